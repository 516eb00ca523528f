"""Pieces of trajectory and chains of them.

States of an arc at its local times and cuts of it, the state at a time on a chain,
s(u) on a trajectory and on the backward trajectories a forward connection may land
on (:class:`LandingSet`).
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass, field

import numpy as np

from ..._roots import solve_scalar
from ...arcs import AxisMotionArc, ConstantSpeedArc, Segment, SpeedArc, State


@dataclass
class Trajectory:
    """A chain of arcs in forward time on one path, with s(u) lookup."""

    arcs: list[Segment] = field(default_factory=list)

    def s_at(self, u: np.ndarray) -> np.ndarray:
        """s on the trajectory at u; +inf below the part it covers (no limit there)."""
        u = np.atleast_1d(u)
        starts = np.array([a.u_start for a in self.arcs])
        idx = np.clip(np.searchsorted(starts, u, side="right") - 1, 0, len(self.arcs) - 1)
        out = np.full(u.shape, np.inf)
        for i in np.unique(idx):
            m = (idx == i) & (u >= starts[0])
            arc = self.arcs[i]
            uu = np.clip(u[m], arc.u_start, arc.u_end)
            out[m] = _s_at_u(arc, uu)
        return out

    def s_at_one(self, u: float) -> float:
        """:meth:`s_at` at one u, in floats on jerk and acceleration arcs."""
        arcs = self.arcs
        if not u >= arcs[0].u_start:
            return np.inf
        i = min(max(bisect.bisect_right([a.u_start for a in arcs], u) - 1, 0), len(arcs) - 1)
        arc = arcs[i]
        return _s_at_u_one(arc, min(max(u, arc.u_start), arc.u_end))

    def arc_at(self, u: float) -> Segment | None:
        return next((a for a in self.arcs if a.u_start <= u <= a.u_end), None)


@dataclass
class Branch:
    """One backward trajectory in forward time: ``arcs`` lead to rest at the span end;
    the first ``n_run`` of them are the maximal-jerk run, up to the limit it crossed."""

    arcs: list[Segment]
    n_run: int

    def __post_init__(self) -> None:
        self.run = Trajectory(self.arcs[:self.n_run])
        self.lo, self.hi = self.arcs[0].u_start, self.arcs[self.n_run - 1].u_end


@dataclass
class LandingSet:
    """The backward trajectories a forward connection may land on (step 5).

    Each branch is a complete trajectory in forward time from some state to rest at
    the span end: the backward pass up to one of its maximal-jerk runs, with that run
    kept up to the limit it crossed (every point of it reaches rest at the end). The
    barrier of the forward pass is the upper envelope of the runs (the minimal-jerk
    back-off arcs between them bound nothing: a forward trajectory may pass above
    them with a lower u-ddot); +inf where no run covers u.
    """

    branches: list[Branch] = field(default_factory=list)

    def s_at(self, u: np.ndarray) -> np.ndarray:
        u = np.atleast_1d(u)
        out = np.full(u.shape, -np.inf)
        for b in self.branches:
            m = (u >= b.lo) & (u <= b.hi)
            if m.any():
                out[m] = np.maximum(out[m], b.run.s_at(u[m]))
        return np.where(out == -np.inf, np.inf, out)

    def s_at_one(self, u: float) -> float:
        """:meth:`s_at` at one u (the root solves' case)."""
        out = -np.inf
        for b in self.branches:
            if b.lo <= u <= b.hi:
                v = b.run.s_at_one(u)
                if v != v:  # NaN wins, as in np.maximum
                    return v
                out = max(out, v)
        return np.inf if out == -np.inf else out

    def branch_at(self, u: float, s: float) -> Branch | None:
        """The branch whose run at u is closest to ``s`` (the one a landing touched)."""
        best, gap = None, np.inf
        for b in self.branches:
            if b.lo <= u <= b.hi:
                d = abs(float(b.run.s_at(np.array([u]))[0]) - s)
                if d < gap:
                    best, gap = b, d
        return best


def _s_at_u(arc: Segment, u: np.ndarray) -> np.ndarray:
    """s on ``arc`` at parameter values u: one monotone solve (time), no second inversion."""
    if isinstance(arc, SpeedArc):
        return arc.feed / arc.path.speed(u)
    if isinstance(arc, ConstantSpeedArc):
        return np.full(np.shape(u), arc.speed)
    assert isinstance(arc, AxisMotionArc)  # the planner's arcs are of these three kinds
    tau = arc.time_at(u) - arc.t_start
    _, v, _ = arc.axis_motion(tau)
    x1 = arc.path.evaluate(u, 1)[:, arc.axis]
    out = np.where(u <= arc.u_start, arc.start.s, np.where(u >= arc.u_end, arc.end.s, 0.0))
    inside = (u > arc.u_start) & (u < arc.u_end)
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.where(inside, v / x1, out)
    return out


def _s_at_u_one(arc: Segment, u: float) -> float:
    """:func:`_s_at_u` at one u: in floats strictly inside a jerk or acceleration arc
    (the same operations: the time on the arc's cubic by the safeguarded Newton
    iteration of ``solve_monotone``), the array path elsewhere."""
    if (type(arc) is AxisMotionArc and arc.u_start < u < arc.u_end and arc.duration > 0
            and not arc._passages()):
        k = arc.axis
        x = arc.path._evaluate_axis(u, 0, "right", k)
        tau = solve_scalar(arc.position, arc.velocity, x, 0.0, arc.duration)
        tau = (arc.t_start + min(max(tau, 0.0), arc.duration)) - arc.t_start  # as time_at
        x1 = arc.path._evaluate_axis(u, 1, "right", k)
        if x1 != 0.0:
            return arc.velocity(tau) / x1
    return float(_s_at_u(arc, np.array([u]))[0])


def _arc_state(arc: Segment, tau: np.ndarray):
    return _arc_state_derivs(arc, tau)[:4]


def _arc_state_derivs(arc: Segment, tau: np.ndarray):
    """(u, s, w, z) of ``arc`` at local times ``tau`` (the stored start state at tau = 0)
    and ``path.derivatives(u)`` at that u (side "right") where the arc's closed form has
    evaluated it on its way (see ``Segment._state_derivs``), else None."""
    tau = np.atleast_1d(np.asarray(tau, dtype=float))
    u, s, w, z, d = arc._state_derivs(tau)
    if isinstance(arc, AxisMotionArc):
        m = tau == 0
        if m.any():
            u0 = u
            u = np.where(m, arc.start.u, u)
            s = np.where(m, arc.start.s, s)
            w = np.where(m, arc.start.w, w)
            if d is not None and not np.array_equal(u, u0):
                d = None  # derivatives at another u than the stored start's
    return u, s, w, z, d


def cut(arc: Segment, tau_lo: float, tau_hi: float) -> Segment:
    """The part of ``arc`` between local times tau_lo and tau_hi, with exact states."""
    if tau_lo == 0:  # the stored start (its state at tau = 0 is not needed)
        st_lo = arc.start
    else:
        lo = _arc_state(arc, np.array([tau_lo]))
        st_lo = State(float(lo[0][0]), float(lo[1][0]), float(lo[2][0]))
    hi = _arc_state(arc, np.array([tau_hi]))
    st_hi = State(float(hi[0][0]), float(hi[1][0]), float(hi[2][0]))
    t0 = arc.t_start + tau_lo
    t1 = arc.t_start + tau_hi
    if isinstance(arc, AxisMotionArc):
        x, v, a = arc.axis_motion(np.array([tau_lo]))
        return AxisMotionArc(arc.path, arc.control, t0, t1, st_lo.u, st_hi.u, st_lo, st_hi,
                             axis=arc.axis, x0=float(x[0]), v0=float(v[0]), a0=float(a[0]),
                             j=arc.j)
    if isinstance(arc, ConstantSpeedArc):
        return ConstantSpeedArc(arc.path, arc.control, t0, t1, st_lo.u, st_hi.u, st_lo,
                                st_hi, speed=arc.speed, axis=arc.axis)
    assert isinstance(arc, SpeedArc)  # the planner's arcs are of these three kinds
    return SpeedArc(arc.path, arc.control, t0, t1, st_lo.u, st_hi.u, st_lo, st_hi,
                    feed=arc.feed)


def _state_on(traj: list[Segment], t: float) -> tuple[int, float, State]:
    i = int(np.clip(np.searchsorted([a.t_start for a in traj], t, side="right") - 1, 0,
                    len(traj) - 1))
    arc = traj[i]
    tau = min(max(t - arc.t_start, 0.0), arc.duration)
    if tau == 0:
        return i, tau, arc.start
    u, s, w, _ = _arc_state(arc, np.array([tau]))
    return i, tau, State(float(u[0]), float(s[0]), float(w[0]))


def _truncate(traj: list[Segment], t: float) -> tuple[list[Segment], State]:
    i, tau, st = _state_on(traj, t)
    head = traj[:i]
    if tau > 0:
        head.append(cut(traj[i], 0.0, tau))
    return head, st


def _end_time(head: list[Segment]) -> float:
    return head[-1].t_end if head else 0.0


def _merge(segs: list[Segment]) -> list[Segment]:
    """Drop zero-length pieces (consecutive arcs of one control stay separate)."""
    return [s for s in segs if s.duration > 0]
