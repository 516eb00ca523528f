"""Batch forms of the segment classes that are closed form in time: constant-speed and
speed arcs, and the grid optimizer's station and rest arcs."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from ..arcs import ConstantSpeedArc, Segment, SpeedArc, speed_arc_rates
from ..planners._timelaw import RestArc, StationArc, _linear_state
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


@register_batch_form(RestArc)
class RestForm(BatchForm):
    """:class:`~feedplan.planners._timelaw.RestArc`: the quintic from or into rest."""

    def __init__(self, segments: list[Segment]) -> None:
        super().__init__(segments)
        self.u_start, self.u_end = stacked(segments, "u_start"), stacked(segments, "u_end")
        self.into = stacked(segments, "into_rest", bool)
        self.coef = SimpleNamespace(**{c: stacked(segments, c) for c in ("c3", "c4", "c5")})
        # duration, span and the powers of the duration as the arc's own Python floats
        self.T = np.array([s.duration for s in segments])
        self.du = np.array([s.u_end - s.u_start for s in segments])
        self.T2 = np.array([s.duration**2 for s in segments])
        self.T3 = np.array([s.duration**3 for s in segments])

    def state(self, rows: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, ...]:
        T, du, into = self.T[rows], self.du[rows], self.into[rows]
        u0, u1 = self.u_start[rows], self.u_end[rows]
        coef = SimpleNamespace(**{k: v[rows] for k, v in vars(self.coef).items()})
        q = np.where(into, 1.0 - tau / T, tau / T)

        def P(order: int) -> np.ndarray:
            return RestArc._P(coef, q, order)  # type: ignore[arg-type]

        P0 = P(0)
        u = np.where(into, u1 - du * P0, u0 + du * P0)
        sg = np.where(into, -1.0, 1.0)
        return (np.clip(u, u0, u1), du * P(1) / T, sg * du * P(2) / self.T2[rows],
                du * P(3) / self.T3[rows])


@register_batch_form(StationArc)
class StationForm(BatchForm):
    """:class:`~feedplan.planners._timelaw.StationArc`: its intervals' linear-ODE forms.

    The rows' station tables are concatenated; a sample's interval is found by one
    search over keys (row, local time), as complex numbers (numpy orders them by real,
    then imaginary part), which is each row's own ``searchsorted`` of its times."""

    def __init__(self, segments: list[Segment]) -> None:
        super().__init__(segments)
        segs: list[StationArc] = segments  # type: ignore[assignment]
        sizes = np.array([s.gamma.size for s in segs], dtype=np.intp)
        self.m = sizes
        self.first = np.r_[0, np.cumsum(sizes + 1)[:-1]]  # row's first station
        self.first_interval = np.r_[0, np.cumsum(sizes)[:-1]]
        self.times = np.concatenate([s.times for s in segs])
        self.keys = np.repeat(np.arange(len(segs), dtype=float), sizes + 1) + 1j * self.times
        self.knots_u = np.concatenate([s.knots_u for s in segs])
        self.rates = np.concatenate([s.rates for s in segs])
        self.accels = np.concatenate([s.accels for s in segs])
        self.gamma = np.concatenate([s.gamma for s in segs])
        self.c = np.array([s.u_end - s.u_start for s in segs])

    def state(self, rows: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, ...]:
        first = self.first[rows]
        found = np.searchsorted(self.keys, rows + 1j * tau, side="right") - first
        i = np.clip(found - 1, 0, self.m[rows] - 1)
        st, gi = first + i, self.first_interval[rows] + i
        c = self.c[rows]
        y, sd, w, z = _linear_state(c * self.rates[st], c * self.accels[st], self.gamma[gi],
                                    tau - self.times[st])
        u = self.knots_u[st] + y
        return np.clip(u, self.knots_u[st], self.knots_u[st + 1]), sd, w, z
