"""The representation of a curve does not decide its default plan.

The paper's curves written four ways (Polynomial, ExpressionPath, Bezier, BSpline with
one clamped segment) are the same curve; the Bezier and BSpline control points of
Example 2 are thirds, so their floats differ from the polynomial's by round-off. The
default plan's time must agree to 1e-9 (relative), and each plan verifies.
"""

from __future__ import annotations

import pytest

import feedplan as fp

# Example 1, r = (10u, 10u^2): Bernstein points of the quadratic are exact
_EX1 = [fp.Polynomial([[0, 10], [0, 0, 10]]),
        lambda: fp.ExpressionPath(["10*u", "10*u**2"]),
        lambda: fp.Bezier([[0, 0], [5, 0], [10, 10]]),
        lambda: fp.BSpline([[0, 0], [5, 0], [10, 10]], 2)]
# Example 2, r = (10u, 100(3u^3 - 4u^2 + u)): Bernstein points (0, 0), (10/3, 100/3),
# (20/3, -200/3), (10, 0) (power to Bernstein by hand: P1 = c0 + c1/3,
# P2 = c0 + 2 c1/3 + c2/3, P3 = c0 + c1 + c2 + c3)
_EX2_NET = [[0, 0], [10 / 3, 100 / 3], [20 / 3, -200 / 3], [10, 0]]
_EX2 = [fp.Polynomial([[0, 10], [0, 100, -400, 300]]),
        lambda: fp.ExpressionPath(["10*u", "100*(3*u**3 - 4*u**2 + u)"]),
        lambda: fp.Bezier(_EX2_NET),
        lambda: fp.BSpline(_EX2_NET, 3)]


@pytest.mark.parametrize("forms, limits", [
    (_EX1, fp.Limits(jmax=1e4)),
    pytest.param(_EX2, fp.Limits(vmax=200, jmax=1e4), marks=pytest.mark.slow),
    (_EX2, fp.Limits(vmax=100, jmax=1e4)),
    (_EX1, fp.Limits(vmax=80, amax=800, jmax=1e4)),  # the paper's experiment span
], ids=["example1", "example2-v200", "example2-v100", "experiment"])
def test_the_default_plan_does_not_depend_on_how_the_curve_is_written(forms, limits):
    ref_path, *twins = forms
    ref = fp.plan(ref_path, limits)
    assert fp.verify(ref, limits).ok
    for make in twins:
        path = make()
        other = fp.plan(path, limits)
        assert other.total_time == pytest.approx(ref.total_time, rel=1e-9, abs=0), \
            (type(path).__name__, other.diagnostics.get("construction"))
        assert fp.verify(other, limits).ok
