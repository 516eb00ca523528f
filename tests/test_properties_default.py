"""Randomized properties of the default method (``"auto"``) over generated paths and limits.

Issue 21, "What must hold": nothing feasible is refused. On ``problems(with_jerk=True)``
(the strategies of ``test_properties``: B-splines, Bezier curves, arcs, helices; V, A_k
and J_k over three orders of magnitude each) the default ``feedplan.plan(path, limits)``
must return a plan (an ``InfeasibleError`` is a failure of the property, recorded with
its reason), and every plan must

* pass the independent ``feedplan.verify`` at 1 + 1e-6 (its default ``VERIFY_RTOL``),
* have u monotone and u-dot, u-ddot continuous at every switch,
* take at least length / V,
* take at least as long as FP_CA on the same path with V and A only (where FP_CA plans:
  the acceleration-confined optimum, the optimum of a relaxation),
* name the construction of every span in its diagnostics ("cj", "lp" or "lookahead").

The default run draws a small seeded sample (seconds per plan: FP_CJ under its CPU
budget, then the optimizer). ``FEEDPLAN_LARGE=1`` draws 2,000 problems
(``FEEDPLAN_LARGE_N`` to change it; ``FEEDPLAN_SHARE=k/m`` plans every m-th from the
k-th, for m processes side by side), records every failed property and refusal and goes
on, fails at the end if there was any, and writes the counts (plans, InfeasibleError by
reason, constructions, worst peak ratio, planning CPU time, per path kind) to
``out/properties-default-stats{FEEDPLAN_STATS_TAG}.json``, every 20 problems as it goes.

The plans are made here, not with ``test_properties.plan_or_reason``: that helper
counts into ``test_properties``' own statistics and, in the large profile, rewrites
``out/properties-stats.json``.
"""

from __future__ import annotations

import json
import os
import time
from collections import Counter
from pathlib import Path as FsPath

import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, given, settings

import feedplan
from feedplan import InfeasibleError
from feedplan.tolerances import VERIFY_RTOL
from test_properties import (
    _reason,
    build_limits,
    build_path,
    check_continuous,
    check_lower_bound,
    check_monotone,
    check_verify,
    problems,
)

LARGE = os.environ.get("FEEDPLAN_LARGE") == "1"

#: problems drawn, default run / large profile
N_MAIN = int(os.environ.get("FEEDPLAN_LARGE_N", "2000")) if LARGE else 6
#: FEEDPLAN_SHARE="k/m": plan only the k-th of every m problems drawn (0 <= k < m), so
#: that m processes side by side (each with its own FEEDPLAN_STATS_TAG) plan the same
#: derandomized sequence once between them
SHARE = tuple(int(x) for x in os.environ.get("FEEDPLAN_SHARE", "0/1").split("/"))
_DRAWN = [0]

SETTINGS = settings(max_examples=N_MAIN, deadline=None, derandomize=True, database=None,
                    # no shrinking: a plan takes seconds; a failing example is recorded
                    # (large profile) or printed as drawn
                    phases=(Phase.explicit, Phase.reuse, Phase.generate),
                    suppress_health_check=[HealthCheck.too_slow,
                                           HealthCheck.data_too_large])


# ----------------------------------------------------------------------------- bookkeeping
def _kind_stats() -> dict:
    return {"problems": 0, "plans": 0, "infeasible": 0, "spans_cj": 0, "spans_lp": 0,
            "cpu": []}


STATS: dict = {"problems": 0, "plans": 0, "infeasible": 0, "reasons": Counter(),
               "infeasible_cases": [], "constructions": Counter(), "cj_errors": Counter(),
               "worst_peak_ratio": 0.0, "worst_case": None, "max_lp_lambda": 0.0,
               "ca_refused": 0, "cpu": [], "kinds": {}, "property_failures": [],
               "cj_stall_cases": []}


def _summary() -> dict:
    def cpu(xs):
        return ({"median": float(np.median(xs)), "max": float(np.max(xs)),
                 "mean": float(np.mean(xs))} if xs else None)

    out = {k: v for k, v in STATS.items() if k not in ("cpu", "kinds")}
    out["reasons"] = dict(STATS["reasons"])
    out["constructions"] = dict(STATS["constructions"])
    out["cj_errors"] = dict(STATS["cj_errors"].most_common(20))
    out["plan_rate"] = STATS["plans"] / STATS["problems"] if STATS["problems"] else None
    out["cpu_plan_s"] = cpu(STATS["cpu"])
    out["kinds"] = {k: {**{n: x for n, x in v.items() if n != "cpu"}, "cpu_plan_s": cpu(v["cpu"])}
                    for k, v in STATS["kinds"].items()}
    out["commit_note"] = "see git log of the tree the run was made in"
    return out


def _dump_stats() -> dict:
    out = _summary()
    if LARGE:
        d = FsPath(__file__).resolve().parents[1] / "out"
        d.mkdir(exist_ok=True)
        tag = os.environ.get("FEEDPLAN_STATS_TAG", "")
        (d / f"properties-default-stats{tag}.json").write_text(json.dumps(out, indent=2))
    return out


@pytest.fixture(scope="module", autouse=True)
def _write_stats():
    yield
    out = _dump_stats()
    print("\ndefault-plan property counts:", json.dumps(
        {k: out[k] for k in ("problems", "plans", "infeasible", "reasons", "constructions",
                             "worst_peak_ratio", "cpu_plan_s")}))
    assert not out["property_failures"], (f"{len(out['property_failures'])} property "
                                          f"failures: {out['property_failures'][:3]}")


class _collect:
    """In the large profile, record a failed property and go on (failed at the end of
    the module); in the default run, fail at once."""

    def __init__(self, case):
        self.case = case

    def __enter__(self):
        return self

    def __exit__(self, typ, exc, tb):
        if LARGE and typ is AssertionError:
            STATS["property_failures"].append({"case": repr(self.case),
                                               "error": str(exc)[:600]})
            return True
        return False


def _worst_ratio(plan) -> float:
    ratios = plan.peak_ratios()
    flat = [ratios["feed"]] if "feed" in ratios else []
    for q in ("acceleration", "jerk"):
        flat.extend(ratios.get(q, {}).values())
    return max(flat)


def default_plan(spec, lspec):
    """(plan, None, cpu seconds) or (None, reason, cpu seconds) of the default method,
    counted in STATS."""
    path = build_path(spec)
    lim = build_limits(lspec, path.dim)
    kind = STATS["kinds"].setdefault(spec[0], _kind_stats())
    STATS["problems"] += 1
    kind["problems"] += 1
    c0 = time.process_time()
    try:
        plan, reason = feedplan.plan(path, lim), None
    except InfeasibleError as exc:
        plan, reason = None, str(exc)
    cpu = time.process_time() - c0
    STATS["cpu"].append(cpu)
    kind["cpu"].append(cpu)
    if plan is None:
        STATS["infeasible"] += 1
        kind["infeasible"] += 1
        STATS["reasons"][_reason(InfeasibleError(reason))] += 1
        if len(STATS["infeasible_cases"]) < 500:  # to reproduce them
            STATS["infeasible_cases"].append([spec, lspec, reason[:600]])
    else:
        STATS["plans"] += 1
        kind["plans"] += 1
        worst = _worst_ratio(plan)
        if worst > STATS["worst_peak_ratio"]:
            STATS["worst_peak_ratio"], STATS["worst_case"] = worst, repr((spec, lspec))
        for d in plan.diagnostics.get("spans", []):
            c = d.get("construction")
            STATS["constructions"][str(c)] += 1
            if c in ("cj", "lp"):
                kind[f"spans_{c}"] += 1
            if d.get("cj_error"):
                STATS["cj_errors"][_reason(InfeasibleError(d["cj_error"]))] += 1
                if ("even the maximal jerk stalls" in d["cj_error"]
                        and len(STATS["cj_stall_cases"]) < 50):
                    STATS["cj_stall_cases"].append([spec, lspec])  # regression candidates
            if d.get("lp_lambda") is not None:
                STATS["max_lp_lambda"] = max(STATS["max_lp_lambda"], float(d["lp_lambda"]))
    if LARGE and STATS["problems"] % 20 == 0:
        _dump_stats()  # the profile may be stopped early: keep the counts so far
    return plan, reason, cpu


def check_default_plan(plan, spec, lspec) -> None:
    """Every property of a default plan (see the module docstring)."""
    assert plan.method == "auto"
    check_verify(plan)
    check_monotone(plan)
    check_continuous(plan)
    check_lower_bound(plan, spec, lspec[0])
    spans = plan.diagnostics.get("spans")
    assert spans, "no per-span diagnostics"
    for d in spans:
        assert d.get("construction") in ("cj", "lp", "lookahead"), d.get("construction")
    path = build_path(spec)
    try:
        ca = feedplan.plan(path, build_limits((lspec[0], lspec[1], None), path.dim),
                           method="ca")
    except InfeasibleError:
        STATS["ca_refused"] += 1
        return
    # FP_CA is the optimum of a relaxation (no jerk bound) of the default's problem
    assert plan.total_time >= ca.total_time * (1 - 1e-9), (plan.total_time, ca.total_time)


def test_verify_default_tolerance_is_the_issues():
    # the property checks at 1 + 1e-6, verify's default
    assert VERIFY_RTOL == 1e-6


# ----------------------------------------------------------------------------- random
@SETTINGS
@given(problems(with_jerk=True))
def test_default_plans_and_verifies(prob):
    _DRAWN[0] += 1
    if (_DRAWN[0] - 1) % SHARE[1] != SHARE[0]:
        return  # another process's share
    spec, lspec = prob
    plan, reason, _ = default_plan(spec, lspec)
    with _collect(prob):
        # nothing feasible is refused: every generated problem has a plan (a lower feed
        # along the whole path is always admissible, so a refusal is the planner's)
        assert plan is not None, f"InfeasibleError: {reason}"
        check_default_plan(plan, spec, lspec)


# ----------------------------------------------------------------------------- fixed cases
#: drawn from problems(with_jerk=True) (derandomized); at fd6d4b7 FP_CJ (method="cj",
#: budget=5.0) refuses each with "... even the maximal jerk stalls at u = ..." (a dead
#: end of its back-off); the default must still plan them
CJ_STALL_CASES: list = []


@pytest.mark.parametrize("spec, lspec", CJ_STALL_CASES,
                         ids=[f"{c[0][0]}{i}" for i, c in enumerate(CJ_STALL_CASES)])
def test_default_plans_cj_stall_cases(spec, lspec):
    path = build_path(spec)
    plan = feedplan.plan(path, build_limits(lspec, path.dim))
    check_default_plan(plan, spec, lspec)
