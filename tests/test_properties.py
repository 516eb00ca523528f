"""Randomized properties of FP_CA and FP_CJ over generated paths and limits (hypothesis).

Paths: C2 cubic B-splines in 2 and 3 axes with 4-12 control points, Bezier curves of
degree 2-5, circular arcs and helices. Limits: V in [10, 1e3] mm/s, A_k in [1e2, 1e5]
mm/s^2 per axis, J_k in [1e3, 1e6] mm/s^3 per axis (three orders of magnitude each).

For every example the planner must return a plan or raise ``InfeasibleError`` with a
reason (both are counted, see ``STATS``). Every plan must

* pass the independent ``feedplan.verify`` at 1 + 1e-6,
* have u monotone (and, for FP_CJ, u-dot and u-ddot continuous at every switch),
* take at least length / V,
* for FP_CJ, take at least as long as FP_CA on the same V and A,
* not get shorter when any limit is tightened,
* keep its total time (to 1e-9) when the path and V, A, J are all scaled by c.

The default run draws 165 examples on FP_CA (0.05 s per plan) and a few on FP_CJ
(seconds per plan on a loaded 2-core machine). ``FEEDPLAN_LARGE=1`` draws 10,000
FP_CA examples for the main property and a larger FP_CJ share, and writes the counts
(successes, infeasible results with their reasons, worst peak ratio) to
``out/properties-stats.json`` (under pytest-xdist, one file per worker,
``properties-stats-gw0.json``, ..., each with that worker's share of the examples).
Hypothesis is derandomized: every run draws the same examples.
"""

from __future__ import annotations

import json
import os
from collections import Counter
from pathlib import Path as FsPath

import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, assume, given, settings
from hypothesis import strategies as st

import feedplan
from feedplan import Arc, Bezier, BSpline, Helix, InfeasibleError, Limits

LARGE = os.environ.get("FEEDPLAN_LARGE") == "1"

#: examples per property, default run / large profile (the default run keeps a smaller
#: derandomized sample: 65 s of the suite's 10 min went to 335 FP_CA examples)
N = {
    "ca_verify": (10, 10_000),
    "ca_bounds": (20, 2_000),
    "ca_tighten": (15, 1_000),
    "ca_scale": (75, 1_000),  # (its first 30 draw _JUMP_CASE, a known finding below)
    "cj_main": (2, 300),
    "cj_tighten": (1, 60),
    "cj_scale": (1, 60),
}


def _n(key: str) -> int:
    return N[key][1 if LARGE else 0]


def _settings(key: str):
    # no shrinking phase: a failing planner call can take seconds, and shrinking would
    # repeat it thousands of times; the failing example is printed as drawn
    return settings(max_examples=_n(key), deadline=None, derandomize=True, database=None,
                    phases=(Phase.explicit, Phase.reuse, Phase.generate),
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


# ----------------------------------------------------------------------------- bookkeeping
STATS: dict[str, dict] = {m: {"plans": 0, "infeasible": 0, "reasons": Counter(),
                              "worst_peak_ratio": 0.0, "worst_case": None,
                              "property_failures": [], "infeasible_cases": []}
                          for m in ("ca", "cj")}


class _collect:
    """In the large profile, record a failed property and go on (counted, then failed at
    the end of the module); in the default run, fail at once."""

    def __init__(self, method: str, case):
        self.method, self.case = method, case

    def __enter__(self):
        return self

    def __exit__(self, typ, exc, tb):
        if LARGE and typ is AssertionError:
            STATS[self.method]["property_failures"].append(
                {"case": repr(self.case), "error": str(exc)[:600]})
            return True
        return False


def _reason(exc: InfeasibleError) -> str:
    """The reason of an InfeasibleError without its numbers (to count kinds)."""
    import re

    text = re.sub(r"[-+]?\d+(\.\d+)?(e[-+]?\d+)?", "#", str(exc))
    return text[:160]


def _record(method: str, plan, spec) -> None:
    s = STATS[method]
    s["plans"] += 1
    ratios = plan.peak_ratios()
    flat = [ratios["feed"]] if "feed" in ratios else []
    for q in ("acceleration", "jerk"):
        flat.extend(ratios.get(q, {}).values())
    worst = max(flat)
    if worst > s["worst_peak_ratio"]:
        s["worst_peak_ratio"] = worst
        s["worst_case"] = repr(spec)


def _dump_stats() -> dict:
    out = {m: {**v, "reasons": dict(v["reasons"])} for m, v in STATS.items()}
    if LARGE:
        d = FsPath(__file__).resolve().parents[1] / "out"
        d.mkdir(exist_ok=True)
        tag = os.environ.get("FEEDPLAN_STATS_TAG", "")
        worker = os.environ.get("PYTEST_XDIST_WORKER")  # xdist workers: one file each
        if worker:
            tag += f"-{worker}"
        (d / f"properties-stats{tag}.json").write_text(json.dumps(out, indent=2))
    return out


@pytest.fixture(scope="module", autouse=True)
def _write_stats():
    yield
    out = _dump_stats()
    print("\nproperty-suite planner counts:", json.dumps(out))
    failures = [f for m in out.values() for f in m["property_failures"]]
    assert not failures, f"{len(failures)} property failures: {failures[:3]}"


# ----------------------------------------------------------------------------- strategies
def build_path(spec, c: float = 1.0):
    """Path of a spec, with every length scaled by c."""
    kind = spec[0]
    if kind == "bspline":
        return BSpline(c * np.asarray(spec[1]), 3)
    if kind == "bezier":
        return Bezier(c * np.asarray(spec[1]))
    if kind == "arc":
        _, radius, a0, sweep = spec
        return Arc([c * 1.0, c * -2.0], c * radius, a0, a0 + sweep)
    if kind == "helix":
        _, radius, pitch, turns, a0 = spec
        return Helix([c * 1.0, c * 2.0, c * -1.0], c * radius, c * pitch, turns, a0)
    raise AssertionError(kind)


def build_limits(lspec, dim: int, c: float = 1.0, f: dict | None = None) -> Limits:
    """Limits of a spec scaled by c; f multiplies V ('v'), A_k ('a', k) or J_k ('j', k)."""
    v, a, j = lspec
    f = f or {}
    v = c * v * f.get("v", 1.0)
    a = tuple(c * a[k] * f.get(("a", k), 1.0) for k in range(dim))
    j = None if j is None else tuple(c * j[k] * f.get(("j", k), 1.0) for k in range(dim))
    return Limits(vmax=v, amax=a, jmax=j)


def _log_uniform(lo: float, hi: float):
    return st.floats(np.log10(lo), np.log10(hi)).map(lambda e: float(10.0 ** e))


def _points(n: int, dim: int):
    # random walk, every step component of 2-20 mm with either sign: neighbouring
    # points are apart (repeated control points: see test_ca_bspline_repeated_point)
    step = st.tuples(st.floats(2.0, 20.0), st.sampled_from([1.0, -1.0])).map(
        lambda p: p[0] * p[1])
    return st.lists(st.lists(step, min_size=dim, max_size=dim), min_size=n, max_size=n).map(
        lambda rows: np.cumsum(np.asarray(rows), axis=0).tolist())


@st.composite
def path_specs(draw, gentle: bool = False):
    kind = draw(st.sampled_from(["bspline", "bezier", "arc", "helix"]))
    if kind == "bspline":
        dim = draw(st.integers(2, 3))
        n = draw(st.integers(4, 6 if gentle else 12))
        spec = ("bspline", draw(_points(n, dim)))
    elif kind == "bezier":
        dim = draw(st.integers(2, 3))
        n = draw(st.integers(3, 4 if gentle else 6))
        spec = ("bezier", draw(_points(n, dim)))
    elif kind == "arc":
        # angles on a 1e-6 rad grid: see test_ca_arc_tiny_start_angle
        spec = ("arc", draw(st.floats(1.0, 50.0)), round(draw(st.floats(-np.pi, np.pi)), 6),
                draw(st.floats(0.2, 1.5 if gentle else 2 * np.pi)) * draw(st.sampled_from([1, -1])))
    else:
        # pitch 0 (a planar arc) or >= 0.1 mm: see test_ca_helix_subnormal_pitch
        pitch = draw(st.one_of(st.just(0.0), st.floats(0.1, 10.0)))
        spec = ("helix", draw(st.floats(1.0, 30.0)), pitch,
                draw(st.floats(0.1, 0.5 if gentle else 3.0)) * draw(st.sampled_from([1, -1])),
                round(draw(st.floats(-np.pi, np.pi)), 6))
    # a random walk may fold back onto itself: the path then has a cusp or zero length
    # (a documented InvalidInputError, covered by the bad-input catalogue), not a
    # planning problem
    try:
        build_path(spec)._check_regular()
    except feedplan.InvalidInputError:
        assume(False)
    return spec


@st.composite
def limit_specs(draw, dim: int, with_jerk: bool):
    v = draw(_log_uniform(10.0, 1e3))
    a = tuple(draw(_log_uniform(1e2, 1e5)) for _ in range(dim))
    j = tuple(draw(_log_uniform(1e3, 1e6)) for _ in range(dim)) if with_jerk else None
    return (v, a, j)


@st.composite
def problems(draw, with_jerk: bool = False, gentle: bool = False):
    spec = draw(path_specs(gentle=gentle))
    dim = build_path(spec).dim
    return spec, draw(limit_specs(dim, with_jerk))


# ----------------------------------------------------------------------------- planning
_CACHE: dict[str, object] = {}


def plan_or_reason(spec, lspec, method: str, c: float = 1.0, f: dict | None = None):
    """(plan, None) or (None, reason); cached per problem so properties share plans."""
    key = json.dumps([spec, lspec, method, c, sorted((str(k), v) for k, v in (f or {}).items())])
    if key in _CACHE:
        return _CACHE[key]
    path = build_path(spec, c)
    lim = build_limits(lspec, path.dim, c, f)
    try:
        out = (feedplan.plan(path, lim, method=method), None)
        if c == 1.0 and not f:
            _record(method, out[0], (spec, lspec))
    except InfeasibleError as exc:
        # an InfeasibleError must say why
        assert str(exc).strip(), "InfeasibleError without a reason"
        if c == 1.0 and not f:
            STATS[method]["infeasible"] += 1
            STATS[method]["reasons"][_reason(exc)] += 1
            if len(STATS[method]["infeasible_cases"]) < 500:  # to reproduce them
                STATS[method]["infeasible_cases"].append([spec, lspec, str(exc)[:300]])
        out = (None, str(exc))
    _CACHE[key] = out
    if LARGE and len(_CACHE) % 20 == 0:
        _dump_stats()  # the large profile may be stopped early: keep the counts so far
    return out


def check_verify(plan) -> None:
    # independent check: numerical differentiation of r(u(t)) (feedplan.verify); the
    # period T / 400 keeps it fast, each peak is refined on a local grid around it
    ver = feedplan.verify(plan, period=plan.total_time / 400, rtol=1e-6)
    if not ver.ok and all(p.ok for d in ver.peaks.values() for p in d.values()):
        # only the rest check failed: a one-sided stencil of one period cannot see the
        # rest when the plan reaches its feed in less than a period; check on a grid
        # that resolves the first and the last segment (the start and the stop)
        ends = min(plan.segments[0].duration, plan.segments[-1].duration)
        ver = feedplan.verify(plan, period=min(plan.total_time / 20_000, ends / 8), rtol=1e-6)
    assert ver.ok, repr(ver)


def check_monotone(plan) -> None:
    for seg in plan.segments:
        assert seg.u_end >= seg.u_start - 1e-15
        assert seg.t_end >= seg.t_start
    t = np.linspace(0.0, plan.total_time, 2001)
    u = np.asarray(plan.u_at(t))
    assert np.all(np.diff(u) >= -1e-13), float(np.min(np.diff(u)))
    assert u[0] == pytest.approx(0.0, abs=1e-12) and u[-1] == pytest.approx(1.0, abs=1e-9)


def check_continuous(plan) -> None:
    """u-dot and u-ddot agree across every switch (a jerk-confined plan has no jumps)."""
    smax = max(max(abs(s.start.s), abs(s.end.s)) for s in plan.segments)
    wmax = max(max(abs(s.start.w), abs(s.end.w)) for s in plan.segments)
    for a, b in zip(plan.segments[:-1], plan.segments[1:], strict=True):
        assert abs(a.end.u - b.start.u) <= 1e-9
        assert abs(a.end.s - b.start.s) <= 1e-6 * smax, (a, b)
        assert abs(a.end.w - b.start.w) <= 1e-6 * wmax, (a, b)


def check_lower_bound(plan, spec, v: float) -> None:
    # closed form: no motion covers the length L faster than at the feed bound V throughout
    L = build_path(spec).length
    assert plan.total_time >= L / v * (1 - 1e-12), (plan.total_time, L / v)


def _tighten_factor(draw, dim: int, with_jerk: bool):
    kinds = [("v",)] + [("a", k) for k in range(dim)]
    if with_jerk:
        kinds += [("j", k) for k in range(dim)]
    which = draw(st.sampled_from(kinds))
    key = "v" if which == ("v",) else which
    return {key: draw(st.floats(0.3, 0.999))}


# ----------------------------------------------------------------------------- FP_CA
@_settings("ca_verify")
@given(problems())
def test_ca_plan_verifies_and_is_monotone(prob):
    spec, lspec = prob
    plan, reason = plan_or_reason(spec, lspec, "ca")
    if plan is None:
        return  # counted in STATS and reported
    with _collect("ca", prob):
        check_verify(plan)
        check_monotone(plan)


@_settings("ca_bounds")
@given(problems())
def test_ca_time_at_least_length_over_v(prob):
    spec, lspec = prob
    plan, _ = plan_or_reason(spec, lspec, "ca")
    if plan is not None:
        check_lower_bound(plan, spec, lspec[0])
        check_monotone(plan)


@_settings("ca_tighten")
@given(st.data())
def test_ca_tightening_a_limit_never_shortens(data):
    # FP_CA is the exact optimum, for which a tighter limit can only lengthen the time
    spec, lspec = data.draw(problems())
    dim = build_path(spec).dim
    f = _tighten_factor(data.draw, dim, with_jerk=False)
    base, _ = plan_or_reason(spec, lspec, "ca")
    tight, reason = plan_or_reason(spec, lspec, "ca", f=f)
    if base is None or tight is None:
        return
    with _collect("ca", (spec, lspec, f)):
        assert tight.total_time >= base.total_time * (1 - 1e-9), (f, tight.total_time,
                                                                   base.total_time)


@_settings("ca_scale")
@given(problems(), st.sampled_from([0.01, 0.1, 3.0, 7.5]))
def test_ca_scaling_path_and_limits_keeps_time(prob, c):
    # r -> c r with V, A -> c V, c A leaves u(t) unchanged (every constraint scales by c)
    spec, lspec = prob
    base, _ = plan_or_reason(spec, lspec, "ca")
    scaled, _ = plan_or_reason(spec, lspec, "ca", c=c)
    with _collect("ca", (prob, c)):
        assert (base is None) == (scaled is None), (base, scaled)
        if base is not None:
            assert scaled.total_time == pytest.approx(base.total_time, rel=1e-9)


# ----------------------------------------------------------------------------- FP_CJ
@_settings("cj_main")
@given(problems(with_jerk=True, gentle=not LARGE))
def test_cj_plan_properties(prob):
    spec, lspec = prob
    plan, reason = plan_or_reason(spec, lspec, "cj")
    if plan is None:
        assert reason  # counted in STATS and reported
        return
    with _collect("cj", prob):
        check_verify(plan)
        check_monotone(plan)
        check_continuous(plan)
        check_lower_bound(plan, spec, lspec[0])
        ca, _ = plan_or_reason(spec, (lspec[0], lspec[1], None), "ca")
        if ca is not None:
            # FP_CA is the optimum of a relaxation (no jerk bound) of FP_CJ's problem
            assert plan.total_time >= ca.total_time * (1 - 1e-9)


@pytest.mark.skipif(not LARGE, reason="FP_CJ takes seconds per plan; set FEEDPLAN_LARGE=1")
@_settings("cj_tighten")
@given(st.data())
def test_cj_tightening_a_limit_never_shortens(data):
    spec, lspec = data.draw(problems(with_jerk=True, gentle=not LARGE))
    dim = build_path(spec).dim
    f = _tighten_factor(data.draw, dim, with_jerk=True)
    base, _ = plan_or_reason(spec, lspec, "cj")
    tight, _ = plan_or_reason(spec, lspec, "cj", f=f)
    if base is None or tight is None:
        return
    assert tight.total_time >= base.total_time * (1 - 1e-9), (spec, lspec, f)


@pytest.mark.skipif(not LARGE, reason="FP_CJ takes seconds per plan; set FEEDPLAN_LARGE=1")
@_settings("cj_scale")
@given(problems(with_jerk=True, gentle=not LARGE), st.sampled_from([0.1, 10.0]))
def test_cj_scaling_path_and_limits_keeps_time(prob, c):
    spec, lspec = prob
    base, _ = plan_or_reason(spec, lspec, "cj")
    scaled, _ = plan_or_reason(spec, lspec, "cj", c=c)
    if base is None or scaled is None:
        # both must agree on whether the case is resolvable: it is the same problem
        assert (base is None) == (scaled is None)
        return
    assert scaled.total_time == pytest.approx(base.total_time, rel=1e-9)


# ----------------------------------------------------------------------------- fixed cases
def test_cj_fixed_bezier_against_ca_and_verify():
    # the paper's Example 1 curve as a cubic Bezier (10u, 10u^2); closed-form check of
    # the lower bound and relaxation order as above, on a case known to plan
    spec = ("bezier", [[0.0, 0.0], [10 / 3, 0.0], [20 / 3, 10 / 3], [10.0, 10.0]])
    lspec = (80.0, (800.0, 800.0), (1e4, 1e4))
    plan, reason = plan_or_reason(spec, lspec, "cj")
    assert plan is not None, reason
    check_verify(plan)
    check_continuous(plan)
    ca, _ = plan_or_reason(spec, (80.0, (800.0, 800.0), None), "ca")
    assert plan.total_time >= ca.total_time


@pytest.mark.slow  # three more FP_CJ plans of 6-10 s each
def test_cj_fixed_bezier_scaling_and_tightening():
    spec = ("bezier", [[0.0, 0.0], [10 / 3, 0.0], [20 / 3, 10 / 3], [10.0, 10.0]])
    lspec = (80.0, (800.0, 800.0), (1e4, 1e4))
    plan, reason = plan_or_reason(spec, lspec, "cj")
    assert plan is not None, reason
    # tightening J_y (the paper's limiting axis) and V never shortens the plan
    for f in ({("j", 1): 0.8}, {"v": 0.7}):
        tight, reason = plan_or_reason(spec, lspec, "cj", f=f)
        if tight is not None:
            assert tight.total_time >= plan.total_time * (1 - 1e-9), f
    # r -> 10 r with V, A, J -> 10 V, 10 A, 10 J: same time to 1e-9
    scaled, reason = plan_or_reason(spec, lspec, "cj", c=10.0)
    assert scaled is not None, reason
    assert scaled.total_time == pytest.approx(plan.total_time, rel=1e-9)


@pytest.mark.xfail(strict=True, reason="found by this suite: FP_CA's sweeps give total time 0 "
                   "on a helix with a subnormal pitch (overflow in A / |x_z'|); the final "
                   "guard refuses that plan (InfeasibleError), so no plan is returned")
def test_ca_helix_subnormal_pitch():
    # a helix of radius 1 mm and one turn is at least 2 pi mm long: T >= 2 pi / V
    path = Helix([1.0, 2.0, -1.0], 1.0, 1.1125369292536007e-308, 1.0, 0.0)
    plan = feedplan.plan(path, Limits(10.0, (100.0, 100.0, 100.0)), method="ca")
    assert plan.total_time >= 2 * np.pi / 10.0


def test_ca_arc_tiny_start_angle():
    # found by this suite: FP_CA raised IndexError in its backward sweep when an axis
    # velocity zero lay 4e-58 after u = 0 (clockwise arc from angle 4e-58 rad); now fixed
    # the same arc from angle 0 plans (0.19195 s); a shift of 4e-58 rad must not matter
    path = Arc([1.0, -2.0], 1.0, 4.050016624009332e-58, 4.050016624009332e-58 - 1.0)
    plan = feedplan.plan(path, Limits(100.0, (100.0, 100.0)), method="ca")
    ref = feedplan.plan(Arc([1.0, -2.0], 1.0, 0.0, -1.0), Limits(100.0, (100.0, 100.0)),
                        method="ca")
    assert plan.total_time == pytest.approx(ref.total_time, rel=1e-9)


@pytest.mark.xfail(strict=True, reason="found by this suite: on a cubic B-spline with a "
                   "repeated control point FP_CA's plan once broke the feed bound by 3e8; its "
                   "-Az arc now ends at u-dot 3e13 against a stored 0, and the final guard "
                   "refuses the plan (InfeasibleError)")
def test_ca_bspline_repeated_point():
    path = BSpline([[0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 1.0, 0.0], [0.0, 2.0, 1e-14]], 3)
    plan = feedplan.plan(path, Limits(100.0, (100.0, 100.0, 100.0)), method="ca")
    check_verify(plan)


_SCALE_CASE = (("bspline", np.cumsum(np.asarray([
    [3.3621784340159646, 12.643007032676312, 13.478889756274894],
    [19.49417850604117, 17.40778047963399, -19.999999999999996],
    [11.768120638046758, -17.634238544336448, 10.696272154277931],
    [15.07741051587274, 3.0572653754305925, -14.114573231638584],
    [-15.095396817746265, 16.728828419467455, -10.936121473974454],
    [-17.22107365878616, 7.893577960153918, -3.0],
    [-2.00001, 4.0, -15.796724891759336],
    [-7.366138766691736, -2.00001, -8.0],
    [-12.289788846074188, 5.929088456775597, -19.584434911778857]]), axis=0).tolist()),
    (931.3348372711279, (203.18218013475285, 232.15211585809146, 3586.659965045786), None))


_TENTH_CASE = (("bspline", np.cumsum(np.asarray([
    [18.757789179596713, -2.00001], [14.954286252445778, 4.232452552636084],
    [-12.60299297712501, -19.999999999999996], [-10.02984031547998, -14.417846949406286],
    [-3.0, 8.88919378661128], [17.789996875366157, 17.742343099536455], [-3.0, 2.0],
    [-12.60299297712501, -2.00001]]), axis=0).tolist()),
    (1000.0, (1814.0195906046877, 192.97761443571494), None))


_JUMP_CASE = (("bspline", [
    [3.844606189212649, 6.999960666651749], [14.130819533739487, 24.885909484530615],
    [29.511586060779052, 6.966442440508526], [17.971864209219476, -0.4453664457593902],
    [4.622874197288356, 15.493946983778256], [-10.703849014130745, 33.90660573621914],
    [-20.2578978359183, 44.830359439588804], [-22.2579078359183, 29.32572605647477],
    [-6.833995317320269, 31.32572605647477], [-14.214809018325104, 36.4846635945248],
    [-29.71944240143914, 47.40841729789446]]),
    (10.0, (100.0, 100.0), None))


@pytest.mark.parametrize("case, c, check", [
    pytest.param(_SCALE_CASE, 100.0, False, id="by_100", marks=pytest.mark.xfail(
        strict=True, reason="found by this suite: FP_CA plans this 3-axis B-spline (2.2194 "
        "s) but raises InfeasibleError on the same problem scaled by 100 (path, V, A); "
        "scale-dependent tolerance; reported to FP_CA")),
    pytest.param(_TENTH_CASE, 0.1, True, id="a_tenth_resolves_a_stalled_sweep",
                 marks=pytest.mark.xfail(
        strict=True, reason="found by the large profile: FP_CA's backward sweep makes no "
        "progress at u = 0.51707 on this cubic B-spline (InfeasibleError 'unresolved "
        "switching structure') at scales 1, 0.01, 3 and 7.5, and plans it at scale 0.1 "
        "(1.749142 s): a scale-dependent tolerance of the sweep")),
    pytest.param(_JUMP_CASE, 0.01, True, id="a_hundredth_has_no_u_dot_jump",
                 marks=pytest.mark.xfail(
        strict=True, reason="found by the default run with 30 scaling examples: on this "
        "cubic B-spline FP_CA refuses its own plan at scales 1, 0.1, 3 and 7.5 (u-dot jumps "
        "from 0.228522 to 0.229615 1/s at u = 0.884644, -Ax -> V) and plans it at scale "
        "0.01 (13.622736 s): a scale-dependent tolerance")),
])
def test_ca_scaling_known_findings(case, c, check):
    # reference: scale invariance (r, V, A -> c r, c V, c A leaves u(t) unchanged); with
    # ``check`` the plan FP_CA finds at scale c is also verified first
    spec, lspec = case
    scaled, why_scaled = plan_or_reason(spec, lspec, "ca", c=c)
    if check:
        assert scaled is not None, why_scaled
        check_verify(scaled)
    base, why_base = plan_or_reason(spec, lspec, "ca")
    assert base is not None, why_base
    assert scaled is not None, why_scaled
    assert scaled.total_time == pytest.approx(base.total_time, rel=1e-9)


@pytest.mark.xfail(strict=True, reason="found by the large profile: on this clockwise arc "
                   "x' = 0 at u = 0, and FP_CA's plan goes from rest into a feed (V) arc with "
                   "u-dot jumping from 0 to 0.476 1/s (verify once saw y at 2.45 x its bound); "
                   "its own check now refuses the plan (InfeasibleError)")
def test_ca_arc_starting_on_feed_arc():
    path = Arc([1.0, -2.0], 10.498848053060263, -0.0, -5.429791328001352)
    plan = feedplan.plan(path, Limits(27.144160573909687, (100.0023026116027, 100000.0)),
                         method="ca")
    check_verify(plan)


@pytest.mark.skipif(not LARGE, reason="FP_CJ takes seconds per plan; set FEEDPLAN_LARGE=1")
def test_cj_bezier_jerk_violation():
    # found by the large profile: FP_CJ returned a plan on this quintic Bezier whose x
    # jerk was 3508 x its bound near u = 0.29 (a curvature spike between the grid points
    # of a long feed arc); fixed: event grids and the final guard are now denser on long
    # arcs, and the planner says it cannot resolve the case instead
    spec = ("bezier", [[-17.789145492440802, -13.97368328022386],
                       [-25.214523164999314, -15.97369328022386],
                       [-31.929895335399618, -21.197508873769436],
                       [-17.52694441835872, -6.343262555870805],
                       [-6.693041432158919, -21.941073030791298],
                       [-4.115236795419451, -5.042293234163804]])
    lspec = (13.305114230237375, (1000.0, 27515.14138345717),
             (3021.292991865136, 22631.43169573852))
    plan, reason = plan_or_reason(spec, lspec, "cj")
    if plan is None:
        return  # an InfeasibleError is an acceptable answer: XPASS, then drop the xfail
    check_verify(plan)


def test_cj_helix_landing_keeps_u_ddot_continuous():
    # found by the large profile: the landing onto the backward trajectory was the
    # located minimum of the margin to it, whose place is known to the square root of
    # round-off only; this plan's u-ddot jumped there by 1.7e-6 of its largest value
    # (x's acceleration by 2.1e-6 of A_x), over the check's 1e-6. The landing is now cut
    # at the simple zero of the difference of the u-dot slopes (cj.touch._tangent_landing)
    spec = ("helix", 1.9, 0.0, 2.635359252361413, -2.277258)
    lspec = (14.09940109211244, (113.71327722159381, 6965.635182967187, 100.0),
             (189046.53743219157, 185133.1782602998, 8959.009178292545))
    plan, reason = plan_or_reason(spec, lspec, "cj")
    assert plan is not None, reason
    check_verify(plan)
    check_continuous(plan)
