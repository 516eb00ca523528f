"""Step 5, the connection: the forward pass lands on a backward trajectory.

The latest P whose minimal-jerk run lands tangentially on a branch of the backward
pass, and the plan continued on that branch.
"""

from __future__ import annotations

import numpy as np

from ...arcs import Segment, State
from .._phase import SpanModel
from .numerics import _domain_edge, _minimize
from .runs import Outcome, run
from .touch import _polish_touch, _Undefined
from .trajectory import LandingSet, _arc_state, _state_on, cut


def _landing_backoff(model: SpanModel, traj: list[Segment], t_anchor: float, out: Outcome,
                     targets: LandingSet):
    """Step 5 onto a branch of the backward pass: the latest P on the current run whose
    minimal-jerk run lands tangentially on a branch. phi(t_P) = the first local minimum
    of the margin to the branches along the run (other limits stay limits); its latest
    sign change on a sample of the run is polished with brentq. Returns (head, arcs
    P..Q, 'backward trajectory') or None."""
    labels = ("backward trajectory",)
    memo: dict[float, tuple] = {}

    def phi(t: float) -> float:
        # the whole minimal-jerk run from P (the branches are no limit for it), and
        # the lowest margin to the branches along it, located to round-off
        _, _, st = _state_on(traj, t)
        arcs, o = run(model, st, t, -1, targets, labels, follow=True)
        # the last local minimum of the margin to the branches along the run: the
        # landing is the run's last contact with them (it may pass above a branch
        # earlier: the branches bound nothing)
        pts: list[tuple[int, float]] = []  # (arc index, local time) of a dense sample of the run
        for i, a in enumerate(arcs):
            if a.duration <= 0:
                continue
            n = int(np.clip(400 * abs(a.u_end - a.u_start) / (model.u_b - model.u_a), 17, 401))
            for x in np.linspace(0.0, a.duration, n)[(1 if pts else 0):]:
                pts.append((i, float(x)))
        if not pts:
            raise _Undefined("empty run")
        uu = np.empty(len(pts))
        ss = np.empty(len(pts))
        for i in {p[0] for p in pts}:
            sel = [k for k, p in enumerate(pts) if p[0] == i]
            u_i, s_i, _, _ = _arc_state(arcs[i], np.array([pts[k][1] for k in sel]))
            uu[sel], ss[sel] = u_i, s_i
        m = (targets.s_at(uu) - ss) / model.s_scale
        fin = np.isfinite(m)
        mins = [k for k in range(1, len(m) - 1)
                if fin[k] and m[k] <= m[k - 1] and m[k] < m[k + 1]]
        if not mins:
            raise _Undefined("no branch is reached")
        k = mins[-1]
        i, x = pts[k]
        val = float(m[k])
        a = arcs[i]

        def f(x, a=a):
            u1, s1, _, _ = _arc_state(a, np.array([x]))
            return float((targets.s_at(u1) - s1)[0]) / model.s_scale

        lo_x = pts[k - 1][1] if pts[k - 1][0] == i else 0.0
        hi_x = pts[k + 1][1] if pts[k + 1][0] == i else a.duration
        if hi_x > lo_x:
            res = _minimize(f, lo_x, hi_x, 1e-15 * max(1.0, a.duration))
            if res.fun < val:
                val, x = float(res.fun), float(res.x)
        if o.kind == "violation" and i == len(arcs) - 1 and x >= arcs[i].duration * (1 - 1e-9):
            raise _Undefined(o.reason)  # still approaching a branch when a limit is crossed
        q_arcs = arcs[:i] + ([cut(arcs[i], 0.0, x)] if x > 0 else [])
        memo[t] = (q_arcs, Outcome("tracked", q_arcs[-1].end if q_arcs else st,
                                   q_arcs[-1].t_end if q_arcs else t, value=val))
        return val

    def value(t: float) -> float:
        """phi, NaN where it is not defined (the domain need not be an interval)."""
        try:
            return phi(t)
        except _Undefined:
            return float("nan")

    def defined(t: float) -> bool:
        return not np.isnan(value(t))

    ts = np.linspace(t_anchor, out.t, 25)
    vals = [value(float(tt)) for tt in ts]
    for i in range(len(ts) - 1, 0, -1):
        lo, hi = float(ts[i - 1]), float(ts[i])
        if not vals[i - 1] > 0 and not np.isnan(vals[i]):
            continue
        if np.isnan(vals[i]) and not np.isnan(vals[i - 1]):
            # phi stops being defined inside the cell: its last defined point may
            # already be a crossing
            hi = _domain_edge(defined, lo, hi, 60)
            if not value(lo) > 0 >= value(hi):
                # the sign change may sit in the narrow defined end of the cell
                sub = np.linspace(lo, hi, 17)
                sv = [value(float(x)) for x in sub]
                cells = [c for c in range(16) if sv[c] > 0 >= sv[c + 1]]
                if not cells:
                    continue
                lo, hi = float(sub[cells[-1]]), float(sub[cells[-1] + 1])
        elif np.isnan(vals[i]) or not vals[i] <= 0:
            continue
        try:
            got = _polish_touch(model, traj, targets, labels, phi, memo, lo, hi)
        except (_Undefined, ValueError):
            continue
        if got is not None:
            return got
    return None


def _on_barrier(barrier: LandingSet | None, st: State) -> bool:
    """Whether a run of the backward pass covers ``st.u`` (then the touch of a back-off
    whose closest limit is the barrier is the landing: on a symmetric path both passes
    reach the same VSC1 passage); the touch may also be a VSC1 passage off every run."""
    return barrier is not None and barrier.branch_at(st.u, st.s) is not None


def _land(traj: list[Segment], backward: list[Segment]) -> list[Segment]:
    """Continue ``traj`` on the backward trajectory from the landing point onward."""
    q = traj[-1].end
    starts = np.array([a.u_start for a in backward])
    i = int(np.clip(np.searchsorted(starts, q.u, side="right") - 1, 0, len(backward) - 1))
    arc = backward[i]
    tau = float(arc.time_at(q.u)[0]) - arc.t_start
    first = cut(arc, tau, arc.duration)
    dt = traj[-1].t_end - first.t_start
    tail = [first.shifted(dt)] + [a.shifted(dt) for a in backward[i + 1:]]
    return traj + tail
