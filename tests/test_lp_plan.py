"""The grid optimizer's time law, its certificate, and the methods "lp" and "auto".

The optimizer's core (``feedplan.planners.lp.optimize_span``) is replaced here by stand-ins
that produce station data obeying its rows exactly (a_{i+1} - a_i = (b_i + b_{i+1})
du_i, rest at both ends): a sine-shaped profile of any magnitude, and FP_CJ's plan of
Example 1 sampled at stations. References that share no code with the time law:
scipy's DOP853 on the time-domain ODE, ``feedplan.verify`` (finite differences of the
positions), and FP_CJ's exact plan.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

import feedplan as fp
from feedplan.errors import BudgetExceededError, InfeasibleError, InvalidInputError
from feedplan.plan import Plan
from feedplan.planners import _guard, _lp_core
from feedplan.planners import _timelaw as tl
from feedplan.planners import auto as auto_module
from feedplan.planners import cj as cj_module
from feedplan.planners import lp as lp_module
from feedplan.planners._view import SpanView
from feedplan.planners.cj import plan_span as cj_plan_span
from feedplan.planners.cj.budget import _STEPS_LEFT

EX1 = fp.Polynomial([[0, 10], [0, 0, 10]])
EX1_LIMITS = fp.Limits(vmax=80, amax=800, jmax=1e4)


@dataclass(frozen=True)
class Profile:
    """The optimizer's StationProfile, as far as its consumers read it."""

    u: np.ndarray
    sd2: np.ndarray
    sdd: np.ndarray
    time: float = float("nan")
    iterations: int = 0
    status: str = "stand-in"
    history: tuple[float, ...] = ()


def _from_b(u: np.ndarray, b: np.ndarray) -> Profile:
    """Station data from u-ddot at the stations: b corrected by a multiple of a sine bump
    so that the rows bring u-dot^2 back to 0 at the end, a from the rows."""
    b = np.asarray(b, dtype=float).copy()
    b[0] = b[-1] = 0.0
    du = np.diff(u)
    h = np.sin(np.pi * (u - u[0]) / (u[-1] - u[0]))
    a = np.concatenate([[0.0], np.cumsum((b[:-1] + b[1:]) * du)])
    b -= a[-1] / np.sum((h[:-1] + h[1:]) * du) * h
    a = np.concatenate([[0.0], np.cumsum((b[:-1] + b[1:]) * du)])
    a[-1] = 0.0
    return Profile(u, a, b)


def sine_profile(u_a: float = 0.0, u_b: float = 1.0, n: int = 200, B: float = 30.0) -> Profile:
    """b = B sin(2 pi x) on n uniform intervals: a = (B / pi)(1 - cos 2 pi x) (du)^-1 ..."""
    u = np.linspace(u_a, u_b, n + 1)
    return _from_b(u, B * np.sin(2 * np.pi * (u - u_a) / (u_b - u_a)))


@pytest.fixture(scope="module")
def cj_example1():
    return fp.plan(EX1, EX1_LIMITS, method="cj")


@pytest.fixture(scope="module")
def cj_profile(cj_example1):
    """FP_CJ's plan of Example 1 at 400 stations (its u-ddot, made to obey the rows)."""
    u = np.linspace(0.0, 1.0, 401)
    return _from_b(u, cj_example1.u_ddot(u))


@pytest.fixture
def standin_core(monkeypatch):
    """A stand-in ``_lp_core``: the sine profile (the certificate scales it to the
    limits). Returns the list of calls' keyword options."""
    calls: list[dict] = []

    def optimize_span(path, limits, u_a=0.0, u_b=1.0, *, stations=None, tol=1e-6,
                      max_iter=50):
        calls.append({"stations": stations, "tol": tol, "max_iter": max_iter})
        n = 200 if stations is None else int(stations) - 1
        return sine_profile(u_a, u_b, n)

    monkeypatch.setattr(lp_module, "optimize_span", optimize_span)
    return calls


# ----------------------------------------------------------------- the linear ODE
@pytest.mark.parametrize("gamma", [4.0e4, -4.0e4, 1e-9, -1e-9, 0.0, 3.0e6])
def test_linear_ode_closed_form_against_dop853(gamma):
    s0, b0, T = 2.0, -30.0, 2e-3
    if gamma == 3.0e6:  # |gamma| tau^2 = 12: the hyperbolic closed form, far from series
        T = 2e-3
    tau = np.linspace(0.0, T, 9)
    y, sd, w, z = tl._linear_state(s0, b0, gamma, tau)
    ref = solve_ivp(lambda t, x: [x[1], b0 + gamma * x[0]], (0.0, T), [0.0, s0],
                    method="DOP853", t_eval=tau, rtol=1e-13, atol=1e-18)
    np.testing.assert_allclose(y, ref.y[0], rtol=1e-11, atol=1e-17)
    np.testing.assert_allclose(sd, ref.y[1], rtol=1e-11, atol=1e-15)
    np.testing.assert_allclose(w, b0 + gamma * ref.y[0], rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(z, gamma * sd, rtol=0, atol=0)
    # the energy integral, the optimizer's model: u-dot^2 = a0 + 2 b0 y + gamma y^2
    np.testing.assert_allclose(sd**2, s0**2 + 2 * b0 * y + gamma * y**2, rtol=1e-12)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_series_and_closed_forms_meet(sign):
    """Either side of |gamma| tau^2 = SERIES_MAX the two forms agree to round-off."""
    tau = 1e-3
    g = sign * tl.SERIES_MAX / tau**2
    lo = tl.linear_ode_functions(g * (1 - 1e-12), tau)
    hi = tl.linear_ode_functions(g * (1 + 1e-12), tau)
    for a, b in zip(lo, hi, strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-11)


# ----------------------------------------------------------------- the time law
def _joint_states(segs):
    """(left, right) closed-form states (u, s, w) at every joint: between segments and
    between the intervals inside each StationArc."""
    pairs = []
    for g in segs:
        if isinstance(g, tl.StationArc):
            m = g.gamma.size
            dt = np.diff(g.times)
            left = g.interval_state(np.arange(m - 1), dt[:-1])
            right = g.interval_state(np.arange(1, m), np.zeros(m - 1))
            pairs.append((np.array(left[:3]), np.array(right[:3])))
    for a, b in zip(segs[:-1], segs[1:], strict=True):
        if isinstance(a, tl.StationArc):
            left = a.interval_state(a.gamma.size - 1, a.times[-1] - a.times[-2])[:3]
        else:
            left = a._state(np.array([a.duration]))[:3]
        if isinstance(b, tl.StationArc):
            right = b.interval_state(0, 0.0)[:3]
        else:
            right = b._state(np.array([0.0]))[:3]
        pairs.append((np.array(left, dtype=float).reshape(3, -1),
                      np.array(right, dtype=float).reshape(3, -1)))
    return pairs


@pytest.mark.parametrize("which", ["sine", "cj"])
def test_time_law_is_continuous_at_every_joint(which, cj_profile):
    prof = sine_profile() if which == "sine" else cj_profile
    segs, _ = tl.certify(EX1, EX1_LIMITS, prof)
    scale = np.array([1.0, max(g.start.s for g in segs), max(abs(g.start.w) for g in segs)])
    n = 0
    for left, right in _joint_states(segs):
        gap = np.abs(left - right) / scale[:, None]
        assert gap.max() <= 1e-12, gap.max()
        n += left.shape[1]
    assert n == prof.u.size - 2 - sum(e.k - 1 for e in tl.choose_ends(
        EX1, EX1_LIMITS, tl.StationData.from_profile(prof)))


@pytest.mark.parametrize("which", ["sine", "cj"])
@pytest.mark.parametrize("k_max", [(None, None), (3, None)])
def test_end_choice_computes_only_entries_that_may_win(which, k_max, cj_profile):
    """choose_ends leaves out the grid rows and refined minima that cannot win; its
    choice is the one of every entry computed (the tables as its retries reuse them)."""
    prof = sine_profile() if which == "sine" else cj_profile
    data = tl.StationData.from_profile(prof)
    _, per = tl.peak_need(EX1, EX1_LIMITS, data, (tl.End(1, 3.0), tl.End(1, 3.0)))
    full = tuple(tl.EndTable(EX1, EX1_LIMITS, data, side) for side in (False, True))
    for tb in full:
        rows = np.arange(tb.ks.size)
        tb.grid(rows)
        tb.refine(rows)
    tables = tuple(tl.EndTable(EX1, EX1_LIMITS, data, side) for side in (False, True))
    assert (tl.choose_ends(EX1, EX1_LIMITS, data, per, k_max, tables)
            == tl.choose_ends(EX1, EX1_LIMITS, data, per, k_max, full))
    for tb, tf in zip(tables, full, strict=True):  # what was computed is computed alike
        done = np.flatnonzero(tb.gridded)
        assert np.array_equal(tb.need[done, :-1], tf.need[done, :-1])
        done = np.flatnonzero(tb.refined)
        assert np.array_equal(tb.need[done], tf.need[done])


def test_time_law_is_exact_at_the_stations(cj_profile):
    """At each station's time the plan's state is the station data (the scaled data:
    the certificate only stretches time)."""
    segs, info = tl.certify(EX1, EX1_LIMITS, cj_profile)
    plan = Plan(segs, "lp", EX1_LIMITS, EX1)
    lam = info["lambda"]
    u, a, b = cj_profile.u, cj_profile.sd2 / lam**2, cj_profile.sdd / lam**2
    ts, idx = [], []
    for g in segs[1:-1]:
        ts.append(g.t_start + g.times)
        idx.append(np.searchsorted(u, g.knots_u - 1e-12))
    ts, idx = np.concatenate(ts), np.concatenate(idx)
    # (the segment stores its stations as fractions of its u-range: to an ulp)
    assert np.all(np.abs(u[idx] - np.concatenate([g.knots_u for g in segs[1:-1]])) <= 2e-16)
    su, ss, sw, _ = plan.state_at_time(ts)
    np.testing.assert_allclose(su, u[idx], rtol=0, atol=1e-15)
    np.testing.assert_allclose(ss, np.sqrt(a[idx]), rtol=1e-14)
    np.testing.assert_allclose(sw, b[idx], rtol=1e-13, atol=1e-13 * np.abs(b).max())
    np.testing.assert_allclose(plan.t_at(u[idx]), ts, rtol=1e-12, atol=1e-15)
    # the closed form of each interval reaches its next station at its duration
    for g in segs[1:-1]:
        m = g.gamma.size
        end = g.interval_state(np.arange(m), np.diff(g.times))
        np.testing.assert_allclose(end[0], g.knots_u[1:], rtol=0, atol=2e-16)
        np.testing.assert_allclose(end[1], g.knots_s[1:], rtol=1e-12)


def test_rest_arcs_leave_and_reach_rest(cj_profile):
    segs, _ = tl.certify(EX1, EX1_LIMITS, cj_profile)
    for g in (segs[0], segs[-1]):
        tau = np.linspace(0.0, g.duration, 201)
        u, s, w, z = g._state(tau)
        assert np.all(np.diff(u) > 0) and np.all(s[1:-1] > 0)
        rest = 0 if not g.into_rest else -1
        assert s[rest] == 0 and w[rest] == 0 and np.isfinite(z).all()
        np.testing.assert_allclose(g.time_at(u) - g.t_start, tau, rtol=1e-9,
                                   atol=1e-12 * g.duration)


def test_certified_plan_passes_verify_and_the_guard(cj_profile, cj_example1):
    segs, info = tl.certify(EX1, EX1_LIMITS, cj_profile)
    _guard(EX1, EX1_LIMITS, segs, "lp", 0.0, 1.0)
    plan = Plan(segs, "lp", EX1_LIMITS, EX1)
    v = fp.verify(plan)
    assert v.ok, v
    # FP_CJ's controls at 400 stations: within 2 % of its exact time, never below it
    assert cj_example1.total_time < plan.total_time < 1.02 * cj_example1.total_time
    assert 1.0 <= info["lambda"] < 1.02


@pytest.mark.parametrize("factor", [1.5, 0.5])
def test_scaling_brings_a_profile_to_its_limits(cj_profile, factor):
    """An over-limit profile (u-dot x 1.5) comes back within the limits, a slow one
    (x 0.5) is sped up to them; either way the binding limit is met."""
    prof = Profile(cj_profile.u, cj_profile.sd2 * factor**2, cj_profile.sdd * factor**2)
    segs, info = tl.certify(EX1, EX1_LIMITS, prof)
    assert info["lambda"] == pytest.approx(factor * tl.certify(EX1, EX1_LIMITS,
                                                               cj_profile)[1]["lambda"],
                                           rel=1e-3)
    _guard(EX1, EX1_LIMITS, segs, "lp", 0.0, 1.0)
    ratios = Plan(segs, "lp", EX1_LIMITS, EX1).peak_ratios(256)
    peak = max(ratios["feed"], *ratios["acceleration"].values(), *ratios["jerk"].values())
    assert 0.999 < peak <= 1 + 1e-9


def test_station_data_are_checked():
    prof = sine_profile()
    with pytest.raises(InvalidInputError, match="sd2 must be 0 at both ends"):
        tl.StationData.from_profile(Profile(prof.u, prof.sd2 + 1.0, prof.sdd))
    bad = prof.sdd.copy()
    bad[50] += 1.0
    with pytest.raises(InvalidInputError, match="breaks by"):
        tl.StationData.from_profile(Profile(prof.u, prof.sd2, bad))
    with pytest.raises(fp.InfeasibleError, match="stall"):
        tl.StationData.from_profile(Profile(prof.u, -prof.sd2, -prof.sdd))


def test_lp_plan_saves_and_loads(tmp_path, standin_core):
    plan = fp.plan(EX1, EX1_LIMITS, method="lp")
    plan.save(tmp_path / "p.json")
    back = fp.load_plan(tmp_path / "p.json")
    t = np.linspace(0.0, plan.total_time, 101)
    for a, b in zip(plan.state_at_time(t)[:3], back.state_at_time(t)[:3], strict=True):
        np.testing.assert_array_equal(a, b)
    assert fp.sample(back, 1e-3).method == "lp"


# ----------------------------------------------------------------- the methods
def test_lp_method_and_its_options(standin_core):
    plan = fp.plan(EX1, EX1_LIMITS, method="lp", stations=100, tol=1e-7, max_iter=3)
    assert plan.method == "lp"
    assert standin_core[-1] == {"stations": 100, "tol": 1e-7, "max_iter": 3}
    d = plan.diagnostics["spans"][0]
    assert d["stations"] == 100 and d["lambda"] > 0
    assert fp.verify(plan).ok


@pytest.mark.parametrize("method, options, match", [
    ("lp", {"stations": 2}, "stations must be an integer >= 4.*got 2"),
    ("lp", {"stations": True}, "stations .*got True"),
    ("lp", {"tol": -1.0}, r"tol must be a number in \(0, 1\); got -1.0"),
    ("lp", {"max_iter": 0}, "max_iter must be an integer >= 1; got 0"),
    ("lp", {"grid": 10}, r"unknown option\(s\) \['grid'\]"),
    ("auto", {"cj_budget": 0}, "cj_budget must be a positive whole number.*got 0"),
    ("auto", {"cj_budget": 0.5}, "cj_budget must be a positive whole number.*got 0.5"),
    ("auto", {"cj_budget": "1"}, "cj_budget .*got '1'"),
    ("auto", {"stations": 3.5}, "stations .*got 3.5"),
    ("auto", {"cj_max_pieces": 0}, "cj_max_pieces must be a positive whole number.*got 0"),
    ("auto", {"cj_max_pieces": 2.0}, "cj_max_pieces .*got 2.0"),
    ("auto", {"compare": 1}, "compare must be True or False; got 1"),
    ("auto", {"budget": 1.0}, r"unknown option\(s\) \['budget'\]"),
    ("cj", {"budget": -1}, "budget must be a positive whole number of construction steps "
                         "or None; got -1"),
    ("xx", {}, "method must be one of .*'auto'.*got 'xx'"),
])
def test_bad_options_raise(standin_core, method, options, match):
    with pytest.raises(InvalidInputError, match=match):
        fp.plan(EX1, EX1_LIMITS, method=method, **options)


def test_default_method_plans_example1_exactly(standin_core):
    """The default method returns FP_CJ's exact plan of Example 1 (the paper's
    controls and switches), says so, and reports the optimizer's slower time."""
    plan = fp.plan(EX1, EX1_LIMITS)
    assert plan.method == "auto"
    assert plan.total_time == pytest.approx(0.368088, abs=5e-7)
    assert [s.control for s in plan.segments] == ["+Jx", "+Jy", "-Jx", "-Jy", "+Jy"]
    assert [s.u_end for s in plan.segments[:-1]] == pytest.approx(
        [0.0500, 0.1893, 0.4336, 0.9580], abs=5e-5)
    d = plan.diagnostics["spans"][0]
    assert d["construction"] == "cj" and d["cj_error"] is None
    # one back-off found no touch and took the latest viable point: the optimizer runs
    # beside FP_CJ, and its plan is the slower
    assert d["depth"] == "quick" and d["fallbacks"] == 1
    assert d["time_cj"] == plan.total_time < d["time_lp"] and d["lp_error"] is None
    assert plan.summary()["spans"][0]["construction"] == "cj"
    assert fp.verify(plan).ok


def test_the_optimizer_is_not_run_where_fp_cj_resolved_without_a_fallback(standin_core):
    """Example 2 (V = 100): FP_CJ's quick depth resolves it within the default step budget
    without a fallback, so the default method keeps its exact plan without running the
    optimizer; compare=True runs the optimizer too (the stand-in's sine profile, scaled to
    the limits by the certificate), which is not faster."""
    path, limits = fp.Polynomial([[0, 10], [0, 100, -400, 300]]), fp.Limits(100, 800, 1e4)
    plan = fp.plan(path, limits)
    d = plan.diagnostics["spans"][0]
    assert d["construction"] == "cj" and d["depth"] == "quick" and d["fallbacks"] == 0
    assert d["time_cj"] == plan.total_time and d["time_lp"] is None
    assert d["lp_error"].startswith("not run: FP_CJ's greedy construction resolved")
    both = fp.plan(path, limits, compare=True).diagnostics["spans"][0]
    assert both["construction"] == "cj" and both["time_cj"] == plan.total_time
    assert both["time_lp"] >= plan.total_time


def test_the_optimizer_runs_where_fp_cj_fell_back(standin_core, monkeypatch):
    """Where FP_CJ's forward pass fell back on the latest viable back-off point (its
    plan may be far from the optimum: up to 11 % on seeded random curves), the
    optimizer runs beside it and the faster plan is kept."""
    real = auto_module.cj_plan_span

    def fell_back(*args, **kwargs):
        segs, diag = real(*args, **kwargs)
        return segs, {**diag, "fallbacks": 1}

    monkeypatch.setattr(auto_module, "cj_plan_span", fell_back)
    d = fp.plan(EX1, EX1_LIMITS).diagnostics["spans"][0]
    assert d["time_lp"] is not None and d["lp_error"] is None
    assert d["construction"] == ("cj" if d["time_cj"] <= d["time_lp"] else "lp")


def test_default_method_takes_the_optimizer_where_fp_cj_gives_up(standin_core):
    plan = fp.plan(EX1, EX1_LIMITS, cj_budget=1)
    d = plan.diagnostics["spans"][0]
    assert d["construction"] == "lp" and d["time_cj"] is None
    assert d["cj_error"].startswith("budget:")
    assert plan.total_time == d["time_lp"]
    assert plan.summary()["spans"][0] == {"u": (0.0, 1.0), "construction": "lp",
                                          "time_cj": None, "time_lp": d["time_lp"],
                                          "cj_error": d["cj_error"]}
    assert fp.verify(plan).ok


def test_fp_cj_budget(cj_example1):
    with pytest.raises(BudgetExceededError) as exc:
        cj_plan_span(EX1, EX1_LIMITS, 0.0, 1.0, budget=1)
    assert exc.value.step == "budget"
    # a budget that is not spent changes nothing, to the last bit
    segs, _ = cj_plan_span(EX1, EX1_LIMITS, 0.0, 1.0, budget=10**6)
    assert [g.to_dict() for g in segs] == [g.to_dict() for g in cj_example1.segments]


def _record_depths(monkeypatch) -> list[str]:
    """The depths FP_CJ's plan_span runs from now on, in order (a spy on _plan_span)."""
    depths: list[str] = []
    real = cj_module._plan_span

    def spy(path, limits, u_a, u_b, depth, fallbacks=None):
        depths.append(depth)
        return real(path, limits, u_a, u_b, depth, fallbacks)

    monkeypatch.setattr(cj_module, "_plan_span", spy)
    return depths


def test_fp_cj_starts_the_landing_depth_only_with_enough_budget_left(monkeypatch):
    """After a fallback the landing depth plans the span again, which takes about as
    many steps as the quick depth did: it is started only where at least that many are
    left of the budget. Example 1 (V = 80, A = 800) falls back once; its quick depth's
    step count n is counted here without a budget (the budget's counter, unspent)."""
    left = [10**9]
    token = _STEPS_LEFT.set(left)
    try:
        cj_plan_span(EX1, EX1_LIMITS, 0.0, 1.0, search="quick")
    finally:
        _STEPS_LEFT.reset(token)
    n = 10**9 - left[0]
    depths = _record_depths(monkeypatch)
    _, diag = cj_plan_span(EX1, EX1_LIMITS, 0.0, 1.0, budget=2 * n - 1)
    assert depths == ["quick"] and diag["depth"] == "quick" and diag["fallbacks"] == 1
    depths.clear()
    cj_plan_span(EX1, EX1_LIMITS, 0.0, 1.0, budget=2 * n)
    assert depths == ["quick", "landing"]


def test_auto_runs_fp_cj_quick_depth_only_unless_asked(monkeypatch):
    """The default method does not start FP_CJ's landing depth after a fallback (the
    optimizer runs there): Example 1 falls back once, and its default plan is the quick
    depth's, exact; search="full" starts the landing depth (the budget left allows it)."""
    depths = _record_depths(monkeypatch)
    plan = fp.plan(EX1, EX1_LIMITS)
    d = plan.diagnostics["spans"][0]
    assert depths == ["quick"] and d["construction"] == "cj" and d["fallbacks"] == 1
    depths.clear()
    fp.plan(EX1, EX1_LIMITS, search="full")
    assert depths == ["quick", "landing"]


def test_auto_on_a_program_remaps_the_optimizer_plan(standin_core):
    """On a composite's spans (plan_program plans each on its span view and maps the
    segments back) the optimizer's segments map exactly; lines keep FP_CJ's S-curve
    and the optimizer is not run on them."""
    prog = fp.Composite([fp.Line([0, 0], [10, 0]), fp.Arc([10, 5], 5.0, -np.pi / 2, 0.0),
                         fp.Line([15, 5], [15, 15])])
    lim = fp.Limits(vmax=50, amax=500, jmax=1e4)
    p = fp.plan_program(prog, lim, workers=1, cj_budget=1)
    q = fp.plan(prog, lim, cj_budget=1)
    for plan in (p, q):
        spans = plan.diagnostics["spans"]
        assert [d["construction"] for d in spans] == ["cj", "lp", "cj"]
        assert spans[0]["time_lp"] is None and spans[1]["cj_error"].startswith("budget")
        assert fp.verify(plan).ok
    assert p.total_time == pytest.approx(q.total_time, rel=1e-12)
    t = np.linspace(0.0, p.total_time, 301)
    np.testing.assert_allclose(p.u_at(t), q.u_at(t), rtol=0, atol=1e-12)


def _blended_corner():
    """One G64 span: a line, the C2 blend of the corner, a line (three pieces)."""
    prog = fp.read_gcode("G21 G90 G64 P0.2\nG0 X0 Y0\nG1 X10 F600\nG1 Y10\nM2\n")
    assert prog.n_pieces == 3 and not prog.stops
    return prog, fp.Limits(vmax=50, amax=500, jmax=1e4)


def test_default_method_leaves_a_chain_of_pieces_to_the_optimizer(standin_core):
    """On a span of several pieces FP_CJ is not tried first (cj_max_pieces, default 1);
    with cj_max_pieces=None it is, and gives up within its budget of one step."""
    prog, lim = _blended_corner()
    plan = fp.plan(prog, lim, lookahead=False)
    d = plan.diagnostics["spans"][0]
    assert d["construction"] == "lp" and d["time_cj"] is None
    assert d["cj_error"] == "pieces: not tried, a chain of 3 pieces (cj_max_pieces=1)"
    assert fp.verify(plan).ok
    tried = fp.plan(prog, lim, cj_max_pieces=None, cj_budget=1, lookahead=False)
    e = tried.diagnostics["spans"][0]
    assert e["construction"] == "lp" and e["cj_error"].startswith("budget:")
    assert tried.total_time == plan.total_time  # the same optimizer plan either way


def test_default_method_leaves_a_chain_the_optimizer_fails_on_to_the_split(monkeypatch):
    # FP_CJ is not run on the chain after the optimizer failed (on pcb2gcode's program
    # it resolved none of 52 such chains); the span fails with both reasons, and the
    # driver splits it at a joint and plans the parts, the single pieces with FP_CJ
    prog, lim = _blended_corner()
    ran = []

    def fails(*args, **kwargs):
        raise InfeasibleError("stand-in: HiGHS status 8", step="lp", u=0.0)

    def cj_spy(*args, **kwargs):
        ran.append(args[3:5])
        return cj_plan_span(*args, **kwargs)

    monkeypatch.setattr(auto_module.lp, "plan_span", fails)
    monkeypatch.setattr(auto_module, "cj_plan_span", cj_spy)
    with pytest.raises(InfeasibleError) as exc:
        auto_module.plan_span(SpanView(prog, 0.0, 1.0), lim, 0.0, 1.0, lookahead=False)
    msg = str(exc.value)
    assert "pieces: not tried, a chain of 3 pieces" in msg
    assert "LP: lp: stand-in: HiGHS status 8" in msg
    assert ran == []
    plan = fp.plan(prog, lim, lookahead=False)  # the driver: split at the joints, FP_CJ per piece
    assert ran and all(s["construction"] == "cj" for s in plan.diagnostics["spans"])
    assert fp.verify(plan).ok


@pytest.mark.parametrize("case", ["bspline", "half-circle", "helix"])
def test_certificate_meets_the_binding_limit_and_keeps_all(case):
    """A dense independent sample (512 points per segment) of the certified plan stays
    within every limit and meets the binding one: the scaling neither misses a peak
    (inside a long end quintic, at a knot from the wrong side) nor overstates one. The
    B-spline's stations include its knots, where the axis jerk jumps."""
    path, lim = {
        "bspline": (fp.BSpline([[0, 0], [10, 15], [25, -5], [35, 20], [50, 0], [60, 12],
                                [70, 0]], 3), fp.Limits(vmax=60, amax=500, jmax=1e4)),
        "half-circle": (fp.Arc([0, 0], 20.0, 0.0, np.pi),
                        fp.Limits(vmax=150, amax=(800, 500), jmax=2e4)),
        "helix": (fp.Helix([0, 0, 0], 10.0, 5.0, 2.0),
                  fp.Limits(vmax=100, amax=(1000, 1000, 50), jmax=(2e4, 2e4, 1e3))),
    }[case]
    segs, info = tl.certify(path, lim, sine_profile(n=200, B=30.0))
    _guard(path, lim, segs, "lp", 0.0, 1.0)
    r = Plan(segs, "lp", lim, path).peak_ratios(512)
    peak = max(r["feed"], *r["acceleration"].values(), *r["jerk"].values())
    assert 1 - 1e-3 < peak <= 1 + 1e-9, (info, r)


def test_default_method_with_the_optimizer_core_on_example1():
    """With the real optimizer: FP_CJ's exact plan still wins on Example 1, and the
    optimizer's certified plan is within 0.5 % of it (0.3691 s at its default stations)."""
    plan = fp.plan(EX1, EX1_LIMITS, compare=True)
    d = plan.diagnostics["spans"][0]
    assert d["construction"] == "cj" and plan.total_time == pytest.approx(0.368088, abs=5e-7)
    assert d["time_cj"] < d["time_lp"] < 1.005 * d["time_cj"]
    assert 1.0 <= d["lp_lambda"] < 1.001


@pytest.mark.parametrize("seed", range(6))
def test_certificate_on_seeded_random_profiles(seed):
    """Seeded random cubic paths and station profiles (three sine modes of u-ddot on
    non-uniform stations): the certified plan passes the guard and meets its binding
    limit without exceeding any, on a dense independent sample."""
    rng = np.random.default_rng(seed)
    path = fp.Polynomial([[0, *rng.uniform(-20, 20, 3)], [0, *rng.uniform(-20, 20, 3)]])
    lim = fp.Limits(vmax=rng.uniform(20, 100), amax=rng.uniform(200, 1000, 2),
                    jmax=rng.uniform(5e3, 3e4, 2))
    x = np.sort(np.concatenate([[0.0, 1.0], rng.uniform(0, 1, 150)]))
    b = sum(c * np.sin(2 * np.pi * (k + 1) * x) for k, c in
            enumerate([30.0, *rng.uniform(-6, 6, 2)]))
    prof = _from_b(x, b)
    if np.any(prof.sd2[1:-1] <= 0):  # (a draw that stalls is not a profile)
        pytest.skip("the draw stalls")
    segs, info = tl.certify(path, lim, prof)
    _guard(path, lim, segs, "lp", 0.0, 1.0)
    r = Plan(segs, "lp", lim, path).peak_ratios(256)
    peak = max(r["feed"], *r["acceleration"].values(), *r["jerk"].values())
    assert 1 - 1e-3 < peak <= 1 + 1e-9, (info, r)


@pytest.mark.parametrize("later", ["converges", "fails"])
def test_a_try_highs_stopped_is_kept_only_where_no_later_one_converges(monkeypatch, later):
    # the first try's iteration ends early (HiGHS stopped a later LP: a valid profile,
    # not converged); the second try's converged plan is taken where it has one, the
    # stopped profile's certified plan where every later try fails
    real = lp_module.optimize_span
    tries = []

    def optimize(path, limits, u_a, u_b, **how):
        tries.append(how)
        if len(tries) == 1:
            prof = real(path, limits, u_a, u_b, max_iter=3)
            return dataclasses.replace(prof, status="stopped after 2 LPs: HiGHS status "
                                                    "'unknown'")
        if later == "fails":
            raise InfeasibleError("stand-in: HiGHS status 'unknown'", step="lp", u=0.0)
        return real(path, limits, u_a, u_b, **how)

    monkeypatch.setattr(lp_module, "optimize_span", optimize)
    segs, diag = lp_module.plan_span(EX1, EX1_LIMITS, 0.0, 1.0)
    assert len(tries) == (2 if later == "converges" else len(lp_module.TRIES))
    assert diag["status"].startswith("stopped") == (later == "fails")
    assert diag["corner_stations"] == (later == "converges")
    _guard(EX1, EX1_LIMITS, segs, "lp", 0.0, 1.0)


@pytest.mark.parametrize("status", ["stopped after 2 LPs: HiGHS status 'unknown'",
                                    "optimal after an interior point retry"])
def test_on_a_chain_a_try_highs_needed_rescuing_is_a_failure(monkeypatch, status):
    # a chain can be split at a joint, and its halves (each with its own stations)
    # planned faster than the whole: the span fails, naming the status
    real = lp_module.optimize_span

    def optimize(path, limits, u_a, u_b, **how):
        return dataclasses.replace(real(path, limits, u_a, u_b, max_iter=3, **how),
                                   status=status)

    monkeypatch.setattr(lp_module, "optimize_span", optimize)
    prog, lim = _blended_corner()
    with pytest.raises(InfeasibleError, match=status.split(":")[0]):
        lp_module.plan_span(SpanView(prog, 0.0, 1.0), lim, 0.0, 1.0)


def test_a_failed_tightening_round_keeps_the_certified_plan_on_one_curve(monkeypatch):
    # the 7-point B-spline at 61 stations: the first certificate scales it by more than
    # 1 + TIGHTEN_WORTH, so a tightening round runs. Where that round fails (an LP or its
    # certificate: InfeasibleError) the curve keeps the certified plan it had; a chain
    # fails instead, and the driver splits it at a joint (its halves plan faster)
    path = fp.BSpline([[0, 0], [10, 15], [25, -5], [35, 20], [50, 0], [60, 12], [70, 0]], 3)
    lim = fp.Limits(vmax=60, amax=500, jmax=1e4)
    segs, diag = lp_module.plan_span(path, lim, 0.0, 1.0, stations=61)
    assert diag["tightened"] >= 1

    def fails(*args, **kwargs):
        raise InfeasibleError("stand-in: the tightened LP failed", step="lp", u=0.0)

    monkeypatch.setattr(lp_module, "reoptimize_span", fails)
    kept, kept_diag = lp_module.plan_span(path, lim, 0.0, 1.0, stations=61)
    assert kept_diag["tightened"] == 0 and kept_diag["lambda"] > 1 + lp_module.TIGHTEN_WORTH
    assert kept[-1].t_end >= segs[-1].t_end  # (the round it lost was a gain)
    _guard(path, lim, kept, "lp", 0.0, 1.0)
    prog, chain_lim = _blended_corner()
    monkeypatch.setattr(lp_module, "TIGHTEN_WORTH", 0.0)  # (a round on the chain too)
    monkeypatch.setattr(lp_module, "TIGHTEN_TOL", 0.0)
    with pytest.raises(InfeasibleError, match="the tightened LP failed"):
        lp_module.plan_span(SpanView(prog, 0.0, 1.0), chain_lim, 0.0, 1.0)


def _dense_peak(path, lim, segs, per_interval: int = 4097, per_quintic: int = 20001) -> float:
    """The largest need of ``segs`` (a certified plan) on a dense sample, independent of
    the certificate's: ``per_interval`` points in time on every station interval,
    ``per_quintic`` on each end quintic."""
    best = 0.0
    for g in segs:
        if isinstance(g, tl.StationArc):
            for i in range(g.gamma.size):
                tau = np.linspace(0.0, g.times[i + 1] - g.times[i], per_interval)
                u, s, w, z = g.interval_state(np.full(per_interval, i), tau)
                best = max(best, float(np.max(tl._ratios(path, lim, u, s, w, z))))
        else:
            u, s, w, z = g.state(g.t_start + np.linspace(0.0, g.duration, per_quintic))
            best = max(best, float(np.max(tl._ratios(path, lim, u, s, w, z))))
    return best


@pytest.mark.parametrize("seed", [1, 7, 9])
def test_certificate_locates_a_peak_between_its_samples(seed, monkeypatch):
    """On 13 random station intervals the need peaks inside intervals, between the
    certificate's REFINE_POINTS samples; located closely (PEAK_BAND), the certified plan
    keeps every limit on a dense independent sample (4,097 points per interval). Without
    the zoom (PEAK_ROUNDS = 0) the same plans exceed a limit by 2.8e-6 to 4.6e-6."""
    rng = np.random.default_rng(seed)
    path = fp.Polynomial([[0, *rng.uniform(-20, 20, 3)], [0, *rng.uniform(-20, 20, 3)]])
    lim = fp.Limits(vmax=rng.uniform(20, 100), amax=rng.uniform(200, 1000, 2),
                    jmax=rng.uniform(5e3, 3e4, 2))
    x = np.sort(np.concatenate([[0.0, 1.0], rng.uniform(0, 1, 12)]))
    profile = _from_b(x, 30 * np.sin(2 * np.pi * x) + 5 * np.sin(6 * np.pi * x))
    segs, _ = tl.certify(path, lim, profile)
    assert _dense_peak(path, lim, segs) <= 1.0
    monkeypatch.setattr(tl, "PEAK_ROUNDS", 0)
    segs, _ = tl.certify(path, lim, profile)
    assert _dense_peak(path, lim, segs) > 1 + 5e-7  # (the test sees the miss)


def _zigzag_programs(count: int) -> list:
    """G64 chains like a CAM pocket's: 20 lines of 3 mm at random turns, every corner
    blended within 0.05 mm (blends of about 0.1 mm between the lines), F1200."""
    rng = np.random.default_rng(3)
    out = []
    for _ in range(count):
        lines = ["G21 G90 G64 P0.05", "G0 X0 Y0 Z0", "G1 Z-1 F1200"]
        x = y = ang = 0.0
        for i in range(20):
            ang += rng.uniform(0.6, 2.0) * rng.choice([-1, 1])
            x, y = x + 3 * np.cos(ang), y + 3 * np.sin(ang)
            lines.append(f"G1 X{x:.3f} Y{y:.3f} Z{-1 - 0.01 * i:.3f}")
        out.append(fp.read_gcode("\n".join(lines + ["M2"]) + "\n"))
    return out


@pytest.mark.parametrize("which", [0, 3])
def test_optimizer_plans_a_chain_of_short_blends(which):
    """With the station density alone a blend of 0.1 mm between long lines gets one
    station or none: the first of these chains stalls between stations, the fourth finds
    no profile with u-dot > 0 at every station. The optimizer then tries once more with
    at least PIECE_INTERVALS intervals on every corner blend and the pieces beside it,
    and its plan keeps every limit (verify, independent). At DEFAULT_STATIONS (the
    default grid of a chain of 19 corners has 32 a corner, and the first of these chains
    then plans on the first try)."""
    prog = _zigzag_programs(4)[which]
    lim = fp.Limits(100.0, 1000.0, 2e4)
    plan = fp.plan(prog, lim, method="lp", stations=_lp_core.DEFAULT_STATIONS)
    long = [d for d in plan.diagnostics["spans"] if d["stations"] > 300]
    assert len(long) == 1  # the chain is one span
    assert long[0]["corner_stations"] is True
    assert fp.verify(plan).ok


def test_default_method_splits_a_span_no_construction_plans(monkeypatch):
    """Rest is always reachable at a joint: a span that neither construction plans is
    split at the joint nearest the middle of its length, with a stop there, and its
    halves planned, recursively. Here the optimizer is made to fail on every span of
    more than one piece (and FP_CJ gets one step): the blended corner ends up as its
    three pieces, each from rest to rest, and the plan keeps every limit."""
    prog, lim = _blended_corner()
    real = auto_module.lp.plan_span

    def fails_on_chains(path, *args, **kwargs):
        if len(path.pieces) > 1:
            raise InfeasibleError("stand-in: HiGHS status 8", step="lp", u=0.0)
        return real(path, *args, **kwargs)

    monkeypatch.setattr(auto_module.lp, "plan_span", fails_on_chains)
    whole = (0.0, 1.0)
    plan = fp.plan(prog, lim, cj_budget=1, lookahead=False)
    spans = plan.diagnostics["spans"]
    cut = [prog.piece_ranges[i][0] for i in range(prog.n_pieces)] + [1.0]
    assert [(d["u_start"], d["u_end"]) for d in spans] == list(zip(cut[:-1], cut[1:], strict=True))
    assert all(d["split_from"] == whole for d in spans)
    assert fp.verify(plan).ok
    with pytest.raises(InfeasibleError):  # the optimizer alone does not split: it says why
        fp.plan(prog, lim, method="lp")


def test_a_circular_interval_is_timed_to_its_first_crossing():
    # an interval whose u-ddot falls (gamma < 0: circular motion) from a large u-ddot to
    # a small u-dot^2 at its end with u-ddot < 0 there: u turns back just past the end,
    # so u - u_i = du a second time on the way back, inside the old bracket [du /
    # sqrt(max a), du / sqrt(min a)]. The values are those of pcb2gcode's 43-piece span
    # whose plan the final guard refused at 716f243 ("u decreases inside LP": the time
    # law had taken the second crossing, with u-dot = -sqrt(a_1) at the station). The
    # reference is the closed form: the first tau with u - u_i = du, before the turn
    du, a0, b0, b1 = 0.00445238, 0.0032917, 1.64264056, -2.22165627
    a1 = a0 + (b0 + b1) * du
    u = np.array([0.0, 0.01, 0.01 + du, 0.02 + du])
    a = np.array([0.0, a0, a1, 0.0])
    b = np.array([0.0, b0, b1, 0.0])
    data = tl.StationData.from_profile(Profile(u, a, b))
    _, _, s0, w0, gamma, T = tl._all_intervals(data)
    om = np.sqrt(-gamma[0])
    turn = np.arctan2(s0[0] * om, -w0[0]) / om
    first = brentq(lambda t: s0[0] * np.sin(om * t) / om
                   + w0[0] * (1 - np.cos(om * t)) / om**2 - du, 0.0, turn)
    assert T[0] == pytest.approx(first, rel=1e-12)
    y, sd, _, _ = tl._linear_state(s0[0], w0[0], gamma[0], T[0])
    assert y == pytest.approx(du, rel=1e-12)
    assert sd == pytest.approx(np.sqrt(a1), rel=1e-9)  # (not -sqrt(a1): the way back)


def test_a_station_is_taken_from_its_own_side_though_rebuilt_an_ulp_off(cj_profile):
    # A StationArc rebuilds its stations from fractions of its u range (knots_u), an
    # ulp or two off the profile's u at some of them; every path breakpoint inside a
    # span is such a station. The one-sided state there (the certificate's breakpoint
    # check) must be the interval ending at the station from the left and the one
    # starting there from the right. Taken as a u inside the next interval, the left
    # state was the right one: u-dddot from the other side of a joint (on a Cereal G64
    # chain a false need of 1.137 at a Bezier-to-line joint slowed the span 13.7 %).
    segs, _ = tl.certify(EX1, EX1_LIMITS, cj_profile)
    u = cj_profile.u
    checked = {"off": 0, "on": 0}
    for g in segs[1:-1]:
        ku = g.knots_u
        for k in range(1, g.gamma.size):
            st = u[np.argmin(np.abs(u - ku[k]))]  # the profile's own station
            left = tl._one_sided_state(g, np.array([st]), "left")
            right = tl._one_sided_state(g, np.array([st]), "right")
            end = g.interval_state(k - 1, g.times[k] - g.times[k - 1])
            start = g.interval_state(k, 0.0)
            assert end[3] != start[3]  # (u-dddot jumps at a station: the sides differ)
            np.testing.assert_allclose(left[3], end[3], rtol=1e-9)
            np.testing.assert_allclose(right[3], start[3], rtol=1e-9)
            checked["off" if st != ku[k] else "on"] += 1
    assert checked["off"] > 0, checked  # (the case of the bug is among them)


def test_the_certificate_sees_u_dot_peak_inside_an_interval():
    # On an interval with gamma < 0 and u-ddot > 0 at its start, u-dot peaks inside,
    # where u-ddot falls through 0: s0 cos k tau + b0 sin k tau / k has the amplitude
    # sqrt(s0^2 + b0^2 / k^2) (closed form, the reference). A feed plateau under a cap
    # bulges there, between the uniform samples (a Cereal chain's plan went 4.5e-6 over
    # its F cap, and verify refused it). The interval's values are those of the first
    # crossing test above; the path is a line of length 10 with V alone.
    du, a0, b0, b1 = 0.00445238, 0.0032917, 1.64264056, -2.22165627
    a1 = a0 + (b0 + b1) * du
    u = np.array([0.0, 0.01, 0.01 + du, 0.02 + du])
    data = tl.StationData.from_profile(Profile(u, np.array([0.0, a0, a1, 0.0]),
                                               np.array([0.0, b0, b1, 0.0])))
    k = np.sqrt((b1 - b0) / -du)
    peak = np.sqrt(a0 + b0**2 / k**2)
    line = fp.Line([0.0, 0.0], [10.0, 0.0])
    lim = fp.Limits(vmax=10.0 * peak)  # (the peak's feed is the bound: need 1 there)
    ends = (tl.End(1, 3.0), tl.End(1, 3.0))
    for points in (tl.CHECK_POINTS, tl.REFINE_POINTS):  # (the coarse and the fine check)
        uu, s, w, z, piece, left = tl._sample(line, data, ends, points, only=np.array([1]))
        assert np.all(piece == 1)
        need = tl._ratios(line, lim, uu, s, w, z, left)
        assert need.max() == pytest.approx(1.0, rel=1e-12)
    assert np.sqrt(a0) * 10.0 < 0.99 * lim.vmax  # (the stations are well below it)


#: pcb2gcode's multivibrator_back.ngc (G20, G64 P0.0004), lines 198-221: a chain of
#: short blends between two reversals. At 716f243 its span [0.890, 1] failed every try
#: of the optimizer (the LP's profile had u-dot > 0 at every station and u-dot^2 < 0
#: between two, the time law's stall) and the driver split it at a joint
PCB2GCODE_BLENDS = """G20 G90 G64 P0.0004
G0 X-4.08449 Y-2.69280
G1 F360
G01 X-4.08544 Y-2.69338
G01 X-4.27368 Y-2.59925
G01 X-4.27367 Y-2.59859
G01 X-4.27368 Y-2.59925
G01 X-4.27458 Y-2.59976
G01 X-4.28147 Y-2.60272
G01 X-4.28718 Y-2.60439
G01 X-4.29343 Y-2.60549
G01 X-4.30121 Y-2.60585
G01 X-4.30670 Y-2.60548
G01 X-4.31285 Y-2.60439
G01 X-4.31853 Y-2.60272
G01 X-4.32402 Y-2.60043
G01 X-4.32583 Y-2.59953
G01 X-4.33129 Y-2.59630
G01 X-4.33599 Y-2.59275
G01 X-4.34030 Y-2.58871
G01 X-4.34512 Y-2.58296
G01 X-4.34558 Y-2.58229
G01 X-4.34529 Y-2.58168
G01 X-4.34558 Y-2.58229
G01 X-4.65441 Y-2.58229
G01 X-4.65471 Y-2.58166
"""


def test_short_blends_that_stalled_between_stations_plan_as_one_span(monkeypatch):
    # the LP's rows a_i + b_i du_i >= 0 (u-dot^2 >= 0 between the stations), entered
    # where a solution dips (the optimizer's fourth try), keep the profile from stalling
    # between two stations: the chain is one span of the optimizer (no split), and the
    # plan keeps every limit
    prog = fp.read_gcode(PCB2GCODE_BLENDS)
    lim = fp.Limits(vmax=100.0, amax=1000.0, jmax=2e4)
    plan = fp.plan_program(prog, lim, workers=1, progress=False, lookahead=False)
    spans = plan.diagnostics["spans"]
    assert len(prog.stops) == 1 and len(spans) == 2
    assert all(d.get("split_from") is None for d in spans)
    assert spans[1]["construction"] == "lp" and spans[1]["dip_rows"] is True
    assert fp.verify(plan).ok
    # without them (no dip ever enters an LP) the chain fails as at 716f243 and is split
    monkeypatch.setattr(_lp_core._Model, "dips",
                        lambda self, a, b: np.zeros(self.dip_iv.size, dtype=bool))
    split = fp.plan_program(prog, lim, workers=1, progress=False,
                            lookahead=False).diagnostics["spans"]
    assert len(split) == 3 and split[1].get("split_from") is not None


def test_default_stations_grow_with_the_corners_of_a_chain():
    # one curve keeps DEFAULT_STATIONS; a chain gets STATIONS_PER_CORNER a corner blend,
    # at most MAX_STATIONS; a chain without corners (tangent arcs) keeps DEFAULT_STATIONS
    assert _lp_core.default_stations(EX1, 0.0, 1.0) == _lp_core.DEFAULT_STATIONS
    prog = fp.read_gcode(PCB2GCODE_BLENDS)
    ua = float(prog.stops[0])
    edges = np.concatenate([[ua], _lp_core._knots(prog, ua, 1.0), [1.0]])
    corners = int(np.count_nonzero(_lp_core._corners(prog, edges)))
    assert corners == 14  # (the chain's blends; its lines are not corners)
    assert _lp_core.default_stations(prog, ua, 1.0) == corners * _lp_core.STATIONS_PER_CORNER
    arcs = fp.read_gcode("G21 G90 G64\nG0 X0 Y0\nG1 F600\n"
                         + "".join(f"G2 X{10 * (k + 1)} Y0 I5 J0\nG3 X{10 * (k + 1) + 10} Y0 "
                                   f"I5 J0\n" for k in range(0, 40, 2)))
    assert len(arcs.pieces) == 79 and _lp_core.default_stations(arcs, 0.0, 1.0) == \
        _lp_core.DEFAULT_STATIONS
    # lines 198-221 planned whole: at the fixed 301 stations 2.6296 s, slower than the
    # 2.5807 s of main's plan split at a joint (2027f03); with the stations of its
    # corners faster (2.5712 s)
    plan = fp.plan_program(prog, fp.Limits(vmax=100.0, amax=1000.0, jmax=2e4), workers=1,
                           progress=False, lookahead=False)
    spans = plan.diagnostics["spans"]
    assert len(spans) == 2 and spans[1]["stations"] >= corners * _lp_core.STATIONS_PER_CORNER
    assert plan.total_time < 2.58
