"""Planning long programs: stop-to-stop spans planned independently, then chained.

A G-code program comes to rest at every stop (rapid ends, sharp corners that are
not blended, curvature jumps, non-C^2 knots). The plan of one stop-to-stop span
does not depend on any other span, so the spans are planned one by one, or in
parallel in a process pool when there are many, and chained into one
:class:`~feedplan.plan.Plan` over the whole program. The work per span depends
only on that span, so the planning time grows linearly with the program length.

:func:`plan_program` is :func:`feedplan.plan` (the same road, see
:mod:`feedplan.planners.driver`) that also takes a list of cutting passes.

Feed caps (the F words): with ``auto`` and ``lp`` each block's F bounds that block
only (the feed changes jerk-limited between blocks). ``cj`` and ``ca``, whose
segments hold one feed bound per span, plan a span with ``vmax = min(V, smallest
cap of the pieces it contains)``: the whole span runs under the slowest block's F,
which keeps every block under its own F (see
:func:`feedplan.planners.driver.span_limits`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .errors import InvalidInputError
from .gcode import GcodeProgram
from .limits import Limits
from .paths.base import Path
from .paths.composite import Composite
from .paths.primitives import Line
from .plan import Plan
from .planners import DEFAULT_METHOD, plan
from .planners._view import U_FIELDS, SpanView, remap_segment
from .planners.driver import PARALLEL_MIN_SPANS, SPANS_PER_TASK, span_edges, span_limits

__all__ = ["plan_program", "join_passes", "SpanView", "remap_segment", "span_edges",
           "span_limits", "U_FIELDS", "PARALLEL_MIN_SPANS", "SPANS_PER_TASK"]


def join_passes(passes: list[Composite]) -> Composite:
    """One composite over several passes, joined by straight rapid moves (stops)."""
    pieces: list[Path] = []
    caps: list[Any] = []
    kinds: list[str] = []
    pass_end: list[int] = []  # index of the last piece of each pass
    for k, p in enumerate(passes):
        if not isinstance(p, Composite):
            raise InvalidInputError(f"pass {k} must be a Composite; got {type(p).__name__}")
        if pieces:
            a = pieces[-1].evaluate(1.0, side="left")
            b = p.pieces[0].evaluate(0.0)
            if np.linalg.norm(b - a) > 1e-9:
                pieces.append(Line(a, b))
                caps.append(None)
                kinds.append("rapid")
        pieces.extend(p.pieces)
        caps.extend(p.feed_cap)
        kinds.extend(["feed"] * p.n_pieces)
        pass_end.append(len(pieces) - 1)
    prog = GcodeProgram(pieces, caps, kinds, [0] * len(pieces), [])
    # a pass boundary is a stop even where two passes meet without a rapid
    ends = set(prog.stops) | {float(prog.piece_ranges[i, 1]) for i in pass_end[:-1]}
    prog._stops = tuple(sorted(s for s in ends if 0.0 < s < 1.0))
    return prog


def plan_program(program: Any, limits: Limits, method: str = DEFAULT_METHOD, *,
                 workers: int | None = None, progress: bool | None = None,
                 time_limit: float | None = None, **options: Any) -> Plan:
    """Plan a whole program, span by span, into one :class:`Plan`.

    The same as :func:`feedplan.plan` (one road: feed caps, spans, pool, guard,
    chain), and it also takes a list of cutting passes.

    Parameters
    ----------
    program : Composite (for example a GcodeProgram) or list of Composite
        The path; a list of cutting passes is joined by straight rapids (stops).
    limits : Limits
        Machine limits; the blocks' F words cap the feed (per block with ``auto``
        and ``lp``, per span at the slowest F with ``cj`` and ``ca``).
    method : str
        A key of ``feedplan.planners.METHODS``.
    workers, progress, time_limit
        As for :func:`feedplan.plan`.
    **options
        Passed to the planner's ``plan_span``.

    Returns
    -------
    Plan
        Over the whole program (``plan.path`` is the joined composite); its
        ``diagnostics["spans"]`` holds each span's edges, vmax and planner diagnostics.

    Raises
    ------
    InvalidInputError
        Bad program, limits, method or workers.
    InfeasibleError
        Some spans cannot be planned (the message names each, with its G-code lines).
    TimeLimitError
        Planning ran over ``time_limit``.
    """
    path: Path
    if isinstance(program, list | tuple):
        path = join_passes(list(program))
    elif isinstance(program, Path):
        path = program
    else:
        raise InvalidInputError(
            f"program must be a Composite or a list of passes; got {type(program).__name__}"
        )
    return plan(path, limits, method, workers=workers, progress=progress,
                time_limit=time_limit, **options)
