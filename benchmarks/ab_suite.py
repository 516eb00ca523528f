"""The default plan of the suite's cases in two (or more) source trees, side by side.

CPU times on this shared host drift by up to 2x within an hour, so two trees are
compared by running them alternately in the same minutes: per round, one child process
per tree (``PYTHONPATH`` set to that tree's source folder) plans every case of
``suite.suite()`` ``--plans`` times after a warm-up and prints the median CPU time per
case, the construction kept and the plan's time; the rounds then give, per case and
tree, the median over rounds and the ratio to the first tree.

Run:  .venv/bin/python benchmarks/ab_suite.py OLD/src src [--rounds 2] [--plans 3]
      [--cases 0,3,6]
      (OLD: e.g. a worktree of an older commit: git worktree add /tmp/old <commit>)
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent

CHILD = """
import json, sys, time
sys.path.insert(0, sys.argv[1])
from suite import suite
import feedplan as fp
cases, plans = suite(), int(sys.argv[2])
out = {}
for i in map(int, sys.argv[3].split(",")):
    name, path, limits = cases[i]
    fp.plan(path, limits)
    times = []
    for _ in range(plans):
        t = time.process_time()
        plan = fp.plan(path, limits)
        times.append(time.process_time() - t)
    times.sort()
    out[i] = {"name": name, "cpu": times[len(times) // 2], "T": plan.total_time,
              "construction": plan.diagnostics["spans"][0]["construction"]}
print(json.dumps(out))
"""


def run_tree(src: Path, plans: int, cases: str) -> dict:
    """One child process planning ``cases`` with the feedplan of ``src``."""
    env = {**os.environ, "PYTHONPATH": str(src)}
    res = subprocess.run([sys.executable, "-c", CHILD, str(HERE), str(plans), cases],
                         env=env, capture_output=True, text=True, check=True)
    return {int(k): v for k, v in json.loads(res.stdout.strip().splitlines()[-1]).items()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("src", nargs="+", type=Path)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--plans", type=int, default=3)
    ap.add_argument("--cases", default=None, help="suite indices, e.g. 0,3,6 (default all)")
    args = ap.parse_args()
    sys.path.insert(0, str(HERE))
    from suite import suite
    cases = args.cases or ",".join(str(i) for i in range(len(suite())))
    runs: list[list[dict]] = [[] for _ in args.src]
    for r in range(args.rounds):
        for k, src in enumerate(args.src):
            runs[k].append(run_tree(src.resolve(), args.plans, cases))
            print(f"round {r + 1}: {src} done", file=sys.stderr, flush=True)
    heads = " | ".join(f"{s} CPU [s]" for s in args.src)
    print(f"| case | {heads} | ratio | construction | T [s] |")
    print("|---|" + "---:|" * len(args.src) + "---:|---|---|")
    for i in map(int, cases.split(",")):
        cpu = [statistics.median(rd[i]["cpu"] for rd in tree) for tree in runs]
        last = runs[-1][-1][i]
        ratio = cpu[-1] / cpu[0] if cpu[0] > 0 else float("nan")
        cells = " | ".join(f"{c:.3f}" for c in cpu)
        print(f"| {last['name'][:40]} | {cells} | {ratio:.2f} | "
              f"{' / '.join(tree[-1][i]['construction'] for tree in runs)} | "
              f"{last['T']:.6f} |")


if __name__ == "__main__":
    main()
