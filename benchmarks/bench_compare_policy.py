"""Is the optimizer ever faster where FP_CJ's greedy construction resolved without a fallback?

Usage: .venv/bin/python benchmarks/bench_compare_policy.py [N] [--programs]

The default method does not run the optimizer on a span where FP_CJ's quick depth
resolved it without falling back on a back-off point (``planners/auto.py``). This
script measures what that policy gives up: it draws N problems (default 120) from the
property suite's ``problems(with_jerk=True)`` (derandomized, so the same sequence every
run), plans each with ``compare=True`` (the optimizer beside FP_CJ on every curved
span) and prints, per group of spans (FP_CJ without a fallback; with one; FP_CJ
failed), how many there were and the ratio time_lp / time_cj: below 1 the optimizer
was faster. ``--programs`` adds the curved spans of the LinuxCNC programs butterfly,
leto (``../shared/gcode/linuxcnc``) and the helical thread milling
(``../shared/gcode/cam``), under the program benchmarks' machine.
"""

from __future__ import annotations

import sys
import time
import warnings
from collections import defaultdict
from pathlib import Path

from hypothesis import HealthCheck, Phase, given, settings

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from bench_programs import LIMITS, read  # noqa: E402

import feedplan as fp  # noqa: E402
from feedplan.errors import InfeasibleError  # noqa: E402
from test_properties import build_limits, build_path, problems  # noqa: E402

warnings.filterwarnings("ignore", category=RuntimeWarning)

GCODE = ROOT.parent / "shared" / "gcode"
PROGRAMS = (GCODE / "linuxcnc" / "butterfly-xy_G5.ngc", GCODE / "linuxcnc" / "leto-xy_G5.ngc",
            GCODE / "cam" / "cncjs_helical-thread-milling.gcode")


def _group(d: dict) -> str | None:
    if d.get("time_cj") is None:
        return "FP_CJ failed" if d.get("time_lp") is not None else None
    if d.get("time_lp") is None:
        return None  # a straight span: the optimizer is not run even with compare=True
    return "no fallback" if d.get("fallbacks") == 0 else f"fallback ({d.get('depth')})"


def _record(plan, ratios: dict, label: str) -> None:
    for d in plan.diagnostics.get("spans", []):
        g = _group(d)
        if g is not None and g != "FP_CJ failed":
            ratios[g].append((d["time_lp"] / d["time_cj"], label))
        elif g is not None:
            ratios[g].append((float("nan"), label))


def random_curves(n: int, ratios: dict) -> None:
    count = [0]

    @settings(max_examples=n, deadline=None, derandomize=True, database=None,
              phases=(Phase.explicit, Phase.reuse, Phase.generate),
              suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
    @given(problems(with_jerk=True))
    def one(prob):
        spec, lspec = prob
        count[0] += 1
        path = build_path(spec)
        try:
            plan = fp.plan(path, build_limits(lspec, path.dim), compare=True)
        except InfeasibleError as exc:
            print(f"{count[0]:4d} {spec[0]}: InfeasibleError {str(exc)[:80]}", flush=True)
            return
        _record(plan, ratios, f"{count[0]}:{spec[0]}")

    one()
    print(f"{count[0]} random problems planned with compare=True")


def programs(ratios: dict) -> None:
    for file in PROGRAMS:
        t0 = time.process_time()
        plan = fp.plan_program(read(file)[0], LIMITS, workers=1, progress=False,
                               compare=True)
        _record(plan, ratios, file.name)
        print(f"{file.name}: {time.process_time() - t0:.1f} s CPU", flush=True)


def main() -> None:
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    n = int(args[0]) if args else 120
    ratios: dict[str, list] = defaultdict(list)
    t0 = time.perf_counter()
    random_curves(n, ratios)
    if "--programs" in sys.argv:
        programs(ratios)
    print(f"\n{'group':22s} {'spans':>6s} {'lp faster':>9s} {'min lp/cj':>10s} "
          f"{'max lp/cj':>10s}  fastest optimizer at")
    for g, rs in sorted(ratios.items()):
        vals = [r for r, _ in rs if r == r]
        if not vals:
            print(f"{g:22s} {len(rs):6d}")
            continue
        worst = min(rs, key=lambda x: x[0] if x[0] == x[0] else 9.0)
        print(f"{g:22s} {len(rs):6d} {sum(v < 1 for v in vals):9d} {min(vals):10.5f} "
              f"{max(vals):10.5f}  {worst[1]}")
    print(f"\nwall {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
