"""Phase-space formulas: axis velocity, acceleration and jerk from (u, s, w, z).

With s = du/dt, w = d2u/dt2, z = d3u/dt3 and primes d/du, for every axis k:

* v_k = x_k' s
* a_k = x_k'' s^2 + x_k' w
* j_k = x_k''' s^3 + 3 x_k'' s w + x_k' z  (the paper's eq. 9 is garbled in the text;
  this is its correct form, consistent with eq. 8)
* feed v = sigma s with sigma = |r'(u)|
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from .paths.base import Path

if TYPE_CHECKING:  # pragma: no cover
    from .plan import Plan

#: Samples evaluated per block (the closed forms run on arrays that fit in cache).
CHUNK = 65536


def axis_kinematics(path: Path, u, s, w, z, side: str = "right",
                    derivs: np.ndarray | None = None):
    """Axis position, velocity, acceleration, jerk, each shape (n, dim), and feed (n,).

    Units: mm, mm/s, mm/s^2, mm/s^3; feed in mm/s. ``derivs``: ``path.derivatives(u,
    side)`` when the caller has it, shape (4, n, dim).
    """
    u = np.atleast_1d(np.asarray(u, dtype=float))
    s = np.atleast_1d(np.asarray(s, dtype=float))[:, None]
    w = np.atleast_1d(np.asarray(w, dtype=float))[:, None]
    z = np.atleast_1d(np.asarray(z, dtype=float))[:, None]
    d = path.derivatives(u, side) if derivs is None else derivs
    x0, x1, x2, x3 = d[0], d[1], d[2], d[3]
    vel = x1 * s
    acc = x2 * s**2 + x1 * w
    jerk = x3 * s**3 + 3 * x2 * s * w + x1 * z
    feed = np.linalg.norm(x1, axis=1) * s[:, 0]
    return x0, vel, acc, jerk, feed


@dataclass(frozen=True, eq=False)
class SampleKinematics:
    """The states and axis kinematics of samples of a plan, as the bounds read them.

    Attributes
    ----------
    u, s, w, z : ndarray, shape (n,)
        u and its time derivatives u-dot [1/s], u-ddot [1/s^2], u-dddot [1/s^3].
    velocity, acceleration, jerk : ndarray, shape (n, dim)
        Per axis [mm/s, mm/s^2, mm/s^3].
    feed : ndarray, shape (n,)
        |dr/dt| [mm/s].
    derivs : ndarray, shape (4, n, dim), or None
        ``path.derivatives(u)`` where the samples were taken on one side ("right").
    """

    u: np.ndarray
    s: np.ndarray
    w: np.ndarray
    z: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray
    feed: np.ndarray
    derivs: np.ndarray | None = None

    @classmethod
    def of(cls, path: Path, u, s, w, z) -> SampleKinematics:
        """The kinematics of states (u, s, w, z) on ``path`` (right side at a joint)."""
        d = path.derivatives(np.atleast_1d(np.asarray(u, dtype=float)))
        _, vel, acc, jerk, feed = axis_kinematics(path, u, s, w, z, derivs=d)
        return cls(u, s, w, z, vel, acc, jerk, feed, d)


def left_side_indices(plan: Any, t, u) -> np.ndarray:
    """Indices of the samples that sit on a path breakpoint before the plan has arrived
    there (u is rounded to the breakpoint): they belong to the piece on the left.

    ``plan``: a :class:`~feedplan.plan.Plan` (its path and ``t_at``); ``t``, ``u`` the
    samples' times and parameters, each shape (n,)."""
    bp = np.asarray(plan.path.breakpoints, dtype=float)
    if bp.size == 0:
        return np.empty(0, dtype=int)
    j = np.clip(np.searchsorted(bp, u), 0, bp.size - 1)
    on = np.nonzero(u == bp[j])[0]
    if on.size == 0:
        return on
    arrival = np.atleast_1d(plan.t_at(u[on]))
    return on[t[on] < arrival]


def left_side_at_joints(plan: Any, t, u, s, w, z, vel, acc, jerk, feed) -> None:
    """Samples that sit on a path breakpoint before the plan has arrived there (u is
    rounded to the breakpoint) belong to the piece on the left: re-evaluate them with
    ``side="left"`` (in place). Samples at or after the arrival keep the right side.

    ``plan``: a :class:`~feedplan.plan.Plan` (its path and ``t_at``); ``t``, ``u`` ...
    ``z`` the samples' times and states, ``vel`` ... ``feed`` their kinematics from
    :func:`axis_kinematics` (right side), overwritten where the left side applies
    (:func:`left_side_indices`)."""
    m = left_side_indices(plan, t, u)
    if m.size == 0:
        return
    _, v2, a2, j2, f2 = axis_kinematics(plan.path, u[m], s[m], w[m], z[m], side="left")
    vel[m], acc[m], jerk[m], feed[m] = v2, a2, j2, f2


def kinematics_at(plan: Plan, t: np.ndarray) -> tuple[np.ndarray, ...]:
    """(u, s, w, z, position, velocity, acceleration, jerk, feed) at times ``t`` [s].

    ``t`` : ndarray, shape (n,), within [0, total_time]. The plan's rule at a segment
    boundary (the later segment wins), and a sample on a path breakpoint before the
    plan arrives there takes the left piece (see :func:`left_side_at_joints`). Axis
    arrays have shape (n, dim); the others (n,).
    """
    n, dim = t.size, plan.path.dim
    u, s, w, z = (np.empty(n) for _ in range(4))
    pos, vel, acc, jerk = (np.empty((n, dim)) for _ in range(4))
    feed = np.empty(n)
    for a in range(0, n, CHUNK):  # blocks that stay in cache: ~1.5x faster than one pass
        b = min(a + CHUNK, n)
        u[a:b], s[a:b], w[a:b], z[a:b] = plan.state_at_time(t[a:b])
        pos[a:b], vel[a:b], acc[a:b], jerk[a:b], feed[a:b] = axis_kinematics(
            plan.path, u[a:b], s[a:b], w[a:b], z[a:b])
    left_side_at_joints(plan, t, u, s, w, z, vel, acc, jerk, feed)
    return u, s, w, z, pos, vel, acc, jerk, feed
