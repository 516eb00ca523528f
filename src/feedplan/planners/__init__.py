"""Planner dispatch: ``plan(path, limits, method)`` plans a path span by span.

Every method is a ``plan_span(path, limits, u_a, u_b, **options)`` registered in
:data:`METHODS` (segments in the path's own parameter, times from 0). The driver
(:mod:`feedplan.planners.driver`) splits the path at its stops, passes the path's
feed caps (a G-code program's F words) on per piece (``auto``, ``lp``) or as each
span's slowest one (``cj``, ``ca``), plans every span
(in a process pool on long programs), guards it, and chains the spans into one
:class:`~feedplan.plan.Plan`. ``plan`` and ``plan_program`` both take this road.
"""

from __future__ import annotations

import importlib
from typing import Any

from ..errors import InvalidInputError
from ..limits import Limits
from ..methods import DEFAULT_METHOD, METHODS, Method, jerk_confined, method_label
from ..paths.base import Path
from ..plan import Plan
from . import _timelaw  # noqa: F401  (registers its segment types for load_plan)
from .driver import GUARD_RTOL, SpanFailure, _guard, plan_spans

__all__ = ["METHODS", "DEFAULT_METHOD", "Method", "jerk_confined", "method_label", "plan",
           "SpanFailure", "GUARD_RTOL", "_guard"]


def plan(path: Path, limits: Limits, method: str = DEFAULT_METHOD, *,
         workers: int | None = None, progress: bool | None = None,
         time_limit: float | None = None, **options: Any) -> Plan:
    """Plan the time-optimal feedrate along ``path`` under ``limits``.

    Parameters
    ----------
    path : Path
        Tool path r(u), u in [0, 1] [mm]. A composite's feed caps (``feed_cap``, the
        F words of a :class:`~feedplan.gcode.GcodeProgram`) are honoured: with
        ``auto`` and ``lp`` each piece's cap bounds that piece; with ``cj`` and ``ca``
        each stop-to-stop span runs under the smallest cap of its pieces.
    limits : Limits
        Feed [mm/s], per-axis velocity [mm/s], acceleration [mm/s^2] and jerk
        [mm/s^3] bounds, and the chord error at the interpolation period. ``auto``
        and ``lp`` honour every one; ``cj`` takes ``axis_vmax`` and ``chord_error``
        only on straight spans (InvalidInputError on a curved one); ``ca`` takes
        ``axis_vmax`` and refuses ``chord_error``.
    method : {"auto", "cj", "lp", "ca"}
        A key of :data:`METHODS`. ``"auto"`` (default): per span, the faster of
        FP_CJ's exact plan (where its greedy construction resolves within
        ``cj_budget``) and the grid optimizer's certified plan;
        ``diagnostics["spans"][i]`` says which (``"construction"``) and both times.
        ``"cj"``: the greedy jerk-confined FP_CJ alone (needs jmax). ``"lp"``: the
        grid optimizer alone. ``"ca"``: the time-optimal acceleration-confined FP_CA
        (needs amax; ignores jmax).
    workers : int, optional
        Processes to plan the spans in. Default: one per CPU (at most 8) for a
        composite of at least 64 spans, else 1 (this process).
    progress : bool, optional
        Progress on stderr. None (default): a tqdm bar on a terminal, otherwise a
        plain line every few seconds of long work; True: always; False: never.
    time_limit : float [s], optional
        Stop planning with :class:`~feedplan.errors.TimeLimitError` after this long.
    **options
        Passed to the method's ``plan_span`` (e.g. FP_CA's ``grid``).

    Raises
    ------
    InvalidInputError
        Bad path, limits, method or options.
    InfeasibleError
        Some span has no plan or a case cannot be resolved; the message names every
        failing span (on a G-code program: its lines and text), ``failures`` lists them.
    TimeLimitError
        Planning ran over ``time_limit``.
    """
    if not isinstance(path, Path):
        raise InvalidInputError(f"path must be a feedplan Path; got {type(path).__name__}")
    if not isinstance(limits, Limits):
        raise InvalidInputError(f"limits must be a feedplan Limits; got {type(limits).__name__}")
    limits.for_dim(path.dim)
    if method not in METHODS:
        raise InvalidInputError(f"method must be one of {tuple(METHODS)}; got {method!r}")
    return plan_spans(path, limits, method, _plan_span(method), workers=workers,
                      progress=progress, time_limit=time_limit, options=options)


def _plan_span(method: str) -> Any:
    """The ``plan_span`` of ``method``'s module in this package, imported on the
    method's first use (FP_CJ, the grid optimizer with highspy and the default method
    are about a tenth of a second, several per cent of ``import feedplan``)."""
    return importlib.import_module(f"{__name__}.{METHODS[method].name}").plan_span
