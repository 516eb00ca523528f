"""Fingerprints of G-code program plans, to show a speed change leaves them the same.

For the LinuxCNC sample programs leto, trident and curva-farfalla (in
``../shared/gcode/linuxcnc`` next to the repository, or ``--root``), planned through
``feedplan.plan_program`` with the methods auto, cj and lp (V = 100 mm/s,
A = 1000 mm/s^2, J = 2e4 mm/s^3, one process): the total and every segment's control,
u-range and end time as hex floats, or the InfeasibleError's text. ``--write FILE``
records them; ``--compare FILE`` plans again and lists every difference (exit status 1
if there is one). Each plan's CPU time is printed as it goes.

    .venv/bin/python benchmarks/program_fingerprints.py --write out/programs-before.json
    ... change the code ...
    .venv/bin/python benchmarks/program_fingerprints.py --compare out/programs-before.json
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path as FsPath
from typing import Any

import feedplan as fp
from feedplan.errors import InfeasibleError

PROGRAMS = ("leto-xy_G5.ngc", "trident-xy-yz-zx_G5.ngc", "curva-farfalla_G6.ngc")
METHODS = ("auto", "cj", "lp")
LIMITS = fp.Limits(vmax=100.0, amax=1000.0, jmax=2e4)


def fingerprint(prog: Any, method: str) -> Any:
    """The plan's total and segments as hex floats, or the refusal's text."""
    try:
        plan = fp.plan_program(prog, LIMITS, method=method, workers=1, progress=False)
    except InfeasibleError as exc:
        return str(exc)
    return [float(plan.total_time).hex()] + [
        [s.control, float(s.u_start).hex(), float(s.u_end).hex(), float(s.t_end).hex()]
        for s in plan.segments]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--root", type=FsPath,
                    default=FsPath(__file__).resolve().parents[2] / "shared" / "gcode" / "linuxcnc")
    group = ap.add_mutually_exclusive_group(required=True)
    group.add_argument("--write", type=FsPath)
    group.add_argument("--compare", type=FsPath)
    args = ap.parse_args()
    out: dict[str, Any] = {}
    for name in PROGRAMS:
        prog = fp.read_gcode(args.root / name)
        for method in METHODS:
            t = time.process_time()
            out[f"{name} {method}"] = got = fingerprint(prog, method)
            head = got[0] if isinstance(got, list) else got[:70]
            print(f"{name} {method}: {time.process_time() - t:.1f} s CPU, {head}", flush=True)
    if args.write:
        args.write.parent.mkdir(parents=True, exist_ok=True)
        args.write.write_text(json.dumps(out, indent=0))
        return 0
    before = json.loads(args.compare.read_text())
    diff = [k for k in sorted(set(before) | set(out)) if before.get(k) != out.get(k)]
    for k in diff:
        print(f"differs: {k}")
    print("identical" if not diff else f"{len(diff)} plan(s) differ")
    return 1 if diff else 0


if __name__ == "__main__":
    sys.exit(main())
