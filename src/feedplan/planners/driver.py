"""The one road from a path to a plan, for every caller (``plan``, ``plan_program``, CLI).

1. Span edges: the path is split at its stops into stop-to-stop spans.
2. Per-span limits: a method that honours per-piece feed caps (``auto``, ``lp``: the
   registry's ``piece_caps``) plans every span under the limits as given, and each
   piece's cap (the F words of a G-code program, ``Composite.feed_cap``) bounds that
   piece only; the span view carries them. For the others (``cj``, ``ca``: their
   segments hold one feed bound per span) a span's vmax is lowered to the smallest
   feed cap of the pieces it runs through.
3. Span views: a span of a composite is planned on a
   :class:`~feedplan.planners._view.SpanView` of its own pieces (and their feed caps).
4. Each span is planned by the method's ``plan_span`` and checked by the same final
   guard (:func:`_guard`), in this process or in a pool of worker processes. The
   guard checks the plan on the span's own path (the view): the axis motions are the
   same on the program, and at the span's end u is the joint, where the program
   would evaluate the next piece (a view evaluates its own last piece there).
5. The view plans are mapped back onto the path and the spans chained into one
   :class:`~feedplan.plan.Plan`.

A span that cannot be planned does not stop the others: every span is planned, then
one :class:`~feedplan.errors.InfeasibleError` lists every failing span (its u-range,
its G-code lines and text, its step and reason) in ``failures``.

Progress goes to stderr: a tqdm bar on a terminal, otherwise one plain line every
``PROGRESS_PERIOD`` seconds once the work has run that long.
"""

from __future__ import annotations

import dataclasses
import multiprocessing
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._batched.table import SegmentTable
from ..arcs import Segment
from ..blocks import span_source
from ..checks import find_violation
from ..constraints import Constraint, applicable, constraints_of
from ..errors import InfeasibleError, InvalidInputError, TimeLimitError
from ..limits import Limits
from ..methods import jerk_confined, method_label, piece_caps, splits
from ..paths.base import Path
from ..paths.composite import Composite
from ..plan import Plan, chain
from ..tolerances import GUARD_RTOL as GUARD_RTOL  # (re-exported: it was defined here)
from . import _symmetry as symmetry
from ._symmetry import Symmetry
from ._view import SpanView, remap_segment

#: Below this many spans the pool's start-up costs more than it saves.
PARALLEL_MIN_SPANS = 64
#: At most this many spans are handed to a worker per task (amortizes the traffic).
SPANS_PER_TASK = 16
#: Default number of worker processes on a long path: one per CPU, at most this.
MAX_WORKERS = 8
#: Seconds between plain progress lines (stderr not a terminal); none before that.
PROGRESS_PERIOD = 5.0
#: plan each set of congruent spans of a composite once (:func:`_congruent_firsts`) and
#: reuse the plan, guarded, on the others
REUSE_CONGRUENT = True
#: how closely two congruent spans must lie on x (``SpanView.same_layout``): a tenth of
#: the optimizer's certificate margin (``_timelaw.CERT_MARGIN``), so that feed,
#: acceleration and jerk (which follow the chain-rule factor to the powers 1, 2, 3)
#: differ between the two by less than the margin each certified plan keeps
CONGRUENCE_RTOL = 1e-10

PlanSpan = Callable[..., tuple[list, dict]]


# ===================================================================== spans
def span_edges(path: Path) -> np.ndarray:
    """[0, stops..., 1]: the edges of the stop-to-stop spans of ``path``."""
    return np.array([0.0, *sorted(float(u) for u in path.stops), 1.0])


def span_limits(path: Path, limits: Limits, edges: np.ndarray,
                slowest_feed: bool = True) -> list[Limits]:
    """Per-span limits: vmax lowered to the smallest feed cap of the span's pieces
    (``slowest_feed``), or the limits as given (``slowest_feed`` False: the planner
    honours each piece's own cap, from the path).

    The slowest-feed rule is for methods that cannot honour a feed bound that varies
    along u (FP_CJ, FP_CA): the whole span runs under its slowest block's F, which keeps
    every block under its own F, at the cost of the faster blocks' time.
    """
    caps = getattr(path, "feed_cap", None)
    if (not slowest_feed or not isinstance(path, Composite) or caps is None
            or all(c is None for c in caps)):
        return [limits] * (len(edges) - 1)
    ranges = path.piece_ranges
    cap_arr = np.array([np.inf if c is None else c for c in caps])
    out = []
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        i0 = int(path.piece_index(a, "right"))
        i1 = int(path.piece_index(b, "left"))
        inside = [i for i in range(i0, i1 + 1) if min(ranges[i, 1], b) > max(ranges[i, 0], a)]
        cap = float(np.min(cap_arr[inside])) if inside else np.inf
        v = min(limits.vmax if limits.vmax is not None else np.inf, cap)
        # (replace keeps every other field of the limits, whatever they are)
        out.append(limits if v == limits.vmax or not np.isfinite(v)
                   else dataclasses.replace(limits, vmax=v))
    return out


@dataclass(frozen=True)
class SpanFailure:
    """A span that could not be planned.

    Attributes
    ----------
    index : int
        0-based span index; ``total`` spans in all.
    u_start, u_end : float
        The span in the path's parameter.
    source : str
        Its G-code lines and text (``""`` when the path is no G-code program).
    step : str
        The planning step that failed.
    u : float or None
        Where, in the path's parameter.
    reason : str
        The planner's message.
    """

    index: int
    total: int
    u_start: float
    u_end: float
    source: str
    step: str
    u: float | None
    reason: str

    def describe(self) -> str:
        where = f"span {self.index + 1} of {self.total} (u {self.u_start:.6g} to {self.u_end:.6g})"
        return f"{where}, {self.source}: {self.reason}" if self.source else \
            f"{where}: {self.reason}"


@dataclass
class _Task:
    """One span to plan: on ``path`` (a view, or the path itself) over [a, b]; the span
    is [u_a, u_b] of the planned path (equal to [a, b] unless ``path`` is a view)."""

    index: int
    path: Path
    a: float
    b: float
    u_a: float
    u_b: float
    limits: Limits
    method: str
    plan_span: PlanSpan
    options: dict[str, Any]

    @property
    def is_view(self) -> bool:
        return isinstance(self.path, SpanView)

    def to_u(self, x: float) -> float:
        """A parameter of ``self.path`` as one of the planned path."""
        return self.u_a + (self.u_b - self.u_a) * x if self.is_view else x


# ===================================================================== guard
def _guard(path: Path, limits: Limits, segs: list, method: str, u_a: float, u_b: float,
           to_u: Callable[[float], float] | None = None,
           extra: Sequence[Constraint] = ()) -> None:
    """The last line of defence, for every method: a span plan must start and end at
    rest, cover [u_a, u_b] with u increasing and time advancing (for a jerk-confined
    method with u-ddot continuous and zero at rest), and respect the feed,
    per-axis velocity, chord error (its feed cap at the path's curvature), per-piece
    feed cap and acceleration bounds (and for a jerk-confined method the jerk bound) on
    a dense sample of its closed forms (:func:`feedplan.checks.find_violation` with
    :func:`feedplan.constraints.constraints_of`). Anything else raises InfeasibleError;
    a limit-breaking plan is never returned.

    ``to_u`` maps ``path``'s parameter to the one reported (a view's to its program's).
    ``extra``: further bounds (:class:`~feedplan.constraints.Constraint`), checked after
    the limits' own; a ``jerk_only`` one only for a jerk-confined method.
    """
    name = method_label(method)
    U = to_u or (lambda x: x)
    jc = jerk_confined(method)

    def refuse(why: str, u: float) -> None:
        raise InfeasibleError(f"{name}: refusing the plan of span [{U(u_a):.6g}, "
                              f"{U(u_b):.6g}]: {why}", step="final guard", u=U(u))

    if not segs:
        refuse("no segments", u_a)
    total = segs[-1].t_end - segs[0].t_start
    if not (total > 0 and np.isfinite(total)):
        refuse(f"total time {total!r} is not positive", u_a)
    if abs(segs[0].u_start - u_a) > 1e-9 or abs(segs[-1].u_end - u_b) > 1e-9:
        refuse(f"it covers [{U(segs[0].u_start):.9g}, {U(segs[-1].u_end):.9g}]", u_a)
    s_ref = max(max(abs(g.start.s), abs(g.end.s)) for g in segs) + 1e-300
    if abs(segs[0].start.s) > 1e-6 * s_ref or abs(segs[-1].end.s) > 1e-6 * s_ref:
        refuse(f"it does not start and end at rest (u-dot {segs[0].start.s:.3g} and "
               f"{segs[-1].end.s:.3g})", u_a)
    for g in segs:
        if g.u_end < g.u_start - 1e-12 or g.t_end < g.t_start:
            refuse(f"u or t decreases on {g.control}", g.u_start)
    for a, b in zip(segs[:-1], segs[1:], strict=True):
        if abs(b.start.s - a.end.s) > 1e-6 * s_ref or abs(b.u_start - a.u_end) > 1e-9:
            refuse(f"u-dot jumps from {a.end.s:.6g} to {b.start.s:.6g} at u = "
                   f"{U(b.u_start):.6g}", b.u_start)
    if jc:  # a jump of u-ddot is an unbounded jerk between samples
        w_ref = max(max(abs(g.start.w), abs(g.end.w)) for g in segs) + 1e-300
        for a, b in zip(segs[:-1], segs[1:], strict=True):
            if abs(b.start.w - a.end.w) > 1e-5 * w_ref:
                refuse(f"u-ddot jumps from {a.end.w:.6g} to {b.start.w:.6g} at u = "
                       f"{U(b.u_start):.6g}", b.u_start)
        # (at rest the end is a multiple root of a jerk arc's cubic: found to ~1e-4)
        if abs(segs[0].start.w) > 1e-4 * w_ref or abs(segs[-1].end.w) > 1e-4 * w_ref:
            refuse(f"u-ddot is not zero at rest ({segs[0].start.w:.3g} and "
                   f"{segs[-1].end.w:.3g})", u_a)
    # the stored boundary states must be those of the closed form (all segments' in one
    # batch: SegmentTable)
    eps = 1e-9 * np.array([g.duration for g in segs])
    t_in = np.ravel(np.column_stack([[g.t_start for g in segs] + eps,
                                     [g.t_end for g in segs] - eps]))
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        _, s_in, _, _ = SegmentTable(segs).state(np.repeat(np.arange(len(segs)), 2), t_in)
    for g, s0, s1 in zip(segs, s_in[0::2], s_in[1::2], strict=True):
        for stored, exact, where in ((g.start.s, s0, g.u_start), (g.end.s, s1, g.u_end)):
            if np.isfinite(exact) and abs(exact - stored) > 1e-6 * s_ref:
                refuse(f"{g.control} starts or ends at u-dot {exact:.6g}, not at its stored "
                       f"{stored:.6g} (a jump)", where)
    bounds = [*constraints_of(limits, path, jc), *applicable(extra, jc)]
    v = find_violation(path, segs, bounds, u_a, u_b, to_u)
    if v is not None:
        refuse(v.why, v.u)


# ===================================================================== one span
def _run_task(task: _Task) -> tuple:
    """Plan and guard one span: ``("ok", segments, diagnostics)`` or ``("failed", step,
    u, reason)``. Runs in this process or in a worker; bad input still raises.

    A method that chooses among candidate plans guards each one itself (:mod:`.auto`,
    with these limits, path and span) and says so by ``diagnostics["guarded"] is
    True``; its chosen plan is not checked a second time."""
    try:
        segs, diag = task.plan_span(task.path, task.limits, task.a, task.b, **task.options)
        if diag.get("guarded") is not True:
            _guard(task.path, task.limits, segs, task.method, task.a, task.b, task.to_u)
    except InfeasibleError as exc:
        return ("failed", exc.step, None if exc.u is None else task.to_u(exc.u), str(exc))
    if task.is_view:  # the view is not sent back; the parent maps onto the path
        diag = _view_diagnostics(diag)
        for sg in segs:
            sg.path = None
    return ("ok", segs, diag)


def _congruent_firsts(tasks: list[_Task]) -> list[tuple[int, Symmetry | None]]:
    """Per task, the index of the first task congruent to it (its own where none is)
    and the symmetry that maps that one onto it (None: a translation, or its own).

    First spans of a composite with equal ``SpanView.congruence_key`` (the same pieces
    up to a translation) and equal limits that lie on x alike to CONGRUENCE_RTOL
    (``SpanView.same_layout``), as a program's repeated passes do; then, among the
    spans left, mirror images and reversals of an earlier one
    (:mod:`._symmetry`: their derivatives equal to CONGRUENCE_RTOL)."""
    groups: dict[Any, list[tuple[int, np.ndarray]]] = {}
    shapes: dict[Any, list[tuple[int, symmetry.Signature]]] = {}
    out: list[tuple[int, Symmetry | None]] = []
    for task in tasks:
        view = task.path
        if not isinstance(view, SpanView):
            out.append((task.index, None))
            continue
        key = view.congruence_key()
        known: list[tuple[int, np.ndarray]] = []
        if key is not None:
            lay = view.layout()
            known = groups.setdefault((key, repr(task.limits)), [])
            match = next((i for i, other in known
                          if SpanView.same_layout(other, lay, CONGRUENCE_RTOL)), None)
            if match is not None:
                out.append((match, None))
                continue
        sig = symmetry.signature(view, repr(task.limits))
        seen = shapes.setdefault(sig.key, [])
        for i, other in seen:
            found = symmetry.match(sig, other, CONGRUENCE_RTOL)
            if found is not None:
                rep = tasks[i].path
                assert isinstance(rep, SpanView)
                out.append((i, symmetry.symmetry_between(view, rep, *found)))
                break
        else:  # its own: the first of its translations and of its mirror images
            if key is not None:
                known.append((task.index, lay))
            seen.append((task.index, sig))
            out.append((task.index, None))
    return out


def _congruent_result(first: _Task, res: tuple, task: _Task,
                      sym: Symmetry | None = None) -> tuple:
    """The plan of ``first`` reused on the congruent span ``task``: the same time law,
    its axis-position closed forms moved by the offset between the two spans (their
    derivatives are the same, bit for bit) or, for a mirror image or reversal
    ``sym``, mirrored and run backwards (:func:`._symmetry.apply`); checked by the
    final guard on ``task``'s own path. Where ``first`` failed, the plan has no such
    form, or the guard refuses the reused plan, ``task`` is planned itself."""
    if res[0] != "ok":
        return _run_task(task)
    if sym is None:
        offset = task.path.evaluate(0.0) - first.path.evaluate(0.0)
        segs = [g.moved(offset) for g in res[1]]
        for g in segs:
            g.path = task.path
    else:
        carried = symmetry.apply(sym, res[1], task.path)
        if carried is None:
            return _run_task(task)
        segs = carried
    try:
        _guard(task.path, task.limits, segs, task.method, task.a, task.b, task.to_u)
    except InfeasibleError:
        return _run_task(task)
    for g in segs:  # (as _run_task sends a view's segments back)
        g.path = None
    diag = {k: v for k, v in res[2].items() if not _is_segments(v)}
    diag["congruent_to"] = first.index
    if sym is not None:
        diag["symmetry"] = sym.describe()
    return ("ok", segs, diag)


def _run_chunk(tasks: list[_Task]) -> list[tuple]:
    """Worker: one result per task (segments of views go back without their path)."""
    return [_run_task(t) for t in tasks]


def _is_us_pair(v: Any) -> bool:
    return (isinstance(v, tuple) and len(v) == 2 and all(isinstance(x, np.ndarray) for x in v)
            and v[0].shape == v[1].shape)


def _is_segments(v: Any) -> bool:
    return isinstance(v, list) and bool(v) and all(isinstance(x, Segment) for x in v)


def _view_diagnostics(diag: dict[str, Any]) -> dict[str, Any]:
    """What is kept of a view plan's diagnostics, all of it mapped back by
    :func:`_map_diagnostics`: scalars; segment lists (FP_CJ's forward and backward
    trajectories); (u, s) array pairs (FP_CA's sweeps and velocity limit curve); FP_CA's
    ``switching_points`` and ``zero_inertia``. Other entries hold planner objects in
    the view's parameter and are dropped."""
    out: dict[str, Any] = {}
    for k, v in diag.items():
        if isinstance(v, int | float | str | bool | type(None)) or _is_us_pair(v):
            out[k] = v
        elif _is_segments(v):
            for sg in v:
                sg.path = None
            out[k] = v
        elif k in ("switching_points", "zero_inertia"):
            out[k] = v
    return out


def _map_diagnostics(diag: dict[str, Any], path: Path, a: float, b: float) -> dict[str, Any]:
    """View diagnostics on ``path``: u = a + (b - a) x, u-dot = (b - a) x-dot."""
    c = b - a
    out: dict[str, Any] = {}
    for k, v in diag.items():
        if _is_segments(v):
            out[k] = [remap_segment(sg, path, a, b) for sg in v]
        elif _is_us_pair(v):
            out[k] = (a + c * v[0], c * v[1])
        elif k == "switching_points":
            out[k] = [{**p, "u": a + c * p["u"], "s": c * p["s"]} for p in v]
        elif k == "zero_inertia":
            out[k] = {ax: [a + c * x for x in xs] for ax, xs in v.items()}
        else:
            out[k] = v
    return out


# ===================================================================== progress
class _Progress:
    """Spans done out of ``total`` on stderr: a tqdm bar, plain lines, or nothing.

    Plain lines come from a heartbeat thread, every ``PROGRESS_PERIOD`` s (also while
    one long span is planned), started by :meth:`start` (after a process pool has
    forked its workers, so that no thread runs across the fork).
    """

    def __init__(self, total: int, label: str, show: bool | None):
        self.total, self.label, self.done = total, label, 0
        self.t0 = time.monotonic()
        self.bar = None
        self.lines = False
        self.printed = False
        self.stop = threading.Event()
        self.thread: threading.Thread | None = None
        self.period = PROGRESS_PERIOD
        if show is False or total < 2 and show is None:
            return
        if show or sys.stderr.isatty():
            try:
                from tqdm import tqdm
            except ImportError:  # pragma: no cover - tqdm is a dependency
                pass
            else:
                self.bar = tqdm(total=total, unit="span", file=sys.stderr, leave=False,
                                desc=f"spans ({label})")
                return
        self.lines = True

    def start(self) -> None:
        if self.lines and self.thread is None:
            self.thread = threading.Thread(target=self._beat, daemon=True)
            self.thread.start()

    def _beat(self) -> None:
        while not self.stop.wait(self.period):
            self._line()

    def update(self, n: int) -> None:
        self.done += n
        if self.bar is not None:
            self.bar.update(n)

    def _line(self) -> None:
        self.printed = True
        sys.stderr.write(f"feedplan: planning ({self.label}): {self.done}/{self.total} spans, "
                         f"{time.monotonic() - self.t0:.1f} s\n")
        sys.stderr.flush()

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
        if self.thread is not None:
            self.stop.set()
            self.thread.join()
            if self.printed:  # lines were printed: a last one
                self._line()


# ===================================================================== time limit
class _Deadline(BaseException):
    """Raised by the alarm inside a span (a BaseException: no planner swallows it)."""


class _Alarm:
    """SIGALRM after ``seconds`` in the main thread, where available and not in use."""

    def __init__(self, seconds: float | None):
        self.armed = False
        if (seconds is None or not hasattr(signal, "setitimer")
                or threading.current_thread() is not threading.main_thread()
                or signal.getitimer(signal.ITIMER_REAL)[0] > 0):
            return

        def on_alarm(signum: int, frame: Any) -> None:
            raise _Deadline

        self.previous = signal.signal(signal.SIGALRM, on_alarm)
        signal.setitimer(signal.ITIMER_REAL, max(seconds, 1e-3))
        self.armed = True

    def clear(self) -> None:
        if self.armed:
            signal.setitimer(signal.ITIMER_REAL, 0)
            signal.signal(signal.SIGALRM, self.previous)
            self.armed = False


# ===================================================================== the road
def plan_spans(path: Path, limits: Limits, method: str, plan_span: PlanSpan, *,
               workers: int | None = None, progress: bool | None = None,
               time_limit: float | None = None, options: dict[str, Any] | None = None) -> Plan:
    """Plan ``path`` span by span with ``plan_span`` and chain the spans into one Plan.

    Parameters
    ----------
    path : Path
        Validated by the caller (``limits.for_dim(path.dim)`` done).
    limits : Limits
        Machine limits; for a method without ``piece_caps`` each span's vmax is
        lowered to its smallest feed cap.
    method : str
        The method's name (kept on the plan; a jerk-confined method's guard checks jerk).
    plan_span : callable
        ``plan_span(path, limits, u_a, u_b, **options) -> (segments, diagnostics)``, a
        module-level function (it is sent to worker processes by reference).
    workers : int, optional
        Processes. Default: one per CPU (at most ``MAX_WORKERS``) for a composite of at
        least ``PARALLEL_MIN_SPANS`` spans, else 1 (this process).
    progress : bool, optional
        None (default): a bar on a terminal, else a line every ``PROGRESS_PERIOD`` s of
        long work; True: always (a bar where tqdm is present); False: nothing.
    time_limit : float [s], optional
        Stop with :class:`~feedplan.errors.TimeLimitError` when planning runs longer.

    Raises
    ------
    InvalidInputError
        Bad workers or time limit (or options, from the planner).
    InfeasibleError
        Some spans cannot be planned; ``failures`` lists every one.
    TimeLimitError
        Over ``time_limit``.
    """
    options = dict(options or {})
    edges = span_edges(path)
    lims = span_limits(path, limits, edges, slowest_feed=not piece_caps(method))
    n = len(lims)
    if workers is None:
        many = isinstance(path, Composite) and n >= PARALLEL_MIN_SPANS
        workers = min(os.cpu_count() or 1, MAX_WORKERS) if many else 1
    if isinstance(workers, bool) or not isinstance(workers, int | np.integer) or workers < 1:
        raise InvalidInputError(f"workers must be an integer >= 1; got {workers!r}")
    workers = int(workers)
    if time_limit is not None and (isinstance(time_limit, bool) or not isinstance(
            time_limit, int | float) or not np.isfinite(time_limit) or time_limit <= 0):
        raise InvalidInputError(f"time_limit must be a finite number > 0 [s]; got "
                                f"{time_limit!r}")
    tasks = []
    for k, (a, b, lim) in enumerate(zip(edges[:-1], edges[1:], lims, strict=True)):
        a, b = float(a), float(b)
        if isinstance(path, Composite):
            tasks.append(_Task(k, SpanView(path, a, b), 0.0, 1.0, a, b, lim, method,
                               plan_span, options))
        else:
            tasks.append(_Task(k, path, a, b, a, b, lim, method, plan_span, options))
    first = (_congruent_firsts(tasks) if REUSE_CONGRUENT
             else [(t.index, None) for t in tasks])
    own = [t for t in tasks if first[t.index][0] == t.index]
    bar = _Progress(n, method_label(method), progress)
    t0 = time.monotonic()
    try:
        if workers == 1 or len(own) < 2:
            planned = _serial(own, bar, time_limit)
        else:
            planned = _pooled(own, workers, bar, time_limit, t0)
        by_index = {t.index: r for t, r in zip(own, planned, strict=True)}
        results = []
        for task in tasks:
            rep, sym = first[task.index]
            results.append(by_index[rep] if rep == task.index
                           else _congruent_result(tasks[rep], by_index[rep], task, sym))
            if rep != task.index:
                bar.update(1)
    finally:
        bar.close()
    if splits(method) and isinstance(path, Composite):
        tasks, results = _split_failures(path, tasks, results)
        edges = np.array([tasks[0].u_a, *(t.u_b for t in tasks)])
    return _assemble(path, limits, method, tasks, results, edges, workers)


def _split_failures(path: Composite, tasks: list[_Task], results: list[tuple]
                    ) -> tuple[list[_Task], list[tuple]]:
    """Every failed span of several pieces split at its joint nearest the middle of its
    length, with a stop there, and its halves planned (in this process), recursively;
    the parts' diagnostics say so (``split_from``: the span as it was)."""
    out_t: list[_Task] = []
    out_r: list[tuple] = []

    def split(task: _Task, res: tuple, whole: tuple[float, float]) -> None:
        cut = _middle_joint(path, task.u_a, task.u_b) if res[0] == "failed" else None
        if cut is None:
            if res[0] == "ok" and whole != (task.u_a, task.u_b):
                res = (res[0], res[1], {**res[2], "split_from": whole})
            out_t.append(task)
            out_r.append(res)
            return
        for a, b in ((task.u_a, cut), (cut, task.u_b)):
            part = dataclasses.replace(task, path=SpanView(path, a, b), u_a=a, u_b=b)
            split(part, _run_task(part), whole)

    for task, res in zip(tasks, results, strict=True):
        split(task, res, (task.u_a, task.u_b))
    return out_t, out_r


def _middle_joint(path: Composite, u_a: float, u_b: float) -> float | None:
    """The joint of ``path``'s pieces inside (u_a, u_b) nearest the middle of the span's
    length, or None (one piece)."""
    edges = np.asarray(path._edges[1:-1], dtype=float)
    inner = edges[(edges > u_a) & (edges < u_b)]
    if not inner.size:
        return None
    s = path.arc_length_at(inner)
    mid = 0.5 * (float(path.arc_length_at(u_a)) + float(path.arc_length_at(u_b)))
    return float(inner[int(np.argmin(np.abs(s - mid)))])


def _timeout(time_limit: float, done: int, total: int, t0: float) -> TimeLimitError:
    return TimeLimitError(f"planning stopped at the time limit of {time_limit:g} s: "
                          f"{done} of {total} spans planned in {time.monotonic() - t0:.1f} s",
                          time_limit=time_limit, done=done, total=total)


def _serial(tasks: list[_Task], bar: _Progress, time_limit: float | None) -> list[tuple]:
    t0 = time.monotonic()
    results: list[tuple] = []
    alarm = _Alarm(time_limit)
    bar.start()
    try:
        for task in tasks:
            if time_limit is not None and time.monotonic() - t0 > time_limit:
                raise _Deadline
            results.append(_run_task(task))
            bar.update(1)
    except _Deadline:
        assert time_limit is not None  # the deadline is raised under a time limit only
        raise _timeout(time_limit, len(results), len(tasks), t0) from None
    finally:
        alarm.clear()
    return results


def _pooled(tasks: list[_Task], workers: int, bar: _Progress, time_limit: float | None,
            t0: float) -> list[tuple]:
    size = max(1, min(SPANS_PER_TASK, -(-len(tasks) // (4 * workers))))
    chunks = [tasks[i:i + size] for i in range(0, len(tasks), size)]
    results: list[tuple] = []
    with multiprocessing.Pool(min(workers, len(chunks))) as pool:  # exit: terminate
        bar.start()
        it = pool.imap(_run_chunk, chunks)
        for chunk in chunks:
            wait = None if time_limit is None else time_limit - (time.monotonic() - t0)
            try:
                if wait is not None and wait <= 0:
                    raise multiprocessing.TimeoutError
                res = it.next(timeout=wait)
            except multiprocessing.TimeoutError:
                assert time_limit is not None  # without a time limit the wait is unbounded
                raise _timeout(time_limit, len(results), len(tasks), t0) from None
            results.extend(res)
            bar.update(len(chunk))
    return results


def _assemble(path: Path, limits: Limits, method: str, tasks: list[_Task],
              results: list[tuple], edges: np.ndarray, workers: int) -> Plan:
    failures = []
    span_segs = []
    spans = []
    for task, res in zip(tasks, results, strict=True):
        if res[0] == "failed":
            _, step, u, reason = res
            failures.append(SpanFailure(task.index, len(tasks), task.u_a, task.u_b,
                                        span_source(path, task.u_a, task.u_b), step, u,
                                        reason))
            continue
        _, segs, diag = res
        if task.is_view:
            segs = [remap_segment(sg, path, task.u_a, task.u_b) for sg in segs]
            diag = _map_diagnostics(diag, path, task.u_a, task.u_b)
        span_segs.append(segs)
        spans.append({"u_start": task.u_a, "u_end": task.u_b, "vmax": task.limits.vmax,
                      **diag})
    if failures:
        raise _infeasible(failures)
    diagnostics = {"spans": spans, "workers": workers}
    return Plan(chain(span_segs), method, limits, path, tuple(float(e) for e in edges),
                diagnostics)


def _infeasible(failures: list[SpanFailure]) -> InfeasibleError:
    first = failures[0]
    if first.total == 1:
        text = f"{first.source}: {first.reason}" if first.source else first.reason
    elif len(failures) == 1:
        text = first.describe()
    else:
        text = (f"{len(failures)} of {first.total} spans cannot be planned: "
                + "; ".join(f"[{f.describe()}]" for f in failures))
    return InfeasibleError(text, step=first.step, u=first.u, failures=tuple(failures))
