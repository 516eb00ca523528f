"""Benchmark report: FP_CA and FP_CJ against independent optima and peers; writes REPORT.md.

Per case of the suite (eleven curves in 2 and 3 axes: the paper's Example 1 and Example 2,
a half circle, an ellipse arc, a helix with a weak z axis, a cubic Bezier S-curve, a
rose petal, two lissajous curves, cubic B-splines of several spans in 2 and 3 axes; V, A
and J for each, each of them active in some of the plans):

* FP_CA total time, and its independent optimum: toppra (TOPP-RA, Interpolation
  discretization, which approaches the optimum from above) on a fine grid of 5000
  intervals (``bench_ca.toppra_time``);
* FP_CJ total time (or the reason of its ``InfeasibleError``), and its independent
  figures: the shooting time of its own control structure
  (``feedplan.reference.reference_time``, exact switching conditions) and, where CasADi
  is installed, the structure-agnostic collocation optimum
  (``feedplan.reference.collocation_optimum``, N = 100/200/400, Richardson);
* planning times (median of repeats) of FP_CA, FP_CJ, toppra (N = 1000, CA peer) and
  copp-py TOPP3-LP (101 and 1001 stations, CJ peer, ``bench_cj_peers.copp_topp3_lp``),
  all run on the same problem in this process, with their total times and ratios.

It ends with the planning time against path length: a zig-zag polyline of 10, 100 and
1000 stop-to-stop spans, for FP_CA and FP_CJ (``--quick``: FP_CJ at 10 spans only).

Run:  .venv/bin/python benchmarks/run_all.py [--quick] [--repeats N] [--out FILE]
(``make bench`` runs it without options and writes benchmarks/REPORT.md.)
"""

from __future__ import annotations

import argparse
import datetime
import logging
import platform
import statistics
import subprocess
import sys
import time
import warnings
from pathlib import Path as FsPath

import numpy as np

HERE = FsPath(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import feedplan  # noqa: E402
import feedplan.reference  # noqa: E402
from feedplan import (  # noqa: E402
    Arc,
    Bezier,
    BSpline,
    Composite,
    ExpressionPath,
    Helix,
    InfeasibleError,
    Limits,
    Line,
    Polynomial,  # noqa: E402
)

logging.getLogger("toppra").setLevel(logging.ERROR)
warnings.filterwarnings("ignore", category=RuntimeWarning)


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


def timed(fn, repeats: int):
    """(result of the first call, median wall time [s] over ``repeats`` calls)."""
    ts, out = [], None
    for i in range(repeats):
        t0 = time.perf_counter()
        r = fn()
        ts.append(time.perf_counter() - t0)
        if i == 0:
            out = r
    return out, statistics.median(ts)


def ca_only(lim: Limits) -> Limits:
    return Limits(vmax=lim.vmax, amax=lim.amax)


def fmt(x, spec=".6f", dash="—"):
    return dash if x is None else format(x, spec)


def run_case(name, path, lim, repeats: int, cj_repeats: int, quick: bool, peers: dict) -> dict:
    row: dict = {"name": name}
    print(f"== {name}", flush=True)
    # FP_CA and its fine-grid toppra limit
    ca, row["ca_ms"] = timed(lambda: feedplan.plan(path, ca_only(lim), method="ca"), repeats)
    row["ca_ms"] *= 1e3
    row["T_ca"] = ca.total_time
    if peers.get("toppra"):
        import bench_ca

        row["T_ca_opt"], _ = bench_ca.toppra_time(path, ca_only(lim), 2000 if quick else 5000)
        tp = [bench_ca.toppra_time(path, ca_only(lim), 1000) for _ in range(repeats)]
        row["T_toppra"] = tp[0][0]
        row["toppra_ms"] = 1e3 * statistics.median(t for _, t in tp)
    # FP_CJ
    try:
        cj, row["cj_ms"] = timed(lambda: feedplan.plan(path, lim, method="cj"), cj_repeats)
        row["cj_ms"] *= 1e3
        row["T_cj"] = cj.total_time
    except InfeasibleError as exc:
        cj = None
        row["cj_error"] = str(exc)
    if cj is not None:
        try:
            row["T_cj_shoot"] = feedplan.reference.reference_time(cj)
        except Exception as exc:  # noqa: BLE001 - reported in the table
            row["shoot_error"] = f"{type(exc).__name__}: {exc}"
    if peers.get("casadi") and not quick:
        from feedplan.reference import collocation_optimum

        try:
            opt = collocation_optimum(path, lim)
            row["T_cj_opt"], row["T_cj_opt_err"] = opt.total_time, opt.error_estimate
        except Exception as exc:  # noqa: BLE001
            row["opt_error"] = f"{type(exc).__name__}: {exc}"
    if peers.get("copp"):
        import bench_cj_peers

        copp = peers["copp"]
        try:
            res, ms = timed(lambda: bench_cj_peers.copp_topp3_lp(copp, path, lim, 101), repeats)
            row["T_copp"], row["copp_ms"] = res[0], 1e3 * ms
            # the fine grid: seconds per run (its 101-grid start included), fewer repeats
            res, ms = timed(lambda: bench_cj_peers.copp_topp3_lp(copp, path, lim, 1001),
                            min(repeats, 3))
            row["T_copp_fine"], row["copp_fine_ms"] = res[0], 1e3 * ms
        except Exception as exc:  # noqa: BLE001
            row["copp_error"] = f"{type(exc).__name__}: {exc}"
    print("   ", {k: v for k, v in row.items() if k != "name"}, flush=True)
    return row


def zigzag(n: int) -> Composite:
    """Polyline of n 10 mm-wide zig-zag lines: every corner is a stop, n spans."""
    pts = [(10.0 * i, 5.0 * (i % 2)) for i in range(n + 1)]
    return Composite([Line(pts[i], pts[i + 1]) for i in range(n)])


def scaling(repeats: int, cj_spans: tuple[int, ...]) -> list[dict]:
    lim = Limits(vmax=100.0, amax=1000.0, jmax=2e4)
    rows = []
    for n in (10, 100, 1000):
        path = zigzag(n)
        pl, t = timed(lambda path=path: feedplan.plan(path, ca_only(lim), method="ca"),
                      repeats if n < 1000 else 1)
        row = {"spans": n, "length": path.length, "T_ca": pl.total_time, "ca_s": t}
        if n in cj_spans:
            pl, t = timed(lambda path=path: feedplan.plan(path, lim, method="cj"), 1)
            row.update(T_cj=pl.total_time, cj_s=t)
        print("   ", row, flush=True)
        rows.append(row)
    return rows


def ratio(a, b):
    return None if a is None or b is None else a / b


def _tree_state() -> tuple[str, bool]:
    """(short commit, whether src/ or benchmarks/ have uncommitted edits), at the start."""
    try:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                                text=True, cwd=HERE).stdout.strip()
        status = subprocess.run(["git", "status", "--porcelain", "--", "../src", "."],
                                capture_output=True, text=True, cwd=HERE).stdout
        # the report this script writes does not count
        dirty = any(not line.endswith("REPORT.md") for line in status.splitlines())
    except OSError:
        commit, dirty = "?", False
    return commit or "?", dirty


def report(rows, scal, args, peers, cj_spans, wall, tree) -> str:
    commit, dirty = tree
    import numpy

    vers = [f"python {platform.python_version()}", f"numpy {numpy.__version__}"]
    from importlib import metadata

    for dist in ("toppra", "casadi", "copp-py"):
        try:
            vers.append(f"{dist} {metadata.version(dist)}")
        except metadata.PackageNotFoundError:
            vers.append(f"{dist} not installed")
    out = [
        "# feedplan benchmark report",
        "",
        f"Written by `benchmarks/run_all.py{' --quick' if args.quick else ''}` "
        f"(`make bench`) on {datetime.datetime.now(datetime.UTC):%Y-%m-%d %H:%M} UTC at "
        f"commit {commit}{' (plus uncommitted edits)' if dirty else ''}; {', '.join(vers)}; "
        f"{platform.machine()}, shared 2-core machine (planning times are wall-clock "
        f"medians and vary with the load). Total run {wall:.0f} s.",
        "",
        f"Repeats: {args.repeats} (FP_CA, toppra, copp-py), {args.cj_repeats} (FP_CJ).",
        "",
        "## FP_CA (acceleration-confined) against toppra",
        "",
        "Independent optimum: toppra on a grid of "
        f"{2000 if args.quick else 5000} intervals (Interpolation discretization: "
        "conservative, converges to the optimum from above as the grid is refined). "
        "Peer: toppra on 1000 intervals.",
        "",
        "| case | T FP_CA [s] | T toppra fine [s] | FP_CA / fine | FP_CA plan [ms] "
        "| T toppra N=1000 [s] | toppra / FP_CA | toppra plan [ms] | plan-time ratio "
        "FP_CA / toppra |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        out.append(
            f"| {r['name']} | {r['T_ca']:.6f} | {fmt(r.get('T_ca_opt'))} | "
            f"{fmt(ratio(r['T_ca'], r.get('T_ca_opt')), '.6f')} | {r['ca_ms']:.1f} | "
            f"{fmt(r.get('T_toppra'))} | {fmt(ratio(r.get('T_toppra'), r['T_ca']), '.6f')} | "
            f"{fmt(r.get('toppra_ms'), '.1f')} | "
            f"{fmt(ratio(r['ca_ms'], r.get('toppra_ms')), '.3f')} |")
    out += [
        "",
        "## FP_CJ (jerk-confined) against the shooting reference, the collocation optimum "
        "and copp-py",
        "",
        "Shooting: the exact time of FP_CJ's own control structure "
        "(`feedplan.reference.reference_time`; equal to FP_CJ's time when FP_CJ solves "
        "its switching conditions exactly). Collocation: the structure-agnostic optimum "
        "T* (`collocation_optimum`, CasADi + IPOPT, N = 100/200/400, Richardson; ± its "
        "error estimate)"
        + (" — skipped in --quick." if args.quick else ".")
        + " Peer: copp-py TOPP3-LP on 101 and 1001 stations (its jerk bound holds at the "
        "stations only, linearized; it converges from above as the grid is refined); the "
        "plan-time ratio is against its 101-station run.",
        "",
        "| case | T FP_CA [s] | T FP_CJ [s] | FP_CJ / FP_CA | FP_CJ plan [ms] | T shooting "
        "[s] | FP_CJ / shooting | T* collocation [s] | FP_CJ / T* | T copp-py 101 [s] "
        "| copp-py 101 / T* | copp-py 101 plan [ms] | T copp-py 1001 [s] "
        "| copp-py 1001 / T* | copp-py 1001 plan [ms] | plan-time ratio FP_CJ / copp-py 101 |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    notes = []
    for r in rows:
        tcj = r.get("T_cj")
        if tcj is None:
            notes.append(f"* {r['name']}: FP_CJ raised InfeasibleError: {r['cj_error']}")
            cj_cell = "InfeasibleError (see notes)"
        else:
            cj_cell = f"{tcj:.6f}"
        opt = r.get("T_cj_opt")
        opt_cell = "—" if opt is None else f"{opt:.6f} ± {r['T_cj_opt_err']:.0e}"
        for key in ("shoot_error", "opt_error", "copp_error"):
            if key in r:
                notes.append(f"* {r['name']}: {key.split('_')[0]}: {r[key][:300]}")
        out.append(
            f"| {r['name']} | {r['T_ca']:.6f} | {cj_cell} | {fmt(ratio(tcj, r['T_ca']))} | "
            f"{fmt(r.get('cj_ms'), '.0f')} | {fmt(r.get('T_cj_shoot'))} | "
            f"{fmt(ratio(tcj, r.get('T_cj_shoot')), '.9f')} | {opt_cell} | "
            f"{fmt(ratio(tcj, opt))} | {fmt(r.get('T_copp'))} | "
            f"{fmt(ratio(r.get('T_copp'), opt))} | {fmt(r.get('copp_ms'), '.0f')} | "
            f"{fmt(r.get('T_copp_fine'))} | {fmt(ratio(r.get('T_copp_fine'), opt))} | "
            f"{fmt(r.get('copp_fine_ms'), '.0f')} | "
            f"{fmt(ratio(r.get('cj_ms'), r.get('copp_ms')), '.2f')} |")
    if notes:
        out += ["", "Notes:", "", *notes]
    out += [
        "",
        "## Planning time against path length",
        "",
        "A zig-zag polyline of n lines (10 mm along x, 5 mm across; every corner is a "
        "stop, so n stop-to-stop spans); V = 100, A = 1000, J = 2e4. FP_CA at 10, 100 "
        f"and 1000 spans; FP_CJ at {', '.join(map(str, cj_spans))} spans (one planning "
        "run each).",
        "",
        "| spans | length [mm] | T FP_CA [s] | FP_CA plan [s] | per span [ms] "
        "| T FP_CJ [s] | FP_CJ plan [s] | per span [ms] |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for s in scal:
        out.append(
            f"| {s['spans']} | {s['length']:.1f} | {s['T_ca']:.6f} | {s['ca_s']:.3f} | "
            f"{1e3 * s['ca_s'] / s['spans']:.2f} | {fmt(s.get('T_cj'))} | "
            f"{fmt(s.get('cj_s'), '.2f')} | "
            f"{fmt(None if 'cj_s' not in s else 1e3 * s['cj_s'] / s['spans'], '.0f')} |")
    if len(scal) >= 2:
        r1 = scal[-1]["ca_s"] / scal[0]["ca_s"]
        out += ["", f"FP_CA planning time, 1000 spans / 10 spans: {r1:.1f} "
                    f"(linear would be 100)."]
        if "cj_s" in scal[-1] and "cj_s" in scal[0]:
            r2 = scal[-1]["cj_s"] / scal[0]["cj_s"]
            out += [f"FP_CJ planning time, {scal[-1]['spans']} spans / 10 spans: {r2:.1f}."]
    return "\n".join(out) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true",
                    help="first two cases, no collocation, FP_CJ once, coarser toppra limit")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--cj-repeats", type=int, default=None)
    ap.add_argument("--out", default=str(HERE / "REPORT.md"))
    args = ap.parse_args()
    if args.cj_repeats is None:
        args.cj_repeats = 1 if args.quick else 2
    if args.quick:
        args.repeats = min(args.repeats, 3)
    peers: dict = {}
    try:
        import toppra  # noqa: F401

        peers["toppra"] = True
    except ImportError:
        print("toppra not installed: FP_CA peer columns empty (pip install toppra)")
    try:
        import copp_py

        peers["copp"] = copp_py
    except ImportError:
        print("copp-py not installed: FP_CJ peer columns empty (pip install copp-py)")
    try:
        import casadi  # noqa: F401

        peers["casadi"] = True
    except ImportError:
        print("casadi not installed: no collocation optimum")
    tree = _tree_state()
    t0 = time.perf_counter()
    cases = suite()[:2] if args.quick else suite()
    rows = [run_case(n, p, lim, args.repeats, args.cj_repeats, args.quick, peers)
            for n, p, lim in cases]
    cj_spans = (10,) if args.quick else (10, 100, 1000)
    print("== scaling", flush=True)
    scal = scaling(args.repeats, cj_spans)
    text = report(rows, scal, args, peers, cj_spans, time.perf_counter() - t0, tree)
    FsPath(args.out).write_text(text)
    print(text)
    print(f"written to {args.out}")


if __name__ == "__main__":
    main()
