"""Congruent spans of a program are planned once: keys, layouts and the reused plans.

A program repeats its passes (depth steps, repeated features); a span that is another
one moved by a translation has the same derivatives, so the same time law is a plan of
both (``Path.congruence_key``, ``SpanView.same_layout``, the driver's reuse). The
reference for the reused plans is the same program planned span by span with the reuse
switched off (``driver.REUSE_CONGRUENT``), and ``feedplan.verify`` on the reused plan.
"""

from __future__ import annotations

import numpy as np
import pytest

import feedplan
from feedplan import Arc, Bezier, BSpline, Composite, Helix, Limits, Line, Polynomial
from feedplan.arcs import AxisMotionArc, Segment
from feedplan.paths import path_from_dict
from feedplan.planners import driver
from feedplan.planners._view import SpanView

# dyadic coordinates: a translation by OFFSET is exact in floats, so the moved copies'
# derivative tables are those of the originals bit for bit
OFFSET = np.array([16.0, -8.0, 4.0])
POINTS = np.array([[0.0, 0.0, 0.0], [10.0, 2.5, 0.25], [20.0, -7.5, 1.0],
                   [30.0, 0.0, 1.5]])


def _families():
    """(path, the same path moved by OFFSET) of every family with a key."""
    p, q = POINTS, POINTS + OFFSET
    knots = [0, 0, 0, 0, 0.5, 1, 1, 1, 1]
    five = np.vstack([p, [[40.0, 5.0, 2.0]]])
    return [(Line(p[0], p[2]), Line(q[0], q[2])),
            (Arc([1.0, 2.0], 5.0, 0.25, 2.0), Arc([17.0, -6.0], 5.0, 0.25, 2.0)),
            (Helix([1.0, 2.0, 3.0], 4.0, -2.5, 1.5, 0.5),
             Helix([17.0, -6.0, 7.0], 4.0, -2.5, 1.5, 0.5)),
            (Bezier(p), Bezier(q)),
            (Polynomial([[0, 10, 5, -1], [1, -4, 2, 0.5]]),
             Polynomial([[16, 10, 5, -1], [-7, -4, 2, 0.5]])),
            (BSpline(five, 3, knots), BSpline(five + OFFSET, 3, knots))]


@pytest.mark.parametrize("index", range(6))
def test_moved_copy_has_the_key_and_the_derivatives(index):
    # the key's promise, checked on the derivative tables themselves
    path, moved = _families()[index]
    assert path.congruence_key() is not None
    assert path.congruence_key() == moved.congruence_key()
    u = np.linspace(0.0, 1.0, 101)
    d, dm = path._derivatives(u, "right"), moved._derivatives(u, "right")
    assert np.array_equal(d[1:], dm[1:])
    assert not np.array_equal(d[0], dm[0])  # (moved indeed)


@pytest.mark.parametrize("index", range(6))
def test_other_shapes_have_other_keys(index):
    # the same family stretched by 2: other derivatives, another key
    path, _ = _families()[index]
    d = path.to_dict()
    for name in ("p0", "p1", "control_points", "coefficients"):
        if name in d:
            d[name] = (2.0 * np.asarray(d[name])).tolist()
    for name in ("radius",):
        if name in d:
            d[name] = 2.0 * d[name]
    other = path_from_dict(d)
    assert other.congruence_key() != path.congruence_key()


def test_nurbs_has_no_key():
    nurbs = BSpline(POINTS, 3, weights=[1.0, 2.0, 1.0, 1.0])
    assert nurbs.congruence_key() is None


def test_same_layout_uses_the_piece_widths():
    # joints compared to rtol of the piece's width: a short piece is held closer
    lay = np.array([0.0, 0.999, 0.999, 0.001, 0.0, 1.0])
    near = lay.copy()
    near[2] += 0.5e-10 * 0.001  # the short piece's joint moved by half rtol of its width
    far = lay.copy()
    far[2] += 2e-10 * 0.001
    assert SpanView.same_layout(lay, near, 1e-10)
    assert not SpanView.same_layout(lay, far, 1e-10)
    assert not SpanView.same_layout(lay, lay[:4], 1e-10)


def _two_passes():
    """A program of the same S-curve pass twice, the second moved by OFFSET, with a
    straight run of two collinear lines (one span of two pieces) in each, stops between."""
    def one(off):
        a = POINTS + off
        mid = a[-1] + np.array([10.0, 0.0, 0.0])
        return [Bezier(a), Line(a[-1], mid), Line(mid, mid + [5.0, 0.0, 0.0])]
    first = one(np.zeros(3))
    second = one(OFFSET)
    link = Line(first[-1].p1, second[0].control_points[0])
    return Composite([*first, link, *second])


def _span_times(plan):
    spans = plan.diagnostics["spans"]
    edges = [spans[0]["u_start"]] + [s["u_end"] for s in spans]
    return np.diff([float(plan.t_at(u)) for u in edges])


@pytest.mark.parametrize("method, workers", [("ca", 1), ("cj", 1), ("auto", 1), ("ca", 2)])
def test_reused_spans_plan_as_their_own(method, workers, monkeypatch):
    # (workers 2: the first spans planned in the pool, the copies here)
    path = _two_passes()
    lim = Limits(vmax=60.0, amax=800.0, jmax=None if method == "ca" else 2e4)
    plan = feedplan.plan(path, lim, method=method, workers=workers)
    spans = plan.diagnostics["spans"]
    reused = [k for k, s in enumerate(spans) if "congruent_to" in s]
    # the second pass's curve and its straight run of two pieces reuse the first's
    assert len(reused) >= 2
    assert any(len(SpanView(path, s["u_start"], s["u_end"]).pieces) == 2
               for s in (spans[k] for k in reused))
    monkeypatch.setattr(driver, "REUSE_CONGRUENT", False)
    own = feedplan.plan(path, lim, method=method, workers=1)
    assert all("congruent_to" not in s for s in own.diagnostics["spans"])
    np.testing.assert_allclose(_span_times(plan), _span_times(own), rtol=1e-9)
    assert feedplan.verify(plan).ok
    # the moved copies follow their own span's positions
    for k in reused:
        s = spans[k]
        t0 = float(plan.t_at(s["u_start"]))
        t1 = float(plan.t_at(s["u_end"]))
        t = np.linspace(t0, t1, 50)
        np.testing.assert_allclose(plan.at_time(t).position, own.at_time(t).position,
                                   atol=1e-9)


def test_a_reused_plan_the_guard_refuses_is_planned_anew(monkeypatch):
    # an axis-motion arc left at the first span's positions is another law on the moved
    # span: the guard refuses it, and the span is planned itself
    monkeypatch.setattr(AxisMotionArc, "moved", Segment.moved)
    path = _two_passes()
    lim = Limits(vmax=60.0, amax=800.0, jmax=2e4)
    plan = feedplan.plan(path, lim, method="cj", workers=1)
    curved = [s for s in plan.diagnostics["spans"]
              if not isinstance(SpanView(path, s["u_start"], s["u_end"]).pieces[0], Line)]
    assert len(curved) == 2 and all("congruent_to" not in s for s in curved)
    monkeypatch.setattr(driver, "REUSE_CONGRUENT", False)
    own = feedplan.plan(path, lim, method="cj", workers=1)
    np.testing.assert_allclose(_span_times(plan), _span_times(own), rtol=1e-9)
