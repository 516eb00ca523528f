"""Batch forms of the segment classes of :mod:`feedplan.arcs` that are closed form in
time: constant-speed and speed arcs. (The grid optimizer's station and rest arcs have
theirs in :mod:`feedplan.planners._timelaw`, with the classes.)"""

from __future__ import annotations

import numpy as np

from ..arcs import ConstantSpeedArc, Segment, SpeedArc, speed_arc_rates
from .forms import BatchForm, register_batch_form, stacked


@register_batch_form(ConstantSpeedArc)
class ConstantSpeedForm(BatchForm):
    """:class:`~feedplan.arcs.ConstantSpeedArc`: u = u_start + speed tau."""

    def __init__(self, segments: list[Segment]) -> None:
        super().__init__(segments)
        self.u_start, self.u_end = stacked(segments, "u_start"), stacked(segments, "u_end")
        self.speed = stacked(segments, "speed")

    def state(self, rows: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, ...]:
        u0, speed = self.u_start[rows], self.speed[rows]
        u = np.clip(u0 + speed * tau, u0, self.u_end[rows])
        zero = np.zeros(u.shape)
        return u, speed, zero, zero.copy()


@register_batch_form(SpeedArc)
class SpeedForm(BatchForm):
    """:class:`~feedplan.arcs.SpeedArc`: arc length linear in time. u from the arc
    length is found per arc (the path's inversion may be an iteration of its own, whose
    one-point form rounds differently); the rates for all samples at once."""

    def __init__(self, segments: list[Segment]) -> None:
        super().__init__(segments)
        self.u_start, self.u_end = stacked(segments, "u_start"), stacked(segments, "u_end")
        self.feed = stacked(segments, "feed")
        # (Python floats' ** as the arc's own speed_arc_state)
        self.feed2 = np.array([s.feed**2 for s in segments])  # type: ignore[attr-defined]
        self.L0 = np.array([float(self.path.arc_length_at(s.u_start)) for s in segments])

    def state(self, rows: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, ...]:
        length = self.L0[rows] + self.feed[rows] * tau
        u = np.empty(tau.shape)
        cuts = np.flatnonzero(np.diff(rows)) + 1
        for a, b in zip(np.r_[0, cuts], np.r_[cuts, rows.size], strict=True):
            u[a:b] = self.path.u_at_arc_length(length[a:b])
        u = np.clip(u, self.u_start[rows], self.u_end[rows])
        return (u, *speed_arc_rates(self.path.derivatives(u), self.feed[rows],
                                    self.feed2[rows]))
