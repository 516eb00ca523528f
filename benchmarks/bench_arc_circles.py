"""Circles of 12 R-word arcs (4 decimals) under G64 P0.01 and with a stop at every joint.

The SketchUcam-like case of issue 23: ``--circles`` circles of radius 3, 3.5, ... mm about
(30, 30), each of 12 G3 R-word arcs with end points rounded to 4 decimals (consecutive
arcs have slightly different centres: the joints are not C2), a plunge before and a
rapid retract after each, at the feed ``--feed`` [mm/min]. Read as written (G64 P0.01:
no stop inside a circle) and with ``exact_stop=True`` (a stop at every joint), planned by
the default method (V = 100 mm/s, A = 1000 mm/s^2, J = 2e4 mm/s^3, one process, after
an untimed warm-up of both readings on one circle); prints
per reading the arcs, the stops (and how many lie inside a circle), the plan's total and
machining time and the planning CPU time, and the ratios of the two readings.

    .venv/bin/python benchmarks/bench_arc_circles.py [--feed 600] [--circles 17]
"""

from __future__ import annotations

import argparse
import math
import time

import feedplan as fp


def program(feed: float, circles: int) -> str:
    """The G-code text: ``circles`` circles of 12 R-word arcs each."""
    lines = ["G21 G90 G64 P0.01"]
    cx, cy = 30.0, 30.0
    for c in range(circles):
        r = 3.0 + 0.5 * c
        lines += [f"G0 X{cx + r:.4f} Y{cy:.4f} Z1", f"G1 Z-1 F{feed:g}"]
        for k in range(1, 13):
            a = 2 * math.pi * k / 12
            lines.append(f"G3 X{cx + r * math.cos(a):.4f} Y{cy + r * math.sin(a):.4f} "
                         f"R{r:.4f}")
        lines.append("G0 Z1")
    return "\n".join(lines + ["M2"]) + "\n"


def inside(prog: fp.GcodeProgram, plan: fp.Plan) -> int:
    """How many of the plan's stops lie strictly inside a circle: between the start of
    its first arc and the end of its last (a circle's arcs are consecutive pieces)."""
    ranges = [r for r, k in zip(prog.piece_ranges, prog.kinds, strict=True) if k == "arc"]
    circles = [(ranges[i][0], ranges[i + 11][1]) for i in range(0, len(ranges), 12)]
    return sum(1 for u in plan.stops for a, b in circles if a < u < b)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--feed", type=float, default=600.0, help="F [mm/min]")
    ap.add_argument("--circles", type=int, default=17)
    args = ap.parse_args()
    text = program(args.feed, args.circles)
    limits = fp.Limits(vmax=100, amax=1000, jmax=2e4)
    for exact in (False, True):  # warm-up, not timed: the planners' first imports
        fp.plan(fp.read_gcode(program(args.feed, 1), exact_stop=exact), limits, workers=1,
                progress=False)
    rows = {}
    for exact in (False, True):
        prog = fp.read_gcode(text, exact_stop=exact)
        t0 = time.process_time()
        plan = fp.plan(prog, limits, workers=1, progress=False)
        cpu = time.process_time() - t0
        machining = fp.cycle_time(plan).machining
        name = "stop at every joint" if exact else "G64 P0.01"
        rows[exact] = (machining, cpu)
        print(f"{name}: {prog.kinds.count('arc')} arcs, {len(plan.stops)} stops "
              f"({inside(prog, plan)} inside a circle), total {plan.total_time:.3f} s, "
              f"machining {machining:.3f} s, planning CPU {cpu:.2f} s", flush=True)
    (m64, c64), (mx, cx) = rows[False], rows[True]
    print(f"stops / G64: machining {mx / m64:.2f}x, planning CPU {cx / c64:.2f}x")


if __name__ == "__main__":
    main()
