"""The product of a planner: a time-ordered chain of closed-form segments.

A :class:`Plan` is a ``searchsorted`` dispatcher over its segments. At a boundary
between two segments the later segment wins (its start state is used), except at
the very end of the plan. Where u-dot-dot jumps (FP_CA switching points) this means
``u_ddot(u)`` returns the value to the right of the switch.
"""

from __future__ import annotations

import json
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path as FsPath
from typing import Any

import numpy as np

from ._batched.table import SegmentTable
from ._files import output_path
from .arcs import Segment, segment_from_dict
from .chord_error import chord_errors_along
from .constraints import AccelerationBound, AxisVelocityBound, FeedBound, JerkBound
from .errors import InvalidInputError
from .kinematics import (
    SampleKinematics,
    axis_kinematics,
    kinematics_at,
    left_side_at_joints,
    left_side_indices,
)
from .limits import Limits, axis_name
from .methods import jerk_confined
from .paths.base import Path
from .paths.io import path_from_dict, path_to_dict
from .speed_caps import piece_feed_caps

PLAN_FORMAT = "feedplan-plan/1"


def _per_axis(peak: Any, ratios: np.ndarray) -> dict[str, float]:
    """The peak (``np.max`` or ``np.nanmax``) of each column of ``ratios``, shape
    (n, dim), by axis letter."""
    return {axis_name(k): float(peak(ratios[:, k])) for k in range(ratios.shape[1])}


@dataclass(frozen=True)
class AxisState:
    """Axis kinematics of a plan at given times (the result of :meth:`Plan.at_time`).

    For a scalar time each axis array has shape (dim,) and ``t``, ``u``, ``feed`` are
    floats; for times of shape (n,) the axis arrays have shape (n, dim) and the
    others (n,).

    Attributes
    ----------
    t : float or ndarray [s]
        The times asked for, clipped to [0, total_time] (at rest outside).
    u : float or ndarray
        Curve parameter.
    position : ndarray, shape (dim,) or (n, dim) [mm]
    velocity : ndarray [mm/s]
    acceleration : ndarray [mm/s^2]
    jerk : ndarray [mm/s^3]
    feed : float or ndarray [mm/s]
        Tangential speed |dr/dt|.
    """

    t: Any
    u: Any
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray
    feed: Any


@dataclass(eq=False)
class Plan:
    """A feedrate plan along ``path``.

    Attributes
    ----------
    segments : list of Segment
        Contiguous in time and in u, from t = 0, u = 0 to t = total_time, u = 1.
    method : str
        ``"auto"`` (per span FP_CJ's or the grid optimizer's plan, see
        ``diagnostics["spans"]``), ``"cj"`` (FP_CJ), ``"lp"`` (the grid optimizer) or
        ``"ca"`` (FP_CA).
    limits : Limits
    path : Path
    stops : tuple of float
        Parameter values where the plan comes to rest (the ends and every stop joint).
    diagnostics : dict
        Planner internals kept for figures: e.g. ``"forward"`` and ``"backward"``
        lists of segments per span (not serialized).
    """

    segments: list[Segment]
    method: str
    limits: Limits
    path: Path
    stops: tuple[float, ...] = (0.0, 1.0)
    diagnostics: dict[str, Any] = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        if not self.segments:
            raise InvalidInputError("a Plan needs at least one segment")
        self._t_edges = np.array([s.t_start for s in self.segments] + [self.segments[-1].t_end])
        self._u_edges = np.array([s.u_start for s in self.segments] + [self.segments[-1].u_end])

    # ----------------------------------------------------------------- time law
    @property
    def total_time(self) -> float:
        """Duration of the plan [s]."""
        return float(self._t_edges[-1])

    @property
    def duration(self) -> float:
        """Duration of the plan [s] (the same as :attr:`total_time`)."""
        return self.total_time

    def _index_t(self, t: np.ndarray) -> np.ndarray:
        i = np.searchsorted(self._t_edges, t, side="right") - 1
        return np.clip(i, 0, len(self.segments) - 1)

    def _index_u(self, u: np.ndarray) -> np.ndarray:
        i = np.searchsorted(self._u_edges, u, side="right") - 1
        return np.clip(i, 0, len(self.segments) - 1)

    def state_at_time(self, t: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(u, s, w, z) at times ``t`` [s]; each shape (n,). Vectorized over segments."""
        tt = np.atleast_1d(np.asarray(t, dtype=float))
        if np.any(~np.isfinite(tt)):
            raise InvalidInputError("t must be finite")
        tt = np.clip(tt, 0.0, self.total_time)
        u, s, w, z = self._segment_table().state(self._index_t(tt), tt)
        return u, s, w, z

    def __getstate__(self) -> dict[str, Any]:
        # (the table is derived: rebuilt on use, not sent to another process)
        return {k: v for k, v in self.__dict__.items() if k != "_table"}

    def _segment_table(self) -> SegmentTable:
        """The segments stacked for batched evaluation (built on first use: a plan and
        its segments do not change after it is made)."""
        table = self.__dict__.get("_table")
        if table is None:
            table = self.__dict__["_table"] = SegmentTable(self.segments)
        return table

    def at_time(self, t: Any) -> AxisState:
        """Axis position, velocity, acceleration and jerk, and the feed, at times ``t``.

        Parameters
        ----------
        t : float or array_like, shape (n,) [s]
            Times; clipped to [0, total_time] (the machine is at rest outside).

        Returns
        -------
        AxisState
            Axis arrays of shape (dim,) for a scalar ``t``, (n, dim) for an array;
            from the closed forms, by the same evaluation as :func:`feedplan.sample`
            (at a segment boundary the later segment wins; so does the next piece of
            the path at a joint the plan has reached).

        Raises
        ------
        InvalidInputError
            ``t`` not finite, or not 0- or 1-dimensional.
        """
        arr = np.asarray(t, dtype=float)
        if arr.ndim > 1:
            raise InvalidInputError(f"t must be a scalar or a 1-D array; got shape {arr.shape}")
        tt = np.atleast_1d(arr)
        if np.any(~np.isfinite(tt)):
            raise InvalidInputError("t must be finite")
        tt = np.clip(tt, 0.0, self.total_time)
        u, _, _, _, pos, vel, acc, jerk, feed = kinematics_at(self, tt)
        if arr.ndim == 0:
            return AxisState(float(tt[0]), float(u[0]), pos[0], vel[0], acc[0], jerk[0],
                             float(feed[0]))
        return AxisState(tt, u, pos, vel, acc, jerk, feed)

    def u_at(self, t: Any) -> np.ndarray | float:
        """Curve parameter at time t [s] (vectorized); exact inverse of :meth:`t_at`."""
        tt = np.atleast_1d(np.asarray(t, dtype=float))
        if np.any(~np.isfinite(tt)):
            raise InvalidInputError("t must be finite")
        tt = np.clip(tt, 0.0, self.total_time)
        # (state_at_time's u: the table skips what only the rates need)
        u = self._segment_table().u(self._index_t(tt), tt)
        return float(u[0]) if np.ndim(t) == 0 else u

    def t_at(self, u: Any) -> np.ndarray | float:
        """Time [s] at which the plan reaches parameter u (vectorized)."""
        uu = np.clip(np.atleast_1d(np.asarray(u, dtype=float)), 0.0, 1.0)
        out = self._segment_table().time_at(self._index_u(uu), uu)
        return float(out[0]) if np.ndim(u) == 0 else out

    def u_dot(self, u: Any) -> np.ndarray | float:
        """Parametric velocity du/dt [1/s] at u (vectorized)."""
        s = self.state_at_time(np.atleast_1d(self.t_at(u)))[1]
        return float(s[0]) if np.ndim(u) == 0 else s

    def u_ddot(self, u: Any) -> np.ndarray | float:
        """Parametric acceleration d2u/dt2 [1/s^2] at u; the right side wins at a jump."""
        w = self.state_at_time(np.atleast_1d(self.t_at(u)))[2]
        return float(w[0]) if np.ndim(u) == 0 else w

    # ----------------------------------------------------------------- reporting
    def peak_ratios(self, points_per_segment: int = 64) -> dict[str, Any]:
        """Peak |quantity| / limit per axis, from the closed forms on a dense time grid.

        Keys (each only when its bound is given): ``"feed"`` (float), ``"velocity"``,
        ``"acceleration"``, ``"jerk"`` (dicts by axis letter), ``"chord error"`` (the
        sagitta at the feed over delta, :func:`feedplan.chord_error.chord_error_at_feed`)
        and ``"feed cap"`` (feed over the cap of its piece, on a path with feed caps).
        """
        ts = np.concatenate(
            [np.linspace(s.t_start, s.t_end, points_per_segment) for s in self.segments]
        )
        u, s, w, z = self.state_at_time(ts)
        with np.errstate(invalid="ignore", over="ignore"):  # (the jerk here is not used:
            # an FP_CA plan's z is infinite where its u-ddot jumps; see below for FP_CJ)
            _, vel, acc, jerk, feed = axis_kinematics(self.path, u, s, w, z)
            left_side_at_joints(self, ts, u, s, w, z, vel, acc, jerk, feed)
        kin = SampleKinematics(u, s, w, z, vel, acc, jerk, feed)
        dim = self.path.dim
        out: dict[str, Any] = {}
        if self.limits.vmax is not None:
            out["feed"] = float(np.max(FeedBound(self.limits.vmax).ratios(self.path, kin)))
        V = self.limits.axis_velocity(dim)
        if V is not None:
            out["velocity"] = _per_axis(np.max, AxisVelocityBound(V).axis_ratios(kin))
        A = self.limits.acceleration(dim)
        if A is not None:
            out["acceleration"] = _per_axis(np.max, AccelerationBound(A).axis_ratios(kin))
        J = self.limits.jerk(dim)
        if J is not None and jerk_confined(self.method):
            # the jerk on interior points only: at a segment end on a VSC1 passage
            # (zero slope of the control axis) the third derivative of u is 0/0 in
            # closed form; the planner's final check samples the same way
            ti = np.concatenate([s.t_start + s.duration * np.linspace(1e-4, 1 - 1e-4,
                                                                      points_per_segment)
                                 for s in self.segments if s.duration > 0])
            ui, si, wi, zi = self.state_at_time(ti)
            _, vel_i, acc_i, jerk_i, feed_i = axis_kinematics(self.path, ui, si, wi, zi)
            left_side_at_joints(self, ti, ui, si, wi, zi, vel_i, acc_i, jerk_i, feed_i)
            kin_i = SampleKinematics(ui, si, wi, zi, vel_i, acc_i, jerk_i, feed_i)
            out["jerk"] = _per_axis(np.nanmax, JerkBound(J).axis_ratios(kin_i))
        # (the chord error here is the sagitta over delta, and the feed cap that of the
        # piece on the side the sample belongs to: not the guard's ratios)
        left = left_side_indices(self, ts, u)
        if self.limits.chord_error is not None:
            assert self.limits.period is not None  # chord_error comes with period (Limits)
            chord = chord_errors_along(self.path, u, feed, self.limits.period, left)
            out["chord error"] = float(np.max(chord) / self.limits.chord_error)
        caps = piece_feed_caps(self.path, u)
        if left.size:
            caps[left] = piece_feed_caps(self.path, u[left], "left")
        if np.any(np.isfinite(caps)):
            out["feed cap"] = float(np.max(feed / caps))
        return out

    def summary(self) -> dict[str, Any]:
        """Total time, count and duration of segments per control, peak limit ratios,
        and, for a plan whose spans say which construction they took (method
        ``"auto"``), per span: its u-range, the construction and both times."""
        count: Counter[str] = Counter()
        duration: dict[str, float] = {}  # (sums of floats: a Counter is typed for int counts)
        for s in self.segments:
            count[s.control] += 1
            duration[s.control] = duration.get(s.control, 0) + s.duration
        out = {
            "method": self.method,
            "total_time": self.total_time,
            "segments": len(self.segments),
            "controls": {c: {"count": count[c], "duration": duration[c]} for c in count},
            "peak_ratio": self.peak_ratios(),
        }
        spans = self.diagnostics.get("spans") or []
        if any(isinstance(d, dict) and "construction" in d for d in spans):
            edges = self.stops
            out["spans"] = [
                {"u": (float(edges[i]), float(edges[i + 1])) if i + 1 < len(edges) else None,
                 **{k: d.get(k) for k in ("construction", "time_cj", "time_lp", "cj_error")}}
                for i, d in enumerate(spans)]
        return out

    def __repr__(self) -> str:
        head = (f"Plan(method={self.method!r}, total_time={self.total_time:.6f} s, "
                f"{len(self.segments)} segments)")
        rows = [f"  {s!r}" for s in self.segments[:40]]
        if len(self.segments) > 40:
            rows.append(f"  ... {len(self.segments) - 40} more")
        return "\n".join([head, *rows])

    # ----------------------------------------------------------------- serialization
    def to_dict(self) -> dict[str, Any]:
        return {
            "format": PLAN_FORMAT,
            "method": self.method,
            "total_time": self.total_time,
            "limits": self.limits.to_dict(),
            "path": path_to_dict(self.path),
            "stops": list(self.stops),
            "segments": [s.to_dict() for s in self.segments],
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Plan:
        if not isinstance(data, dict) or data.get("format") != PLAN_FORMAT:
            raise InvalidInputError(
                f"plan JSON must have \"format\": \"{PLAN_FORMAT}\"; got "
                f"{data.get('format') if isinstance(data, dict) else type(data).__name__!r}"
            )
        path = path_from_dict(data["path"])
        segs = [segment_from_dict(path, d) for d in data["segments"]]
        return cls(segs, data["method"], Limits.from_dict(data["limits"]), path,
                   tuple(data.get("stops", (0.0, 1.0))))

    def save(self, file: str | FsPath) -> None:
        """Write the plan as JSON (``feedplan-plan/1``), creating the folder."""
        output_path(file).write_text(json.dumps(self.to_dict(), indent=1))


def load_plan(file: str | FsPath) -> Plan:
    """Read a plan written by :meth:`Plan.save`."""
    try:
        data = json.loads(FsPath(file).read_text())
    except FileNotFoundError:
        raise InvalidInputError(f"plan file not found: {file}") from None
    except json.JSONDecodeError as exc:
        raise InvalidInputError(f"plan file {file} is not valid JSON: {exc}") from None
    return Plan.from_dict(data)


def chain(plans_segments: list[list[Segment]]) -> list[Segment]:
    """Concatenate span segment lists, each starting at t = 0, into one time line."""
    out: list[Segment] = []
    t = 0.0
    for segs in plans_segments:
        for s in segs:
            out.append(s.shifted(t))
        t = out[-1].t_end
    return out
