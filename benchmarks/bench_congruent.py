"""Congruent spans planned once against every span planned itself, in one process.

Plans a G-code program with the default method twice, with the driver's reuse of
congruent spans (``feedplan.planners.driver.REUSE_CONGRUENT``) on and off, and prints
the planning CPU time of each, the spans and how many reused a plan, the total times,
where both runs have the same spans the largest relative difference of a span's time,
and whether ``feedplan.verify`` passes the reused plan. Limits V = 100 mm/s,
A = 1000 mm/s^2, J = 2e4 mm/s^3 (those of ``bench_programs.py``).

    .venv/bin/python benchmarks/bench_congruent.py PROGRAM [--workers 1]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from bench_programs import planned, read

import feedplan
from feedplan.planners import driver


def span_times(plan: feedplan.Plan) -> np.ndarray:
    spans = plan.diagnostics["spans"]
    edges = [spans[0]["u_start"]] + [s["u_end"] for s in spans]
    return np.diff([float(plan.t_at(u)) for u in edges])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("program")
    ap.add_argument("--workers", type=int, default=1)
    args = ap.parse_args()
    prog, _ = read(Path(args.program))
    plans = {}
    for reuse in (True, False):
        driver.REUSE_CONGRUENT = reuse
        plan, cpu = planned(prog, args.workers)
        spans = plan.diagnostics["spans"]
        print(f"reuse {'on ' if reuse else 'off'}: plan CPU {cpu:.1f} s (with its workers), "
              f"{len(spans)} spans, {sum('congruent_to' in s for s in spans)} reused, "
              f"total {plan.total_time:.6f} s")
        plans[reuse] = plan
    a, b = span_times(plans[True]), span_times(plans[False])
    if a.shape == b.shape:
        print(f"largest relative difference of a span's time: {np.max(np.abs(a - b) / b):.3g}")
    else:
        print(f"the runs have different spans ({a.size} and {b.size}: spans that failed "
              f"planned themselves were split at a joint)")
    print(f"verify of the plan with reuse: {'ok' if feedplan.verify(plans[True]).ok else 'FAILED'}")


if __name__ == "__main__":
    main()
