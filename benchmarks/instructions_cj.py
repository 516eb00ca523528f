"""Instructions per plan, counted by valgrind's callgrind: FP_CJ on Example 1, or the
default method on suite cases or on a G-code program.

Planning times on a shared machine vary by 20-50 % from run to run with the load (up
to 2x within minutes); the number of instructions a plan executes does not depend on
the load and varies by about 1.5 % between runs of the same code (324-332 M on Example
1 at e173051: hash seeds and memory layout). Each source tree given is counted in a
child process that plans the workload once (a warm-up) and then N times, minus the
same process with no timed plans; the first tree is the reference of the ratios.

Workloads: Example 1 with J = 1e4 alone, FP_CJ's default search (the default);
``--cases 0,1,7`` the default method on those cases of ``suite.suite()`` (by index);
``--program FILE`` ``feedplan.plan_program`` on a G-code file with the program
benchmarks' machine (``bench_programs.LIMITS``), one worker.

Run:  .venv/bin/python benchmarks/instructions_cj.py [SRC ...] [--plans 3]
      [--cases 0,1,2,7,9 | --program ../shared/gcode/cam/cncjs_helical-thread-milling.gcode]
      (SRC: a source folder holding the feedplan package, default this tree's src;
      e.g. a worktree of an older commit: git worktree add /tmp/old <commit>, then
      benchmarks/instructions_cj.py /tmp/old/src src). About 2 minutes per tree on
      Example 1; the suite cases 0,1,2,7,9 about 15 minutes per tree at --plans 1.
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
plans, workload = int(sys.argv[1]), sys.argv[2]
if workload == "example1":
    path = fp.Polynomial([[0.0, 10.0], [0.0, 0.0, 10.0]])
    limits = fp.Limits(jmax=1e4)

    def go():
        fp.plan(path, limits)
elif workload.startswith("cases:"):
    sys.path.insert(0, sys.argv[3])
    from suite import suite
    picked = [int(i) for i in workload[6:].split(",")]
    cases = [c for i, c in enumerate(suite()) if i in picked]

    def go():
        for _, path, limits in cases:
            fp.plan(path, limits)
else:
    sys.path.insert(0, sys.argv[3])
    from pathlib import Path
    from bench_programs import LIMITS, read
    prog = read(Path(workload[8:]))[0]

    def go():
        fp.plan_program(prog, LIMITS, workers=1, progress=False)
go()
for _ in range(plans):
    go()
"""


def _instructions(src: Path, plans: int, workload: str) -> int:
    env = dict(os.environ, PYTHONPATH=str(src))
    out = subprocess.run(
        ["valgrind", "--tool=callgrind", "--callgrind-out-file=/dev/null",
         sys.executable, "-c", CHILD, str(plans), workload, str(Path(__file__).parent)],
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
    group = ap.add_mutually_exclusive_group()
    group.add_argument("--cases", default=None,
                       help="comma-separated indices of suite.suite(): the default method")
    group.add_argument("--program", type=Path, default=None,
                       help="a G-code file: plan_program with the default method")
    args = ap.parse_args()
    workload = ("example1" if args.cases is None and args.program is None else
                f"cases:{args.cases}" if args.cases is not None else
                f"program:{args.program.resolve()}")
    if shutil.which("valgrind") is None:
        sys.exit("valgrind is not installed: nothing to count")
    ref = None
    print(f"{'source':50s} {'M instructions per plan':>24s} {'ratio':>7s}")
    for src in args.src:
        per_plan = ((_instructions(src, args.plans, workload)
                     - _instructions(src, 0, workload)) / args.plans)
        ref = ref or per_plan
        print(f"{str(src):50s} {per_plan / 1e6:24.1f} {per_plan / ref:7.3f}", flush=True)


if __name__ == "__main__":
    main()
