"""Determinism: the same inputs give bit-identical plans (in one process and across two)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

import feedplan
from feedplan import BSpline, Limits, Polynomial

EX1 = Polynomial([[0.0, 10.0], [0.0, 0.0, 10.0]])
SPLINE = BSpline([[0, 0, 0], [10, 15, 2], [25, -5, 4], [35, 20, 1], [50, 0, 3]], 3)

CASES = {
    "ca-spline": (SPLINE, Limits(vmax=60.0, amax=(500.0, 400.0, 300.0)), "ca"),
    "cj-ex1": (EX1, Limits(vmax=80.0, amax=800.0, jmax=1e4), "cj"),
}


def _fingerprint(plan) -> str:
    # to_dict writes floats with repr (round-trip exact), so equal strings mean
    # bit-identical segment times, u, u-dot and u-ddot
    return json.dumps(plan.to_dict(), sort_keys=True)


@pytest.mark.parametrize("case", sorted(CASES))
def test_same_inputs_same_plan_in_process(case):
    path, lim, method = CASES[case]
    a = feedplan.plan(path, lim, method=method)
    # planned again from a rebuilt path and limits (from their JSON): the same plan
    path2 = feedplan.path_from_dict(json.loads(json.dumps(feedplan.path_to_dict(path))))
    lim2 = Limits.from_dict(json.loads(json.dumps(lim.to_dict())))
    c = feedplan.plan(path2, lim2, method=method)
    assert _fingerprint(c) == _fingerprint(a)
    assert a.total_time.hex() == c.total_time.hex()


_CHILD = """
import json, feedplan
from feedplan import BSpline, Limits
p = BSpline([[0, 0, 0], [10, 15, 2], [25, -5, 4], [35, 20, 1], [50, 0, 3]], 3)
pl = feedplan.plan(p, Limits(vmax=60.0, amax=(500.0, 400.0, 300.0)), method="ca")
print(json.dumps(pl.to_dict(), sort_keys=True))
"""


def test_same_plan_in_a_fresh_process():
    # hash randomization and import order differ between processes; the plan must not
    out = subprocess.run([sys.executable, "-c", _CHILD], capture_output=True, text=True,
                         timeout=120, env={"PYTHONHASHSEED": "12345", "PATH": ""})
    assert out.returncode == 0, out.stderr
    path, lim, method = CASES["ca-spline"]
    here = _fingerprint(feedplan.plan(path, lim, method=method))
    assert out.stdout.strip() == here
