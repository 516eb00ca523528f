"""Benchmark report: the default method, FP_CJ, the optimizer and FP_CA against independent
optima and peers; writes REPORT.md.

Per case of the suite (``suite.suite()``: eleven curves in 2 and 3 axes, the paper's
Example 1 and Example 2, a half circle, an ellipse arc, a helix with a weak z axis, a
cubic Bezier S-curve, a rose petal, two lissajous curves, cubic B-splines in 2 and 3
axes; V, A and J for each), all run on the same problem in this process:

* FP_CA and toppra (TOPP-RA, Interpolation discretization, 1000 intervals; its limit on
  5000 intervals as the independent optimum of the acceleration-confined problem);
* the default method ("auto", ``bench_auto.default_row``): its time, construction per
  span, ``verify``, median CPU and wall time of ``--auto-repeats`` plans;
* FP_CJ unbudgeted (``method="cj"``) and the shooting time of its own structure
  (``feedplan.reference.reference_time``);
* the optimizer (``method="lp"``) at 61, 101, 301 (its default), 1001 and 2001 stations
  (``bench_lp_core.convergence_row``);
* the structure-agnostic collocation optimum T* (``collocation_optimum``, CasADi +
  IPOPT, N = 100/200/400, Richardson), skipped with ``--quick`` (then T* is the last
  report's, ``suite.T_STAR_RECORDED``);
* copp-py TOPP3-LP at 101 and 1001 stations (``bench_cj_peers.copp_run``).

Then the planning time against length: one span lengthened 1x to 16x
(``bench_auto.length_rows``) and a zig-zag polyline of 10, 100 and 1000 stop-to-stop
spans (FP_CA and the default method).

Run:  .venv/bin/python benchmarks/run_all.py [--quick] [--repeats N] [--fine-repeats N]
          [--out FILE]
(``make bench`` runs it without options and writes benchmarks/REPORT.md.)
"""

from __future__ import annotations

import argparse
import datetime
import logging
import os
import pickle
import platform
import statistics
import subprocess
import sys
import time
import warnings
from pathlib import Path as FsPath

HERE = FsPath(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import bench_auto  # noqa: E402
import bench_lp_core  # noqa: E402
from suite import T_STAR_RECORDED, suite, timed  # noqa: E402, F401 (suite: re-exported)

import feedplan  # noqa: E402
import feedplan.reference  # noqa: E402
from feedplan import Composite, InfeasibleError, Limits, Line  # noqa: E402

logging.getLogger("toppra").setLevel(logging.ERROR)
warnings.filterwarnings("ignore", category=RuntimeWarning)

STATIONS = bench_lp_core.CONVERGENCE_STATIONS
PEER_N = bench_lp_core.PEER_STATIONS
#: where a run keeps its measurements (in the ignored output folder)
ROWS_FILE = HERE.parent / "out" / "run_all-rows.pkl"


def ca_only(lim: Limits) -> Limits:
    return Limits(vmax=lim.vmax, amax=lim.amax)


def fmt(x, spec=".6f", dash="—"):
    return dash if x is None else format(x, spec)


def ratio(a, b):
    return None if a is None or b is None else a / b


def gap(t, t_star):
    """(t / T* - 1) in %, or None."""
    return None if t is None or t_star is None else 100.0 * (t / t_star - 1.0)


def load() -> str:
    """The machine's 1-minute load average, as text."""
    return f"{os.getloadavg()[0]:.2f}"


def run_case(name, path, lim, args, peers: dict) -> dict:
    row: dict = {"name": name, "load": load()}
    print(f"== {name} (load {row['load']})", flush=True)
    ca, row["ca_wall"], row["ca_cpu"] = timed(
        lambda: feedplan.plan(path, ca_only(lim), method="ca"), args.repeats)
    row["T_ca"] = ca.total_time
    if peers.get("toppra"):
        import bench_ca

        row["T_ca_opt"], _ = bench_ca.toppra_time(path, ca_only(lim), 2000 if args.quick else 5000)
        tp = [bench_ca.toppra_time(path, ca_only(lim), 1000) for _ in range(args.repeats)]
        row["T_toppra"] = tp[0][0]
        row["toppra_wall"] = statistics.median(t for _, t in tp)
    row["auto"] = bench_auto.default_row(path, lim, args.auto_repeats)
    try:
        cj, row["cj_wall"], row["cj_cpu"] = timed(
            lambda: feedplan.plan(path, lim, method="cj"), args.cj_repeats)
        row["T_cj"] = cj.total_time
    except InfeasibleError as exc:
        cj = None
        row["cj_error"] = str(exc)
    if cj is not None:
        try:
            row["T_cj_shoot"] = feedplan.reference.reference_time(cj)
        except Exception as exc:  # noqa: BLE001 - reported in the notes
            row["shoot_error"] = f"{type(exc).__name__}: {exc}"
    row["lp"] = bench_lp_core.convergence_row(path, lim, args.auto_repeats)
    if args.t_star == "recorded":
        row["T_star"], row["T_star_err"] = T_STAR_RECORDED.get(name, (None, None))
    elif args.t_star:
        pass  # read from the file when the report is written (it may still be computing)
    elif peers.get("casadi") and not args.quick:
        from feedplan.reference import collocation_optimum

        try:
            opt = collocation_optimum(path, lim)
            row["T_star"], row["T_star_err"] = opt.total_time, opt.error_estimate
        except Exception as exc:  # noqa: BLE001
            row["opt_error"] = f"{type(exc).__name__}: {exc}"
    else:
        row["T_star"], row["T_star_err"] = T_STAR_RECORDED.get(name, (None, None))
    if peers.get("copp"):
        import bench_cj_peers

        copp = peers["copp"]
        try:
            row["copp"] = bench_cj_peers.copp_run(copp, path, lim, 101, args.repeats)
            row["copp_fine"] = bench_cj_peers.copp_run(copp, path, lim, PEER_N,
                                                       args.fine_repeats)
        except copp.CoppError as exc:
            row["copp_error"] = f"{type(exc).__name__}: {exc}"
    print("   ", {k: v for k, v in row.items() if k != "name"}, flush=True)
    return row


def zigzag(n: int) -> Composite:
    """Polyline of n 10 mm-wide zig-zag lines: every corner is a stop, n spans."""
    pts = [(10.0 * i, 5.0 * (i % 2)) for i in range(n + 1)]
    return Composite([Line(pts[i], pts[i + 1]) for i in range(n)])


def zigzag_rows(repeats: int, spans: tuple[int, ...]) -> list[dict]:
    lim = Limits(vmax=100.0, amax=1000.0, jmax=2e4)
    rows = []
    for n in spans:
        path = zigzag(n)
        reps = repeats if n < 1000 else 1
        # one process (workers=1): the CPU time of this process is then the whole work
        ca, _, ca_cpu = timed(lambda path=path: feedplan.plan(path, ca_only(lim), method="ca",
                                                               workers=1), reps)
        auto, _, auto_cpu = timed(lambda path=path: feedplan.plan(path, lim, workers=1), reps)
        row = {"spans": n, "length": path.length, "T_ca": ca.total_time, "ca_cpu": ca_cpu,
               "T_auto": auto.total_time, "auto_cpu": auto_cpu, "repeats": reps}
        print("   ", row, flush=True)
        rows.append(row)
    return rows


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


def _versions() -> list[str]:
    import numpy

    vers = [f"python {platform.python_version()}", f"numpy {numpy.__version__}"]
    from importlib import metadata

    for dist in ("highspy", "toppra", "casadi", "copp-py"):
        try:
            vers.append(f"{dist} {metadata.version(dist)}")
        except metadata.PackageNotFoundError:
            vers.append(f"{dist} not installed")
    return vers


def _span_text(values, spec=".6f") -> str:
    return ", ".join(fmt(v, spec) for v in values)


def _range(xs, spec) -> str:
    xs = [x for x in xs if x is not None]
    return "—" if not xs else f"{format(min(xs), spec)} … {format(max(xs), spec)}"


def header(args, info: dict) -> list[str]:
    commit, dirty = info["tree"]
    return [
        "# feedplan benchmark report",
        "",
        f"Written by `benchmarks/run_all.py{info['options']}` "
        f"(`make bench` runs it without options) on {info['date']} UTC at commit {commit}"
        f"{' (plus uncommitted edits)' if dirty else ''}; {', '.join(_versions())}; "
        f"{platform.machine()}, {os.cpu_count()} cores shared with other work. Machine load "
        f"(1-minute load average): {info['load_start']} at the start, {info['load_end']} at "
        f"the end, per case in the first table's log; "
        "wall-clock times vary with the load, CPU times (this process, all its threads) "
        f"much less. Total run {info['wall']:.0f} s.",
        "",
        f"Medians over: {args.repeats} runs (FP_CA, toppra, copp-py 101), {args.auto_repeats} "
        f"(default method, LP), {args.cj_repeats} (FP_CJ unbudgeted), {args.fine_repeats} "
        f"(copp-py {PEER_N}: 13–100 s per run).",
    ]


#: the defaults of the measuring options (``make bench`` runs with these)
DEFAULTS = {"--repeats": 5, "--auto-repeats": 3, "--cj-repeats": 1, "--fine-repeats": 3}


def _options(args) -> str:
    """The measuring options of this run as they were given (not --out, --from-rows)."""
    given = []
    for flag, value in (("--quick", args.quick), ("--repeats", args.repeats),
                        ("--auto-repeats", args.auto_repeats), ("--cj-repeats", args.cj_repeats),
                        ("--fine-repeats", args.fine_repeats), ("--t-star", args.t_star)):
        if value is True:
            given.append(flag)
        elif value not in (False, None) and value != DEFAULTS.get(flag):
            given.append(f"{flag} {value}")
    return "".join(" " + g for g in given)


def ca_section(rows, args) -> list[str]:
    out = [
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
            f"{fmt(ratio(r['T_ca'], r.get('T_ca_opt')))} | {1e3 * r['ca_wall']:.1f} | "
            f"{fmt(r.get('T_toppra'))} | {fmt(ratio(r.get('T_toppra'), r['T_ca']))} | "
            f"{fmt(r.get('toppra_wall') and 1e3 * r['toppra_wall'], '.1f')} | "
            f"{fmt(ratio(r['ca_wall'], r.get('toppra_wall')), '.3f')} |")
    return out


def default_section(rows, args) -> list[str]:
    src = "computed in this run"
    if args.t_star == "recorded":
        src = "the suite's recorded optimum (`suite.T_STAR_RECORDED`), not computed again"
    elif args.t_star:
        src = "computed by `benchmarks/suite.py --t-star` in a second process beside this run"
    if args.quick:
        src = "the last full report's (`suite.T_STAR_RECORDED`)"
    out = [
        "",
        "## (a) The default method on the suite",
        "",
        "The default plan (`feedplan.plan(path, limits)`, method \"auto\": FP_CJ under its "
        "budget of construction steps beside the grid optimizer at 301 stations, the faster "
        "verified plan "
        "kept) beside FP_CJ unbudgeted, the optimizer alone (LP, 301 stations), copp-py "
        "TOPP3-LP (jerk bound at its stations only, linearized; not certified between "
        "them) and the collocation optimum T* (CasADi + IPOPT, N = 100/200/400, "
        f"Richardson, ± its error estimate; {src}). Gaps are (T / T* − 1) in %; a "
        "negative gap is within T*'s error. FP_CA and toppra plan without the jerk bound: "
        "their times are lower bounds, listed for scale. Construction: per span, `cj` "
        "(FP_CJ's exact plan) or `lp` (the optimizer's certified plan).",
        "",
        "| case | T default [s] | construction | default gap [%] | default CPU [s] "
        "| default wall [s] | verify | T FP_CJ [s] | FP_CJ gap [%] | T LP [s] | LP gap [%] "
        f"| T copp-py 101 [s] | copp-py 101 gap [%] | T copp-py {PEER_N} [s] "
        f"| copp-py {PEER_N} gap [%] | T* [s] | T FP_CA [s] | T toppra N=1000 [s] |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    notes = []
    for r in rows:
        a, ts = r["auto"], r.get("T_star")
        lp = r["lp"][301]
        cp, cf = r.get("copp", {}), r.get("copp_fine", {})
        if "cj_error" in r:
            notes.append(f"* {r['name']}: FP_CJ raised InfeasibleError: {r['cj_error'][:300]}")
        for key in ("shoot_error", "opt_error", "copp_error"):
            if key in r:
                notes.append(f"* {r['name']}: {key.split('_')[0]}: {r[key][:300]}")
        star = "—" if ts is None else f"{ts:.6f} ± {r['T_star_err']:.0e}"
        out.append(
            f"| {r['name']} | {a['T']:.6f} | {', '.join(a['constructions'])} | "
            f"{fmt(gap(a['T'], ts), '+.3f')} | {a['cpu']:.3f} | {a['wall']:.3f} | "
            f"{'ok' if a['verify'] else 'FAILED'} | "
            f"{fmt(r.get('T_cj')) if 'cj_error' not in r else 'InfeasibleError'} | "
            f"{fmt(gap(r.get('T_cj'), ts), '+.3f')} | {lp['T']:.6f} | "
            f"{fmt(gap(lp['T'], ts), '+.3f')} | {fmt(cp.get('T'))} | "
            f"{fmt(gap(cp.get('T'), ts), '+.3f')} | {fmt(cf.get('T'))} | "
            f"{fmt(gap(cf.get('T'), ts), '+.3f')} | {star} | {r['T_ca']:.6f} | "
            f"{fmt(r.get('T_toppra'))} |")
    gaps = [gap(r["auto"]["T"], r.get("T_star")) for r in rows]
    cpus = [r["auto"]["cpu"] for r in rows]
    out += [
        "",
        f"Default plan: gap to T* {_range(gaps, '+.3f')} % (median "
        f"{fmt(_median(gaps), '+.3f')} %); CPU per case {_range(cpus, '.3f')} s (median "
        f"{statistics.median(cpus):.3f} s); {sum(r['auto']['verify'] for r in rows)} of "
        f"{len(rows)} pass `verify`; constructions: "
        f"{_counts(c for r in rows for c in r['auto']['constructions'])}.",
        "",
        "Planning times per case (medians; CPU of this process) and the ratios against the "
        "default plan's CPU time:",
        "",
        "| case | default CPU [s] | FP_CJ unbudgeted wall [s] | FP_CJ CPU [s] | LP 301 CPU [s] "
        f"| copp-py 101 CPU [s] | copp-py {PEER_N} CPU [s] | copp-py 101 / default "
        f"| copp-py {PEER_N} / default | FP_CA wall [s] | toppra N=1000 wall [s] "
        "| load at start |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        a, cp, cf = r["auto"], r.get("copp", {}), r.get("copp_fine", {})
        out.append(
            f"| {r['name']} | {a['cpu']:.3f} | {fmt(r.get('cj_wall'), '.2f')} | "
            f"{fmt(r.get('cj_cpu'), '.2f')} | {r['lp'][301]['cpu']:.3f} | "
            f"{fmt(cp.get('cpu'), '.3f')} | {fmt(cf.get('cpu'), '.2f')} | "
            f"{fmt(ratio(cp.get('cpu'), a['cpu']), '.2f')} | "
            f"{fmt(ratio(cf.get('cpu'), a['cpu']), '.1f')} | {r['ca_wall']:.3f} | "
            f"{fmt(r.get('toppra_wall'), '.3f')} | {r['load']} |")
    out += [
        "",
        "FP_CJ against the shooting time of its own control structure "
        "(`feedplan.reference.reference_time`, exact switching conditions; — where the "
        "structure cannot be posed, see the notes):",
        "",
        "| case | T FP_CJ [s] | T shooting [s] | FP_CJ / shooting | per span: FP_CJ under "
        "the default budget [s] | per span: LP in the default [s] | per span: lambda |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        a = r["auto"]
        out.append(
            f"| {r['name']} | {fmt(r.get('T_cj'))} | {fmt(r.get('T_cj_shoot'))} | "
            f"{fmt(ratio(r.get('T_cj'), r.get('T_cj_shoot')), '.9f')} | "
            f"{_span_text(a['time_cj'])} | {_span_text(a['time_lp'])} | "
            f"{_span_text(a['lambda'], '.6f')} |")
    if notes:
        out += ["", "Notes (FP_CJ's, the shooting's and the peers' failures):", "", *notes]
    return out


def _median(xs):
    xs = [x for x in xs if x is not None]
    return statistics.median(xs) if xs else None


def _counts(items) -> str:
    from collections import Counter

    return ", ".join(f"{k} {v}" for k, v in sorted(Counter(items).items()))


def convergence_section(rows) -> list[str]:
    out = [
        "",
        "## (b) The optimizer's convergence against the station count",
        "",
        "The certified plan of `method=\"lp\"` (`stations=n`; 301 is the default) against "
        "T*: gap (T / T* − 1) in %, then the median CPU time of a plan [s]. The optimizer's "
        "rows hold at its stations; the certificate (a uniform time scaling by lambda) "
        "makes them hold everywhere, so a coarse grid pays in lambda.",
        "",
        "| case | T* [s] | " + " | ".join(f"gap {n} [%]" for n in STATIONS) + " | "
        + " | ".join(f"CPU {n} [s]" for n in STATIONS) + " |",
        "|---|---|" + "---|" * (2 * len(STATIONS)),
    ]
    for r in rows:
        ts = r.get("T_star")
        out.append(
            f"| {r['name']} | {fmt(ts)} | "
            + " | ".join(fmt(gap(r["lp"][n]["T"], ts), "+.4f") for n in STATIONS) + " | "
            + " | ".join(f"{r['lp'][n]['cpu']:.3f}" for n in STATIONS) + " |")
    meds = [_median([gap(r["lp"][n]["T"], r.get("T_star")) for r in rows]) for n in STATIONS]
    out += ["", "Median gap over the suite: " + ", ".join(
        f"{n} stations {fmt(m, '+.4f')} %" for n, m in zip(STATIONS, meds, strict=True))
        + "; median CPU: " + ", ".join(
        f"{n} {statistics.median(r['lp'][n]['cpu'] for r in rows):.3f} s" for n in STATIONS)
        + "."]
    return out


def peer_section(rows) -> list[str]:
    out = [
        "",
        f"## (c) The optimizer against copp-py's TOPP3-LP, both at {PEER_N} stations",
        "",
        f"The same problems in this process: `method=\"lp\"` with `stations={PEER_N}` (a "
        f"certified plan) and copp-py TOPP3-LP on {PEER_N} uniform stations "
        "(`bench_cj_peers.copp_topp3_lp`: re-linearized until T settles, starting from its "
        "101-station solution, which is included in its time; its jerk bound holds at the "
        "stations only; peak |j|/J is its jerk at the stations by finite differences). "
        "CPU ratio = copp-py CPU / LP CPU (target: at least 5); ΔT = T LP − T copp-py "
        "(target: ≤ 0).",
        "",
        f"| case | T LP {PEER_N} [s] | T copp-py {PEER_N} [s] | ΔT [s] | LP gap [%] "
        "| copp-py gap [%] | LP CPU [s] | copp-py CPU [s] | CPU ratio copp-py / LP "
        "| wall ratio | copp-py peak \\|j\\|/J |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    ratios, shorter, n = [], 0, 0
    for r in rows:
        lp, cf, ts = r["lp"][PEER_N], r.get("copp_fine"), r.get("T_star")
        if cf is None:
            out.append(f"| {r['name']} | {lp['T']:.6f} | — (see notes) | — | "
                       f"{fmt(gap(lp['T'], ts), '+.4f')} | — | {lp['cpu']:.3f} | — | — | — | — |")
            continue
        vs = bench_lp_core.versus_copp(lp, cf)
        ratios.append(vs["cpu_ratio"])
        n += 1
        shorter += vs["dT"] <= 0
        out.append(
            f"| {r['name']} | {lp['T']:.6f} | {cf['T']:.6f} | {vs['dT']:+.2e} | "
            f"{fmt(gap(lp['T'], ts), '+.4f')} | {fmt(gap(cf['T'], ts), '+.4f')} | "
            f"{lp['cpu']:.3f} | {cf['cpu']:.2f} | {vs['cpu_ratio']:.1f} | "
            f"{vs['wall_ratio']:.1f} | {cf['peak_jerk']:.4f} |")
    if ratios:
        out += ["", f"CPU ratio copp-py / LP: {min(ratios):.1f} … {max(ratios):.1f} (median "
                    f"{statistics.median(ratios):.1f}); at least 5 on "
                    f"{sum(x >= 5 for x in ratios)} of {n} cases. The LP time is equal or "
                    f"shorter on {shorter} of {n} cases."]
    return out


def length_section(length_rows, zig) -> list[str]:
    out = [
        "",
        "## (d) Planning time against length",
        "",
        "One span lengthened: the suite's 7-point cubic B-spline (70 mm along x; V = 60, "
        "A = 500, J = 1e4) repeated 1, 2, 4, 8 and 16 times along x as one cubic B-spline "
        "(one span, rest to rest, no stop inside; `bench_auto.chain`). The default method "
        "(FP_CJ's budget, then the optimizer at 301 stations whatever the length), the "
        "optimizer alone at 301 stations and at "
        f"{bench_auto.STATIONS_PER_COPY} stations per copy (the single copy's spacing). "
        "Median CPU times.",
        "",
        "| copies | length [mm] | T default [s] | construction | default CPU [s] "
        "| CPU per copy [s] | T LP 301 [s] | LP 301 CPU [s] | stations "
        "| T LP [s] | LP CPU [s] | LP CPU per copy [s] |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in length_rows:
        c = r["copies"]
        out.append(
            f"| {c} | {r['length']:.1f} | {r['T_auto']:.6f} | {r['construction']} | "
            f"{r['auto_cpu']:.3f} | {r['auto_cpu'] / c:.3f} | {r['T_lp']:.6f} | "
            f"{r['lp_cpu']:.3f} | {r['lp_fine_stations']} | {r['T_lp_fine']:.6f} | "
            f"{r['lp_fine_cpu']:.3f} | {r['lp_fine_cpu'] / c:.3f} |")
    if len(length_rows) >= 2:
        x = [r["length"] for r in length_rows]
        exps = {k: bench_auto.loglog_exponent(x, [r[k] for r in length_rows])
                for k in ("auto_cpu", "lp_cpu", "lp_fine_cpu")}
        import numpy as np

        slope = np.polyfit(x, [r["lp_fine_cpu"] for r in length_rows], 1)[0]
        out += ["", f"Log-log exponent of CPU time against length (1: linear): default "
                    f"{exps['auto_cpu']:.2f}, LP at 301 stations {exps['lp_cpu']:.2f}, LP at "
                    f"{bench_auto.STATIONS_PER_COPY} stations per copy "
                    f"{exps['lp_fine_cpu']:.2f} (least-squares slope "
                    f"{1e3 * slope:.2f} ms of CPU per mm)."]
    out += [
        "",
        "Stop-to-stop spans: a zig-zag polyline of n lines (10 mm along x, 5 mm across; "
        "every corner is a stop, so n spans); V = 100, A = 1000, J = 2e4. On a line the "
        "default method is FP_CJ's closed-form S-curve (the optimizer is not run). One "
        "process (`workers=1`), so that the CPU time is the whole work.",
        "",
        "| spans | length [mm] | T FP_CA [s] | FP_CA CPU [s] | per span [ms] | T default [s] "
        "| default CPU [s] | per span [ms] | runs |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for s in zig:
        out.append(
            f"| {s['spans']} | {s['length']:.1f} | {s['T_ca']:.6f} | {s['ca_cpu']:.3f} | "
            f"{1e3 * s['ca_cpu'] / s['spans']:.2f} | {s['T_auto']:.6f} | {s['auto_cpu']:.3f} | "
            f"{1e3 * s['auto_cpu'] / s['spans']:.2f} | {s['repeats']} |")
    if len(zig) >= 2:
        x = [s["spans"] for s in zig]
        out += ["", "Log-log exponent against the span count: FP_CA "
                    f"{bench_auto.loglog_exponent(x, [s['ca_cpu'] for s in zig]):.2f}, default "
                    f"{bench_auto.loglog_exponent(x, [s['auto_cpu'] for s in zig]):.2f}."]
    return out


def _read_t_star(rows, file: str) -> None:
    """T* of each row from ``suite.py --t-star``'s JSON file (the recorded value, noted,
    where the file lacks the case)."""
    import json

    found = json.loads(FsPath(file).read_text()) if FsPath(file).exists() else {}
    for r in rows:
        if r["name"] in found:
            r["T_star"], r["T_star_err"] = found[r["name"]][:2]
        else:
            r["T_star"], r["T_star_err"] = T_STAR_RECORDED.get(r["name"], (None, None))
            r["opt_error"] = f"not in {file}: T* is the recorded one (suite.T_STAR_RECORDED)"


#: the line after which REPORT.md holds sections measured by other scripts (each names its
#: command); a run of this script writes everything above it and keeps what follows
KEPT_MARK = ("<!-- Sections below: measured by other scripts of benchmarks/; "
             "run_all.py keeps them. -->")


def kept_sections(report: FsPath) -> str:
    """The part of an existing report from ``KEPT_MARK`` on ("" without one)."""
    old = report.read_text() if report.exists() else ""
    at = old.find(KEPT_MARK)
    return "" if at < 0 else "\n" + old[at:]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true",
                    help="first two cases, no collocation (T* recorded), FP_CJ once, coarser "
                         "toppra limit, copy counts 1, 2, 4, zig-zag to 100 spans")
    ap.add_argument("--repeats", type=int, default=DEFAULTS["--repeats"])
    ap.add_argument("--auto-repeats", type=int, default=DEFAULTS["--auto-repeats"])
    ap.add_argument("--cj-repeats", type=int, default=DEFAULTS["--cj-repeats"])
    ap.add_argument("--fine-repeats", type=int, default=DEFAULTS["--fine-repeats"],
                    help=f"repeats of copp-py at {PEER_N} stations")
    ap.add_argument("--t-star", default=None,
                    help="take T* from this JSON file (written by `suite.py --t-star FILE` "
                         "in another process) instead of computing it here; 'recorded': "
                         "the suite's recorded T* (suite.T_STAR_RECORDED)")
    ap.add_argument("--from-rows", default=None,
                    help=f"write the report from the measurements of an earlier run "
                         f"(it saves them to {ROWS_FILE.relative_to(HERE.parent)})")
    ap.add_argument("--out", default=str(HERE / "REPORT.md"))
    args = ap.parse_args()
    options = _options(args)  # as given (--quick lowers the repeats below)
    if args.quick:
        args.repeats, args.fine_repeats = min(args.repeats, 3), 1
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
        print("casadi not installed: T* from the last report")
    if args.from_rows:
        with open(args.from_rows, "rb") as fh:
            info, rows, lengths, zig = pickle.load(fh)
        info.setdefault("options", options)
    else:
        info = {"tree": _tree_state(), "load_start": load(), "options": options,
                "date": f"{datetime.datetime.now(datetime.UTC):%Y-%m-%d %H:%M}"}
        t0 = time.perf_counter()
        cases = suite()[:2] if args.quick else suite()
        rows = [run_case(n, p, lim, args, peers) for n, p, lim in cases]
        print(f"== length (load {load()})", flush=True)
        lengths = bench_auto.length_rows(args.auto_repeats,
                                         (1, 2, 4) if args.quick else bench_auto.COPIES)
        zig = zigzag_rows(args.repeats, (10, 100) if args.quick else (10, 100, 1000))
        info.update(load_end=load(), wall=time.perf_counter() - t0)
        # the measurements, to write the report again (--from-rows) without measuring
        ROWS_FILE.parent.mkdir(exist_ok=True)
        with open(ROWS_FILE, "wb") as fh:
            pickle.dump((info, rows, lengths, zig), fh)
    if args.t_star and args.t_star != "recorded":
        _read_t_star(rows, args.t_star)
    text = "\n".join(header(args, info) + default_section(rows, args)
                     + convergence_section(rows) + peer_section(rows)
                     + length_section(lengths, zig) + ca_section(rows, args)) + "\n"
    text += kept_sections(FsPath(args.out))
    FsPath(args.out).write_text(text)
    print(text)
    print(f"written to {args.out}")


if __name__ == "__main__":
    main()
