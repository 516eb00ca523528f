"""FP_CJ's fast forms round exactly as the array forms they stand for.

The greedy search is sensitive to the last digits of its margins, so every shortcut
must give the same bits as the computation it replaces. References here:

* the array path of ``_margins`` at one point (``np.array([t])``) for the float margin
  rows of a feed arc (``_speed_arc_row``);
* ``path.derivatives(u)`` and ``Segment._state`` for the derivatives an arc's state
  hands back (``Segment._state_derivs``), and ``SpanModel.kinematics`` evaluating the
  path itself for the margins that reuse them.
"""

from __future__ import annotations

import numpy as np
import pytest

import feedplan as fp
from feedplan.arcs import AxisMotionArc, SpeedArc, State, speed_arc_state
from feedplan.paths.composite import Composite
from feedplan.planners._phase import Control, SpanModel
from feedplan.planners._view import SpanView
from feedplan.planners.cj.controls import build_arc
from feedplan.planners.cj.margins import _margin_row, _margins, _speed_arc_row
from feedplan.planners.cj.trajectory import _arc_state_derivs

LIMITS = fp.Limits(vmax=80.0, amax=[800.0, 700.0, 300.0], jmax=[1e4, 9e3, 4e3])


def _paths():
    helix = fp.Helix([1.0, 2.0, 3.0], 4.0, -2.5, 1.7, 0.4)
    spline = fp.BSpline([[0, 0, 0], [10, 10, 1], [20, -5, 2], [30, 10, 1], [40, 0, 0]], 3)
    chain = Composite([fp.Line([0.0, 0.0, 0.0], [5.0, 0.0, 0.0]),
                       fp.Helix([5.0, 5.0, 0.0], 5.0, 4.0, 0.25, -np.pi / 2),
                       fp.Line([10.0, 5.0, 1.0], [10.0, 12.0, 1.0])])
    e = chain._edges
    return [helix, spline,
            SpanView(chain, e[1], e[2]),  # one piece of a program: the affine map
            SpanView(chain, 0.5 * e[1], 0.5 * (e[2] + e[3]))]  # several pieces


@pytest.mark.parametrize("index", range(4))
@pytest.mark.parametrize("mode", [1, -1])
def test_feed_arc_margin_row_equals_the_array_path_bit_for_bit(index, mode):
    path = _paths()[index]
    model = SpanModel(path, LIMITS, 0.0, 1.0)
    for u0 in (0.05, 0.3, 0.62):
        arc, tau_max, _ = build_arc(model, Control("V"), State(u0, 1.0, 0.0), 0.0)
        assert isinstance(arc, SpeedArc) and tau_max > 0
        for t in np.linspace(0.0, tau_max, 23)[1:-1].tolist():
            row = _speed_arc_row(model, arc, Control("V"), mode, t, None)
            assert row is not None
            sw, vi, _, _ = _margins(model, arc, Control("V"), mode, np.array([t]), None)
            assert np.array_equal(row, np.hstack([sw, vi])[0])
            assert np.array_equal(_margin_row(model, arc, Control("V"), mode, t, None), row)


@pytest.mark.parametrize("index", range(4))
def test_an_arc_state_hands_back_the_derivatives_it_evaluated(index):
    path = _paths()[index]
    model = SpanModel(path, LIMITS, 0.0, 1.0)
    st = State(0.2, 2.0 / model.t_scale, 0.0)
    arcs = [build_arc(model, Control("V"), st, 0.0)]
    arcs += [build_arc(model, Control("J", k, 1), st, 0.0) for k in range(model.dim)
             if model.active[k]]
    for arc, tau_max, _ in arcs:
        if not tau_max > 0:
            continue
        tau = np.linspace(0.0, tau_max, 31)
        u, s, w, z, d = arc._state_derivs(tau)
        for got, want in zip((u, s, w, z), arc._state(tau), strict=True):
            assert np.array_equal(got, want, equal_nan=True)
        assert d is not None and np.array_equal(d, path.derivatives(u))
        # the margins computed with them are those that evaluate the path again
        u2, s2, w2, z2, d2 = _arc_state_derivs(arc, tau)
        geom = None if d2 is None else (d2[1], d2[2], d2[3])
        for a, b in zip(model.kinematics(u2, s2, w2, z2, geometry=geom),
                        model.kinematics(u2, s2, w2, z2), strict=True):
            assert np.array_equal(a, b, equal_nan=True)
        if isinstance(arc, AxisMotionArc):  # one point: the float form, nothing to hand back
            assert arc._state_derivs(np.array([0.5 * tau_max]))[4] is None


@pytest.mark.parametrize("index", range(4))
def test_a_feed_arc_state_at_one_point_rounds_as_the_array_form(index):
    # reference: speed_arc_state and path.derivatives on the arc's u (the array forms);
    # the one-point state evaluates the path by its float form instead
    path = _paths()[index]
    model = SpanModel(path, LIMITS, 0.0, 1.0)
    arc, tau_max, _ = build_arc(model, Control("V"), State(0.1, 1.0, 0.0), 0.0)
    for t in np.linspace(0.0, tau_max, 17).tolist():
        u, s, w, z, d = arc._state_derivs(np.array([t]))
        assert np.array_equal(u, arc._u_at(np.array([t])))
        assert np.array_equal(d, path.derivatives(u))
        for got, want in zip((s, w, z), speed_arc_state(path, arc.feed, u), strict=True):
            assert np.array_equal(got, want)


@pytest.mark.parametrize("index", range(4))
@pytest.mark.parametrize("mode", [1, -1])
def test_margin_rows_with_the_constant_speed_jerk_column_equal_the_array_path(index, mode):
    # reference: the array path of _margins at one point with csj=True for the column to
    # the constant-speed jerk arcs (SpanModel.csj_speed on x''' there; the float rows use
    # math.cbrt), and the float row without it for the others
    path = _paths()[index]
    model = SpanModel(path, LIMITS, 0.0, 1.0)
    st = State(0.2, 2.0 / model.t_scale, 0.0)
    arcs = [build_arc(model, Control("V"), State(0.3, 1.0, 0.0), 0.0)]
    arcs += [build_arc(model, Control("J", k, 1), st, 0.0) for k in range(model.dim)
             if model.active[k]]
    compared = 0
    for arc, tau_max, _ in arcs:
        if not tau_max > 0:
            continue
        c = Control("V") if isinstance(arc, SpeedArc) else Control("J", arc.axis, 1)
        for t in np.linspace(0.0, tau_max, 19)[1:-1].tolist():
            row = _margin_row(model, arc, c, mode, t, None, csj=True)
            _, vi, labels, _ = _margins(model, arc, c, mode, np.array([t]), None, csj=True)
            assert labels[-1].startswith("CSJ")
            assert np.array_equal(row[-1:], vi[0, -1:])
            assert np.array_equal(row[:-1], _margin_row(model, arc, c, mode, t, None))
            compared += 1
    assert compared >= 17 * 2
