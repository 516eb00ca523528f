"""Sampling and verification values of a set of plans, to show a speed change of the
evaluation leaves them the same bit for bit.

The plans: FP_CA, FP_CJ and the default method ("auto") on five cases of
``suite.suite()``; pcb2gcode's ``multivibrator_back.ngc`` read with ``exact_stop=True``
and planned by FP_CA (V = 100 mm/s, A = 1000 mm/s^2, J = 2e4 mm/s^3, the limits of
``bench_verify_program.py``); LinuxCNC's trident planned by the default method (the
programs next to the repository, ``../shared/gcode``, or ``--root``). Per plan it
records u, s, w, z and the axis kinematics of ``kinematics_at`` on the default sample
grid and at every segment boundary and midpoint, the arrays of ``feedplan.sample``,
and every field of ``feedplan.verify`` (floats as hex).

``--write FILE`` records them (an ``.npz``); ``--compare FILE`` evaluates again and lists
every array that differs in any bit (exit status 1 if one does). ``--plans DIR`` keeps
the plans as pickles there and evaluates the pickled plans on later runs, so both
sides evaluate the same plan objects without planning twice (the planners are not
what is compared; ``plan_fingerprints.py`` compares those).

    python benchmarks/sampling_identity.py --plans out/identity --write out/identity/before.npz
    ... change the code ...
    python benchmarks/sampling_identity.py --plans out/identity --compare out/identity/before.npz
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import pickle
import sys
import time
from collections.abc import Iterator
from pathlib import Path as FsPath
from typing import Any

import numpy as np

sys.path.insert(0, str(FsPath(__file__).resolve().parent))

from suite import suite  # noqa: E402

import feedplan as fp  # noqa: E402
from feedplan.errors import InfeasibleError  # noqa: E402
from feedplan.sampling import kinematics_at, sample_times  # noqa: E402

HERE = FsPath(__file__).resolve().parent
#: suite cases (by position in suite()) planned by each method
CASES = (0, 1, 3, 4, 6)
METHODS = ("ca", "cj", "auto")
PCB = "cam/pcb2gcode_multivibrator_back.ngc"
TRIDENT = "linuxcnc/trident-xy-yz-zx_G5.ngc"
PROGRAM_LIMITS = fp.Limits(100.0, 1000.0, 2e4)


def plans(root: FsPath) -> Iterator[tuple[str, Any]]:
    """(name, plan) of every plan compared; an InfeasibleError's text instead of a plan."""
    cases = suite()
    for i in CASES:
        name, path, limits = cases[i]
        for method in METHODS:
            try:
                yield f"{method}: {name}", fp.plan(path, limits, method=method, workers=1)
            except InfeasibleError as exc:
                yield f"{method}: {name}", str(exc)
    prog = fp.read_gcode(root / PCB, exact_stop=True)
    yield "ca: pcb2gcode exact stop", fp.plan(prog, PROGRAM_LIMITS, "ca", progress=False)
    prog = fp.read_gcode(root / TRIDENT)
    yield "auto: trident", fp.plan(prog, PROGRAM_LIMITS, progress=False)


def cached_plans(root: FsPath, folder: FsPath | None) -> Iterator[tuple[str, Any]]:
    """:func:`plans`, read from (or written to) pickles in ``folder``."""
    if folder is None:
        yield from plans(root)
        return
    index = folder / "plans.pkl"
    if index.exists():
        yield from pickle.loads(index.read_bytes())
        return
    made = list(plans(root))
    folder.mkdir(parents=True, exist_ok=True)
    index.write_bytes(pickle.dumps(made))
    yield from made


def _hex(x: Any) -> Any:
    """Floats as hex, recursively (the verification's fields, exactly)."""
    if isinstance(x, float):
        return x.hex()
    if isinstance(x, dict):
        return {str(k): _hex(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_hex(v) for v in x]
    if isinstance(x, np.ndarray):
        return [_hex(float(v)) for v in x.ravel()]
    if dataclasses.is_dataclass(x) and not isinstance(x, type):
        return {f.name: _hex(getattr(x, f.name)) for f in dataclasses.fields(x)}
    return repr(x)


def values(plan: Any) -> dict[str, np.ndarray]:
    """Every value compared, for one plan."""
    names = ("u", "s", "w", "z", "position", "velocity", "acceleration", "jerk", "feed")
    out: dict[str, np.ndarray] = {}
    grid = sample_times(plan.total_time, 1e-3)
    for key, v in zip(names, kinematics_at(plan, grid), strict=True):
        out[f"grid {key}"] = v
    edges = np.array([s.t_start for s in plan.segments] + [plan.total_time])
    mids = 0.5 * (edges[:-1] + edges[1:])
    for key, v in zip(names, kinematics_at(plan, np.sort(np.r_[edges, mids])), strict=True):
        out[f"boundaries {key}"] = v
    smp = fp.sample(plan)
    for key in ("t", "u", "position", "velocity", "acceleration", "jerk", "feed"):
        out[f"sample {key}"] = getattr(smp, key)
    check = fp.verify(plan)
    out["verify"] = np.array(json.dumps(_hex(check), sort_keys=True))
    return out


def all_values(root: FsPath, folder: FsPath | None) -> dict[str, np.ndarray]:
    out: dict[str, np.ndarray] = {}
    for name, plan in cached_plans(root, folder):
        if isinstance(plan, str):
            out[f"{name} | refused"] = np.array(plan)
            print(f"{name}: refused", flush=True)
            continue
        t0 = time.perf_counter()
        for key, v in values(plan).items():
            out[f"{name} | {key}"] = v
        print(f"{name}: {len(plan.segments)} segments, evaluated in "
              f"{time.perf_counter() - t0:.2f} s", flush=True)
    return out


def same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    """Equal shapes and dtypes and every byte equal (NaN payloads and signed zeros too)."""
    return a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    g = ap.add_mutually_exclusive_group(required=True)
    g.add_argument("--write", metavar="FILE")
    g.add_argument("--compare", metavar="FILE")
    ap.add_argument("--plans", metavar="DIR", help="keep and reuse the plans as pickles here")
    ap.add_argument("--root", default=str(HERE.parents[1] / "shared" / "gcode"),
                    help="folder of the cam/ and linuxcnc/ programs")
    args = ap.parse_args()
    print(f"feedplan from {FsPath(fp.__file__).parent}")
    now = all_values(FsPath(args.root), FsPath(args.plans) if args.plans else None)
    if args.write:
        FsPath(args.write).parent.mkdir(parents=True, exist_ok=True)
        with open(args.write, "wb") as fh:
            np.savez(fh, **now)
        print(f"{len(now)} arrays written to {args.write}")
        return
    with np.load(args.compare) as data:
        before = {k: data[k] for k in data.files}
    differ = sorted(k for k in set(before) | set(now)
                    if k not in before or k not in now or not same_bits(before[k], now[k]))
    for k in differ:
        if k in before and k in now and before[k].shape == now[k].shape and before[k].ndim:
            bad = np.flatnonzero((before[k] != now[k]).reshape(before[k].shape[0], -1).any(1))
            print(f"DIFFERS: {k}: {bad.size} of {before[k].shape[0]} rows, first at {bad[:5]}")
        else:
            print(f"DIFFERS: {k}")
    n = sum(v.size for v in now.values())
    print(f"{len(now)} arrays ({n:,} values), {len(differ)} differ")
    sys.exit(1 if differ else 0)


if __name__ == "__main__":
    main()
