"""A run: the greedy rule of one mode, followed from a state until an event ends it.

Mode ``+`` takes the maximal u-jerk, ``-`` the minimal; one arc per control, until the
span ends, the run stalls or a limit would be crossed (:func:`run`, :class:`Outcome`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...arcs import AxisMotionArc, Segment, State
from ...errors import InfeasibleError
from ...limits import axis_name
from .._phase import Control, SpanModel
from .budget import _check_budget
from .controls import build_arc, decide
from .events import scan
from .margins import VSC2_LABEL, _vsc2_margin
from .tolerances import MAX_EVENTS, TRACK_SKIP
from .trajectory import LandingSet, cut


@dataclass
class Outcome:
    """How a run ended: 'end', 'stall' or 'violation' (with the margin that crossed)."""

    kind: str
    state: State
    t: float
    reason: str = ""
    value: float = float("nan")


def run(model: SpanModel, st: State, t0: float, mode: int, barrier: LandingSet | None,
        track: tuple[str, ...] | None = None, first: Control | None = None,
        relax_control: bool = True, follow: bool = False):
    """Follow the greedy rule of ``mode`` from ``st`` until the span ends, it stalls or
    a limit would be crossed. Returns (arcs, Outcome).

    With ``track``, that violation margin is not an event; the run ends ('tracked') at
    its first local minimum, reporting the minimum's value (see :func:`scan`)."""
    arcs: list[Segment] = []
    ign = track if relax_control else None
    c = first if first is not None else decide(model, st, mode, ignore=ign)
    t = t0
    low = np.inf  # running minimum of the tracked margin (grid values)
    for _ in range(MAX_EVENTS):
        _check_budget(st.u)
        if isinstance(c, str):
            return arcs, Outcome("violation", st, t, c, value=low)
        if mode < 0 and st.s <= 1e-15 * model.s_scale and st.w <= 0:
            return arcs, Outcome("stall", st, t, value=low)
        arc, tau_max, why = build_arc(model, c, st, t)
        ev = scan(model, arc, tau_max, why, c, mode, barrier, track, follow,
                  departing=not arcs)  # still at the run's start point
        if ev.kind != "tracked" and np.isfinite(ev.value):
            low = min(low, ev.value)
        if ev.tau > 0:
            piece = cut(arc, 0.0, ev.tau)
            arcs.append(piece)
            st, t = piece.end, piece.t_end
            if not (np.isfinite(st.s) and np.isfinite(st.w)) or st.s > 1e6 * model.s_scale:
                # an arc that reaches x_k' = 0 with a non-zero axis velocity ends at
                # infinite u-dot: a jerk bound is crossed there (no continuation)
                axis = arc.axis if isinstance(arc, AxisMotionArc) else 0
                return arcs[:-1], Outcome("violation", piece.start, piece.t_start,
                                          f"VLS1 ({axis_name(axis)} jerk)")
        if ev.kind == "end":
            return arcs, Outcome("end", st, t, value=low)
        if ev.kind == "tracked":
            return arcs, Outcome("tracked", st, t, value=ev.value)
        if ev.kind == "stall":
            if st.s > 1e-6 * model.s_scale and isinstance(arc, AxisMotionArc):
                # the axis turned exactly where x_k' = 0: a VSC1 passage, not a rest;
                # only the passage search continues through it (as a jerk crossing here)
                return arcs, Outcome("violation", st, t, f"VLS1 ({axis_name(arc.axis)} jerk)")
            return arcs, Outcome("stall", st, t, value=low)
        if ev.kind in ("violation", "barrier", "crit"):
            return arcs, Outcome("violation", st, t, ev.reason or ev.kind)
        if ev.kind == "switch":
            x1 = float(model.path.evaluate(st.u, 1)[ev.axis])
            c = Control("J", ev.axis, mode * (1 if x1 > 0 else -1))
            continue
        if ev.kind == "break" and track and VSC2_LABEL in track:
            # VSC2 tracked: the run's margin at the breakpoint is the width of the jerk
            # interval past it (x_k''' jumps there); one well clear is passed over
            m = _vsc2_margin(model, st)
            if m <= TRACK_SKIP:
                return arcs, Outcome("tracked", st, t, value=m)
        c = decide(model, st, mode, ignore=ign)  # accel / feed bound reached, or a breakpoint
        if isinstance(c, str):
            if ev.kind == "break":
                return arcs, Outcome("violation", st, t, VSC2_LABEL)
            return arcs, Outcome("violation", st, t, ev.reason or c)
    raise InfeasibleError(f"FP_CJ: more than {MAX_EVENTS} events in one run near u = {st.u:.6g}",
                          step="run", u=st.u)
