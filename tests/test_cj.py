"""FP_CJ: the paper's Example 1, bang-bang-singular plans, and independent checks.

References used here, none of which shares code with the planner:

* ``feedplan.reference.shoot`` / ``reference_time``: the plan's control structure
  re-solved from scratch by shooting with a DOP853 integration of the time-domain
  ODE (u, s, w)' = (s, w, z) and exact switching conditions (rtol 1e-12);
* ``feedplan.verify``: positions r(u(t)) from the path at the plan's time law,
  differentiated numerically with a bounded finite-difference error;
* closed forms for the first piece of Example 1 (u' = 5 (6u)^(2/3)).
"""

from __future__ import annotations

import numpy as np
import pytest

import feedplan as fp
from feedplan.reference import reference_time


@pytest.fixture(scope="module")
def example1():
    return fp.plan(fp.Polynomial([[0, 10], [0, 0, 10]]), fp.Limits(jmax=1e4), method="cj")


def test_example1_switching_points_and_labels(example1):
    # paper: segments controlled by Jx, Jy, -Jx, -Jy, Jy; switches at 0.05, 0.1893, 0.4336, 0.9580
    assert [s.control for s in example1.segments] == ["+Jx", "+Jy", "-Jx", "-Jy", "+Jy"]
    inner = [s.u_end for s in example1.segments[:-1]]
    assert inner == pytest.approx([0.05, 0.1893, 0.4336, 0.9580], abs=5e-4)


def test_example1_first_piece_closed_form(example1):
    # on [0, 0.05]: x = 10u with j_x = J gives x = J t^3 / 6, so u' = 5 (6u)^(2/3)
    u = np.linspace(1e-4, 0.0499, 25)
    assert example1.u_dot(u) == pytest.approx(5 * (6 * u) ** (2 / 3), rel=1e-9)


def test_example1_total_time_against_shooting(example1):
    ref = reference_time(example1)
    assert example1.total_time == pytest.approx(ref, rel=1e-9)


def test_example1_continuity_and_rest(example1):
    segs = example1.segments
    for a, b in zip(segs[:-1], segs[1:], strict=True):
        assert b.t_start == a.t_end
        assert b.start.s == pytest.approx(a.end.s, rel=1e-9, abs=1e-9)
        assert b.start.w == pytest.approx(a.end.w, rel=1e-7, abs=1e-7)
    assert segs[0].start.s == 0 and segs[0].start.w == 0
    assert segs[-1].end.s == pytest.approx(0, abs=1e-9)
    assert segs[-1].end.w == pytest.approx(0, abs=1e-6)


def test_example1_time_law_inverse(example1):
    t = np.linspace(0, example1.total_time, 301)
    u = example1.u_at(t)
    assert np.all(np.diff(u) > 0)
    assert example1.t_at(u) == pytest.approx(t, abs=1e-11)


def test_example1_passes_independent_verification(example1):
    v = fp.verify(example1, period=1e-4)
    assert v.ok, v
    # both jerk limits are active somewhere (bang-bang control)
    assert v.ratios()["jerk"]["x"] == pytest.approx(1.0, abs=1e-3)
    assert v.ratios()["jerk"]["y"] == pytest.approx(1.0, abs=1e-3)


# bang-bang-singular: acceleration and feed bounds active as well
SINGULAR_CASES = {
    "parabola, A and V active": (
        fp.Polynomial([[0, 10], [0, 0, 10]]), fp.Limits(vmax=80, amax=800, jmax=1e6)),
    "helix, weak z, A and V active": (
        fp.Helix([0, 0, 0], 10, 2, 1.0),
        fp.Limits(vmax=60, amax=[800, 800, 300], jmax=[1e5, 1e5, 2e4])),
    "experiment span": (fp.Polynomial([[0, 10], [0, 0, 10]]),
                        fp.Limits(vmax=80, amax=800, jmax=1e4)),
}


@pytest.fixture(scope="module", params=list(SINGULAR_CASES))
def singular_case(request):
    path, limits = SINGULAR_CASES[request.param]
    return request.param, path, limits, fp.plan(path, limits, method="cj")


def test_singular_total_time_against_shooting(singular_case):
    _, _, _, plan = singular_case
    assert plan.total_time == pytest.approx(reference_time(plan), rel=1e-6)


def test_singular_passes_independent_verification(singular_case):
    _, _, _, plan = singular_case
    v = fp.verify(plan, period=1e-4)
    assert v.ok, v


def test_cj_not_faster_than_ca(singular_case):
    # FP_CA is a relaxation of FP_CJ (it ignores the jerk bound)
    _, path, limits, plan = singular_case
    assert plan.total_time >= fp.plan(path, limits, method="ca").total_time


def test_singular_labels_include_acceleration_and_feed():
    path, limits = SINGULAR_CASES["parabola, A and V active"]
    plan = fp.plan(path, limits, method="cj")
    labels = {s.control for s in plan.segments}
    assert "V" in labels and {"+Ax", "+Ay"} <= labels and {"-Ay"} <= labels
    summ = plan.summary()
    assert summ["peak_ratio"]["feed"] == pytest.approx(1.0, abs=1e-6)
    assert summ["controls"]["V"]["duration"] > 0


@pytest.mark.slow
def test_experiment_five_identical_spans():
    piece = fp.Polynomial([[0, 10], [0, 0, 10]])
    # each copy starts where the last ended
    copies = [fp.Polynomial([[10 * k, 10], [10 * k, 0, 10]]) for k in range(5)]
    path = fp.Composite(copies, stop_at_joints=True)
    limits = fp.Limits(vmax=80, amax=800, jmax=1e4)
    plan = fp.plan(path, limits, method="cj")
    single = fp.plan(piece, limits, method="cj")
    assert plan.total_time == pytest.approx(5 * single.total_time, rel=1e-9)
    assert plan.total_time >= fp.plan(path, limits, method="ca").total_time
    v = fp.verify(plan, period=2e-4)
    assert v.ok, v


def test_needs_jerk_limit():
    with pytest.raises(fp.InvalidInputError, match="FP_CJ needs jmax"):
        fp.plan(fp.Polynomial([[0, 10], [0, 0, 10]]), fp.Limits(vmax=80, amax=800), method="cj")


@pytest.mark.slow
def test_unresolved_case_raises_loudly():
    # a C2 B-spline whose knot sits on a sharp turn of y (jerk bounds only): the exact
    # approach to the knot follows a slow manifold of +Jy arcs that has no switching
    # point of the greedy kinds, and the back-off lands in a dead end; the planner must
    # say so (InfeasibleError naming the step and u), never return a bad plan
    path = fp.BSpline([[0, 0], [10, 10], [20, -5], [30, 10], [40, 0]], 3)
    with pytest.raises(fp.InfeasibleError, match="cannot resolve") as info:
        fp.plan(path, fp.Limits(jmax=1e4), method="cj")
    assert info.value.u is not None


@pytest.mark.slow
def test_landing_search_with_gaps_in_its_domain_raises_infeasible():
    # found by the large property profile: on this arc the landing search's function is
    # undefined at points between defined ones (its domain is not an interval), and the
    # sub-sample of a cell raised the planner's internal "undefined" signal out of
    # feedplan.plan; the case must end as an InfeasibleError with its reason
    path = fp.Arc([1.0, -2.0], 37.934504182364584, -0.0, -4.664874479880289)
    limits = fp.Limits(vmax=598.5348554460271, amax=(1527.2162863787555, 648.1986451932237),
                       jmax=(2504.9659882001492, 198297.52891453696))
    with pytest.raises(fp.InfeasibleError, match="cannot resolve"):
        fp.plan(path, limits, method="cj")


# numpy's floating-point warnings from inside the planner are not for the user (they
# leaked from scipy's minimizer and from inf * 0 in the kinematics of a state at
# infinite u-dot): these cases met both
NO_WARNINGS = pytest.mark.filterwarnings("error::RuntimeWarning")


def _collocation_check(plan):
    """The plan against the structure-agnostic direct-collocation optimum of its problem
    (CasADi + IPOPT, grids 100/200/400, Richardson-extrapolated): within the
    extrapolation's error band and 1e-3, and not slower than any grid's optimum (the
    piecewise-constant-jerk transcription is a restriction of the problem, so every
    grid's time is at least the optimum's; a plan that passes verify and beats them
    all is within the band of the optimum)."""
    pytest.importorskip("casadi")
    from feedplan.reference import collocation_optimum

    opt = collocation_optimum(plan.path, plan.limits)
    assert plan.total_time == pytest.approx(opt.total_time, rel=1e-3)
    assert abs(plan.total_time - opt.total_time) <= 1.5 * opt.error_estimate, opt
    assert all(t > plan.total_time for t in opt.times), opt


@pytest.mark.slow
@NO_WARNINGS
def test_example2_v100_is_bang_bang_singular():
    # Example 2 with V = 100: the feed bound binds on two intervals. After the first
    # speed arc the plan leaves VLS3 with the minimal jerk (+Jy), switches to -Jx at a
    # CASS right before the turn of y (u = 0.7384, passed under x's jerk bound) and to
    # -Jy after it, and touches VLS3 again tangentially: the back-off point lies 1e-8 s
    # before the separatrix of the minimal-jerk runs (those from later points cross x's
    # jerk bound, from earlier ones y's). Reference: the collocation optimum
    # (1.030003 +- 3.5e-4 s on grids 200/400/800, structure +Jy, -Jy, +Jy, V, +Jy, -Jx,
    # -Jy, V, -Jy, +Jy with the -Jx pieces too short for its grid). Shooting of the
    # structure does not converge: its residual is exponentially sensitive there.
    from feedplan.reference import structure_of

    plan = fp.plan(fp.Polynomial([[0, 10], [0, 100, -400, 300]]), fp.Limits(vmax=100, jmax=1e4),
                   method="cj")
    labels = structure_of(plan.segments)[0]
    assert labels == ["+Jy", "-Jy", "-Jx", "+Jy", "V", "+Jy", "-Jx", "-Jy", "V", "-Jy", "+Jy"]
    second_turn = next(s for s in plan.segments if s.control == "-Jx" and s.u_start > 0.5)
    assert second_turn.u_start < 0.738417 < second_turn.u_end  # y' = 0 at u = 0.738417
    assert plan.peak_ratios()["feed"] == pytest.approx(1.0, abs=1e-9)
    assert fp.verify(plan).ok
    _collocation_check(plan)


@pytest.mark.slow
def test_example2_with_acceleration_bound_passes_the_turns_on_acceleration_arcs():
    # Example 2 with V = 100 and A = 800: both turns of y (u = 0.150472, 0.738417) are
    # passed on acceleration arcs of y (-Ay, +Ay), each a parabola in time stationary
    # exactly at the turn (a VSC1 passage of an acceleration arc: one condition on the
    # back-off point). References: shooting of the structure with both passages on the
    # A arcs (exact switching conditions), and the collocation optimum (1.083679 +-
    # 4.3e-4 s, structure +Jy, -Jy, -Ay, +Jy, V, +Jy, +Ay, -Jy, V, -Jy, -Ay, +Jy).
    from feedplan.reference import structure_of

    plan = fp.plan(fp.Polynomial([[0, 10], [0, 100, -400, 300]]),
                   fp.Limits(vmax=100, amax=800, jmax=1e4), method="cj")
    assert structure_of(plan.segments)[0] == ["+Jy", "-Jy", "-Ay", "+Jy", "V", "+Jy", "+Ay",
                                              "-Jy", "V", "-Jy", "-Ay", "+Jy"]
    for label, turn in (("-Ay", 0.150472), ("+Ay", 0.738417)):
        arcs = [s for s in plan.segments if s.control == label and s.u_start < 0.9]
        assert min(s.u_start for s in arcs) < turn < max(s.u_end for s in arcs)
    total, shots = reference_time(plan, details=True)
    assert [p[0] for p in shots[0].passages] == [2, 6]  # the -Ay and +Ay segments
    assert plan.total_time == pytest.approx(total, rel=1e-9)
    assert fp.verify(plan).ok
    _collocation_check(plan)


def test_jerk_only_bspline_switches_on_vsc2_at_its_knots():
    # a monotone C2 cubic B-spline of three spans, jerk bounds only: x''' and y''' jump
    # at the knots u = 1/3 and 2/3, and a state reached before a knot may leave no
    # admissible jerk after it (the planner failed at the first knot before). In the
    # quick depth both knots are switch points, and at 2/3 the back-off meets VSC2: just
    # past the knot the jerk interval has zero width, both axes at their jerk bounds at
    # once (computed here from the path's right-side derivatives and the plan's state).
    # At 1/3 the switch comes from the fallback (latest viable back-off point), so the
    # full search plans the span again against the whole backward pass and lands on it
    # after the first knot: a faster plan (0.6814 against 0.7234 s), which must still
    # switch at both knots. No optimum to compare with: the collocation does not
    # converge on this path (IPOPT iteration limit), so the plans are checked for
    # feasibility and structure only
    path = fp.BSpline([[0, 0], [10, 2], [20, 8], [30, 12], [40, 14], [50, 20]], 3)
    limits = fp.Limits(jmax=1e4)
    quick = fp.plan(path, limits, search="quick", method="cj")
    plan = fp.plan(path, limits, method="cj")
    for p in (quick, plan):
        assert fp.verify(p).ok
        starts = {round(s.u_start, 12) for s in p.segments[1:]}
        assert {round(1 / 3, 12), round(2 / 3, 12)} <= starts
    assert plan.total_time < quick.total_time * (1 - 1e-2)
    seg = next(s for s in quick.segments if abs(s.u_start - 2 / 3) < 1e-12)
    u, s, w, z = (float(q[0]) for q in seg.state(np.array([seg.t_start + 1e-12])))
    d = path.derivatives(seg.u_start, "right")
    jerk = d[1] * z + 3 * d[2] * s * w + d[3] * s**3
    assert np.abs(jerk) / 1e4 == pytest.approx([1.0, 1.0], abs=1e-6)


@pytest.mark.slow
def test_ellipse_arc_lands_on_the_backward_acceleration_arc():
    # Half an ellipse (30 cos pi u, 10 sin pi u) with V, A and J. The quick depth's
    # forward pass leaves the speed arc by the bisection fallback (no touch), and its
    # only landing target, the first run from rest at u = 1, ends at u = 0.958: that
    # plan slows to u-dot 0.13 near the end, 8.6 % over the optimum. Its fallbacks send
    # the span to the landing depth, where the backward pass's acceleration arc (a
    # later run of it) is a target: the plan becomes the mirror image of its own start,
    # as the optimum of a path and limits symmetric under u -> 1 - u must be (the
    # backward pass found only its first run before: a minimal-jerk back-off run that
    # touched VLS2 and then came to rest was taken as the pass's end). References: that
    # symmetry, and the collocation optimum (1.288907 +- 2e-4 s in the benchmark)
    path = fp.ExpressionPath(["30*cos(pi*u)", "10*sin(pi*u)"])
    limits = fp.Limits(vmax=60, amax=500, jmax=1e4)
    plan = fp.plan(path, limits, method="cj")
    quick = fp.plan(path, limits, search="quick", method="cj")
    assert fp.verify(plan).ok
    assert plan.total_time < quick.total_time * (1 - 0.05)
    u = np.linspace(0.01, 0.49, 49)
    assert plan.u_dot(1 - u) == pytest.approx(plan.u_dot(u), rel=1e-6)
    _collocation_check(plan)


@pytest.mark.slow
def test_bezier_s_curve_rides_the_constant_speed_jerk_arc():
    # The cubic Bezier S-curve with jerk bounds only. x''' = 6 (P3 - 3 P2 + 3 P1 - P0)_x
    # = 240 and y''' = -120 are constant, so u(t) = u0 + s* t with s* = (J / 240)^(1/3)
    # is exactly a +Jx arc (x's jerk 240 s*^3 = J at z = 0; y's is half its bound): the
    # optimum rides it between the turns (the collocation's structure +Jx, -Jx, -Jy,
    # +Jx, -Jy, -Jx, +Jx). The quick depth's first back-off finds no touch of a limit;
    # its latest viable point gave 0.510238 s (0.9 % over the optimum). The back-off
    # onto that arc (its minimal-jerk run tangent to s = s*) is later, and the plan
    # follows the arc as a ConstantSpeedArc, exact across u = 0.5 where x' and x''
    # vanish together. References: s* in closed form, the symmetry of the problem
    # under u -> 1 - u, and the collocation optimum
    from feedplan.arcs import ConstantSpeedArc

    path = fp.Bezier([[0, 0], [10, 0], [0, 10], [10, 10]])
    plan = fp.plan(path, fp.Limits(jmax=1e4), method="cj")
    assert [s.control for s in plan.segments] == ["+Jx", "-Jx", "-Jy", "+Jx", "-Jy", "-Jx",
                                                  "+Jx"]
    ride = plan.segments[3]
    assert isinstance(ride, ConstantSpeedArc)
    assert ride.speed == pytest.approx((1e4 / 240.0) ** (1 / 3), rel=1e-12)
    assert ride.u_start < 0.5 < ride.u_end
    assert fp.verify(plan, period=1e-4).ok
    u = np.linspace(0.01, 0.49, 49)
    assert plan.u_dot(1 - u) == pytest.approx(plan.u_dot(u), rel=1e-6)
    _collocation_check(plan)


def test_search_option_is_checked():
    path = fp.Polynomial([[0, 10], [0, 0, 10]])
    with pytest.raises(fp.InvalidInputError, match="search must be one of"):
        fp.plan(path, fp.Limits(jmax=1e4), search="deep", method="cj")
    with pytest.raises(fp.InvalidInputError, match=r"unknown option\(s\) \['serach'\]"):
        fp.plan(path, fp.Limits(jmax=1e4), serach="quick", method="cj")
    # on a case without fallbacks the two searches give the same plan
    quick = fp.plan(path, fp.Limits(jmax=1e4), search="quick", method="cj")
    assert quick.total_time == fp.plan(path, fp.Limits(jmax=1e4), method="cj").total_time


@pytest.mark.slow
def test_lissajous_passes_its_second_turn_behind_a_speed_arc():
    # (20 sin pi u, 15 sin 2 pi u) with V, A and J: the speed arc from u = 0.41 passes the
    # turn of x at u = 0.5 (no VSC1 on a speed arc) and is stopped by the turn of y at
    # 0.75, which the passage search must aim at (it aimed at x's and missed it; the plan
    # slowed to u-dot 0.13 there, 11 % over the optimum). The plan passes both turns of
    # y on acceleration arcs (-Ay, +Ay), like the collocation optimum (0.994345 +- 2e-4
    # s, grids 100/200/400). Reference: shooting of the structure with both passages.
    path = fp.ExpressionPath(["20*sin(pi*u)", "15*sin(2*pi*u)"])
    plan = fp.plan(path, fp.Limits(vmax=100, amax=1000, jmax=2e4), method="cj")
    total, shots = reference_time(plan, details=True)
    assert [p[1] for p in shots[0].passages] == pytest.approx([0.25, 0.75], abs=1e-12)
    assert plan.total_time == pytest.approx(total, rel=1e-9)
    assert plan.total_time == pytest.approx(0.994345, abs=3e-4)
    assert fp.verify(plan).ok


@pytest.mark.slow
@NO_WARNINGS
def test_half_circle_with_an_acceleration_bound_at_its_turn():
    # half circle R = 20 with V, A and J (A_y < A_x): at the top y' = 0 and the plan
    # leaves the -Ay arc with jerk arcs of x across the turn (u = 0.4995 .. 0.5001);
    # shooting of this structure is underdetermined (the switches at the top are free),
    # so the reference is the collocation optimum
    plan = fp.plan(fp.Arc([0, 0], 20, 0, np.pi), fp.Limits(vmax=150, amax=[800, 500], jmax=2e4),
                   method="cj")
    labels = [s.control for s in plan.segments]
    assert "+Ay" in labels and "-Ay" in labels
    assert fp.verify(plan).ok
    _collocation_check(plan)


TURN_CASES = {
    # a VSC1 passage of y at the top (u = 0.5), jerk only; and a 3-axis helix with a weak z
    "half circle R 10": (fp.Arc([0, 0], 10, 0, np.pi), fp.Limits(jmax=1e4)),
    "helix, weak z": (fp.Helix([0, 0, 0], 10, 2, 1.0), fp.Limits(jmax=[1e4, 1e4, 2e3])),
}


@pytest.mark.slow
@NO_WARNINGS
@pytest.mark.parametrize("name", list(TURN_CASES))
def test_turn_cases_against_shooting(name):
    # a minimal-jerk run that turns exactly at x_k' = 0 is a passage, not a rest: the
    # back-off search must not take it as a viable stall (it once did, and then looped)
    path, limits = TURN_CASES[name]
    plan = fp.plan(path, limits, method="cj")
    assert plan.total_time == pytest.approx(reference_time(plan), rel=1e-9)
    assert fp.verify(plan).ok


@pytest.mark.slow
def test_example2_v200_passes_both_turns():
    # the paper's Example 2 as printed (V = 200 never binds: peak feed < 0.7 V): the plan
    # passes both sharp turns of y inside -Jy arcs (VSC1 passages at u = 0.150472 and
    # 0.738417) and lands on the backward trajectory right after the second one.
    # References: shooting of that structure, and the structure-agnostic collocation
    # optimum (0.946601 +- 7.9e-4 s; the plan's 0.946503 s is below all its grids)
    from feedplan.reference import structure_of

    plan = fp.plan(fp.Polynomial([[0, 10], [0, 100, -400, 300]]), fp.Limits(vmax=200, jmax=1e4),
                   method="cj")
    assert structure_of(plan.segments)[0] == ["+Jy", "-Jy", "+Jy", "-Jx", "-Jy", "+Jy"]
    assert plan.total_time == pytest.approx(reference_time(plan), rel=1e-9)
    assert fp.verify(plan).ok
    assert plan.peak_ratios()["feed"] < 0.7  # shooting of the same structure: 0.693
    _collocation_check(plan)


@pytest.mark.slow
def test_arc_whose_backoff_lands_right_after_a_passage():
    # a 267-degree arc, jerk limits only (a dead end of the large profile): after the
    # passage of y at u = 0.3367 the plan backs off 0.67 ms later and its minimal-jerk
    # run (+Jx, -Jy, -Jx across two CASS) lands tangentially on the backward trajectory
    # at u = 0.8917. Independent: shooting of the structure, and the direct-collocation
    # optimum (collocation_optimum, grids 200 and 400: 0.912725 +- 0.0013 s, structure
    # -Jy, +Jy, +Jx, -Jy, -Jx, +Jy, +Jx with the same switches to 1e-3 in u)
    from feedplan.reference import structure_of

    path = fp.Arc([1.0, -2.0], 2.777089446450201, 0.0, -4.664874479880289)
    plan = fp.plan(path, fp.Limits(jmax=(2504.9659882001492, 1000.0)), method="cj")
    assert structure_of(plan.segments)[0] == ["-Jy", "+Jy", "+Jx", "-Jy", "-Jx", "+Jy", "+Jx"]
    assert plan.total_time == pytest.approx(reference_time(plan), rel=1e-9)
    assert plan.total_time == pytest.approx(0.912725, abs=0.0013)
    assert fp.verify(plan).ok


def test_deterministic(example1):
    again = fp.plan(fp.Polynomial([[0, 10], [0, 0, 10]]), fp.Limits(jmax=1e4), method="cj")
    assert [s.to_dict() for s in again.segments] == [s.to_dict() for s in example1.segments]


def test_final_check_refuses_a_plan_over_its_limits(example1):
    # the guard that runs on every span: the same segments checked against jerk
    # limits 10 % lower must be refused, naming the step
    from feedplan.planners._phase import SpanModel
    from feedplan.planners.cj import _final_check

    tighter = SpanModel(example1.path, fp.Limits(jmax=0.9e4), 0.0, 1.0)
    with pytest.raises(fp.InfeasibleError, match="exceeds a limit") as info:
        _final_check(tighter, example1.segments)
    assert info.value.step == "final check"
    _final_check(SpanModel(example1.path, example1.limits, 0.0, 1.0), example1.segments)


def test_final_check_refuses_a_jump_of_u_inside_a_segment(example1, monkeypatch):
    # each state stays consistent and within the limits, but u(t) jumps by 1e-5 in the
    # middle of the third segment (two closed forms of one arc disagreeing, as a passage
    # arc across knots once did): the check must see it and refuse, naming the step;
    # the same segments without the jump pass
    from feedplan.planners._phase import SpanModel
    from feedplan.planners.cj import _final_check

    model = SpanModel(example1.path, example1.limits, 0.0, 1.0)
    seg = example1.segments[2]
    mid = 0.5 * (seg.t_start + seg.t_end)
    exact = type(seg).state

    def jumping(self, t):
        u, s, w, z = exact(self, t)
        if self is seg:
            u = np.where(np.asarray(t) > mid, u + 1e-5, u)
        return u, s, w, z

    _final_check(model, example1.segments)
    monkeypatch.setattr(type(seg), "state", jumping)
    with pytest.raises(fp.InfeasibleError, match="u\\(t\\) jumps inside -Jx") as info:
        _final_check(model, example1.segments)
    assert info.value.step == "final check"
    assert info.value.u == pytest.approx(seg.state(np.array([mid]))[0][0], abs=1e-3)


@pytest.mark.slow
def test_ellipse_arc_against_shooting():
    # an ellipse arc with jerk limits only: resolved by the thorough depth (the quick
    # one dead-ends); the total time is re-solved from scratch by shooting on the
    # plan's control structure, and the sampled check runs on positions
    path = fp.ExpressionPath(["30*cos(pi*u)", "10*sin(pi*u)"])
    plan = fp.plan(path, fp.Limits(jmax=1e4), method="cj")
    assert plan.total_time == pytest.approx(reference_time(plan), rel=1e-9)
    v = fp.verify(plan, period=1e-4)
    assert v.ok, v
    assert {s.control[1:] for s in plan.segments} == {"Jx", "Jy"}


@pytest.mark.slow
def test_peak_ratios_skip_the_0_over_0_at_a_vsc1_passage():
    # found by the large property profile: this arc turns through x' = 0 and y' = 0,
    # and segments end on those VSC1 passages, where the third derivative of u is 0/0
    # in closed form; the plan's peak jerk ratios read 1.3e10 from that alone.
    # Reference: the independent sampled check on positions.
    path = fp.Arc([1.0, -2.0], 1.5, 0.11272, 0.11272 + 4.148131502417065)
    limits = fp.Limits(vmax=216.67851601979362, amax=(465.85612464195015, 270.4507262997373),
                       jmax=(963754.8471192743, 1365.1936658313375))
    plan = fp.plan(path, limits, method="cj")
    v = fp.verify(plan, period=plan.total_time / 4000)
    assert v.ok, v
    jerk = plan.peak_ratios()["jerk"]
    assert max(jerk.values()) <= 1 + 1e-6
    assert jerk["y"] == pytest.approx(v.ratios()["jerk"]["y"], rel=1e-3)


# ------------------------------------------------------------------ straight spans
LINE_CASES = {
    # jerk only: +J, -J, -J, +J
    "jerk only": (fp.Line([0, 0], [100, 0]), fp.Limits(jmax=1e4), ["+Jx", "-Jx", "-Jx", "+Jx"]),
    # the feed bound reached: a speed arc in the middle
    "feed": (fp.Line([0, 0], [100, 0]), fp.Limits(vmax=50, jmax=1e4),
             ["+Jx", "-Jx", "V", "-Jx", "+Jx"]),
    # acceleration reached, the feed not (a short move)
    "acceleration": (fp.Line([0, 0], [10, 5]), fp.Limits(vmax=100, amax=1000, jmax=2e4),
                     ["+Jx", "+Ax", "-Jx", "-Jx", "-Ax", "+Jx"]),
    # 3 axes, y binds (A_k / |d_k| and J_k / |d_k| smallest), moving toward -x
    "3 axes": (fp.Line([0, 0, 0], [-3, 40, 2]),
               fp.Limits(vmax=500, amax=(1000, 300, 50), jmax=(1e4, 5e3, 2e3)),
               ["+Jy", "+Ay", "-Jy", "-Jy", "-Ay", "+Jy"]),
}


@pytest.mark.parametrize("name", list(LINE_CASES))
def test_line_span_is_the_closed_form_scurve(name, monkeypatch):
    # a straight span is planned as the seven-phase S-curve in closed form; checked
    # against the shooting solution of its structure (exact switching conditions,
    # DOP853), the sampled check, FP_CA (a relaxation), and the greedy construction
    # (which cannot beat the optimum)
    path, lim, labels = LINE_CASES[name]
    plan = fp.plan(path, lim, method="cj")
    assert [s.control for s in plan.segments] == labels
    assert plan.total_time == pytest.approx(reference_time(plan), rel=1e-9)
    assert fp.verify(plan).ok
    if lim.amax is not None:
        assert plan.total_time >= fp.plan(path, lim, method="ca").total_time
    from feedplan.planners import cj

    monkeypatch.setattr(cj, "straight_span", lambda *args: None)
    greedy = fp.plan(path, lim, method="cj")
    assert greedy.total_time >= plan.total_time * (1 - 1e-12)
    assert greedy.total_time == pytest.approx(plan.total_time, rel=1e-9)


def test_line_span_of_a_composite_uses_the_closed_form():
    # the span views of a polyline with stops are straight: every span is an S-curve,
    # and mirror-image lines take the same time
    poly = fp.Composite([fp.Line([0, 0], [10, 5]), fp.Line([10, 5], [20, 0]),
                         fp.Line([20, 0], [30, 5])])
    lim = fp.Limits(vmax=100, amax=1000, jmax=2e4)
    plan = fp.plan(poly, lim, method="cj")
    one = fp.plan(fp.Line([0, 0], [10, 5]), lim, method="cj")
    assert plan.total_time == pytest.approx(3 * one.total_time, rel=1e-12)
    assert fp.verify(plan).ok



def test_quick_backoff_search_tracks_an_untracked_limit_before_sweeping_on(monkeypatch):
    """The quick back-off search (phi on the arc starts, latest first) stops its sweep
    where a run crossed a limit it does not track yet and starts the next round with
    that limit tracked: in a round, no trial run of the sweep (outside the polish of a
    bracket) follows one that crossed an untracked limit. Example 2 (V = 100, A = 800)
    has such rounds; its plan time stays the benchmarks' FP_CJ value."""
    from feedplan.planners.cj import backoff

    real_root, real_run, real_polish = backoff._touch_root, backoff.run, backoff._polish_touch
    rounds: list[list[tuple[bool, bool]]] = []  # per round: (in a polish, crossed untracked)
    polishing = [False]

    def run(model, st, t, mode, barrier, track=None, *args, **kwargs):
        arcs, out = real_run(model, st, t, mode, barrier, track, *args, **kwargs)
        if rounds and track is not None:
            crossed = (out.kind == "violation" and out.reason.startswith(("VLS", "backward"))
                       and out.reason not in track)
            rounds[-1].append((polishing[0], crossed))
        return arcs, out

    def touch_root(model, traj, out, barrier, labels, t_anchor):
        rounds.append([])
        return real_root(model, traj, out, barrier, labels, t_anchor)

    def polish(*args, **kwargs):
        polishing[0] = True
        try:
            return real_polish(*args, **kwargs)
        finally:
            polishing[0] = False

    monkeypatch.setattr(backoff, "run", run)
    monkeypatch.setattr(backoff, "_touch_root", touch_root)
    monkeypatch.setattr(backoff, "_polish_touch", polish)
    path = fp.Polynomial([[0, 10], [0, 100, -400, 300]])
    plan = fp.plan(path, fp.Limits(vmax=100, amax=800, jmax=1e4), method="cj", search="quick")
    assert plan.total_time == pytest.approx(1.083504, abs=1e-6)
    sweeps = [[crossed for in_polish, crossed in r if not in_polish] for r in rounds]
    cut = [r for r in sweeps if any(r)]
    assert cut  # rounds whose sweep met an untracked limit
    for r in cut:
        assert r.index(True) == len(r) - 1  # the last run of its sweep
