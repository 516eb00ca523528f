"""A segment on which u is a cubic in time: constant u-dddot.

u(tau) = u_0 + s_0 tau + w_0 tau^2 / 2 + z tau^3 / 6, with (u_0, s_0, w_0) the
segment's start state and z = (w_1 - w_0) / T from its end state and duration T, so
the segment needs no constants of its own and maps from a span view to its program
like any other (:func:`feedplan.planners._view.remap_segment` scales the states).

On a straight piece traversed uniformly (r' constant) this is the motion of every
phase of a jerk-limited S-curve: every axis moves by x_k = x_k0 + r'_k (u - u_0), so
its jerk is r'_k z, its acceleration r'_k u-ddot. On a curved piece with z = w = 0 it
is a constant u-dot. The time at a u is the root of the cubic
(:func:`feedplan._cubic_time.time_at_position`, closed form), monotone on the segment
because u-dot >= 0 on it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from .._batched.forms import BatchForm, register_batch_form, stacked
from .._cubic_time import time_at_position
from ..arcs import Segment, State, register_segment_type


@register_segment_type
@dataclass(eq=False, repr=False)
class CubicArc(Segment):
    """u cubic in time from its start state, u-dddot = (end.w - start.w) / duration."""

    kind: ClassVar[str] = "cubic"

    @property
    def jerk(self) -> float:
        """u-dddot [1/s^3], constant on the segment."""
        T = self.duration
        return (self.end.w - self.start.w) / T if T > 0 else 0.0

    def _state(self, tau: np.ndarray):
        s0, w0, z = self.start.s, self.start.w, self.jerk
        u = self.u_start + tau * (s0 + tau * (w0 / 2 + tau * z / 6))
        u = np.minimum(np.maximum(u, self.u_start), self.u_end)
        return u, s0 + tau * (w0 + tau * z / 2), w0 + z * tau, np.full(tau.shape, z)

    def _time(self, u: np.ndarray) -> np.ndarray:
        tau, _ = time_at_position(self.u_start, self.start.s, self.start.w, self.jerk,
                                  self.duration, u)
        return tau


def cubic_phase(path: Any, control: str, t0: float, start: State, duration: float,
                jerk: float, end_u: float | None = None, end_w: float | None = None
                ) -> CubicArc:
    """The phase of u-dddot ``jerk`` for ``duration`` [s] from ``start`` at time ``t0``.

    ``end_u`` and ``end_w``, where given, replace the end state's u and u-ddot computed
    from the cubic (a phase that ends on a joint, or where u-ddot is zero by
    construction: the values the next phase starts from, exact)."""
    T, s0, w0 = duration, start.s, start.w
    u1 = start.u + T * (s0 + T * (w0 / 2 + T * jerk / 6))
    s1 = s0 + T * (w0 + T * jerk / 2)
    w1 = w0 + jerk * T
    end = State(u1 if end_u is None else end_u, s1, w1 if end_w is None else end_w)
    return CubicArc(path=path, control=control, t_start=t0, t_end=t0 + T,
                    u_start=start.u, u_end=end.u, start=start, end=end)


# ---------------------------------------------------------------------- batch form
@register_batch_form(CubicArc)
class CubicForm(BatchForm):
    """:class:`CubicArc`: the cubics of many segments in one pass."""

    def __init__(self, segments: list[Segment]) -> None:
        super().__init__(segments)
        self.u0, self.u1 = stacked(segments, "u_start"), stacked(segments, "u_end")
        self.s0 = np.array([g.start.s for g in segments])
        self.w0 = np.array([g.start.w for g in segments])
        self.z = np.array([g.jerk for g in segments])  # type: ignore[attr-defined]

    def state(self, rows: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, ...]:
        s0, w0, z = self.s0[rows], self.w0[rows], self.z[rows]
        u = self.u0[rows] + tau * (s0 + tau * (w0 / 2 + tau * z / 6))
        u = np.minimum(np.maximum(u, self.u0[rows]), self.u1[rows])
        return u, s0 + tau * (w0 + tau * z / 2), w0 + z * tau, z
