"""The grid optimizer's core (``planners._lp_core.optimize_span``).

The reference times are independent of the optimizer: Example 1's T* = 0.368088 s is
the direct-collocation optimum (CasADi + IPOPT, Richardson-extrapolated, equal to the
shooting solution of FP_CJ's structure; benchmarks/REPORT.md), and a straight line's
optimum is the classical seven-phase S-curve (``planners._scurve``). The station rows
are re-evaluated here from the path's derivatives, with the true jerk row
(J / sqrt(a), not the tangent the LPs use).
"""

from __future__ import annotations

import numpy as np
import pytest

import feedplan as fp
from feedplan.errors import InfeasibleError, InvalidInputError
from feedplan.planners import _lp_core
from feedplan.planners._lp_core import StationProfile, optimize_span
from feedplan.planners._scurve import scurve_phases

EX1 = fp.Polynomial([[0, 10], [0, 0, 10]])
EX1_LIMITS = fp.Limits(vmax=80, amax=800, jmax=1e4)
#: Example 1's optimum from direct collocation (an independent optimizer) [s]
EX1_TSTAR = 0.368088


@pytest.fixture(scope="module")
def ex1() -> StationProfile:
    return optimize_span(EX1, EX1_LIMITS)


def station_ratios(path, limits, prof: StationProfile) -> dict[str, float]:
    """Largest |row| / bound of every family at the stations, from scratch."""
    u, a, b = prof.u, prof.sd2, prof.sdd
    dim = path.dim
    du = np.diff(u)
    right = path.derivatives(u[:-1], "right")  # interval i at its start
    left = path.derivatives(u[1:], "left")  # interval i at its end
    out = {}
    speed2 = np.maximum(np.sum(right[1] ** 2, axis=1) * a[:-1],
                        np.sum(left[1] ** 2, axis=1) * a[1:])
    out["feed"] = float(np.max(speed2)) / limits.vmax**2
    A = limits.acceleration(dim)
    acc = [np.abs(d[2] * aa[:, None] + d[1] * bb[:, None]) / A
           for d, aa, bb in ((right, a[:-1], b[:-1]), (left, a[1:], b[1:]))]
    out["acceleration"] = float(max(np.max(x) for x in acc))
    J = limits.jerk(dim)
    slope = np.diff(b) / du
    slope[0] /= 3  # rest intervals: b grows as (u - u_0)^(1/3), db/du = b_1 / (3 du)
    slope[-1] /= 3
    jerk = [np.abs(d[3] * aa[:, None] + 3 * d[2] * bb[:, None] + d[1] * slope[:, None])
            * np.sqrt(aa)[:, None] / J
            for d, aa, bb in ((right, a[:-1], b[:-1]), (left, a[1:], b[1:]))]
    # at the rest ends the jerk is x' j with j = a^(3/2) / (4.5 du^2)
    j0 = a[1] ** 1.5 / (4.5 * du[0] ** 2)
    j1 = a[-2] ** 1.5 / (4.5 * du[-1] ** 2)
    ends = max(np.max(np.abs(right[1, 0]) * j0 / J), np.max(np.abs(left[1, -1]) * j1 / J))
    out["jerk"] = float(max(max(np.max(x) for x in jerk), ends))
    return out


def station_time(prof: StationProfile) -> float:
    s = np.sqrt(prof.sd2)
    du = np.diff(prof.u)
    return float(np.sum(2 * du[1:-1] / (s[1:-2] + s[2:-1])) + 3 * du[0] / s[1]
                 + 3 * du[-1] / s[-2])


def test_example1_time_against_collocation(ex1):
    assert ex1.status == "optimal"
    assert abs(ex1.time / EX1_TSTAR - 1) < 5e-3
    assert ex1.time >= EX1_TSTAR * (1 - 1e-3)  # a feasible profile cannot beat T* much


def test_profile_shape_and_rest(ex1):
    n1 = ex1.u.size
    assert ex1.sd2.shape == ex1.sdd.shape == (n1,)
    assert ex1.u[0] == 0.0 and ex1.u[-1] == 1.0
    assert np.all(np.diff(ex1.u) > 0)
    assert ex1.sd2[0] == ex1.sd2[-1] == ex1.sdd[0] == ex1.sdd[-1] == 0.0
    assert np.all(ex1.sd2[1:-1] > 0)
    assert ex1.time == pytest.approx(station_time(ex1), rel=1e-14)
    # the law's relation between stations: interior trapezoid, 1.5 on the rest intervals
    du = np.diff(ex1.u)
    fac = np.ones(du.size)
    fac[0] = fac[-1] = 1.5
    resid = np.diff(ex1.sd2) - fac * (ex1.sdd[:-1] + ex1.sdd[1:]) * du
    assert np.max(np.abs(resid)) < 1e-9 * np.max(ex1.sd2)


def test_every_station_row_holds(ex1):
    r = station_ratios(EX1, EX1_LIMITS, ex1)
    assert max(r.values()) <= 1 + 1e-9, r
    assert r["jerk"] > 1 - 1e-6  # and the jerk bound is reached (time optimal)


def test_history_is_monotone(ex1):
    h = np.array(ex1.history)
    assert h.size >= 2
    assert np.all(np.diff(h) <= 1e-12 * h[0])
    assert ex1.time <= h[-1] * (1 + 1e-6)  # the final scaling changes T by round-off only
    assert ex1.iterations >= len(h)


@pytest.mark.parametrize("length, limits", [
    (100.0, fp.Limits(vmax=100, amax=500, jmax=1e4)),  # all seven phases
    (10.0, fp.Limits(jmax=1e4)),  # jerk phases only
    (30.0, fp.Limits(vmax=100, amax=(300, 800), jmax=(5e3, 2e4))),  # per-axis bounds
])
def test_straight_line_against_scurve(length, limits):
    d = np.array([0.6, 0.8])
    path = fp.Line([0.0, 0.0], list(length * d))
    v = limits.vmax / length if limits.vmax else np.inf
    A = limits.acceleration(2)
    a = float(np.min(A / (length * d))) if A is not None else np.inf
    j = float(np.min(limits.jerk(2) / (length * d)))
    T = sum(p[2] for p in scurve_phases(1.0, v, a, j))
    prof = optimize_span(path, limits)
    assert prof.time == pytest.approx(T, rel=2e-3)
    assert prof.time >= T * (1 - 1e-9)  # the S-curve is the optimum
    assert max(station_ratios(path, fp.Limits(vmax=limits.vmax or 1e9, amax=limits.amax or 1e9,
                                              jmax=limits.jmax), prof).values()) <= 1 + 1e-9


def test_sub_span_and_knots_are_stations():
    path = fp.BSpline([[0, 0], [10, 15], [25, -5], [35, 20], [50, 0], [60, 12], [70, 0]], 3)
    lim = fp.Limits(vmax=60, amax=500, jmax=1e4)
    knots = np.asarray(path.breakpoints)
    ua, ub = 0.1, float(knots[-1]) + 0.05
    prof = optimize_span(path, lim, ua, ub, stations=120)
    assert prof.u[0] == ua and prof.u[-1] == ub
    inside = knots[(knots > ua) & (knots < ub)]
    assert inside.size and np.all(np.isin(inside, prof.u))
    assert max(station_ratios(path, lim, prof).values()) <= 1 + 1e-9


def test_station_array_is_used_exactly():
    u = np.linspace(0.0, 1.0, 41) ** 1.2
    prof = optimize_span(EX1, EX1_LIMITS, stations=u)
    np.testing.assert_array_equal(prof.u, u)
    assert max(station_ratios(EX1, EX1_LIMITS, prof).values()) <= 1 + 1e-9


def test_converges_as_stations_are_added():
    t = [optimize_span(EX1, EX1_LIMITS, stations=n).time for n in (61, 151, 401)]
    assert t[0] > t[1] > t[2] > EX1_TSTAR


@pytest.mark.parametrize("kwargs, match", [
    ({"stations": 3}, r"stations must be >= 4"),
    ({"stations": True}, r"stations must be None, an integer"),
    ({"stations": "fine"}, r"stations must be None, an integer"),
    ({"stations": [0.0, 0.5, 0.4, 0.8, 1.0]}, r"strictly increasing; entries 1 and 2"),
    ({"stations": [0.0, 0.2, np.nan, 0.8, 1.0]}, r"stations must be finite; entry 2 is nan"),
    ({"stations": [0.0, 0.5, 1.0]}, r"at least 4 values"),
    ({"stations": [0.0, 0.2, 0.5, 0.9]}, r"end at u_b = 1.0"),
    ({"tol": 0.0}, r"tol must be a number in \(0, 1\)"),
    ({"max_iter": 0}, r"max_iter must be an integer >= 1"),
    ({"u_a": 0.6, "u_b": 0.4}, r"0 <= u_a < u_b <= 1"),
    ({"u_b": float("nan")}, r"u_b must be a finite number"),
])
def test_bad_options_raise(kwargs, match):
    with pytest.raises(InvalidInputError, match=match):
        optimize_span(EX1, EX1_LIMITS, **kwargs)


def test_needs_jerk_or_acceleration():
    with pytest.raises(InvalidInputError, match="needs jmax or amax"):
        optimize_span(EX1, fp.Limits(vmax=80))


def test_solver_status_other_than_optimal_raises(monkeypatch):
    monkeypatch.setitem(_lp_core.HIGHS_OPTIONS, "time_limit", 0.0)
    with pytest.raises(InfeasibleError, match="HiGHS status 'time limit reached'") as info:
        optimize_span(EX1, EX1_LIMITS, stations=40)
    assert info.value.step == "lp" and info.value.u == 0.0


def test_an_lp_the_dual_simplex_leaves_without_a_status_is_solved_by_the_primal():
    # a planar helix in 3 axes (no z motion) whose rest intervals come out at 1.3e-6:
    # graded at 1.08 they are 349 stations, and HiGHS's dual simplex stops on the first
    # LP with status 'unknown' (from a warm or a cold start); the primal simplex solves it
    path = fp.Helix([1.0, 2.0, -1.0], 15.107452271925075, 0.0, 2.0261237505023217, 1.998098)
    lim = fp.Limits(vmax=162.69529973305637, amax=(1164.8037371832208, 1076.6481257425964,
                                                   100.0023026116027),
                    jmax=(13981.410143732335, 43066.66096536879, 134549.23430913445))
    u = _lp_core._place(path, 0.0, 1.0, 61, _lp_core._rest_estimate(path, lim, 0.0, 1.0),
                        ratio=1.08)
    assert u.size == 349
    prof = optimize_span(path, lim, stations=u)
    assert prof.status == "optimal"
    assert max(station_ratios(path, lim, prof).values()) <= 1 + 1e-9
    assert prof.time >= path.length / lim.vmax


def test_a_stall_that_moves_under_the_gradient_is_planned_with_relative_weights(monkeypatch):
    # pcb2gcode's spans of short blends: under the station time's gradient the first LP's
    # vertex stops u-dot at a station, and lowering that station's reference only moves
    # the stall on. Here every first LP with the gradient's weights (the smallest
    # weight is not 1 / a_ref) is made to stall at one station: the relative weights
    # -1 / a_ref (``relative``, the planner's third try) must plan the span (the stalls
    # stop at the first such LP), and without them it is refused
    solve = _lp_core._LP.solve

    def stalling(self, cost_a, aref, bref=None, box=_lp_core._INF, lower=None):
        a, b = solve(self, cost_a, aref, bref, box, lower)
        inner = slice(1, aref.size - 1)
        if np.allclose(cost_a[inner], -(1 / aref[inner]) / np.max(1 / aref[inner])):
            RELATIVE.append(self.count)
        if not RELATIVE:
            STALLS.append(self.count)
            a = a.copy()
            a[aref.size // 2] = 0.0
        return a, b

    STALLS: list[int] = []
    RELATIVE: list[int] = []
    monkeypatch.setattr(_lp_core._LP, "solve", stalling)
    prof = optimize_span(EX1, EX1_LIMITS, stations=60, relative=True)
    assert len(STALLS) == _lp_core.FIRST_TRIES and RELATIVE  # (all five stalled)
    assert np.all(prof.sd2[1:-1] > 0)
    assert max(station_ratios(EX1, EX1_LIMITS, prof).values()) <= 1 + 1e-9
    STALLS.clear()
    RELATIVE.clear()
    with pytest.raises(InfeasibleError, match="no profile with u-dot > 0"):
        optimize_span(EX1, EX1_LIMITS, stations=60)  # (relative=False: the first tries only)
    assert not RELATIVE


def test_coarse_level_is_graded_coarsely():
    # the same helix with J_y = J_x (a problem of the default method's large profile):
    # graded at the fine level's 1.08 its coarse grid was 349 stations, on which the first
    # LP from the rough reference found no profile with u-dot > 0 at every station
    path = fp.Helix([1.0, 2.0, -1.0], 15.107452271925075, 0.0, 2.0261237505023217, 1.998098)
    lim = fp.Limits(vmax=162.69529973305637, amax=(1164.8037371832208, 1076.6481257425964,
                                                   100.0),
                    jmax=(13981.410143732335, 13981.410143732335, 134549.23430913445))
    prof = optimize_span(path, lim)
    assert prof.status == "optimal"
    assert max(station_ratios(path, lim, prof).values()) <= 1 + 1e-9
    plan = fp.plan(path, lim, method="lp")
    assert fp.verify(plan).ok


def test_rest_intervals_hold_all_along(ex1):
    """The rest law u = u_0 + j t^3 / 6 (j = a_1^(3/2) / (4.5 du^2)), sampled densely in
    time on the first and the last interval, keeps every bound (not only at u_1)."""
    u, a = ex1.u, ex1.sd2
    A, J = EX1_LIMITS.acceleration(2), EX1_LIMITS.jerk(2)
    for u0, a1, du in ((u[0], a[1], u[1] - u[0]), (u[-1], a[-2], u[-1] - u[-2])):
        j = a1**1.5 / (4.5 * du**2)
        t1 = 3 * du / np.sqrt(a1)
        tau = np.linspace(0.0, t1, 401)
        s, sd, sdd = j * tau**3 / 6, j * tau**2 / 2, j * tau  # distance from the rest end
        if u0 == u[0]:
            uu, ud, udd = u0 + s, sd, sdd
        else:  # reversed in time: u-dot = s-dot, u-ddot = -s-ddot, u-dddot = s-dddot
            uu, ud, udd = u0 - s, sd, -sdd
        d = EX1.derivatives(np.clip(uu, 0.0, 1.0))
        acc = d[2] * (ud**2)[:, None] + d[1] * udd[:, None]
        jerk = d[3] * (ud**3)[:, None] + 3 * d[2] * (ud * udd)[:, None] + d[1] * j
        feed = np.linalg.norm(d[1], axis=1) * ud
        assert np.max(np.abs(acc) / A) <= 1 + 1e-9
        assert np.max(np.abs(jerk) / J) <= 1 + 1e-9
        assert np.max(feed) / EX1_LIMITS.vmax <= 1 + 1e-9


# ----------------------------------------------------------- local tightening
def test_tightening_everywhere_by_two_is_the_optimum_twice_as_slow(ex1):
    """Every station's rows as for a motion twice as slow (speed caps and acceleration
    / 4, jerk / 8): the problem is the original one in time t / 2, so its optimum is the
    same u law at half the speed: a / 4, b / 4, twice the time (exact time scaling)."""
    slow = np.full(ex1.u.size, 2.0)
    tight = _lp_core.reoptimize_span(EX1, EX1_LIMITS, ex1, slow)
    assert np.array_equal(tight.u, ex1.u)
    assert tight.time == pytest.approx(2 * ex1.time, rel=1e-5)
    assert np.max(np.abs(tight.sd2 - ex1.sd2 / 4)) <= 1e-3 * np.max(ex1.sd2)


def test_tightening_holds_the_tightened_rows_and_is_local(ex1):
    """Stations 100 .. 120 tightened by 1.5: a there is at most its cap / 1.5^2; the
    profile elsewhere may only lose what the slower stretch costs (not a uniform 1.5)."""
    slow = np.ones(ex1.u.size)
    slow[100:121] = 1.5
    tight = _lp_core.reoptimize_span(EX1, EX1_LIMITS, ex1, slow)
    d1 = EX1.derivatives(tight.u)[1]
    feed = np.sqrt(np.einsum("ij,ij->i", d1, d1) * tight.sd2)
    assert feed[100:121].max() <= 80 / 1.5 * (1 + 1e-9)
    assert ex1.time < tight.time < 1.5 * ex1.time * 0.9


@pytest.mark.parametrize("slow, match", [(np.ones(3), r"one per station"),
                                         (0.5, r"factors >= 1")])
def test_bad_tightening_factors_are_named(ex1, slow, match):
    q = np.broadcast_to(slow, ex1.u.shape) if np.ndim(slow) == 0 else slow
    with pytest.raises(InvalidInputError, match=match):
        _lp_core.reoptimize_span(EX1, EX1_LIMITS, ex1, q)


def test_a_later_lp_without_optimal_status_ends_the_level_with_its_iterate(monkeypatch, ex1):
    """HiGHS may end a later LP of a level without an optimal status ('unknown' on some
    of pcb2gcode's chains, after the primal simplex too). The iterate in hand holds the
    true rows (it lies inside its own tangent rows), so the level ends there: the
    profile keeps every row at the stations, is slower than the converged one, and says
    where it stopped."""
    solve = _lp_core._LP.solve

    def flaky(self, *args, **kwargs):
        if self.model.n > 100 and self.count >= 3:  # the fine level's fourth LP
            self.count += 1  # (as solve counts it, before HiGHS runs)
            self.status = "unknown"
            raise InfeasibleError("stand-in: HiGHS status 'unknown'", step="lp", u=0.0)
        return solve(self, *args, **kwargs)

    monkeypatch.setattr(_lp_core._LP, "solve", flaky)
    prof = optimize_span(EX1, EX1_LIMITS)
    assert prof.status == "stopped after 3 LPs: HiGHS status 'unknown'"
    assert max(station_ratios(EX1, EX1_LIMITS, prof).values()) <= 1 + 1e-9
    assert prof.time > ex1.time
    assert np.all(prof.sd2[1:-1] > 0)


def test_an_lp_both_simplex_runs_leave_goes_to_the_interior_point_method(monkeypatch, ex1):
    """With the simplex held to 0 iterations no LP ends optimal under the dual or the
    primal simplex; HiGHS's interior point method (RETRY_SOLVER, with its crossover)
    solves each one, to the same profile, and the status says so. With the simplex as
    the last retry too the span fails."""
    monkeypatch.setattr(_lp_core, "HIGHS_OPTIONS",
                        {**_lp_core.HIGHS_OPTIONS, "simplex_iteration_limit": 0})
    prof = optimize_span(EX1, EX1_LIMITS)
    assert prof.status == "optimal after an interior point retry"
    assert prof.time == pytest.approx(ex1.time, rel=1e-9)
    monkeypatch.setattr(_lp_core, "RETRY_SOLVER", "simplex")
    with pytest.raises(InfeasibleError, match="HiGHS status"):
        optimize_span(EX1, EX1_LIMITS)
