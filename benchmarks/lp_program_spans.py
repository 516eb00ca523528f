"""The grid optimizer on the spans a program gives it: LPs, station time and CPU per span.

Plans a G-code program with the default method (``workers=1``, read as
``bench_programs.py`` reads it, its limits), records every span handed to the optimizer
(``planners.lp.plan_span``: the G64 chains and the curved single-piece spans), then
solves each of them again with the optimizer's core alone
(``planners._lp_core.optimize_span`` at its defaults) and prints per span the pieces,
stations, LPs, station time and CPU time, and the totals. ``--lines A:B`` plans only
the program's lines A to B (1-based, inclusive) after its first ``--head`` lines (the
preamble: units, G64, feed), so that a long program's first chains can be timed
quickly. ``--write F`` / ``--compare F`` keep the station times and LPs in a JSON file
and compare another source tree's against them (run each tree with
``PYTHONPATH=<tree>/src``).

    .venv/bin/python benchmarks/lp_program_spans.py PROGRAM [--lines 31:330] [--head 30]
        [--write F | --compare F]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

from bench_programs import planned, read

from feedplan.errors import InfeasibleError
from feedplan.planners import _lp_core, auto


def recorded_spans(program: Path) -> list[tuple]:
    """(path, limits, u_a, u_b) of every optimizer call of the program's default plan."""
    spans: list[tuple] = []
    plan_span = auto.lp.plan_span

    def recording(path, limits, u_a, u_b, **options):
        spans.append((path, limits, u_a, u_b))
        return plan_span(path, limits, u_a, u_b, **options)

    auto.lp.plan_span = recording
    try:
        prog, _ = read(program)
        planned(prog)
    finally:
        auto.lp.plan_span = plan_span
    return spans


def key(path, u_a: float, u_b: float) -> str:
    """A span's end points (to match the spans of two runs: a failed span is split)."""
    ends = [path.evaluate(u_a), path.evaluate(u_b)]
    return " ".join(f"{x:.9f}" for end in ends for x in end)


def excerpt(program: Path, lines: str, head: int) -> Path:
    """The program's first ``head`` lines and lines A..B, ended by a retract and M2, in
    a temporary file."""
    a, b = (int(x) for x in lines.split(":"))
    text = program.read_text(errors="replace").splitlines()
    body = text[:head] + text[a - 1:b] + ["G00 Z1.0", "M2"]
    out = Path(tempfile.mkdtemp()) / f"{program.stem}-{a}-{b}{program.suffix}"
    out.write_text("\n".join(body) + "\n")
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("program")
    ap.add_argument("--lines", default=None, metavar="A:B")
    ap.add_argument("--head", type=int, default=30)
    ap.add_argument("--write", default=None, metavar="F")
    ap.add_argument("--compare", default=None, metavar="F")
    args = ap.parse_args()
    program = Path(args.program)
    if args.lines:
        program = excerpt(program, args.lines, args.head)
    rows = []
    print("| span | pieces | stations | LPs | station time [s] | CPU [s] |")
    print("|---|---|---|---|---|---|")
    for k, (path, limits, u_a, u_b) in enumerate(recorded_spans(program)):
        c0 = time.process_time()
        try:
            prof = _lp_core.optimize_span(path, limits, u_a, u_b)
        except InfeasibleError as exc:
            rows.append(None)
            print(f"| {k} | {len(getattr(path, 'pieces', [None]))} | | | failed: "
                  f"{str(exc)[:60]} | {time.process_time() - c0:.2f} |")
            continue
        cpu = time.process_time() - c0
        rows.append({"key": key(path, u_a, u_b), "time": prof.time, "lps": prof.iterations,
                     "cpu": cpu})
        print(f"| {k} | {len(getattr(path, 'pieces', [None]))} | {prof.u.size} | "
              f"{prof.iterations} | {prof.time:.9f} | {cpu:.2f} |")
    ok = [r for r in rows if r is not None]
    print(f"\n{len(rows)} spans ({len(rows) - len(ok)} failed): {sum(r['lps'] for r in ok)} "
          f"LPs, station time {sum(r['time'] for r in ok):.9f} s, CPU "
          f"{sum(r['cpu'] for r in ok):.2f} s")
    if args.write:
        Path(args.write).write_text(json.dumps(rows))
    if args.compare:
        old = {o["key"]: o for o in json.loads(Path(args.compare).read_text()) if o}
        both = [(r, old[r["key"]]) for r in ok if r["key"] in old]
        rel = [r["time"] / o["time"] - 1 for r, o in both]
        print(f"against {args.compare} on the {len(both)} spans both solved (the same end "
              f"points): LPs "
              f"{sum(o['lps'] for _, o in both)} -> {sum(r['lps'] for r, _ in both)}, "
              f"station time relative change {min(rel):+.2e} ... {max(rel):+.2e}")


if __name__ == "__main__":
    main()
