"""A long program end to end: read, plan (FP_CA), sample and verify times, medians.

The program: pcb2gcode's ``multivibrator_back.ngc`` from ``../shared/gcode/cam`` (next to
the repository; ``--file`` to point elsewhere), read with ``exact_stop=True`` (5,880
pieces, every corner a stop: FP_CA does not resolve the switching structure of most of
its G64 P0.0004 blend spans); or ``--generated N``, the N-piece line and arc contour
of ``bench_composite_eval.py`` read with ``exact_stop=True``. Limits V = 100 mm/s,
A = 1000 mm/s^2 (FP_CA ignores the jerk bound J = 2e4 mm/s^3).

Prints, as the median of ``--repeat`` runs: read (``feedplan.read_gcode``), plan
(``feedplan.plan``, method ``"ca"``, default workers), sample (``feedplan.sample`` at
its default period) and verify (``feedplan.verify`` at its default grid), and once
the command ``feedplan verify PLAN.json`` (a subprocess: start-up, reading the plan
JSON and verifying). The plan JSON is written under ``--out``; ``--load PLAN.json``
samples and verifies such a plan instead of reading and planning (to time the evaluation
of one plan under two versions of the code, without planning it again in each).

    .venv/bin/python benchmarks/bench_verify_program.py [--generated 5000] [--repeat 3]
    .venv/bin/python benchmarks/bench_verify_program.py --load out/bench_verify_program/plan.json
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

import feedplan

HERE = Path(__file__).resolve().parent
PCB = HERE.parents[1] / "shared" / "gcode" / "cam" / "pcb2gcode_multivibrator_back.ngc"
LIMITS = feedplan.Limits(100.0, 1000.0, 2e4)


def read(args: argparse.Namespace) -> feedplan.GcodeProgram:
    if args.generated:
        sys.path.insert(0, str(HERE))
        from bench_composite_eval import program

        # (its blocks are half its pieces: the other half are blends, not made here)
        return feedplan.read_gcode(program(2 * args.generated), exact_stop=True)
    return feedplan.read_gcode(args.file, exact_stop=True)


def timed(f, repeat: int) -> tuple[float, object]:
    """Median wall time [s] of ``repeat`` calls of ``f``, and the last result."""
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = f()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--file", default=str(PCB), help="G-code program (default pcb2gcode's)")
    ap.add_argument("--generated", type=int, default=0, metavar="N",
                    help="plan a generated N-piece contour instead of --file")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--out", default="out/bench_verify_program", help="folder of the plan JSON")
    ap.add_argument("--load", metavar="PLAN.json",
                    help="sample and verify this plan (from an earlier run's --out) instead "
                         "of reading and planning")
    args = ap.parse_args()
    if args.load:
        t_read = t_plan = float("nan")
        plan = feedplan.load_plan(args.load)
        print(f"{args.load}: {plan.path!r}")
    else:
        t_read, prog = timed(lambda: read(args), args.repeat)
        name = (f"generated {args.generated}-piece contour" if args.generated
                else Path(args.file).name)
        print(f"{name}: {prog!r}")
        t_plan, plan = timed(lambda: feedplan.plan(prog, LIMITS, "ca", progress=False),
                             args.repeat)
    c = feedplan.cycle_time(plan)
    print(f"plan: {len(plan.segments):,} segments, {len(plan.stops) - 1:,} spans, "
          f"{c}")
    t_sample, smp = timed(lambda: feedplan.sample(plan), args.repeat)
    t_verify, check = timed(lambda: feedplan.verify(plan), args.repeat)
    grid = int(round(plan.total_time / 1e-4)) + 1
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    plan.save(out / "plan.json")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        [str(Path(feedplan.__file__).parents[1]), os.environ.get("PYTHONPATH", "")])}
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "feedplan.cli", "verify", str(out / "plan.json"),
                           "--quiet"], capture_output=True, text=True, env=env)
    t_cli = time.perf_counter() - t0
    print(f"\nmedians of {args.repeat} runs [s]:")
    print(f"  read    {t_read:8.2f}")
    print(f"  plan    {t_plan:8.2f}  (FP_CA, workers default)")
    print(f"  sample  {t_sample:8.2f}  ({len(smp):,} samples at 1e-3 s: "
          f"{len(smp) / t_sample:,.0f} samples/s)")
    print(f"  verify  {t_verify:8.2f}  ({grid:,} grid points at 1e-4 s: "
          f"{grid / t_verify:,.0f} points/s; ok = {check.ok})")
    print(f"  feedplan verify plan.json  {t_cli:.2f} (once; exit status {proc.returncode})")
    print(f"  verify / machining time = {t_verify / c.machining:.3f}")


if __name__ == "__main__":
    main()
