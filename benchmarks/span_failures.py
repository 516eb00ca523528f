"""Which spans of a program fail to plan, and what the failed attempts cost.

Plans a G-code program with the default method in this process (``workers=1``) and
records every planning task the driver runs (the program's spans, and the halves of
those it splits at a joint after a failure): pieces, CPU time, and for a failed one the
reason. Prints the counts and CPU of the tasks that planned and of those that failed,
and the most common reasons (cut to their first words, with the optimizer's part).
Limits V = 100 mm/s, A = 1000 mm/s^2, J = 2e4 mm/s^3 (those of ``bench_programs.py``).

    .venv/bin/python benchmarks/span_failures.py PROGRAM
"""

from __future__ import annotations

import argparse
import collections
import time
from pathlib import Path

from bench_programs import planned, read

from feedplan.planners import driver


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("program")
    args = ap.parse_args()
    prog, _ = read(Path(args.program))
    run_task = driver._run_task
    tasks: list[dict] = []

    def recorded(task):
        c0 = time.process_time()
        res = run_task(task)
        tasks.append({"pieces": len(getattr(task.path, "pieces", [None])),
                      "cpu": time.process_time() - c0, "ok": res[0] == "ok",
                      "reason": "" if res[0] == "ok" else res[3]})
        return res

    driver._run_task = recorded
    _, cpu = planned(prog)
    print(f"plan CPU {cpu:.1f} s")
    ok = [t for t in tasks if t["ok"]]
    bad = [t for t in tasks if not t["ok"]]
    print(f"{len(tasks)} planning tasks: {len(ok)} planned ({sum(t['cpu'] for t in ok):.1f} s "
          f"CPU), {len(bad)} failed ({sum(t['cpu'] for t in bad):.1f} s CPU)")
    why = collections.Counter()
    for t in bad:
        lp = t["reason"].split("LP: ", 1)[-1]
        why[lp[:100]] += 1
    for reason, n in why.most_common(8):
        print(f"{n:5d}  {reason}")


if __name__ == "__main__":
    main()
