"""Real G-code programs end to end: read, plan, verify; a Markdown table.

For every program in ``../shared/gcode/cam`` and ``../shared/gcode/linuxcnc`` (next to
the repository; ``--root`` or $FEEDPLAN_SHARED_GCODE to point elsewhere; ``--dirs`` to
take one of them): the generator (from the program's own comments), blocks, pieces of
the composite, stops, read time, the CPU time of planning with ``method="ca"``
(``--method``) through ``feedplan.plan_program`` (this process and its workers), the
spans and how many of them reused the plan of a congruent one (the same pieces moved,
as repeated passes are), the program's cycle time by parts (``feedplan.cycle_time``:
machining on the feed moves, rapid on the G0 moves, G4 dwell), the ratio plan CPU
time / machining time (``--repeats N``: the median of N plans, their range in
brackets), whether ``feedplan.verify`` passes, and the median CPU time of a reference
workload run just before each plan (the paper's Example 1, default method): the host's
speed at the time, against which plan CPU times of different runs compare. Failures are listed
under the table with their whole message. Each program is read as its G61 / G64 P Q
words say; a program with cutter compensation is refused by default and then read
uncompensated (``cutter_compensation="ignore"``), which the table marks. Limits:
V = 100 mm/s, A = 1000 mm/s^2, J = 2e4 mm/s^3.

    .venv/bin/python benchmarks/bench_programs.py [--root DIR] [--dirs linuxcnc]
        [--workers 1] [--only NAME] [--method auto] [--time-limit S] [--repeats 3]
        [--readme]

(``--readme`` prints, after the table, the README's shorter one of the same runs.)
"""

from __future__ import annotations

import argparse
import os
import re
import time
from pathlib import Path

import numpy as np

import feedplan
from feedplan.errors import InfeasibleError, InvalidInputError, TimeLimitError
from feedplan.gcode import tokenize
from feedplan.methods import METHODS

#: generator signatures in a program's first comments (case-insensitive)
GENERATORS = [("cambam", "CamBam"), ("pcb2gcode", "pcb2gcode"), ("pycam", "PyCAM"),
              ("vcarve|vectric|aspire", "Vectric"), ("fusion|autodesk", "Fusion 360"),
              ("estlcam", "Estlcam"), ("sketchucam", "SketchUcam"), ("f-engrave", "F-Engrave"),
              ("inkscape|gcodetools", "Inkscape Gcodetools")]


def generator(path: Path, text: str) -> str:
    head = "\n".join(text.splitlines()[:60]).lower()
    for pattern, name in GENERATORS:
        if re.search(pattern, head):
            return name
    if path.parent.name == "linuxcnc":
        return "LinuxCNC sample"
    return "unknown"


#: the machine of every program benchmark (the other program scripts import it)
LIMITS = feedplan.Limits(100.0, 1000.0, 2e4)


def read(path: Path, **kw: object) -> tuple[feedplan.GcodeProgram, str]:
    """The program as a user reads it; cutter compensation, which is refused by
    default, is then ignored (the programmed path planned), and the name says so."""
    try:
        return feedplan.read_gcode(path, **kw), ""
    except InvalidInputError as exc:
        if "cutter radius compensation" not in str(exc):
            raise
        return (feedplan.read_gcode(path, cutter_compensation="ignore", **kw),
                " (G41/G42 ignored)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    here = Path(__file__).resolve().parents[1].parent / "shared" / "gcode"
    ap.add_argument("--root", default=os.environ.get("FEEDPLAN_SHARED_GCODE", str(here)))
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--dirs", default="cam,linuxcnc",
                    help="comma-separated folders of the root to read (default cam,linuxcnc)")
    ap.add_argument("--method", default="ca", choices=tuple(METHODS),
                    help="planner (default ca: the default method may change)")
    ap.add_argument("--time-limit", type=float, default=None, metavar="S",
                    help="wall-clock limit of each program's planning [s] (default none)")
    ap.add_argument("--only", default=None,
                    help="comma-separated substrings of the program names to run")
    ap.add_argument("--repeats", type=int, default=1,
                    help="plans per program; the table gives the median CPU time and "
                         "its range (default 1)")
    ap.add_argument("--readme", action="store_true",
                    help="also print the README's shorter table of the same runs")
    args = ap.parse_args()
    root = Path(args.root)
    files = sorted(p for sub in args.dirs.split(",") for p in (root / sub).glob("*")
                   if p.suffix.lower() in (".ngc", ".nc", ".gcode", ".tap"))
    if args.only:
        files = [p for p in files if any(k in p.name for k in args.only.split(","))]
    files.sort(key=lambda p: p.stat().st_size)  # small programs first
    if not files:
        raise SystemExit(f"no programs under {root}/{{{args.dirs}}}")
    limits = LIMITS
    print(f"V = 100 mm/s, A = 1000 mm/s^2, J = 2e4 mm/s^3; method {args.method}; "
          f"workers {args.workers}\n")
    print("| program | generator | blocks | pieces | stops | read [s] | spans (reused) "
          "| plan CPU [s] | machining [s] | rapid [s] | dwell [s] | cycle [s] "
          "| plan / machining | verify | reference [s] |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    failed: list[Path] = []
    messages: list[str] = []
    short: list[list[str]] = []  # the README's rows (--readme)
    for path in files:
        text = path.read_text(errors="replace")
        name = path.name
        t0 = time.perf_counter()
        try:
            prog, note = read(path)
        except InvalidInputError as exc:
            print(f"| {name} | {generator(path, text)} | | | | read failed | | |{' |' * 7}")
            messages.append(f"{name}: read: {exc}")
            continue
        name += note
        t_read = time.perf_counter() - t0
        head = [name, generator(path, text), f"{len(tokenize(text)):,}",
                f"{prog.n_pieces:,}", f"{len(prog.stops):,}"]
        row = "| " + " | ".join(head) + f" | {t_read:.2f} |"
        if run(name, row, prog, limits, args, messages, head, short):
            failed.append(path)
    # a program the planner cannot plan as programmed: once more with exact_stop=True
    # (every joint that is not C^2 a stop, no blends), which the table marks
    for path in failed:
        prog, _ = read(path, exact_stop=True)
        name = f"{path.name} (exact_stop=True)"
        head = [name, "", "", f"{prog.n_pieces:,}", f"{len(prog.stops):,}"]
        row = "| " + " | ".join(head) + " | |"
        run(name, row, prog, limits, args, messages, head, short)
    if messages:
        print("\nFailures (whole messages):\n")
        print("\n".join(f"- {m}" for m in messages))
    if args.readme:
        print("\n| program | generator | blocks | pieces | stops | plan CPU [s] "
              "| machining [s] | plan / machining | verify |")
        print("|---|---|---|---|---|---|---|---|---|")
        print("\n".join("| " + " | ".join(cells) + " |" for cells in short))


def cpu_time() -> float:
    """CPU time [s] of this process and of its finished children (pool workers)."""
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def planned(prog: feedplan.GcodeProgram, workers: int = 1,
            limits: feedplan.Limits = LIMITS) -> tuple[feedplan.Plan, float]:
    """The default plan of ``prog`` through ``feedplan.plan_program`` and its CPU time
    [s] (:func:`cpu_time`: this process and its pool workers)."""
    c0 = cpu_time()
    plan = feedplan.plan_program(prog, limits, workers=workers, progress=False)
    return plan, cpu_time() - c0


#: the reference workload of the last column: the paper's Example 1 planned by the
#: default method (FP_CJ's exact plan and the optimizer's beside it)
REFERENCE = (feedplan.Polynomial([[0, 10], [0, 0, 10]]), feedplan.Limits(80, 800, 1e4))


def reference_time() -> float:
    """CPU time [s] of the reference workload: the host's speed at the moment (the
    same plan's CPU time has varied threefold within minutes on these machines)."""
    c0 = cpu_time()
    feedplan.plan(*REFERENCE, workers=1, progress=False)
    return cpu_time() - c0


def run(name: str, row: str, prog: feedplan.GcodeProgram, limits: feedplan.Limits,
        args: argparse.Namespace, messages: list[str], head: list[str],
        short: list[list[str]]) -> bool:
    """Plan, verify and print one table row; True when planning failed. Appends the
    README's row to ``short``: ``head`` (the first five cells), then plan CPU,
    machining, their ratio and verify."""
    times, refs = [], []
    for _ in range(max(1, args.repeats)):
        refs.append(reference_time())
        c0 = cpu_time()
        try:
            plan = feedplan.plan_program(prog, limits, args.method, workers=args.workers,
                                         progress=False, time_limit=args.time_limit)
        except (InfeasibleError, InvalidInputError, TimeLimitError) as exc:
            print(f"{row} | failed after {cpu_time() - c0:.1f} s CPU (below) |{' |' * 7}",
                  flush=True)
            messages.append(f"{name}: {type(exc).__name__}: {exc}")
            return True
        times.append(cpu_time() - c0)
    t_plan = float(np.median(times))
    spread = f" ({min(times):.1f}-{max(times):.1f})" if len(times) > 1 else ""
    check = feedplan.verify(plan)
    c = feedplan.cycle_time(plan)
    spans = plan.diagnostics["spans"]
    reused = sum("congruent_to" in d for d in spans)
    print(f"{row} {len(spans):,} ({reused:,}) | {t_plan:.1f}{spread} | {c.machining:.3f} | "
          f"{c.rapid:.3f} | {c.dwell:g} | {c.total:.3f} | {t_plan / c.machining:.3f} | "
          f"{'ok' if check.ok else 'FAILED'} | {float(np.median(refs)):.2f} |", flush=True)
    if not check.ok:
        messages.append(f"{name}: verify: " + "; ".join(check.failures))
    short.append(head + [f"{t_plan:.2f}", f"{c.machining:.1f}", f"{t_plan / c.machining:.3f}",
                         "ok" if check.ok else "FAILED"])
    return False


if __name__ == "__main__":
    main()
