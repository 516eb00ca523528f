"""Bounds as objects (feedplan.constraints) and the sampled check (feedplan.checks).

* A bound defined here alone, a lower feed bound on part of the path, reaches the
  shared check and the final guard without an edit of the library: a plan that
  breaks it is refused with the bound named, one that keeps it passes.
* Each built-in bound's ratios equal those computed here from the path's derivatives
  and the plan's u, u-dot, u-ddot, u-dddot by the chain rule.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np
import pytest

import feedplan as fp
from feedplan.checks import check_segments
from feedplan.constraints import (
    AccelerationBound,
    AxisVelocityBound,
    ChordErrorBound,
    FeedBound,
    JerkBound,
    PieceFeedCapBound,
    constraints_of,
)
from feedplan.kinematics import SampleKinematics
from feedplan.planners import _guard

PATH = fp.Polynomial([[0, 10], [0, 0, 10]])  # (10u, 10u^2)
LIMITS = fp.Limits(vmax=80, amax=800, jmax=1e4)


class PartFeedBound:
    """A toy bound: feed <= ``cap`` [mm/s] on u in [0.3, 0.6], free elsewhere."""

    name: ClassVar[str] = "feed on [0.3, 0.6]"
    jerk_only: ClassVar[bool] = False

    def __init__(self, cap: float):
        self.cap = cap

    def ratios(self, path, kin):
        on = (kin.u >= 0.3) & (kin.u <= 0.6)
        return np.where(on, kin.feed / self.cap, 0.0)


class ToyJerkBound(PartFeedBound):
    """The same toy bound, declared for jerk-confined methods only."""

    jerk_only: ClassVar[bool] = True


# ------------------------------------------------------------ a bound of the caller's
@pytest.mark.parametrize("method", ["cj", "ca"])
def test_the_shared_check_refuses_a_plan_that_breaks_a_toy_bound(method):
    plan = fp.plan(PATH, LIMITS, method=method)
    _, feed, *_ = _chain_rule(PATH, plan)
    toy = PartFeedBound(0.5 * feed.max())
    with pytest.raises(fp.InfeasibleError, match=r"feed on \[0\.3, 0\.6\] reaches") as info:
        check_segments(plan.path, plan.segments, [toy])
    assert info.value.step == "sampled check" and 0.0 <= info.value.u <= 0.6
    with pytest.raises(fp.InfeasibleError, match=r"feed on \[0\.3, 0\.6\] reaches") as info:
        _guard(PATH, LIMITS, plan.segments, method, 0.0, 1.0, extra=(toy,))
    assert info.value.step == "final guard"
    slow = fp.plan(PATH, LIMITS.replace(vmax=0.45 * feed.max()), method=method)
    check_segments(slow.path, slow.segments, [toy])
    _guard(PATH, slow.limits, slow.segments, method, 0.0, 1.0, extra=(toy,))


def test_the_guard_applies_a_jerk_only_bound_to_jerk_confined_methods_only():
    plan = fp.plan(PATH, LIMITS, method="ca")
    toy = ToyJerkBound(1.0)
    _guard(PATH, LIMITS, plan.segments, "ca", 0.0, 1.0, extra=(toy,))
    cj = fp.plan(PATH, LIMITS, method="cj")
    with pytest.raises(fp.InfeasibleError, match=r"feed on \[0\.3, 0\.6\] reaches"):
        _guard(PATH, LIMITS, cj.segments, "cj", 0.0, 1.0, extra=(toy,))


def test_the_limits_bounds_with_a_toy_bound_check_a_plan():
    plan = fp.plan(PATH, LIMITS, method="cj")
    bounds = constraints_of(plan.limits, plan.path, jerk_confined=True)
    check_segments(plan.path, plan.segments, [*bounds, PartFeedBound(1e3)])
    with pytest.raises(fp.InfeasibleError, match="acceleration reaches"):
        check_segments(plan.path, plan.segments,
                       constraints_of(LIMITS.replace(amax=700), PATH, jerk_confined=True))


def test_constraints_of_in_the_guards_order():
    limits = LIMITS.replace(axis_vmax=(60, 50), chord_error=1e-4, period=2e-3)
    capped = fp.Composite([fp.Line([0, 0], [20, 0]), fp.Line([20, 0], [40, 0])],
                          feed_cap=[30.0, 60.0])
    names = [c.name for c in constraints_of(limits, capped, jerk_confined=True)]
    assert names == ["feed", "axis velocity", "chord error feed cap", "piece feed cap (F)",
                     "acceleration", "jerk"]
    assert [c.name for c in constraints_of(limits, PATH, jerk_confined=False)] == [
        "feed", "axis velocity", "chord error feed cap", "acceleration"]
    assert constraints_of(fp.Limits(), PATH, jerk_confined=True) == []


# ------------------------------------------------------------ the built-in bounds
def _chain_rule(path, plan, n=3001):
    """Interior samples of the plan: (u, feed, velocity, acceleration, jerk, r', r'')
    from the path's derivatives and u, u-dot, u-ddot, u-dddot."""
    t = np.linspace(0.0, plan.total_time, n)[1:-1]
    u, s, w, z = plan.state_at_time(t)
    d = path.derivatives(u)
    s_, w_, z_ = s[:, None], w[:, None], z[:, None]
    vel = d[1] * s_
    acc = d[2] * s_**2 + d[1] * w_
    jerk = d[3] * s_**3 + 3 * d[2] * s_ * w_ + d[1] * z_
    feed = np.sqrt(np.sum(d[1] ** 2, axis=1)) * s
    return (u, s, w, z), feed, vel, acc, jerk, d[1], d[2]


def test_each_builtin_bound_gives_the_chain_rules_ratios():
    plan = fp.plan(PATH, LIMITS, method="cj")
    states, feed, vel, acc, jerk, d1, d2 = _chain_rule(PATH, plan)
    kin = SampleKinematics.of(PATH, *states)
    V, A, J = np.array([60.0, 50.0]), np.array([800.0, 700.0]), np.array([1e4, 2e4])
    close = {"rtol": 1e-12, "atol": 1e-12}
    np.testing.assert_allclose(FeedBound(80.0).ratios(PATH, kin), feed / 80.0, **close)
    np.testing.assert_allclose(AxisVelocityBound(V).ratios(PATH, kin),
                               np.maximum(abs(vel[:, 0]) / 60, abs(vel[:, 1]) / 50), **close)
    np.testing.assert_allclose(AccelerationBound(A).ratios(PATH, kin),
                               np.maximum(abs(acc[:, 0]) / 800, abs(acc[:, 1]) / 700), **close)
    np.testing.assert_allclose(JerkBound(J).ratios(PATH, kin),
                               np.maximum(abs(jerk[:, 0]) / 1e4, abs(jerk[:, 1]) / 2e4),
                               rtol=1e-9, atol=1e-12)
    # the chord error: v <= 4 / (kappa T) asin(sqrt(kappa delta / 2)), kappa of a plane curve
    delta, period = 1e-4, 2e-3
    kappa = abs(d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / np.hypot(d1[:, 0], d1[:, 1]) ** 3
    cap = 4 / (kappa * period) * np.arcsin(np.sqrt(kappa * delta / 2))
    np.testing.assert_allclose(ChordErrorBound(delta, period).ratios(PATH, kin), feed / cap,
                               rtol=1e-10)


def test_the_piece_feed_cap_bound_takes_the_smaller_cap_at_a_joint():
    capped = fp.Composite([fp.Line([0, 0], [20, 0]), fp.Line([20, 0], [40, 0])],
                          feed_cap=[30.0, 60.0])
    plan = fp.plan(capped, fp.Limits(vmax=100, amax=800, jmax=1e4))
    states, feed, *_ = _chain_rule(capped, plan)
    u = states[0]
    kin = SampleKinematics.of(capped, *states)
    cap = np.where(u <= 0.5, 30.0, 60.0)  # the joint at u = 0.5 keeps both caps
    np.testing.assert_allclose(PieceFeedCapBound().ratios(capped, kin), feed / cap,
                               rtol=1e-12, atol=1e-15)


def _first_violation_one_segment_at_a_time(path, segments, constraints):
    """The reference: each segment alone, its own ``state`` at the check's samples,
    the first failing check of the first failing segment, as (text, u)."""
    from feedplan.checks import SAMPLES_MAX, SAMPLES_MIN, SAMPLES_PER_SPAN
    from feedplan.tolerances import GUARD_RTOL
    u_a, u_b = segments[0].u_start, segments[-1].u_end
    for g in segments:
        if g.duration <= 0:
            continue
        n = int(np.clip(SAMPLES_PER_SPAN * (g.u_end - g.u_start) / (u_b - u_a),
                        SAMPLES_MIN, SAMPLES_MAX))
        u, s, w, z = g.state(g.t_start + g.duration * np.linspace(1e-4, 1 - 1e-4, n))
        kin = SampleKinematics.of(path, u, s, w, z)
        for c in constraints:
            worst = float(np.nanmax(c.ratios(path, kin)))
            if worst > 1 + GUARD_RTOL:
                return c.name, g.u_start, worst
    return None


@pytest.mark.parametrize("method", ["cj", "ca", "lp"])
def test_the_batched_check_reports_the_violation_a_segment_by_segment_check_meets_first(
        method):
    """find_violation evaluates every segment's samples in one batch; the violation it
    reports (bound, segment, ratio) is the one a loop over the segments, each on its own
    closed form, meets first: with a bound broken on several segments, and with two
    bounds broken where the second is met earlier in time."""
    from feedplan.checks import find_violation
    plan = fp.plan(PATH, LIMITS, method=method)
    _, feed, *_ = _chain_rule(PATH, plan)
    cases = [[PartFeedBound(0.5 * feed.max())],
             [PartFeedBound(0.5 * feed.max()), FeedBound(0.3 * feed.max())],
             [AccelerationBound(np.array([400.0, 400.0])), FeedBound(0.3 * feed.max())],
             [FeedBound(2 * feed.max())]]
    for bounds in cases:
        ref = _first_violation_one_segment_at_a_time(PATH, plan.segments, bounds)
        got = find_violation(PATH, plan.segments, bounds, 0.0, 1.0)
        if ref is None:
            assert got is None
            continue
        name, u, worst = ref
        assert got is not None and got.u == u
        assert got.why.startswith(f"{name} reaches {worst:.6g} x its bound")
