"""Instructions per FP_CJ plan of Example 1, counted by valgrind's callgrind.

Planning times on a shared machine vary by 20-50 % from run to run with the load; the
number of instructions a plan executes does not depend on the load and varies by about
1.5 % between runs of the same code (324-332 M on Example 1 at e173051: hash seeds and
memory layout). Each source tree given is counted in
a child process that plans Example 1 once (a warm-up) and then N times, minus the same
process with no timed plans; the first tree is the reference of the ratios.

Run:  .venv/bin/python benchmarks/instructions_cj.py [SRC ...] [--plans 3]
      (SRC: a source folder holding the feedplan package, default this tree's src;
      e.g. a worktree of an older commit: git worktree add /tmp/old <commit>, then
      benchmarks/instructions_cj.py /tmp/old/src src). About 2 minutes per tree.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

CHILD = """
import sys
import feedplan as fp
path = fp.Polynomial([[0.0, 10.0], [0.0, 0.0, 10.0]])
limits = fp.Limits(jmax=1e4)
fp.plan(path, limits)
for _ in range(int(sys.argv[1])):
    fp.plan(path, limits)
"""


def _instructions(src: Path, plans: int) -> int:
    env = dict(os.environ, PYTHONPATH=str(src))
    out = subprocess.run(
        ["valgrind", "--tool=callgrind", "--callgrind-out-file=/dev/null",
         sys.executable, "-c", CHILD, str(plans)],
        env=env, capture_output=True, text=True, check=True)
    found = re.search(r"Collected : (\d+)", out.stderr)
    if not found:
        raise RuntimeError(f"no callgrind total in:\n{out.stderr[-2000:]}")
    return int(found.group(1))


def main() -> None:
    here = Path(__file__).resolve().parent.parent
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("src", nargs="*", type=Path, default=[here / "src"])
    ap.add_argument("--plans", type=int, default=3)
    args = ap.parse_args()
    if shutil.which("valgrind") is None:
        sys.exit("valgrind is not installed: nothing to count")
    ref = None
    print(f"{'source':50s} {'M instructions per plan':>24s} {'ratio':>7s}")
    for src in args.src:
        per_plan = (_instructions(src, args.plans) - _instructions(src, 0)) / args.plans
        ref = ref or per_plan
        print(f"{str(src):50s} {per_plan / 1e6:24.1f} {per_plan / ref:7.3f}", flush=True)


if __name__ == "__main__":
    main()
