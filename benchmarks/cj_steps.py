"""FP_CJ's construction steps per suite case: what the default method's step budget lets through.

Counts the calls of the budget check (events of a run, back-offs and bisection steps)
of FP_CJ on every case of ``run_all.suite()``, with the CPU time, for the quick depth
(``--search quick``) or the full one. ``auto.DEFAULT_CJ_BUDGET`` is chosen from this table.

    python benchmarks/cj_steps.py [--search quick|full]
"""

from __future__ import annotations

import argparse
import time

from run_all import suite

import feedplan.planners.cj as cj
from feedplan.errors import InfeasibleError
from feedplan.planners.auto import DEFAULT_CJ_BUDGET
from feedplan.planners.cj.budget import _STEPS_LEFT

#: a budget no plan spends: the budget check counts down from it
UNSPENT = 10**15


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--search", choices=cj.SEARCHES, default="quick")
    args = ap.parse_args()
    print(f"| case | steps ({args.search}) | CPU [s] | time [s] | within {DEFAULT_CJ_BUDGET} |")
    print("|---|---:|---:|---:|---|")
    for name, path, lim in suite():
        # plan_span without a budget counts its steps against the one in force
        left = [UNSPENT]
        token = _STEPS_LEFT.set(left)
        t0 = time.process_time()
        try:
            segs, _ = cj.plan_span(path, lim, 0.0, 1.0, search=args.search)
            result = f"{segs[-1].t_end - segs[0].t_start:.6f}"
        except InfeasibleError as exc:
            result = f"gave up ({exc.step})"
        finally:
            _STEPS_LEFT.reset(token)
        cpu = time.process_time() - t0
        steps = UNSPENT - left[0]
        print(f"| {name} | {steps} | {cpu:.2f} | {result} | "
              f"{'yes' if steps <= DEFAULT_CJ_BUDGET else 'no'} |", flush=True)


if __name__ == "__main__":
    main()
