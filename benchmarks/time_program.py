"""Planning CPU time of one G-code program with the default method, median of repeats.

Plans the program (read as ``bench_programs.py`` reads it) ``--repeat`` times in
this process with ``workers=1`` and prints the median and each run's CPU time and the
plan's total time and machining time (``feedplan.cycle_time``: on the feed moves),
with the ratio of the median CPU time to it. Run it on two source trees alternately to
compare them on the same machine at the same time (the machines are noisy: alternate,
and report both):

    PYTHONPATH=<tree>/src .venv/bin/python benchmarks/time_program.py PROGRAM [--repeat 3]

Limits V = 100 mm/s, A = 1000 mm/s^2, J = 2e4 mm/s^3 (those of ``bench_programs.py``).
"""

from __future__ import annotations

import argparse
import statistics
from pathlib import Path

from bench_programs import planned, read

import feedplan


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("program")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    prog, _ = read(Path(args.program))
    times = []
    for _ in range(args.repeat):
        plan, cpu = planned(prog)
        times.append(cpu)
    machining = feedplan.cycle_time(plan).machining
    cpu = statistics.median(times)
    print(f"{feedplan.__file__}: median {cpu:.3f} s CPU "
          f"({', '.join(f'{t:.2f}' for t in times)}); total time {plan.total_time:.9f} s; "
          f"machining {machining:.3f} s (plan / machining {cpu / machining:.3f})")


if __name__ == "__main__":
    main()
