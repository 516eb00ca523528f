"""Line, circular Arc and Helix: constant-speed paths with closed-form derivatives.

All three have |r'(u)| constant, so arc length and its inverse are closed forms
(L(u) = length * u). Angles are in radians; lengths in mm.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .._validate import as_finite_array, as_finite_float, as_positive_float
from ..errors import InvalidInputError
from .base import Path, checked_arc_length

#: a Helix plane -> its axes (the circle's first and second, then the linear one)
PLANE_AXES = {"xy": (0, 1, 2), "yz": (1, 2, 0), "zx": (2, 0, 1)}


class _ConstantSpeed(Path):
    """A path with constant parametric speed: closed-form arc length and inverse."""

    _speed: float

    def arc_length(self, u0: float = 0.0, u1: float = 1.0) -> float:
        return self._speed * (float(u1) - float(u0))

    @property
    def length(self) -> float:
        return self._speed

    def arc_length_at(self, u: Any) -> np.ndarray:
        return self._speed * np.clip(np.asarray(u, dtype=float), 0.0, 1.0)

    def u_at_arc_length(self, s: Any) -> np.ndarray:
        L = self._speed
        ss = checked_arc_length(s, L)
        return np.clip(ss / L, 0.0, 1.0)


class Line(_ConstantSpeed):
    """Straight segment r(u) = p0 + u (p1 - p0), u in [0, 1] [mm].

    Parameters
    ----------
    p0, p1 : array_like, shape (dim,) [mm]
        Start and end points; ``dim = len(p0)`` (any dim >= 1). They must differ.
    """

    def __init__(self, p0: Any, p1: Any):
        self.p0 = as_finite_array("Line p0", p0, ndim=1)
        self.p1 = as_finite_array("Line p1", p1, ndim=1)
        if self.p0.size == 0 or self.p0.shape != self.p1.shape:
            raise InvalidInputError(
                f"Line p0 and p1 must have the same number (>= 1) of coordinates; got "
                f"{self.p0.size} and {self.p1.size}"
            )
        self.dim = self.p0.size
        self.breakpoints = np.empty(0)
        self._delta = self.p1 - self.p0
        self._speed = float(np.linalg.norm(self._delta))
        if self._speed == 0.0:
            raise InvalidInputError(
                f"Line: zero-length curve (p0 == p1 == {self.p0.tolist()}); a tool path "
                f"must have nonzero length"
            )

    def _evaluate(self, u: np.ndarray, order: int, side: str) -> np.ndarray:
        if order == 0:
            return self.p0[None, :] + u[:, None] * self._delta[None, :]
        if order == 1:
            return np.broadcast_to(self._delta, (u.size, self.dim)).astype(u.dtype)
        return np.zeros((u.size, self.dim), dtype=u.dtype)

    # one axis (the planner's root solves): column k of _evaluate, the same roundings
    def _evaluate_axes(self, u: np.ndarray, order: int, side: str, k: int) -> np.ndarray:
        if order == 0:
            return self.p0[k] + u * self._delta[k]
        return np.full(u.shape, self._delta[k] if order == 1 else 0.0, dtype=u.dtype)

    def _evaluate_axis(self, u: float, order: int, side: str, k: int) -> float:
        if order == 0:
            return float(self.p0[k] + u * self._delta[k])
        return float(self._delta[k]) if order == 1 else 0.0

    def congruence_key(self) -> tuple[Any, ...]:
        return ("Line", self._delta.tobytes())

    def to_dict(self) -> dict[str, Any]:
        return {"type": "Line", "p0": self.p0.tolist(), "p1": self.p1.tolist()}


#: which entries of the rotated (cos, sin) of _Circular._from_trig are negated, per
#: entry (the first axis, the second) and order
_ROT_NEGATED = ((False, True, True, False), (False, False, True, True))
#: cos and sin, indexed as the rotated pair's entry
_TRIG = (np.cos, np.sin)


class _Circular(_ConstantSpeed):
    """Shared closed form: circle of radius R in axes (i, j), theta = a0 + dtheta u,
    plus an optional linear motion ``rise * u`` along axis ``k``."""

    def _setup(self, center: np.ndarray, radius: float, a0: float, dtheta: float,
               axes: tuple[int, ...], rise: float) -> None:
        self._c = center
        self._R = radius
        self._a0 = a0
        self._dth = dtheta
        self._axes = axes
        self._rise = rise
        self.breakpoints = np.empty(0)
        self._speed = float(np.hypot(radius * dtheta, rise))

    def circle_terms(self) -> tuple[float, float, float, tuple[int, ...]]:
        """(radius R [mm], sweep dtheta [rad], rise [mm], axes): theta = a0 + dtheta u on
        the circle in axes[0], axes[1], and ``rise * u`` along axes[2] (where given)."""
        return self._R, self._dth, self._rise, self._axes

    def congruence_key(self) -> tuple[Any, ...]:
        # (the centre is the translation; the derivatives are R, theta's law, the rise)
        return (type(self).__name__, self.dim, self._R, self._a0, self._dth, self._axes,
                self._rise)

    def _derivatives(self, u: np.ndarray, side: str) -> np.ndarray:
        th = self._a0 + self._dth * u
        c, s = np.cos(th), np.sin(th)  # once for all four orders
        return np.stack([self._from_trig(u, k, c, s) for k in range(4)])

    def _evaluate(self, u: np.ndarray, order: int, side: str) -> np.ndarray:
        th = self._a0 + self._dth * u
        return self._from_trig(u, order, np.cos(th), np.sin(th))

    # one axis (the planner's root solves): column k of _evaluate, the same roundings
    # (only the trig function that axis needs)
    def _evaluate_axes(self, u: np.ndarray, order: int, side: str, k: int) -> np.ndarray:
        out = self._axis_value(u, order, k)
        if isinstance(out, np.ndarray) and out.shape == u.shape:
            return out
        return np.full(u.shape, out, dtype=np.result_type(u, float))  # (a constant)

    # one point (the planner's root solves and margins): the same arithmetic on floats,
    # numpy's cos and sin called on a float (the ufunc's own loop: the array's roundings)
    def _evaluate_axis(self, u: float, order: int, side: str, k: int) -> float:
        return float(self._axis_value(u, order, k))

    def _axis_value(self, u: Any, order: int, k: int) -> Any:
        """Axis ``k`` of the ``order``-th derivative at ``u`` (an array or a float; a
        float where the axis's value is a constant)."""
        i, j = self._axes[0], self._axes[1]
        if k == i or k == j:
            th = self._a0 + self._dth * u
            f = self._R * self._dth**order
            # rot[order] = (cos, sin) rotated by order quarter turns: its entry for k
            second = int(k == j)
            t = _TRIG[second ^ (order % 2)](th)
            out = f * -t if _ROT_NEGATED[second][order] else f * t
        elif len(self._axes) == 3 and k == self._axes[2]:
            out = self._rise * u if order == 0 else (self._rise if order == 1 else 0.0)
        else:
            out = 0.0
        return out + self._c[k] if order == 0 else out

    def _derivatives_at(self, u: float, side: str) -> list[list[float]]:
        th = self._a0 + self._dth * u
        c, s = float(np.cos(th)), float(np.sin(th))
        i, j = self._axes[0], self._axes[1]
        rows = []
        for order, rot in enumerate(((c, s), (-s, c), (-c, -s), (s, -c))):
            f = self._R * self._dth**order
            row = [0.0] * self.dim
            row[i], row[j] = f * rot[0], f * rot[1]
            if len(self._axes) == 3 and order < 2:
                row[self._axes[2]] = self._rise * u if order == 0 else self._rise
            if order == 0:
                row = [float(x + ck) for x, ck in zip(row, self._c, strict=True)]
            rows.append([float(x) for x in row])
        return rows

    def _from_trig(self, u: np.ndarray, order: int, c: np.ndarray, s: np.ndarray) -> np.ndarray:
        # d^k/du^k (cos th, sin th) = dtheta^k (cos(th + k pi/2), sin(th + k pi/2))
        f = self._R * self._dth**order
        rot = [(c, s), (-s, c), (-c, -s), (s, -c)][order]
        out = np.zeros((u.size, self.dim), dtype=np.result_type(u, float))
        i, j = self._axes[0], self._axes[1]
        out[:, i] = f * rot[0]
        out[:, j] = f * rot[1]
        if len(self._axes) == 3:
            k = self._axes[2]
            if order == 0:
                out[:, k] = self._rise * u
            elif order == 1:
                out[:, k] = self._rise
        if order == 0:
            out += self._c[None, :]
        return out


class Arc(_Circular):
    """Planar circular arc r(u) = center + R (cos theta, sin theta), 2 axes [mm].

    theta = start_angle + (end_angle - start_angle) u [rad]; the arc runs
    counter-clockwise when end_angle > start_angle and clockwise otherwise. Sweeps
    larger than 2 pi (several turns) are allowed.

    Parameters
    ----------
    center : array_like, shape (2,) [mm]
    radius : float [mm], > 0
    start_angle, end_angle : float [rad], different
    """

    def __init__(self, center: Any, radius: float, start_angle: float, end_angle: float):
        c = as_finite_array("Arc center", center, ndim=1)
        if c.size != 2:
            raise InvalidInputError(
                f"Arc center must have 2 coordinates (x, y); got {c.size} (use Helix with "
                f"pitch=0 for an arc in 3 axes)"
            )
        self.center = c
        self.radius = as_positive_float("Arc radius [mm]", radius)
        self.start_angle = as_finite_float("Arc start_angle [rad]", start_angle)
        self.end_angle = as_finite_float("Arc end_angle [rad]", end_angle)
        if self.end_angle == self.start_angle:
            raise InvalidInputError(
                f"Arc: zero-length curve (start_angle == end_angle == {self.start_angle!r} rad)"
            )
        self.dim = 2
        self._setup(c, self.radius, self.start_angle, self.end_angle - self.start_angle,
                    (0, 1), 0.0)

    def to_dict(self) -> dict[str, Any]:
        return {"type": "Arc", "center": self.center.tolist(), "radius": self.radius,
                "start_angle": self.start_angle, "end_angle": self.end_angle}


class Helix(_Circular):
    """Circular helix in 3 axes [mm].

    r(u) = center + (R cos theta, R sin theta, pitch * turns * u) with
    theta = start_angle + 2 pi turns u [rad], written for ``plane="xy"``.

    ``plane`` names the two axes (first, second) of the circle; the linear motion is
    along the remaining axis: ``"xy"`` (circle in x, y; linear z; G17), ``"zx"``
    (circle in z, x, angle measured from +z toward +x; linear y; G18), ``"yz"``
    (circle in y, z; linear x; G19). The circle runs counter-clockwise seen from the
    positive linear axis when ``turns > 0`` and clockwise when ``turns < 0``.
    ``pitch`` is the axial travel per (signed) turn: the total axial travel is
    ``pitch * turns`` (so a clockwise helix that rises has negative pitch);
    ``pitch = 0`` gives a planar arc embedded in 3 axes.

    Parameters
    ----------
    center : array_like, shape (3,) [mm]
        Circle center at u = 0 (its linear coordinate is the start height).
    radius : float [mm], > 0
    pitch : float [mm per turn]
    turns : float, nonzero (fractions allowed)
    start_angle : float [rad]
    plane : {"xy", "zx", "yz"}
    """

    def __init__(self, center: Any, radius: float, pitch: float, turns: float,
                 start_angle: float = 0.0, plane: str = "xy"):
        c = as_finite_array("Helix center", center, ndim=1)
        if c.size != 3:
            raise InvalidInputError(f"Helix center must have 3 coordinates; got {c.size}")
        if plane not in PLANE_AXES:
            raise InvalidInputError(
                f"Helix plane must be one of {sorted(PLANE_AXES)}; got {plane!r}"
            )
        self.center = c
        self.radius = as_positive_float("Helix radius [mm]", radius)
        self.pitch = as_finite_float("Helix pitch [mm/turn]", pitch)
        self.turns = as_finite_float("Helix turns", turns)
        if self.turns == 0.0:
            raise InvalidInputError("Helix: zero-length curve (turns = 0; must be nonzero)")
        self.start_angle = as_finite_float("Helix start_angle [rad]", start_angle)
        self.plane = plane
        self.dim = 3
        self._setup(c, self.radius, self.start_angle, 2.0 * np.pi * self.turns,
                    PLANE_AXES[plane], self.pitch * self.turns)

    def to_dict(self) -> dict[str, Any]:
        return {"type": "Helix", "center": self.center.tolist(), "radius": self.radius,
                "pitch": self.pitch, "turns": self.turns, "start_angle": self.start_angle,
                "plane": self.plane}
