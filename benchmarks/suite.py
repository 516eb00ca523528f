"""The benchmark suite: eleven curves in 2 and 3 axes with V, A and J, and timing helpers.

``suite()`` is the problem set of ``run_all.py`` (REPORT.md) and of the single scripts
(``bench_auto.py``, ``bench_lp_core.py``, ``bench_cj_search.py``). ``T_STAR_RECORDED`` is
the collocation optimum of each case as the last full report computed it, for the single
scripts and ``run_all.py --quick``, which do not run the collocation themselves.
"""

from __future__ import annotations

import statistics
import time

import numpy as np

import feedplan
from feedplan import Arc, Bezier, BSpline, ExpressionPath, Helix, Limits, Polynomial

#: the rose r = 20 cos(2 theta), one petal: theta from -pi/4 to pi/4 as u goes 0 .. 1
_ROSE = "(-pi/4+pi/2*u)"


def suite() -> list[tuple[str, feedplan.Path, Limits]]:
    """(name, path, limits with V, A and J) of every case."""
    return [
        ("Example 1 (10u, 10u^2); V=80, A=800, J=1e4",
         Polynomial([[0, 10], [0, 0, 10]]), Limits(vmax=80, amax=800, jmax=1e4)),
        ("Example 2 (10u, 100(3u^3-4u^2+u)); V=100, A=800, J=1e4",
         Polynomial([[0, 10], [0, 100, -400, 300]]), Limits(vmax=100, amax=800, jmax=1e4)),
        ("half circle R=20; V=150, A=(800,500), J=2e4",
         Arc([0, 0], 20.0, 0.0, np.pi), Limits(vmax=150, amax=(800, 500), jmax=2e4)),
        ("helix R=10, 2 turns; V=100, A=(1000,1000,50), J=(2e4,2e4,1e3)",
         Helix([0, 0, 0], 10.0, 5.0, 2.0),
         Limits(vmax=100, amax=(1000, 1000, 50), jmax=(2e4, 2e4, 1e3))),
        ("cubic B-spline, 7 control points; V=60, A=500, J=1e4",
         BSpline([[0, 0], [10, 15], [25, -5], [35, 20], [50, 0], [60, 12], [70, 0]], 3),
         Limits(vmax=60, amax=500, jmax=1e4)),
        ("ellipse arc 30 x 10; V=60, A=500, J=1e4",
         ExpressionPath(["30*cos(pi*u)", "10*sin(pi*u)"]), Limits(vmax=60, amax=500, jmax=1e4)),
        ("cubic Bezier S-curve; V=50, A=500, J=1e4",
         Bezier([[0, 0], [10, 0], [0, 10], [10, 10]]), Limits(vmax=50, amax=500, jmax=1e4)),
        ("rose petal r = 20 cos 2θ; V=80, A=800, J=2e4",
         ExpressionPath([f"20*cos(2*{_ROSE})*cos({_ROSE})", f"20*cos(2*{_ROSE})*sin({_ROSE})"]),
         Limits(vmax=80, amax=800, jmax=2e4)),
        ("lissajous (20 sin 3πu, 15 sin 2πu); V=100, A=1000, J=2e4",
         ExpressionPath(["20*sin(3*pi*u)", "15*sin(2*pi*u)"]),
         Limits(vmax=100, amax=1000, jmax=2e4)),
        ("lissajous (20 sin πu, 15 sin 2πu); V=100, A=1000, J=2e4",
         ExpressionPath(["20*sin(pi*u)", "15*sin(2*pi*u)"]),
         Limits(vmax=100, amax=1000, jmax=2e4)),
        ("3-axis cubic B-spline, 6 control points; V=80, A=(800,800,200), J=(2e4,2e4,5e3)",
         BSpline([[0, 0, 0], [10, 5, 2], [20, -5, 4], [30, 5, 6], [40, 0, 8], [50, 5, 10]], 3),
         Limits(vmax=80, amax=(800, 800, 200), jmax=(2e4, 2e4, 5e3))),
    ]



#: collocation optimum T* [s] and its error estimate per suite case, by name. Seven were
#: solved again on 2026-12-24 on finer grids (``collocation_optimum(path, limits, grids=
#: (200, 400, 800))``, the Bezier S-curve (200, 400, 800, 1600); Richardson): they moved
#: by up to 1.9e-4 s from the N = 100/200/400 values of REPORT.md of 2026-12-15, within
#: those values' error estimates, and their own estimates are 1.4e-5 ... 3.1e-4 s. The
#: rose petal, both lissajous curves and the 3-axis B-spline keep the 2026-12-15 values.
#: (run_all.py recomputes T* on N = 100/200/400.)
T_STAR_RECORDED: dict[str, tuple[float, float]] = {
    "Example 1 (10u, 10u^2); V=80, A=800, J=1e4":
        (0.368087, 0.00012),
    "Example 2 (10u, 100(3u^3-4u^2+u)); V=100, A=800, J=1e4":
        (1.083490, 0.00031),
    "half circle R=20; V=150, A=(800,500), J=2e4":
        (0.826830, 1.4e-05),
    "helix R=10, 2 turns; V=100, A=(1000,1000,50), J=(2e4,2e4,1e3)":
        (1.469808, 8.6e-05),
    "cubic B-spline, 7 control points; V=60, A=500, J=1e4":
        (1.540700, 3.3e-05),
    "ellipse arc 30 x 10; V=60, A=500, J=1e4":
        (1.288923, 8.3e-05),
    "cubic Bezier S-curve; V=50, A=500, J=1e4":
        (0.515342, 7.3e-05),
    "rose petal r = 20 cos 2θ; V=80, A=800, J=2e4":
        (0.756004, 0.0001),
    "lissajous (20 sin 3πu, 15 sin 2πu); V=100, A=1000, J=2e4":
        (1.721407, 0.0008),
    "lissajous (20 sin πu, 15 sin 2πu); V=100, A=1000, J=2e4":
        (0.994345, 0.0002),
    "3-axis cubic B-spline, 6 control points; V=80, A=(800,800,200), J=(2e4,2e4,5e3)":
        (0.793097, 3e-05),
}


def timed(fn, repeats: int):
    """(result of the first call, median wall time [s], median CPU time [s] of this process)
    over ``repeats`` calls."""
    walls, cpus, out = [], [], None
    for i in range(repeats):
        w0, c0 = time.perf_counter(), time.process_time()
        r = fn()
        walls.append(time.perf_counter() - w0)
        cpus.append(time.process_time() - c0)
        if i == 0:
            out = r
    return out, statistics.median(walls), statistics.median(cpus)


def collocation_times(out: str) -> None:
    """Compute T* (``feedplan.reference.collocation_optimum``) of every suite case and write
    ``{name: [T*, error estimate, CPU seconds]}`` to the JSON file ``out`` as it goes
    (``run_all.py --t-star FILE`` reads it)."""
    import json
    import pathlib

    from feedplan.reference import collocation_optimum

    found: dict[str, list[float]] = {}
    for name, path, lim in suite():
        c0 = time.process_time()
        opt = collocation_optimum(path, lim)
        found[name] = [opt.total_time, opt.error_estimate, time.process_time() - c0]
        print(name, found[name], flush=True)
        pathlib.Path(out).write_text(json.dumps(found, indent=1))


if __name__ == "__main__":
    import argparse

    ap = argparse.ArgumentParser(description="the collocation optimum T* of every suite case")
    ap.add_argument("--t-star", required=True, help="JSON file to write")
    collocation_times(ap.parse_args().t_star)
