"""The demo job behind ``feedplan demo`` / ``make demo``: the paper's examples end to end.

Cases (units mm, s):

* Example 1: r = (10u, 10u^2), J = 1e4 mm/s^3 per axis, no feed or acceleration
  bound; FP_CJ. The paper's control sequence is +Jx, +Jy, -Jx, -Jy, +Jy.
* Example 2: r = (10u, 100(3u^3 - 4u^2 + u)), J = 1e4 mm/s^3, V = 200 mm/s (the
  printed value: the feed bound is never reached, the optimum stays below 0.7 V, so
  the paper's speed arcs must come from other limits) and V = 100 mm/s
  (two intervals on the feed bound); FP_CJ.
* Five-copy experiment: five copies of the Example 1 curve, each starting where
  the last ended, at rest at every connection; V = 80 mm/s, A = 800 mm/s^2,
  J = 1e4 mm/s^3 per axis; FP_CA against FP_CJ, sampled at 1 ms.

Writes figures and ``report.md`` (tables and image links) into the output folder.
A case whose planner fails is reported as such in the report; the demo goes on.
"""

from __future__ import annotations

import platform
import time
import warnings
from collections.abc import Callable, Iterable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path as FsPath
from typing import Any

import numpy as np

from .errors import FeedplanError, InvalidInputError
from .limits import Limits
from .methods import METHOD_LABELS as METHOD_NAMES
from .paths.base import Path
from .paths.composite import Composite
from .paths.polynomial import Polynomial
from .planners import plan as make_plan
from .plotting import save_figure, spectrum_figure, write_comparison, write_figures
from .sampling import sample
from .verify import verify

#: Sampling period of the experiment [s] (paper section 4.2).
EXPERIMENT_PERIOD = 1e-3

#: Default wall-clock budget of one planner run in the demo [s] (FP_CJ on Example 2,
#: V = 200, takes about 25 s in its thorough depth): the runs and the
#: figures must stay well inside the two minutes ``make demo`` is allowed.
CASE_TIME_LIMIT = 40.0

#: The five-copy experiment plans five spans, so it gets a longer budget [s].
EXPERIMENT_TIME_LIMIT = 60.0


#: Wall-clock budget of all planner runs of one demo [s] (each run gets what is left,
#: at most its own limit), so that ``make demo`` ends in under two minutes.
DEMO_BUDGET = 90.0


class CaseTimeout(BaseException):
    """A demo case ran over its time budget (a BaseException so that no ``except
    Exception`` inside a planner can swallow it)."""


@contextmanager
def time_limit(seconds: float | None) -> Iterator[None]:
    """Raise :class:`CaseTimeout` in the main thread after ``seconds`` of wall time.

    Uses ``SIGALRM``; where that is not available (Windows, a non-main thread) the
    block runs without a limit.
    """
    import signal
    import threading

    if (seconds is None or not hasattr(signal, "setitimer")
            or threading.current_thread() is not threading.main_thread()):
        yield
        return

    def on_alarm(signum: int, frame: Any) -> None:
        raise CaseTimeout(f"timed out after {seconds:g} s")

    previous = signal.signal(signal.SIGALRM, on_alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def example1_path() -> Path:
    """Paper Example 1: r(u) = (10u, 10u^2) [mm]."""
    return Polynomial([[0.0, 10.0], [0.0, 0.0, 10.0]])


def example2_path() -> Path:
    """Paper Example 2: r(u) = (10u, 100(3u^3 - 4u^2 + u)) [mm]."""
    return Polynomial([[0.0, 10.0], [0.0, 100.0, -400.0, 300.0]])


def five_copies_path() -> Path:
    """Five copies of (10u, 10u^2), each starting where the last ended, stops at joints."""
    pieces = [Polynomial([[10.0 * i, 10.0], [10.0 * i, 0.0, 10.0]]) for i in range(5)]
    return Composite(pieces, stop_at_joints=True)


@dataclass
class Case:
    """One planning problem of the demo."""

    key: str
    title: str
    path_factory: Callable[[], Path]
    limits: Limits
    methods: tuple[str, ...]
    note: str = ""
    results: dict[str, Any] = field(default_factory=dict)


def demo_cases() -> list[Case]:
    """The demo's problems, in report order."""
    return [
        Case("example1", "Example 1: r = (10u, 10u²), J = 10⁴ mm/s³", example1_path,
             Limits(jmax=1e4), ("cj",),
             "Paper: switches at u = 0.05, 0.1893, 0.4336, 0.9580; controls "
             "+Jx, +Jy, −Jx, −Jy, +Jy (the paper's piecewise u̇(u) formulas for this "
             "example have misprinted coefficients; these points and controls hold)."),
        Case("example2-v200", "Example 2: r = (10u, 100(3u³ − 4u² + u)), J = 10⁴ mm/s³, "
             "V = 200 mm/s", example2_path, Limits(vmax=200.0, jmax=1e4), ("cj",),
             "The paper's printed limits; the feed bound is not reached (the optimum stays "
             "below 0.7 V, so the paper's speed arcs must come from other limits)."),
        Case("example2-v100", "Example 2 with V = 100 mm/s", example2_path,
             Limits(vmax=100.0, jmax=1e4), ("cj",),
             "Reaches the feed bound on two intervals (the V that exercises speed arcs on "
             "this curve; the printed V = 200 never binds)."),
        Case("five-copies", "Experiment: five copies of Example 1, stops at the joints, "
             "V = 80 mm/s, A = 800 mm/s², J = 10⁴ mm/s³", five_copies_path,
             Limits(vmax=80.0, amax=800.0, jmax=1e4), ("ca", "cj"),
             "Machine times in the paper: FP_CA 1.405 s, FP_CJ 1.815 s (measured, not "
             "plan durations; the paper's text names FP_CA twice, \"FP_CA and FP_CA\")."),
    ]


def control_sequence(plan: Any) -> list[str]:
    """Segment controls in time order, consecutive repeats merged."""
    seq: list[str] = []
    for s in plan.segments:
        if not seq or seq[-1] != s.control:
            seq.append(s.control)
    return seq


def _identity(items: Iterable[Any], total: int | None = None, desc: str = "",
              name: Callable[[Any], str] | None = None) -> Iterable[Any]:
    return items


def _run_case(case: Case, method: str, out: FsPath, formats: Sequence[str],
              seconds: float | None = CASE_TIME_LIMIT) -> dict[str, Any]:
    res: dict[str, Any] = {"method": method}
    t0 = time.perf_counter()
    try:
        # the planners' internal round-off warnings are not for the demo's reader
        with time_limit(seconds), np.errstate(all="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            # (the demo reports its own progress, run by run)
            plan = make_plan(case.path_factory(), case.limits, method, progress=False)
    except (FeedplanError, NotImplementedError, ImportError, CaseTimeout) as exc:
        res["error"] = f"{type(exc).__name__}: {' '.join(str(exc).split())}"
        return res
    res["plan_seconds"] = time.perf_counter() - t0
    res["plan"] = plan
    stem = f"{case.key}-{method}"
    res["figures"] = [f.name for f in write_figures(plan, out, stem, formats)]
    try:
        plan.save(out / f"{stem}.plan.json")
        res["plan_file"] = f"{stem}.plan.json"
    except (ImportError, FeedplanError, TypeError) as exc:
        res["plan_file_error"] = f"{type(exc).__name__}: {exc}"
    if case.key == "five-copies":
        try:
            with time_limit(seconds):
                res.update(_sample_and_verify(plan, out, stem))
        except CaseTimeout as exc:
            res["verify_error"] = str(exc)
    return res


def _sample_and_verify(plan: Any, out: FsPath, stem: str) -> dict[str, Any]:
    """Samples at 1 ms (CSV) and the independent verification."""
    res: dict[str, Any] = {}
    try:
        samples = sample(plan, EXPERIMENT_PERIOD)
        samples.save(out / f"{stem}-samples.csv")
        res["samples_file"] = f"{stem}-samples.csv"
        res["samples"] = len(np.atleast_1d(samples.t))
    except Exception as exc:  # the demo reports and goes on
        res["samples_error"] = f"{type(exc).__name__}: {' '.join(str(exc).split())}"
        return res
    try:
        v = verify(samples)
        worst = v.worst() if hasattr(v, "worst") else None
        res["verify"] = f"{'passed' if v.ok else 'FAILED'}" + (
            f"; largest ratio {worst.ratio:.6f} ({worst.quantity} {worst.axis or ''})".rstrip()
            if worst is not None else "")
        if not v.ok:
            res["verify"] += "; " + "; ".join(getattr(v, "failures", []))
    except Exception as exc:
        res["verify_error"] = f"{type(exc).__name__}: {' '.join(str(exc).split())}"
    return res


#: Structural mode of the demo's vibration simulation: (frequency [Hz], damping ratio).
#: 100 Hz is where the paper measured the strongest vibration (section 4.2).
DEMO_MODES = ((100.0, 0.05),)


def _vibration(plan_a: Any, plan_b: Any, out: FsPath, stem: str,
               formats: Sequence[str]) -> dict[str, Any]:
    """Simulated vibration of the two plans sampled at 1 ms, and the spectrum figure."""
    try:
        from .vibration import compare  # (scipy.signal: loaded for the vibration only)

        vib = compare(sample(plan_a, EXPERIMENT_PERIOD), sample(plan_b, EXPERIMENT_PERIOD),
                      DEMO_MODES)
        fig = spectrum_figure([vib["result_a"], vib["result_b"]],
                              [METHOD_NAMES[plan_a.method], METHOD_NAMES[plan_b.method]])
        files = [save_figure(fig, out / f"{stem}.{fmt}") for fmt in formats]
    except Exception as exc:  # the demo reports and goes on
        return {"error": f"{type(exc).__name__}: {' '.join(str(exc).split())}"}
    return {"a": vib["a"], "b": vib["b"], "peak_ratio": vib["peak_ratio"],
            "residual_ratio": vib["residual_ratio"], "contour_ratio": vib["contour_ratio"],
            "figure": files[0].name}


def _vibration_lines(vib: dict[str, Any]) -> list[str]:
    if "error" in vib:
        return [f"Vibration simulation not available: {vib['error']}", ""]
    modes = ", ".join(f"{f:g} Hz, ζ = {z:g}" for f, z in DEMO_MODES)
    a, b = vib["a"], vib["b"]
    return [f"Simulated structural vibration (one mode per axis: {modes}; samples every "
            f"{EXPERIMENT_PERIOD * 1e3:g} ms):", "",
            "| | FP_CA | FP_CJ | FP_CJ / FP_CA |", "|---|---|---|---|",
            f"| peak structural acceleration [g] | {a['peak_g']:.4g} | {b['peak_g']:.4g} | "
            f"{vib['peak_ratio']:.4f} |",
            f"| largest residual at stops [mm] | {a['residual_mm']:.4g} | "
            f"{b['residual_mm']:.4g} | {vib['residual_ratio']:.4f} |",
            f"| contour error [mm] | {a['contour_error_mm']:.4g} | "
            f"{b['contour_error_mm']:.4g} | {vib['contour_ratio']:.4f} |", "",
            f"![vibration spectrum]({vib['figure']})", ""]


def _ratios_cell(plan: Any) -> str:
    r = plan.peak_ratios()
    parts = []
    if "feed" in r:
        parts.append(f"V {r['feed']:.3f}")
    for key, letter in (("acceleration", "A"), ("jerk", "J")):
        if key in r:
            parts.append(" ".join(f"{letter}{a} {v:.3f}" for a, v in r[key].items()))
    return "; ".join(parts)


def _report(cases: list[Case], out: FsPath, seconds: float) -> str:
    lines = ["# feedplan demo report", "",
             "The paper's Example 1, Example 2 and five-copy experiment, planned by "
             "`feedplan demo`. Units: mm, s. Peak ratios are peak |quantity| / limit on a "
             "dense grid of the closed-form plan (≤ 1 means within the limit).", ""]
    for case in cases:
        lines += [f"## {case.title}", ""]
        if case.note:
            lines += [case.note, ""]
        lines += ["| method | total time [s] | segments | controls (merged) | "
                  "peak / limit | plan time [s] |",
                  "|---|---|---|---|---|---|"]
        for method in case.methods:
            res = case.results.get(method, {})
            name = METHOD_NAMES.get(method, method)
            if "plan" not in res:
                lines.append(f"| {name} | — | — | not available: "
                             f"{res.get('error', 'not run')} | — | — |")
                continue
            plan = res["plan"]
            seq = control_sequence(plan)
            seq_txt = ", ".join(seq[:24]) + (" …" if len(seq) > 24 else "")
            lines.append(f"| {name} | {plan.total_time:.6f} | {len(plan.segments)} | "
                         f"{seq_txt} | {_ratios_cell(plan)} | {res['plan_seconds']:.2f} |")
        lines.append("")
        done = [case.results[m] for m in case.methods if "plan" in case.results.get(m, {})]
        if len(done) == 2:
            a, b = done[0]["plan"], done[1]["plan"]
            paper = (" (paper, measured on the machine: 1.815 / 1.405 = 1.2918)"
                     if case.key == "five-copies" else "")
            lines += [f"Time ratio {METHOD_NAMES.get(b.method)} / {METHOD_NAMES.get(a.method)}"
                      f" = {b.total_time / a.total_time:.4f}{paper}.", ""]
        for res in done:
            cuts = [s.u_start for s in res["plan"].segments[1:]]
            shown = ", ".join(f"{u:.4f}" for u in cuts[:12]) + (" …" if len(cuts) > 12 else "")
            lines.append(f"- {METHOD_NAMES[res['method']]} switches at u = {shown or 'none'}")
        if done:
            lines.append("")
        for res in done:
            for key, label in (("samples_file", "samples (1 ms)"), ("plan_file", "plan JSON")):
                if key in res:
                    lines.append(f"- {METHOD_NAMES[res['method']]} {label}: "
                                 f"[{res[key]}]({res[key]})"
                                 + (f", {res['samples']} samples" if key == "samples_file"
                                    else ""))
            for key in ("verify", "verify_error", "samples_error"):
                if key in res:
                    lines.append(f"- {METHOD_NAMES[res['method']]} "
                                 f"{key.replace('_', ' ')}: {res[key]}")
        if any(("samples_file" in r or "plan_file" in r) for r in done):
            lines.append("")
        if case.results.get("comparison"):
            f = case.results["comparison"]
            lines += [f"![FP_CA vs FP_CJ]({f})", ""]
        if case.results.get("vibration"):
            lines += _vibration_lines(case.results["vibration"])
        for res in done:
            name = METHOD_NAMES[res["method"]]
            for fig in res["figures"]:
                if fig.endswith(".png") or not any(g.endswith(".png") for g in res["figures"]):
                    lines.append(f"![{name} {fig}]({fig})")
            lines.append("")
    lines += ["---", "",
              f"Ran in {seconds:.1f} s with Python {platform.python_version()}, "
              f"numpy {np.__version__}."]
    return "\n".join(lines) + "\n"


def run_demo(out: str | FsPath = "feedplan-out", formats: Sequence[str] = ("png",),
             progress: Callable[..., Iterable[Any]] = _identity,
             only: Sequence[str] | None = None,
             time_limit_s: float | None = CASE_TIME_LIMIT) -> FsPath:
    """Run every demo case, write figures and ``report.md`` into ``out``; return the report.

    Parameters
    ----------
    out : path-like
        Output folder, created when missing.
    formats : sequence of {"png", "svg"}
        Figure file formats.
    progress : callable
        ``progress(iterable, total=..., desc=..., name=...)`` wrapper over the planner
        runs, ``name(run)`` naming the run (``"example1 FP_CJ"``); the CLI passes its
        progress on stderr (a bar on a terminal, otherwise a line every few seconds).
    only : sequence of str or None
        Keys of the cases to run (see :func:`demo_cases`); None runs every case.
    time_limit_s : float [s] or None
        Wall-clock budget of each planner run (and of the sampling and verification
        that follow it), capped by what is left of ``DEMO_BUDGET``; a run over budget
        is reported as timed out. The default gives the five-copy experiment
        ``EXPERIMENT_TIME_LIMIT``. None: no limit.

    Raises
    ------
    InvalidInputError
        A key of ``only`` names no case.
    """
    out = FsPath(out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    cases = demo_cases()
    if only is not None:
        keys = [c.key for c in cases]
        unknown = [k for k in only if k not in keys]
        if unknown:
            raise InvalidInputError(f"demo case {unknown[0]!r} does not exist; the cases are "
                                    f"{', '.join(keys)}")
        cases = [c for c in cases if c.key in only]
    # the experiment first: it is the headline comparison and the longest run
    jobs = sorted(((c, m) for c in cases for m in c.methods),
                  key=lambda job: job[0].key != "five-copies")
    deadline = t0 + DEMO_BUDGET
    for case, method in progress(jobs, total=len(jobs), desc="demo",
                                 name=lambda job: f"{job[0].key} {METHOD_NAMES[job[1]]}"):
        budget: float | None = None
        if time_limit_s is not None:
            own = (EXPERIMENT_TIME_LIMIT
                   if case.key == "five-copies" and time_limit_s == CASE_TIME_LIMIT
                   else time_limit_s)
            budget = max(1.0, min(own, deadline - time.perf_counter()))
        case.results[method] = _run_case(case, method, out, formats, budget)
    for case in cases:
        plans = [case.results[m].get("plan") for m in ("ca", "cj") if m in case.results]
        if len(plans) == 2 and all(p is not None for p in plans):
            files = write_comparison(plans[0], plans[1], out, f"{case.key}-compare", formats)
            case.results["comparison"] = files[0].name
            try:
                with time_limit(time_limit_s):
                    case.results["vibration"] = _vibration(plans[0], plans[1], out,
                                                           f"{case.key}-spectrum", formats)
            except CaseTimeout as exc:
                case.results["vibration"] = {"error": str(exc)}
    report = out / "report.md"
    report.write_text(_report(cases, out, time.perf_counter() - t0))
    return report


__all__ = ["run_demo", "demo_cases", "example1_path", "example2_path", "five_copies_path",
           "control_sequence"]
