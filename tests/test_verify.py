"""Independent verification: feedplan.verify on hand-built plans with known peaks.

References: the S-curve plans of test_sampling reach exactly V, A and J on axis x
and half of each on axis y (the line (20u, 10u) has y = x/2), by construction in
closed form; the axis-x S-curves on the parabola give y'' = (2 xdot^2 + 2 x xddot)/10,
evaluated here from the segments' own polynomial laws on a fine grid.
"""

from __future__ import annotations

import dataclasses
import os

import numpy as np
import pytest

from feedplan import InvalidInputError, Limits
from feedplan.sampling import sample
from feedplan.verify import Verification, verify
from test_sampling import (
    example1_ca,
    example1_cj,
    example2_cj,
    example2_cj_v100,
    parabola_jerk_plan,
    parabola_s_curve_plan,
    s_curve_plan,
)


def test_valid_s_curve_passes_with_exact_ratios():
    v = verify(s_curve_plan())
    assert isinstance(v, Verification)
    assert v.ok, v.failures
    r = v.ratios()
    assert r["feed"][""] == pytest.approx(1.0, abs=1e-6)
    assert r["acceleration"]["x"] == pytest.approx(1.0, abs=1e-6)
    assert r["acceleration"]["y"] == pytest.approx(0.5, abs=1e-6)
    assert r["jerk"]["x"] == pytest.approx(1.0, abs=1e-6)
    assert r["jerk"]["y"] == pytest.approx(0.5, abs=1e-6)
    assert v.monotone and all(rc.ok for rc in v.rest)


def test_error_bound_is_reported_and_small_at_the_peaks():
    v = verify(s_curve_plan(), period=1e-4)
    for q, step in v.steps.items():
        assert 1e-7 <= step <= 1e-4, q
    for d in v.peaks.values():
        for p in d.values():
            assert 0 < p.error_bound < 1e-4 * p.limit
            assert p.certified_ratio <= p.ratio


def test_peak_location_is_where_the_closed_form_has_it():
    # the jerk of axis x is +J on [0, 0.01] and [0.30, 0.31], -J on [0.10, 0.11] and
    # [0.20, 0.21]; the acceleration is +-A on [0.01, 0.10] and [0.21, 0.30]
    v = verify(s_curve_plan())
    tj = v.peaks["jerk"]["x"].t
    assert any(a <= tj <= b for a, b in [(0, .01), (.1, .11), (.2, .21), (.3, .31)])
    ta = v.peaks["acceleration"]["x"].t
    assert 0.01 <= ta <= 0.1 or 0.21 <= ta <= 0.3
    p = v.peaks["acceleration"]["x"]
    assert p.u == pytest.approx(float(s_curve_plan().u_at(p.t)), abs=1e-12)


def test_scaled_limits_flag_the_right_axis_with_the_right_ratio():
    plan = s_curve_plan()
    v = verify(plan, plan.limits.scaled(0.9))
    assert not v.ok
    bad = {(p.quantity, p.axis) for d in v.peaks.values() for p in d.values() if not p.ok}
    assert bad == {("feed", ""), ("acceleration", "x"), ("jerk", "x")}
    for q in ("acceleration", "jerk"):
        assert v.peaks[q]["x"].ratio == pytest.approx(1 / 0.9, rel=1e-6)
        assert v.peaks[q]["y"].ratio == pytest.approx(0.5 / 0.9, rel=1e-6)
    assert any("acceleration on axis x" in f for f in v.failures)


def test_other_limits_flag_axis_y_only():
    plan = s_curve_plan()
    lim = Limits(vmax=plan.limits.vmax, amax=(1000.0, 400.0), jmax=plan.limits.jmax)
    v = verify(plan, lim)
    assert not v.ok
    assert v.peaks["acceleration"]["y"].ratio == pytest.approx(500 / 400, rel=1e-6)
    assert not v.peaks["acceleration"]["y"].ok and v.peaks["acceleration"]["x"].ok
    assert len(v.failures) == 1 and "acceleration on axis y" in v.failures[0]


def _parabola_y_acceleration_peak(plan):
    """max |y''| of the axis-x S-curves on (10u, 10u^2) from the segments' x(t) laws."""
    peak = 0.0
    for seg in plan.segments:
        tau = np.linspace(0.0, seg.duration, 4001)
        x, xd, xdd = seg.axis_motion(tau)
        peak = max(peak, float(np.max(np.abs(2 * xd**2 + 2 * x * xdd) / 10)))
    return peak


def test_violation_on_a_curved_axis_is_measured_accurately():
    plan = parabola_s_curve_plan()  # limits hold on axis x; axis y exceeds them
    v = verify(plan)
    ref = _parabola_y_acceleration_peak(plan)
    p = v.peaks["acceleration"]["y"]
    assert not p.ok
    # the peak sits on a corner of y'' (a jerk switch of axis x), where the centred
    # difference averages both sides: the reported bound must cover the difference
    assert abs(p.value - ref) <= p.error_bound
    assert p.value == pytest.approx(ref, rel=1e-4)
    # located to within the stencil half-width h
    assert p.t == pytest.approx(plan.segments[-1].t_start, abs=v.steps["acceleration"])
    assert v.peaks["acceleration"]["x"].ratio == pytest.approx(1.0, abs=1e-6)


def test_samples_input_gives_the_same_answer():
    plan = s_curve_plan()
    vs = verify(sample(plan, 1e-3))
    assert vs.ok, vs.failures
    assert vs.position_error is not None and vs.position_error < 1e-12
    assert vs.ratios()["acceleration"]["x"] == pytest.approx(1.0, abs=1e-6)
    assert vs.ratios()["jerk"]["y"] == pytest.approx(0.5, abs=1e-6)
    bad = verify(sample(plan, 1e-3), plan.limits.scaled(0.9))
    assert not bad.ok and bad.peaks["jerk"]["x"].ratio == pytest.approx(1 / 0.9, rel=1e-6)


def test_rest_at_an_interior_stop_is_checked():
    plan = s_curve_plan(vx=50.0, stops=(0.5,))
    v = verify(plan)
    assert v.ok, v.failures
    assert [r.t for r in v.rest] == pytest.approx([0.0, plan.total_time / 2, plan.total_time])
    assert all(r.u_dot <= r.u_dot_bound and r.u_ddot <= r.u_ddot_bound for r in v.rest)
    vs = verify(sample(plan, 1e-3))
    assert vs.ok, vs.failures and len(vs.rest) == 3


def test_a_plan_that_ends_in_motion_is_flagged():
    # one +Jx arc from rest: at its end u-dot = J t^2/20 > 0 and u-ddot = J t/10 > 0
    plan = parabola_jerk_plan()
    v = verify(plan)
    assert not v.ok
    end = v.rest[-1]
    t = plan.total_time
    assert not end.ok
    assert end.u_dot == pytest.approx(1e4 * t**2 / 20, rel=1e-3)
    assert any("not at rest at t = " in f for f in v.failures)
    assert v.rest[0].ok


def test_non_monotone_u_is_flagged():
    smp = sample(s_curve_plan(), 1e-3)
    u = smp.u.copy()
    u[100:110] = u[100:110][::-1]
    pos = smp.position.copy()
    pos[100:110] = pos[100:110][::-1]
    broken = dataclasses.replace(smp, u=u, position=pos)
    v = verify(broken)
    assert not v.monotone and not v.ok
    assert any("u decreases" in f for f in v.failures)


def test_bad_inputs_are_rejected():
    with pytest.raises(InvalidInputError, match="verify needs a feedplan Plan or Samples; got int"):
        verify(42)
    with pytest.raises(InvalidInputError, match="verification period must be > 0"):
        verify(s_curve_plan(), period=-1.0)
    with pytest.raises(InvalidInputError, match="amax has 3 per-axis values but the path has 2"):
        verify(s_curve_plan(), Limits(amax=(1, 2, 3)))


def test_fp_ca_plan_passes_and_its_jerk_is_not_held_to_a_limit():
    plan = example1_ca()
    v = verify(plan)
    assert v.ok, v.failures
    assert "jerk" not in v.peaks
    # FP_CA rides the acceleration bound of some axis on every non-speed arc
    assert max(p.ratio for p in v.peaks["acceleration"].values()) == pytest.approx(1, abs=1e-5)
    bad = verify(plan, plan.limits.scaled(0.9))
    assert not bad.ok
    worst = bad.worst()
    assert worst.ratio == pytest.approx(1 / 0.9, rel=1e-4)


def test_fp_cj_example1_passes():
    plan = example1_cj()
    v = verify(plan)
    assert v.ok, v.failures
    assert max(p.ratio for p in v.peaks["jerk"].values()) == pytest.approx(1, abs=1e-5)


@pytest.mark.slow  # each FP_CJ plan of Example 2 takes 20-40 s
@pytest.mark.parametrize("maker", [example2_cj, example2_cj_v100])
def test_fp_cj_example2_passes(maker):
    plan = maker()
    v = verify(plan)
    assert v.ok, v.failures
    if plan.limits.vmax == 100.0:  # two intervals on the feed bound (V = 200 never binds)
        assert v.peaks["feed"][""].ratio == pytest.approx(1, abs=1e-5)


# ---------------------------------------------------------------- seeded random S-curves
_N_RANDOM = 60 if os.environ.get("FEEDPLAN_LARGE") == "1" else 4


@pytest.mark.parametrize("seed", range(_N_RANDOM))
def test_random_s_curves_pass_and_fail_as_their_closed_form_says(seed):
    # the closed-form S-curve reaches V, A, J on axis x exactly and b/20 of them on y
    rng = np.random.default_rng(seed)
    jx = float(rng.uniform(2e4, 2e5))
    ax = float(rng.uniform(200, 2000))
    vx = float(rng.uniform(ax * ax / jx * 1.05, 80.0)) if ax * ax / jx < 76 else ax * ax / jx
    b = float(rng.uniform(0.5, 15.0))
    try:
        plan = s_curve_plan(b=b, vx=vx, ax=ax, jx=jx)
    except AssertionError:  # the span is too short for this S-curve: nothing to check
        pytest.skip("random parameters give no cruise phase")
    v = verify(plan)
    assert v.ok, v.failures
    # without a constant-acceleration phase the peak is a corner of a(t), which the
    # centred difference rounds off: the reported bound covers it
    p = v.peaks["acceleration"]["y"]
    assert abs(p.value - b / 20 * ax) <= p.error_bound + 1e-6 * p.limit
    assert v.peaks["jerk"]["x"].ratio == pytest.approx(1.0, rel=1e-6)
    f = float(rng.uniform(0.8, 0.98))
    bad = verify(plan, plan.limits.scaled(f))
    assert not bad.ok
    assert bad.peaks["jerk"]["x"].ratio == pytest.approx(1 / f, rel=1e-6)
    # a y bound 5 % below or above the closed-form peak is flagged or not
    g = 0.95 if seed % 2 else 1.05
    lim = Limits(plan.limits.vmax, (ax, g * b / 20 * ax), plan.limits.jmax)
    assert verify(plan, lim).peaks["acceleration"]["y"].ok == (g > 1)


# ---------------------------------------------------------------- ok agrees with the ratios
@pytest.mark.parametrize("period", [5e-3, 7e-3, 1e-2, 2e-2])
def test_samples_whose_last_step_is_shorter_are_not_flagged_at_the_end(period):
    # Regression: the samples were extended past their last uniform point with that
    # point's position, as if at rest there, while the plan still moves to total_time:
    # FP_CA's samples at 1e-2 s showed acceleration y at 1.33 (+-0.41) with ok=True.
    # Every estimate is an average of the true derivative, so for a plan that keeps its
    # limits no ratio exceeds 1 beyond round-off.
    plan = example1_ca()
    smp = sample(plan, period)
    assert smp.t[-1] - smp.t[-2] < period * (1 - 1e-9)  # a shorter last step
    v = verify(smp)
    assert v.ok, v.failures
    for d in v.peaks.values():
        for p in d.values():
            assert p.ratio <= 1 + 1e-9, (p.quantity, p.axis, p.ratio)


@pytest.mark.parametrize("maker, period", [(example1_ca, 1e-2), (example1_cj, 2e-2),
                                           (s_curve_plan, 1e-3)])
@pytest.mark.parametrize("f", [0.9, 0.999, 0.99999, 1.0])
def test_ok_agrees_with_the_printed_ratios(maker, period, f):
    # a ratio above 1 + rtol fails, whatever the error bound; the printed text says so
    plan = maker()
    v = verify(sample(plan, period), plan.limits.scaled(f))
    peaks = [p for d in v.peaks.values() for p in d.values()]
    for p in peaks:
        # the two differ by the stencil's round-off only (4.7e-9 for the jerk at 1 ms)
        assert 0 <= p.ratio - p.certified_ratio <= 1e-7
        if p.ok:
            assert p.ratio <= 1 + v.rtol + 1e-7, (p.quantity, p.axis, p.ratio)
        else:
            assert p.ratio > 1 + v.rtol, (p.quantity, p.axis, p.ratio)
    assert v.ok == all(p.ok for p in peaks)
    text = str(v)
    assert "a lower bound of the true peak" in text and "it fails" in text
    for p in peaks:
        if not p.ok:
            assert f"ratio {p.ratio:.6f}" in text and "FAIL" in text
    if f < 1:
        assert not v.ok  # each plan reaches some limit exactly


def test_coarse_sampling_warns_and_two_samples_are_refused():
    import warnings

    from feedplan import CoarsePeriodWarning

    plan = example1_cj()  # 0.368 s
    with pytest.raises(InvalidInputError, match=r"verify needs at least 3 samples to "
                       r"estimate a derivative; got 2 \(sampling period 10.0 s over "
                       r"0.368\d* s\): sample with a period of at most 0.0368 s"):
        verify(sample(plan, 10.0))
    with pytest.warns(CoarsePeriodWarning, match=r"sampling period 0.05 s is longer than a "
                      r"tenth of the plan's 0.368 s: peaks between samples are not seen"):
        v = verify(sample(plan, 0.05))
    assert v.ok  # the ratios are still lower bounds of the true peaks
    with pytest.warns(CoarsePeriodWarning, match=r"verification period 0.1 s is longer"):
        verify(plan, period=0.1)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        verify(sample(plan, 0.03))  # a tenth or less: no warning
        verify(plan)


@pytest.mark.xfail(strict=True, reason="known finding (2026-12-24): at a period 1000x below "
                   "its default, verify's round-off model is too small for a jerk bound of "
                   "1e6 mm/s^3; the plan's closed-form jerk is at the bound exactly")
def test_known_finding_fine_grid_jerk_false_alarm():
    # the default method's large profile (problem 1,5xx of 2,000): FP_CJ's plan of a short
    # planar arc in 3 axes with J_y = 1e6 mm/s^3. Its closed-form y jerk is J_y on the
    # first segment (1.4 ms) and never above it (at_time on 200,001 points: ratio 1.0);
    # verify at the period the property test falls back to (T / 20,000 = 2e-5 s) reports
    # 1.00083 at t = 1.35 ms, next to the first switch
    import feedplan as fp

    path = fp.Helix([1.0, 2.0, -1.0], 4.42708960890171, 0.0, -0.148672854959412, 0.0)
    lim = Limits(vmax=17.509216293182824,
                 amax=(26735.57992648588, 2814.692821152017, 34462.90734561354),
                 jmax=(1000.0, 999999.9999999979, 999999.9999999979))
    plan = fp.plan(path, lim)
    t = np.linspace(0.0, 0.01, 20_001)
    assert np.max(np.abs(plan.at_time(t).jerk) / np.array(lim.jerk(3))) <= 1 + 1e-12
    ends = min(plan.segments[0].duration, plan.segments[-1].duration)
    assert verify(plan, period=min(plan.total_time / 20_000, ends / 8), rtol=1e-6).ok


def test_rest_check_norm_and_stencils_are_numpys():
    # the rest checks' |x| and stencil weights, hoisted out of the per-stop loop;
    # reference: np.linalg.norm and _fd_weights themselves, bit for bit
    from feedplan.verify import _fd_weights, _norm, _rest_stencils

    rng = np.random.default_rng(5)
    for x in rng.normal(size=(200, 3)) * 10.0 ** rng.integers(-8, 8, (200, 1)):
        assert _norm(x) == float(np.linalg.norm(x))
    off = np.array([0.0, 1.0, 2.0, 3.0]) * -3.7e-5
    w1, w2, w3, hmax, s1, s2 = _rest_stencils(tuple(off.tolist()))
    for w, ref in ((w1, _fd_weights(off[:3], 1)), (w2, _fd_weights(off[:3], 2)),
                   (w3, _fd_weights(off, 3))):
        assert w.tobytes() == ref.tobytes()
    assert hmax == float(np.max(np.abs(off)))
    assert s1 == np.sum(np.abs(w1)) and s2 == np.sum(np.abs(w2))
