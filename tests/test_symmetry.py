"""Spans that are mirror images or reversals of another are planned once.

Per-axis bounds do not see an axis's sign and a plan runs from rest to rest, so a plan
of a span is, mirrored and run backwards, one of its mirror image and of its reversal
(``planners/_symmetry.py``). The reference is the same program planned span by span
with the reuse switched off (``driver.REUSE_CONGRUENT``): the same span times and axis
positions; and ``feedplan.verify`` on the plan with the reuse.
"""

from __future__ import annotations

import numpy as np
import pytest

import feedplan
from feedplan import Bezier, Composite, Limits, Line
from feedplan.planners import _symmetry as symmetry
from feedplan.planners import driver
from feedplan.planners._view import SpanView

POINTS = np.array([[0.0, 0.0, 0.0], [10.0, 2.5, 0.25], [20.0, -7.5, 1.0],
                   [30.0, 0.0, 1.5]])
OFFSET = np.array([50.0, -8.0, 4.0])
LIMITS = Limits(vmax=60.0, amax=800.0, jmax=2e4)


def _program(signs, reverse: bool, nudge: float = 0.0) -> Composite:
    """The S-curve, a link and its copy mirrored by ``signs`` (and reversed), with a
    corner (a stop) at every joint; ``nudge`` moves one control point of the copy."""
    copy = POINTS * np.asarray(signs) + OFFSET
    if reverse:
        copy = copy[::-1].copy()
    copy[1, 1] += nudge
    first, second = Bezier(POINTS), Bezier(copy)
    return Composite([first, Line(POINTS[-1], copy[0]), second])


def _span_times(plan):
    spans = plan.diagnostics["spans"]
    edges = [spans[0]["u_start"]] + [s["u_end"] for s in spans]
    return np.diff([float(plan.t_at(u)) for u in edges])


CASES = [((-1.0, 1.0, 1.0), True), ((1.0, -1.0, 1.0), False), ((-1.0, -1.0, -1.0), True),
         ((1.0, 1.0, 1.0), True), ((1.0, 1.0, -1.0), False)]


@pytest.mark.parametrize("method", ["cj", "auto"])
@pytest.mark.parametrize("signs, reverse", CASES)
def test_mirrored_and_reversed_copies_plan_as_their_own(method, signs, reverse, monkeypatch):
    path = _program(signs, reverse)
    plan = feedplan.plan(path, LIMITS, method=method, workers=1)
    spans = plan.diagnostics["spans"]
    assert len(spans) == 3
    copy = spans[2]
    assert copy["congruent_to"] == 0
    assert copy["symmetry"] == {"mirrored_axes": [k for k in range(3) if signs[k] < 0],
                                "reversed": reverse}
    monkeypatch.setattr(driver, "REUSE_CONGRUENT", False)
    own = feedplan.plan(path, LIMITS, method=method, workers=1)
    assert "congruent_to" not in own.diagnostics["spans"][2]
    np.testing.assert_allclose(_span_times(plan), _span_times(own), rtol=1e-9)
    # the carried plan follows the copy's own positions (its axis closed forms mirrored)
    t0, t1 = float(plan.t_at(copy["u_start"])), float(plan.t_at(copy["u_end"]))
    t = np.linspace(t0, t1, 61)
    np.testing.assert_allclose(plan.at_time(t).position, own.at_time(t).position, atol=1e-8)
    assert feedplan.verify(plan).ok


def test_a_copy_that_differs_is_planned_itself():
    # a control point moved by 1e-6 mm: derivatives differ by far more than the
    # congruence tolerance (1e-10 of their scale)
    plan = feedplan.plan(_program((-1.0, 1.0, 1.0), True, nudge=1e-6), LIMITS, method="cj",
                         workers=1)
    assert "congruent_to" not in plan.diagnostics["spans"][2]


def test_match_finds_the_signs_and_the_direction():
    path = _program((1.0, -1.0, -1.0), True)
    e = path._edges
    p, q = SpanView(path, e[0], e[1]), SpanView(path, e[2], e[3])
    sp, sq = symmetry.signature(p, "L"), symmetry.signature(q, "L")
    assert symmetry.match(sq, sp, 1e-10) == ((1.0, -1.0, -1.0), True)
    assert symmetry.match(sp, sq, 1e-10) == ((1.0, -1.0, -1.0), True)
    assert symmetry.match(sq, symmetry.signature(q, "other limits"), 1e-10) is None
    line = SpanView(path, e[1], e[2])
    assert symmetry.match(sq, symmetry.signature(line, "L"), 1e-10) is None
    sym = symmetry.symmetry_between(q, p, (1.0, -1.0, -1.0), True)
    x = np.linspace(0.0, 1.0, 11)
    np.testing.assert_allclose(q.evaluate(x),
                               p.evaluate(1.0 - x) * np.array(sym.signs) + sym.offset,
                               atol=1e-12)


def test_a_reversal_without_a_reversed_form_is_planned_itself():
    # FP_CA's acceleration arcs have no reversed form here: the reversed copy is
    # planned itself; the mirrored one (no reversal) reuses the plan
    lim = Limits(vmax=60.0, amax=800.0)
    rev = feedplan.plan(_program((-1.0, 1.0, 1.0), True), lim, method="ca", workers=1)
    assert "congruent_to" not in rev.diagnostics["spans"][2]
    mir = feedplan.plan(_program((-1.0, 1.0, 1.0), False), lim, method="ca", workers=1)
    assert mir.diagnostics["spans"][2]["congruent_to"] == 0
    assert feedplan.verify(mir).ok


def test_a_carried_plan_the_guard_refuses_is_planned_anew(monkeypatch):
    # axis closed forms left unmirrored are another law on the copy: the guard refuses
    # it, and the copy is planned itself
    real = symmetry.apply

    def unmirrored(sym, segments, path):
        return real(symmetry.Symmetry((1.0,) * len(sym.signs), sym.reverse,
                                                sym.offset), segments, path)

    monkeypatch.setattr(driver.symmetry, "apply", unmirrored)
    plan = feedplan.plan(_program((-1.0, 1.0, 1.0), True), LIMITS, method="cj", workers=1)
    assert "congruent_to" not in plan.diagnostics["spans"][2]
    assert feedplan.verify(plan).ok
