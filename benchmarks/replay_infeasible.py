"""Replay the FP_CJ infeasible cases recorded by the large property profile.

Usage: .venv/bin/python benchmarks/replay_infeasible.py out/properties-stats-cj.json [i,j,...]

Each case (path spec, limit spec, reason) is rebuilt with the property suite's own
builders and planned again; a plan is checked with ``feedplan.verify``. Prints one line
per case and the count that now plans.
"""

from __future__ import annotations

import json
import sys
import time
import warnings
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

import feedplan as fp  # noqa: E402
from feedplan.errors import InfeasibleError  # noqa: E402
from test_properties import build_limits, build_path  # noqa: E402

warnings.filterwarnings("ignore", category=RuntimeWarning)


def main() -> None:
    cases = json.loads(Path(sys.argv[1]).read_text())["cj"]["infeasible_cases"]
    sel = range(len(cases)) if len(sys.argv) < 3 else [int(x) for x in sys.argv[2].split(",")]
    ok = 0
    for i in sel:
        spec, lspec, _ = cases[i]
        path = build_path(spec)
        lim = build_limits(lspec, path.dim)
        t0 = time.process_time()
        try:
            plan = fp.plan(path, lim)
            good = fp.verify(plan).ok
            ok += good
            print(f"{i:3d} {spec[0]:7s} plan {plan.total_time:.6f} s, verify {good}, "
                  f"{time.process_time() - t0:.1f} s CPU", flush=True)
        except InfeasibleError as exc:
            print(f"{i:3d} {spec[0]:7s} InfeasibleError after {time.process_time() - t0:.1f} s "
                  f"CPU: {str(exc)[:100]}", flush=True)
    print(f"{ok} of {len(sel)} now plan")


if __name__ == "__main__":
    main()
