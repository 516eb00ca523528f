"""FP_CJ on spans that are their own mirror image: the forward pass to the middle, mirrored.

References: ``feedplan.reference.reference_time`` (the plan's control structure
re-solved by shooting, no code shared with the planner); the grid optimizer
(``method="lp"``, within 0.5 % of the optimum above it) where the shooting system of
the plan's structure is underdetermined (the ellipse arc); FP_CJ's own construction
with the mirror switched off (the greedy forward pass to the end and the landing on
the backward trajectory); ``feedplan.verify`` (finite differences of the sampled
positions).
"""

from __future__ import annotations

import numpy as np
import pytest

import feedplan as fp
import feedplan.planners.cj as cj
from feedplan.planners._phase import SpanModel
from feedplan.planners.cj.mirror import span_mirror
from feedplan.reference import reference_time

UNIFORM = fp.Limits(vmax=100, amax=1000, jmax=2e4)
#: a quarter turn of a helix from the bottom of its circle (as a G-code G3 with Z
#: writes it): run backwards it is itself with x and y swapped and mirrored
QUARTER = fp.Helix([0.0, 0.0, 0.0], 3.0, 1.8, 0.25, start_angle=-np.pi / 2)
CASES = {
    "ellipse arc": (fp.ExpressionPath(["30*cos(pi*u)", "10*sin(pi*u)"]),
                    fp.Limits(vmax=60, amax=500, jmax=1e4)),
    "helix, 2 turns": (fp.Helix([0, 0, 0], 10.0, 5.0, 2.0),
                       fp.Limits(vmax=100, amax=(1000, 1000, 50), jmax=(2e4, 2e4, 1e3))),
    "lissajous 3pi u": (fp.ExpressionPath(["20*sin(3*pi*u)", "15*sin(2*pi*u)"]), UNIFORM),
    "helix quarter turn": (QUARTER, fp.Limits(vmax=10, amax=1000, jmax=2e4)),
}


def _mirror_of(path, limits):
    return span_mirror(SpanModel(path, limits, 0.0, 1.0))


def _unmirrored(path, limits, monkeypatch):
    with monkeypatch.context() as m:
        m.setattr(cj, "span_mirror", lambda model: None)
        return cj.plan_span(path, limits, 0.0, 1.0, search="quick")


def test_the_symmetries_found():
    arc = _mirror_of(fp.Arc([0, 0], 20.0, 0.0, np.pi), fp.Limits(vmax=150, amax=(800, 500),
                                                                jmax=2e4))
    assert arc is not None and arc.perm == (0, 1) and arc.signs == (-1.0, 1.0)
    quarter = _mirror_of(QUARTER, UNIFORM)
    assert quarter is not None and quarter.perm == (1, 0, 2)
    assert quarter.signs == (-1.0, -1.0, -1.0)
    # the swap of x and y is no symmetry of the bounds where theirs differ
    assert _mirror_of(QUARTER, fp.Limits(vmax=100, amax=(1000, 800, 1000), jmax=2e4)) is None
    assert _mirror_of(fp.Polynomial([[0, 10], [0, 0, 10]]), UNIFORM) is None  # Example 1
    assert _mirror_of(fp.Bezier([[0, 0], [10, 0], [0, 10], [10, 10.01]]), UNIFORM) is None


@pytest.mark.parametrize("name", list(CASES))
def test_mirrored_plan_is_symmetric_continuous_and_verified(name):
    path, limits = CASES[name]
    segs, diag = cj.plan_span(path, limits, 0.0, 1.0, search="quick")
    assert diag["mirrored"]
    plan = fp.plan(path, limits, method="cj", search="quick")
    T = plan.total_time
    assert T == pytest.approx(segs[-1].t_end, rel=1e-15)
    u = np.linspace(0.0, 1.0, 201)
    assert np.max(np.abs(plan.t_at(u) + plan.t_at(1.0 - u) - T)) <= 1e-12 * T
    for a, b in zip(segs[:-1], segs[1:], strict=True):
        assert b.t_start == a.t_end and b.u_start == a.u_end
        assert b.start.s == pytest.approx(a.end.s, rel=1e-9)
        assert b.start.w == pytest.approx(a.end.w, rel=1e-7, abs=1e-7 * b.start.s**2)
    assert segs[-1].end.u == 1.0 and segs[-1].end.s == pytest.approx(0.0, abs=1e-9)
    assert fp.verify(plan, period=1e-4).ok


@pytest.mark.parametrize("name", list(CASES))
def test_mirrored_plan_against_shooting_and_the_unmirrored_construction(name, monkeypatch):
    path, limits = CASES[name]
    plan = fp.plan(path, limits, method="cj", search="quick")
    if name == "ellipse arc":
        t_lp = fp.plan(path, limits, method="lp").total_time
        assert t_lp / 1.005 <= plan.total_time <= t_lp
    else:
        assert plan.total_time == pytest.approx(reference_time(plan), rel=1e-9)
    segs, diag = _unmirrored(path, limits, monkeypatch)
    assert not diag["mirrored"]
    t_greedy = segs[-1].t_end
    if name == "ellipse arc":
        # the greedy second half fell back on bisection there: 1.3992 s against 1.2889
        assert diag["fallbacks"] > 0 and plan.total_time < 0.93 * t_greedy
    else:  # where the greedy resolves, its plan is the same
        assert plan.total_time == pytest.approx(t_greedy, rel=1e-12)
