"""Step 2.3, the back-off: the latest P whose minimal-jerk run touches a limit.

A continuous root on the trajectory; bisection on viability where that finds none,
and then where the critical run touches; the back-off onto a constant-speed jerk arc.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ...arcs import AxisMotionArc, ConstantSpeedArc, Segment
from ...errors import BudgetExceededError, InfeasibleError
from .._phase import SpanModel
from .budget import _check_budget
from .controls import _control_of, _starts_on_passage
from .margins import _MARGIN_LABELS, CSJ_LABEL, _margins
from .numerics import _domain_edge, _minimize, _quadratic_root_settled
from .runs import Outcome, run
from .tolerances import GRID, SETTLED_TOL, TRACK_SKIP
from .touch import PHI_CLEAR, _polish_touch, _Undefined
from .trajectory import LandingSet, _arc_state, _end_time, _state_on


def _touch_backoff(model, traj, out, barrier, t_anchor: float | None = None,
                   thorough: bool = False, min_q: float = -np.inf,
                   first: tuple[str, ...] | None = None):
    """Step 2.3 as a continuous root: the latest P whose minimal-jerk run just touches
    a limit. phi(t_P) = the first local minimum near the limit of the tracked margins
    along the run from P, relaxed on them (negative when the run crosses one); P solves
    phi = 0 by brentq after bracketing on a sample of the trajectory (its arc starts
    and points of the current run from ``t_anchor``). A run that crosses a limit not
    yet tracked makes phi undefined there; that limit is tracked in the next round
    (which the quick search starts at once: the latest touch lies past that point).
    Returns (head, arcs P..Q, touched label) or None; the caller then falls back to
    bisection on viability. A touch whose Q is not past ``min_q`` (the point the last
    back-off reached: no progress) counts as none found, so the thorough search runs."""
    # a quick search on the arc starts first; a thorough one (a sample of the current
    # run, and the edge of phi's domain) only when that finds nothing
    for deep in ((False, True) if thorough else (False,)):
        labels = first or (out.reason,)
        # the binding limit may be another one than the first crossed: a round per
        # limit that made phi undefined, at most one per margin label (2 per axis, the
        # feed, VSC2, the backward trajectory, the CSJ arcs) and the first
        for _ in range(2 * model.dim + 5):
            if not all(lb.startswith(_MARGIN_LABELS) for lb in labels):
                break
            found, seen = _touch_root(model, traj, out, barrier, labels,
                                      t_anchor if deep else None)
            if found is not None and found[1][-1].end.u > min_q:
                return found
            new = _untracked(seen, labels)
            if not new:
                break
            labels = labels + new
    return None


def _untracked(seen: list[str], labels: tuple[str, ...]) -> tuple[str, ...]:
    """The margin labels of ``seen`` (limits that made phi undefined) not among the
    tracked ``labels``: what the next round of the search tracks besides them."""
    return tuple(lb for lb in dict.fromkeys(seen)
                 if lb.startswith(_MARGIN_LABELS) and lb not in labels)


def _phi_value(o: Outcome) -> float:
    """phi of the back-off searches from the outcome of a run that tracks the limits
    searched: the first local minimum's value of their margins where the run reports
    one; raises _Undefined where the run crossed another limit first."""
    if o.kind == "tracked":
        return o.value
    if o.kind in ("stall", "end"):
        # no local minimum near the limit: the run crossed it (negative), or stays
        # clear of it; its lowest margin then keeps phi's slope for the root finder
        # where it is well clear (a lowest margin near 0 at the run's start is where
        # the run leaves that limit: PHI_CLEAR, 1, as before)
        v = float(o.value)
        return v if v < 0 or TRACK_SKIP < v < PHI_CLEAR else PHI_CLEAR
    raise _Undefined(o.reason)


def _touch_root(model: SpanModel, traj: list[Segment], out: Outcome,
                barrier: LandingSet | None, labels: tuple[str, ...], t_anchor: float | None
                ) -> tuple[Any, list[str]]:
    """(touch or None, labels of the limits that made phi undefined)."""
    memo: dict[float, tuple] = {}
    seen: list[str] = []

    def phi(t: float) -> float:
        if t not in memo:  # the sample and the bracket's polish share their ends
            _, _, st = _state_on(traj, t)
            memo[t] = run(model, st, t, -1, barrier, labels)
        return _phi_value(memo[t][1])

    def value(t: float) -> float:
        try:
            return phi(t)
        except _Undefined as exc:
            seen.append(exc.args[0] if exc.args else "")
            return float("nan")
        except BudgetExceededError:
            raise
        except InfeasibleError:  # a run that chatters between controls: no value here
            return float("nan")

    t_end = out.t
    cands = {_start_time(model, a) for a in traj if a.t_start < t_end}
    if t_anchor is not None and t_anchor < t_end:
        cands |= set(np.linspace(t_anchor, t_end, 13)[1:-1].tolist())
    cands |= _before_passages(model, traj, t_end)
    for a in traj:  # a constant-speed jerk arc is left anywhere along it (see CSJ_LABEL)
        if isinstance(a, ConstantSpeedArc) and a.t_start < t_end:
            cands |= set(np.linspace(a.t_start, min(a.t_end, t_end), 13)[1:-1].tolist())
    later_t, later_v = t_end, value(t_end)
    if barrier is not None and out.reason == "backward trajectory" and t_end in memo:
        # where the barrier was crossed on a long arc, the bracket of its start is
        # flat but near its end (the run from P reaches the barrier only there)
        guess = _landing_guess(out, barrier, memo[t_end][0])
        if guess is not None and traj[0].t_start < guess:
            cands.add(guess)
    for t in sorted(cands, reverse=True):
        if t_anchor is None and _untracked(seen, labels):
            # the quick search: a limit not tracked made phi undefined at a later
            # point, so the latest touch lies past a round that tracks it; the rest of
            # this sweep (each point a trial run) is not needed first
            return None, seen
        v = value(t)
        if v > 0 and not later_v > 0:
            lo, hi = t, later_t
            if np.isnan(later_v):
                if t_anchor is None:  # the quick search
                    later_t, later_v = t, v
                    continue
                # phi stops being defined inside the cell: its last defined point may
                # already be a crossing
                hi = _domain_edge(lambda x: not np.isnan(value(x)), lo, hi, 40)
                if not value(hi) <= 0:
                    later_t, later_v = t, v
                    continue
            try:
                got = _polish_touch(model, traj, barrier, labels, phi, memo, lo, hi)
            except _Undefined as exc:
                seen.append(exc.args[0] if exc.args else "")
                got = None
            except ValueError:
                got = None
            if got is not None:
                return got, seen
        later_t, later_v = t, v
    return None, seen


def _start_time(model: SpanModel, arc: Segment) -> float:
    """A bracketing time at the start of ``arc``; just inside it when it starts on a
    VSC1 passage of its own axis."""
    if _starts_on_passage(model, arc):
        return arc.t_start + 1e-4 * arc.duration
    return arc.t_start


def _before_passages(model: SpanModel, traj: list[Segment], t_end: float) -> set[float]:
    """Back-off candidates just before the start P* of each VSC1 passage arc of ``traj``,
    geometrically closer to P*: t = P* - d 10^-k, k = 1 .. 14, d the time to the arc
    start before it.

    P* is a separatrix of the minimal-jerk runs: from later points the run crosses the
    jerk limit of the turning axis before its turn, from earlier ones that of another
    axis; only from a window just before P* (its width shrinks exponentially with the
    run's length) do the runs switch to the other axis at a CASS right before the turn
    and pass it under that axis's jerk bound. A touch of a later limit by such a run is
    invisible to an evenly spaced sample."""
    span = model.u_b - model.u_a
    out: set[float] = set()
    starts = [a.t_start for a in traj]
    for i, a in enumerate(traj):
        if not isinstance(a, AxisMotionArc) or a.t_start >= t_end:
            continue
        if not any(abs(a.u_end - u0) <= 1e-9 * span for u0 in model.crit[a.axis]):
            continue
        prev = max((s for s in starts[:i] if s < a.t_start), default=None)
        if prev is None:
            continue
        d = a.t_start - prev
        out |= {a.t_start - d * 10.0**-k for k in range(1, 15) if a.t_start - d * 10.0**-k > prev}
    return out


#: bisection steps on viability before the latest viable point is solved as a root of
#: the critical run's touch (:func:`_critical_root`): its bracket is then 2^-12 of the
#: first one, across which a touch's margin is linear in the back-off time (the margin of
#: the run from a viable point 2^-k before it is ~3 x 2^-k on Example 1 and the helix,
#: measured), so that a few quadratic steps do what 38 more bisection steps did
ROOT_AFTER = 12


def _run_from(model, traj, t, barrier, track=None) -> Outcome:
    """The minimal-jerk run's outcome from time ``t`` of ``traj``."""
    _, _, st = _state_on(traj, t)
    return run(model, st, t, -1, barrier, track)[1]


def _bisect_backoff(model, traj, out, barrier, track):
    """(t_lo, t_hi): the latest viable time on ``traj`` before the crossing, bracketed.

    Bisection on viability; after ``ROOT_AFTER`` steps the latest viable point is solved
    as the root where the run from it just touches the limit the runs from t_hi cross
    (:func:`_critical_root`), and bisection goes on where that finds none (the boundary
    is then no touch: a VSC1 separatrix, see :func:`_before_passages`) or its root is not
    viable."""
    t_hi, reason = out.t, out.reason
    starts = sorted({a.t_start for a in traj if a.t_start < t_hi}, reverse=True)
    t_lo = None
    for cand in starts:
        o = _run_from(model, traj, cand, barrier, track)
        if o.kind != "violation":
            t_lo = cand
            break
        t_hi, reason = cand, o.reason
    if t_lo is None:
        raise InfeasibleError(
            f"FP_CJ: no viable back-off point before u = {out.state.u:.6g} ({out.reason})",
            step="back-off", u=out.state.u)
    for step in range(200):
        _check_budget(out.state.u)
        if t_hi - t_lo <= 4e-16 * max(1.0, t_hi):
            break
        if step == ROOT_AFTER and track is None:
            root = _critical_root(model, traj, barrier, reason, t_lo, t_hi)
            if root is not None and t_lo < root < t_hi:
                o = _run_from(model, traj, root, barrier)
                if o.kind != "violation":
                    return root, t_hi
                t_hi, reason = root, o.reason
        mid = 0.5 * (t_lo + t_hi)
        if mid <= t_lo or mid >= t_hi:
            break
        o = _run_from(model, traj, mid, barrier, track)
        if o.kind != "violation":
            t_lo = mid
        else:
            t_hi, reason = mid, o.reason
    return t_lo, t_hi


def _critical_root(model: SpanModel, traj: list[Segment], barrier: LandingSet | None,
                   label: str, lo: float, hi: float) -> float | None:
    """The back-off time in (lo, hi) whose minimal-jerk run just touches ``label`` (the
    limit the run from ``hi`` crosses; the run from ``lo`` is viable): the root of phi,
    the run's first local minimum of that margin with the margin relaxed
    (:func:`_phi_value`, as in :func:`_touch_root`), by quadratic steps. None where phi
    is not defined on the bracket's ends (another limit crossed first), has no sign
    change, or is not near 0 at lo (a jump, no touch: more than ``TRACK_SKIP``)."""
    if not label.startswith(_MARGIN_LABELS):
        return None
    memo: dict[float, Outcome] = {}

    def phi(t: float) -> float:
        if t not in memo:
            memo[t] = _run_from(model, traj, t, barrier, (label,))
        return _phi_value(memo[t])

    try:
        if not 0.0 < phi(lo) <= TRACK_SKIP:
            return None
        return _quadratic_root_settled(phi, lo, hi, 4e-16 * max(1.0, hi), SETTLED_TOL,
                                       PHI_CLEAR)
    except BudgetExceededError:
        raise
    except (_Undefined, ValueError, InfeasibleError):
        return None


def _touch_point(model: SpanModel, arcs: list[Segment], barrier: LandingSet | None,
                 label: str, t_cross: float):
    """Where the critical back-off run touches the limit ``label``.

    The late neighbour of the critical run crosses that limit at time ``t_cross``; the
    critical run touches it nearby. Returns (normalized margin, arc index, local time).
    """
    total = arcs[-1].t_end - arcs[0].t_start
    window = 0.25 * total
    best = (np.inf, 0, 0.0)
    span = model.u_b - model.u_a
    for i, arc in enumerate(arcs):
        # VSC1 of the control axis: the critical arc reaches x_k' = 0 with zero axis
        # velocity (its cubic is stationary there); the early neighbour ends just short
        if isinstance(arc, AxisMotionArc) and arc.t_end <= t_cross + window:
            for u0 in model.crit[arc.axis]:
                if abs(u0 - arc.u_end) <= 1e-3 * span:
                    return (0.0, i, arc.duration)
        if arc.duration <= 0 or arc.t_start > t_cross + window:
            continue
        c = _control_of(arc)
        tau = np.linspace(0.0, arc.duration, GRID)
        _, vi, labels, _ = _margins(model, arc, c, -1, tau, barrier)
        if label in labels:
            col = labels.index(label)
        else:  # a crossing found by the control choice: take the closest violation margin
            col = int(np.argmin(np.min(vi, axis=0)))
        m = vi[:, col]
        inwin = arc.t_start + tau <= t_cross + window
        m = np.where(inwin, m, np.inf)
        k = int(np.argmin(m))
        lo, hi = tau[max(k - 1, 0)], tau[min(k + 1, GRID - 1)]

        def f(x, col=col, arc=arc, c=c):
            return float(_margins(model, arc, c, -1, np.array([x]), barrier)[1][0, col])

        val, x = m[k], tau[k]
        if hi > lo:
            res = _minimize(f, lo, hi, 1e-14 * max(1.0, hi))
            if res.fun < val:
                val, x = res.fun, float(res.x)
        # VSC1: a non-control axis passes x_k' = 0 inside the arc, where its jerk
        # margin can jump; the touch is exactly there
        for kk in range(model.dim):
            for u0 in model.crit[kk]:
                if arc.u_start < u0 < arc.u_end and arc.t_start + tau[-1] >= 0:
                    t0 = float(arc.time_at(u0)[0]) - arc.t_start
                    for tt in (t0, min(t0 * (1 + 1e-12) + 1e-15, arc.duration)):
                        if arc.t_start + tt <= t_cross + window and f(tt) < val:
                            val, x = f(tt), tt
        if val < best[0]:
            best = (val, i, float(x))
    return best


def _csj_backoff(model: SpanModel, traj, out: Outcome, barrier, t_anchor: float,
                 progress: float, minus: list[Segment] | None, t_lo: float):
    """A P later than ``t_lo`` whose minimal-jerk run reaches the constant-speed jerk
    arc tangentially (see CSJ_LABEL), from where the maximal-jerk run goes on along it;
    or None. Searched only on cubic spans, on a sample of the current run: where no
    touch of a limit is found (t_lo the latest viable point, and only when the run from
    it, ``minus``, comes near that arc: u-dot above 0.8 s* somewhere), and where the
    touch found led into a dead end (``minus`` None)."""
    if not model.csj_arcs or (minus is not None and not minus):
        return None
    if minus is not None:
        ends = [a.end for a in minus]
        x3 = model.path.evaluate(np.array([q.u for q in ends]), 3)
        if not np.max(np.array([q.s for q in ends]) / model.csj_speed(x3)) >= 0.8:
            return None
    got = _touch_backoff(model, traj, out, barrier, t_anchor, True, progress,
                         first=(CSJ_LABEL,))
    if got is None or got[2] != CSJ_LABEL or _end_time(got[0]) <= t_lo:
        return None
    if got[0] and isinstance(got[0][-1], ConstantSpeedArc):
        return None  # a P on that arc itself would only come back to it
    return got


def _landing_guess(out: Outcome, barrier: LandingSet, arcs: list[Segment]) -> float | None:
    """The back-off time P expected for a landing on the backward trajectory that the
    run crossed at ``out``: :func:`tangent_backoff` on the slopes (u-ddot) and u-jerks
    there, of the trajectory, the barrier, and the minimal-jerk run from the crossing
    (``arcs``, the run phi made there). A sweep candidate: the sweep otherwise starts
    the landing's bracket at the last arc's start, across a long speed arc where phi is
    flat but near its end."""
    st = out.state
    branch = barrier.branch_at(st.u, st.s)
    seg = branch.run.arc_at(st.u) if branch is not None else None
    if seg is None or not arcs:
        return None
    _, _, w_b, z_b = (float(q[0]) for q in seg.state(seg.time_at(st.u)))
    z = float(_arc_state(arcs[0], np.array([0.0]))[3][0])
    d = tangent_backoff(w_b - st.w, z_b, z)
    return None if d is None else out.t - d


def tangent_backoff(dw: float, z_b: float, z: float) -> float | None:
    """How long d before a crossing a run of jerk ``z`` must leave a trajectory to
    touch the barrier it crossed, in a second-order model in time about the crossing
    (x = t - t_c): the trajectory s_c + w x, the barrier s_c + (w + dw) x + z_b x^2 / 2,
    the run from x = -d with the trajectory's state, s_c + w x + z (x + d)^2 / 2. They
    touch at x > 0 where values and slopes agree: z (x + d) = dw + z_b x and
    z (x + d)^2 / 2 = dw x + z_b x^2 / 2, so z_b (z_b - z) x^2 + 2 dw (z_b - z) x
    + dw^2 = 0 (its least positive root) and d = (dw + z_b x) / z - x. None where the
    model has no touch (the barrier not below the trajectory's slope, z not negative)."""
    if not (z < 0 and dw < 0 and math.isfinite(z_b)):
        return None
    a, b, c = z_b * (z_b - z), 2.0 * dw * (z_b - z), dw * dw
    if a == 0.0:
        xs = [-c / b] if b != 0.0 else []
    else:
        disc = b * b - 4.0 * a * c
        root = math.sqrt(disc) if disc >= 0 else float("nan")
        xs = [(-b - root) / (2.0 * a), (-b + root) / (2.0 * a)]
    xs = [x for x in xs if x > 0]
    if not xs:
        return None
    x = min(xs)
    d = (dw + z_b * x) / z - x
    return d if math.isfinite(d) and d > 0 else None
