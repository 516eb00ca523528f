"""FP_CJ on random spans that are their own mirror image, with and without the mirror.

Draws ``--count`` seeded problems in turn from four symmetric kinds: a circular arc
whose bisector is an axis (A_x and A_y drawn apart), an ellipse's half, a cubic Bézier
symmetric about x = L/2 (control points (0, 0), (p, q), (L - p, q), (L, 0)), and a
helix of 1/4 to 2 turns from the bottom of its circle (x and y swapped by the
reversal); V, A and J drawn per problem. Plans each with FP_CJ's quick depth under a
budget of ``--budget`` steps twice, with the mirror (:mod:`feedplan.planners.cj.mirror`)
and with it switched off, and prints per problem both times, whether the plan was
mirrored, the fallbacks and the CPU of each; then the counts (mirrored, the same time
to 1e-12, faster, slower, resolved by one only) and the median CPU ratio.

    .venv/bin/python benchmarks/bench_mirror.py [--count 40] [--seed 1] [--budget 3000]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

import feedplan as fp
import feedplan.planners.cj as cj
from feedplan.errors import InfeasibleError

KINDS = ("arc", "ellipse", "bezier", "helix")


def problem(kind: str, rng: np.random.Generator) -> tuple[fp.Path, fp.Limits]:
    """A random span of ``kind`` that is its own mirror image, and its limits."""
    V, A = float(rng.uniform(20, 150)), float(rng.uniform(200, 2000))
    J = float(rng.uniform(5e3, 5e4))
    if kind == "arc":
        sweep, R = float(rng.uniform(0.3, 2 * np.pi)), float(rng.uniform(2, 40))
        a0 = np.pi / 2 * int(rng.integers(0, 4)) - sweep / 2
        return (fp.Arc([0, 0], R, a0, a0 + sweep),
                fp.Limits(vmax=V, amax=(A, float(rng.uniform(200, 2000))), jmax=J))
    if kind == "ellipse":
        a, b = rng.uniform(5, 40, 2)
        return (fp.ExpressionPath([f"{a}*cos(pi*u)", f"{b}*sin(pi*u)"]),
                fp.Limits(vmax=V, amax=A, jmax=J))
    if kind == "bezier":
        p, q = rng.uniform(-10, 10, 2)
        L = float(rng.uniform(5, 30))
        return (fp.Bezier([[0, 0], [p, q], [L - p, q], [L, 0]]),
                fp.Limits(vmax=V, amax=A, jmax=J))
    turns, R = float(rng.choice([0.25, 0.5, 1.0, 1.5, 2.0])), float(rng.uniform(2, 20))
    return (fp.Helix([0, 0, 0], R, float(rng.uniform(0.5, 5)), turns, start_angle=-np.pi / 2),
            fp.Limits(vmax=V, amax=(A, A, A / 5), jmax=(J, J, J / 5)))


def planned(path: fp.Path, limits: fp.Limits, budget: int, mirror: bool):
    """(time or None, mirrored, fallbacks or the step that gave up, CPU s)."""
    keep = cj.span_mirror
    if not mirror:
        cj.span_mirror = lambda model: None
    t0 = time.process_time()
    try:
        segs, diag = cj.plan_span(path, limits, 0.0, 1.0, search="quick", budget=budget)
        out = (float(segs[-1].t_end), bool(diag.get("mirrored")), diag.get("fallbacks"))
    except InfeasibleError as exc:
        out = (None, False, exc.step)
    finally:
        cj.span_mirror = keep
    return (*out, time.process_time() - t0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--count", type=int, default=40)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--budget", type=int, default=3000)
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    print("| # | kind | mirrored T [s] | mirrored | fallbacks | CPU [s] | plain T [s] | "
          "fallbacks | CPU [s] | T / plain - 1 |")
    print("|---:|---|---:|---|---:|---:|---:|---:|---:|---:|")
    counts = {"mirrored": 0, "same": 0, "faster": 0, "slower": 0, "mirror only": 0,
              "plain only": 0, "neither": 0}
    ratios = []
    for i in range(args.count):
        kind = KINDS[i % len(KINDS)]
        path, limits = problem(kind, rng)
        m = planned(path, limits, args.budget, True)
        p = planned(path, limits, args.budget, False)
        counts["mirrored"] += m[1]
        rel = None
        if m[0] is not None and p[0] is not None:
            rel = m[0] / p[0] - 1
            counts["same" if abs(rel) <= 1e-12 else "faster" if rel < 0 else "slower"] += 1
            ratios.append(m[3] / p[3])
        else:
            counts["mirror only" if m[0] is not None else "plain only" if p[0] is not None
                   else "neither"] += 1
        fmt = lambda t: "-" if t is None else f"{t:.9f}"  # noqa: E731
        print(f"| {i} | {kind} | {fmt(m[0])} | {m[1]} | {m[2]} | {m[3]:.2f} | {fmt(p[0])} | "
              f"{p[2]} | {p[3]:.2f} | {'-' if rel is None else f'{rel:.1e}'} |", flush=True)
    print()
    print(", ".join(f"{k} {v}" for k, v in counts.items()))
    if ratios:
        print(f"CPU mirrored / plain where both planned: median {statistics.median(ratios):.2f} "
              f"({min(ratios):.2f}-{max(ratios):.2f})")


if __name__ == "__main__":
    main()
