"""What each construction costs on a program: every FP_CJ and optimizer call of its plan.

Plans a G-code program with the default method in this process (``workers=1``, read and
limited as ``bench_programs.py`` does: V = 100 mm/s, A = 1000 mm/s^2, J = 2e4 mm/s^3)
and records every call of FP_CJ (``planners.auto._run_cj``) and of the optimizer
(``planners.lp.plan_span``) with its span's pieces, whether it planned, and its CPU.
Prints the plan's CPU and time (feed moves and rapids), then per construction the calls
that planned and those that failed, with their CPU, on all spans and on chains (more
than one piece). ``--set NAME=VALUE`` overrides a constant of ``planners.lp`` for the
run (e.g. ``TIGHTEN_ROUNDS=1``), to compare a setting on the same program.

    .venv/bin/python benchmarks/construction_calls.py PROGRAM [--set NAME=VALUE ...]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

from bench_programs import planned, read

from feedplan.planners import auto, lp
from feedplan.planners._view import pieces_in


def _override(settings: list[str]) -> None:
    """Set ``planners.lp`` constants from NAME=VALUE strings (the value in the
    constant's own type)."""
    for item in settings:
        name, value = item.split("=", 1)
        old = getattr(lp, name)
        setattr(lp, name, type(old)(float(value)) if isinstance(old, int | float) else value)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("program")
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                    help="a constant of feedplan.planners.lp for this run")
    args = ap.parse_args()
    _override(args.set)
    calls: list[dict[str, Any]] = []
    run_cj, plan_lp = auto._run_cj, auto.lp.plan_span

    def cj(path, limits, cj_limits, u_a, u_b, opts):
        c0 = time.process_time()
        res, why = run_cj(path, limits, cj_limits, u_a, u_b, opts)
        calls.append({"kind": "FP_CJ", "pieces": pieces_in(path, u_a, u_b),
                      "ok": res is not None, "cpu": time.process_time() - c0})
        return res, why

    def optimizer(path, limits, u_a, u_b, **options):
        c0 = time.process_time()
        ok = False
        try:
            res = plan_lp(path, limits, u_a, u_b, **options)
            ok = True
            return res
        finally:
            calls.append({"kind": "optimizer", "pieces": pieces_in(path, u_a, u_b),
                          "ok": ok, "cpu": time.process_time() - c0})

    auto._run_cj, auto.lp.plan_span = cj, optimizer
    try:
        prog, _ = read(Path(args.program))
        plan, cpu = planned(prog)
    finally:
        auto._run_cj, auto.lp.plan_span = run_cj, plan_lp
    print(f"{Path(args.program).name} {' '.join(args.set)}: plan CPU {cpu:.1f} s, plan "
          f"time {plan.duration:.3f} s (feed moves and rapids)")
    for kind in ("FP_CJ", "optimizer"):
        for ok in (True, False):
            sel = [c for c in calls if c["kind"] == kind and c["ok"] == ok]
            chains = [c for c in sel if c["pieces"] > 1]
            print(f"  {kind} {'planned' if ok else 'failed'}: {len(sel)} calls, "
                  f"{sum(c['cpu'] for c in sel):.1f} s CPU; on chains {len(chains)}, "
                  f"{sum(c['cpu'] for c in chains):.1f} s")


if __name__ == "__main__":
    main()
