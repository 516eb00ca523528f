"""FP_CJ planning time on the paper's examples and a suite of curves.

For each case: the median planning time over repeats (CPU time of this process, so
that other load on the machine inflates it less), the total time, and its relative
difference to the independent shooting reference (``feedplan.reference``). Cases the
greedy construction cannot resolve are reported with the planner's reason.

Run:  .venv/bin/python benchmarks/bench_cj.py [--repeats 7] [--quick]
(one untimed plan of Example 1 first: the first plan of a process pays for imports).
The issue's target: Example 1 under 50 ms (median).
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

import feedplan as fp
from feedplan.errors import InfeasibleError

EX1 = fp.Polynomial([[0.0, 10.0], [0.0, 0.0, 10.0]])
EX2 = fp.Polynomial([[0.0, 10.0], [0.0, 100.0, -400.0, 300.0]])
CASES = [
    ("Example 1 (J = 1e4)", EX1, fp.Limits(jmax=1e4)),
    ("experiment span (V 80, A 800, J 1e4)", EX1, fp.Limits(vmax=80, amax=800, jmax=1e4)),
    ("parabola, A and V active (J 1e6)", EX1, fp.Limits(vmax=80, amax=800, jmax=1e6)),
    ("half circle R 10", fp.Arc([0, 0], 10, 0, np.pi), fp.Limits(jmax=1e4)),
    ("ellipse arc 30 x 10 (thorough depth)",
     fp.ExpressionPath(["30*cos(pi*u)", "10*sin(pi*u)"]), fp.Limits(jmax=1e4)),
    ("cubic B-spline, 5 points (J 1e4)",
     fp.BSpline([[0, 0], [10, 10], [20, -5], [30, 10], [40, 0]], 3), fp.Limits(jmax=1e4)),
    ("helix, weak z", fp.Helix([0, 0, 0], 10, 2, 1.0), fp.Limits(jmax=[1e4, 1e4, 2e3])),
    ("helix, A and V active", fp.Helix([0, 0, 0], 10, 2, 1.0),
     fp.Limits(vmax=60, amax=[800, 800, 300], jmax=[1e5, 1e5, 2e4])),
    ("cubic Bezier S", fp.Bezier([[0, 0], [10, 0], [0, 10], [10, 10]]), fp.Limits(jmax=1e4)),
    ("Example 2 (V 200)", EX2, fp.Limits(vmax=200, jmax=1e4)),
    ("Example 2 (V 100)", EX2, fp.Limits(vmax=100, jmax=1e4)),
]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--quick", action="store_true", help="Example 1 only, 25 repeats")
    args = ap.parse_args()
    cases = CASES[:1] if args.quick else CASES
    repeats = 25 if args.quick else args.repeats
    from feedplan.reference import reference_time

    fp.plan(EX1, CASES[0][2])  # warm-up: the first plan of a process pays for imports

    print(f"{'case':40s} {'T [s]':>12s} {'vs shooting':>12s} {'median plan [ms]':>17s} "
          f"{'worst [ms]':>11s}")
    for name, path, limits in cases:
        times = []
        plan = None
        try:
            for _ in range(repeats):
                t0 = time.process_time()
                plan = fp.plan(path, limits)
                times.append(time.process_time() - t0)
        except InfeasibleError as exc:
            print(f"{name:40s} unresolved: {str(exc)[:90]}")
            continue
        try:
            ref = reference_time(plan)
            rel = f"{abs(plan.total_time - ref) / ref:.1e}"
        except Exception as exc:  # the reference may not handle every structure
            rel = f"n/a ({type(exc).__name__})"
        print(f"{name:40s} {plan.total_time:12.9f} {rel:>12s} "
              f"{1e3 * statistics.median(times):17.1f} {1e3 * max(times):11.1f}")


if __name__ == "__main__":
    main()
