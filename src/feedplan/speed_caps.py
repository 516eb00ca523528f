"""Bounds on the speed alone: feed, per-axis velocity and the chord error of sampling.

Each caps u-dot at a point of the path, whatever the acceleration and jerk do, so
together they are one upper bound on u-dot^2 along u (a velocity limit curve):

* feed: sigma s <= V, sigma = |r'(u)|;
* per-axis velocity: |x_k'(u)| s <= V_k;
* chord error: the interpolation points one period T apart are joined by chords; on a
  circle of curvature kappa traversed at feed v the chord spans the arc v T and
  deviates from it by the sagitta (1 - cos(kappa v T / 2)) / kappa. Keeping it within
  delta gives the feed cap

      v <= 2 / (kappa T) arccos(1 - kappa delta) = 4 / (kappa T) asin(sqrt(kappa delta / 2)),

  exact on circles and lines (kappa = 0: no cap). On a curve the osculating circle
  of the chord's points stands for it: the error of that approximation is of the
  order of the change of kappa along one chord, |dkappa/ds| (v T)^3 / 48 beside the
  sagitta's kappa (v T)^2 / 8, i.e. a relative error of about |dkappa/ds| v T / (6 kappa).
  The leading term of the sagitta gives the better-known v <= sqrt(8 delta / kappa) / T.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Protocol, TypeGuard

import numpy as np

from .errors import InvalidInputError
from .limits import Limits


def curvature_from_derivatives(d1: np.ndarray, d2: np.ndarray) -> np.ndarray:
    """Curvature kappa [1/mm] from r' and r'' (each shape (n, dim)), any dimension.

    kappa = sqrt(|r'|^2 |r''|^2 - (r' . r'')^2) / |r'|^3 (Lagrange's identity for
    |r' x r''| in 3 axes; the same in 2, and it needs no cross product in more).
    """
    n1 = np.einsum("ij,ij->i", d1, d1)
    n2 = np.einsum("ij,ij->i", d2, d2)
    dot = np.einsum("ij,ij->i", d1, d2)
    cross2 = np.maximum(n1 * n2 - dot * dot, 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(n1 > 0, np.sqrt(cross2) / n1**1.5, 0.0)


def chord_feed_cap(kappa: np.ndarray, chord_error: float, period: float) -> np.ndarray:
    """Largest feed [mm/s] whose chords at ``period`` deviate <= ``chord_error`` [mm].

    v = 4 / (kappa T) asin(sqrt(kappa delta / 2)); +inf where kappa = 0 (a line has
    no chord error); for kappa delta >= 2 (the tolerance exceeds the circle's
    diameter) the chord may span a whole turn, v = 2 pi / (kappa T).
    """
    k = np.asarray(kappa, dtype=float)
    x = np.minimum(k * chord_error / 2.0, 1.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        cap = 4.0 * np.arcsin(np.sqrt(x)) / (k * period)
    return np.where(k > 0, cap, np.inf)


def sd2_cap(limits: Limits, d1: np.ndarray, d2: np.ndarray) -> np.ndarray:
    """Upper bound on u-dot^2 [1/s^2] from the speed-only bounds, shape (n,).

    ``d1``, ``d2``: r' and r'' at the points, each shape (n, dim). +inf where no such
    bound applies (no vmax, axis_vmax or chord_error given, or a point where none binds).
    """
    dim = d1.shape[1]
    speed2 = np.einsum("ij,ij->i", d1, d1)
    cap = np.full(d1.shape[0], np.inf)
    with np.errstate(divide="ignore"):
        if limits.vmax is not None:
            cap = np.minimum(cap, limits.vmax**2 / speed2)
        axis = limits.axis_velocity(dim)
        if axis is not None:
            cap = np.minimum(cap, np.min(axis[None, :] ** 2 / (d1 * d1), axis=1))
        if limits.chord_error is not None and limits.period is not None:
            v = chord_feed_cap(curvature_from_derivatives(d1, d2), limits.chord_error,
                               limits.period)
            cap = np.minimum(cap, v * v / speed2)
    return cap


def feed_cap(limits: Limits, d1: np.ndarray, d2: np.ndarray) -> np.ndarray:
    """The same bound as a feed [mm/s]: sqrt(sd2_cap) |r'|, shape (n,)."""
    return np.sqrt(sd2_cap(limits, d1, d2)) * np.linalg.norm(d1, axis=1)


def piece_feed_caps(path: Any, u: Any, side: str = "right") -> np.ndarray:
    """Per-piece feed cap [mm/s] at each u, shape like ``u`` (at least 1-d).

    The cap of the piece that u belongs to, from a :class:`~feedplan.paths.composite.
    Composite`'s ``feed_cap`` list (the F words of a G-code program's blocks), with
    :meth:`~feedplan.paths.composite.Composite.piece_index` deciding joints by ``side``
    ("right": the piece that starts there, "left": the one that ends there). +inf
    where a piece has no cap (None) and everywhere on a path without ``feed_cap``.
    """
    if side not in ("left", "right"):
        raise InvalidInputError(f"side must be 'left' or 'right'; got {side!r}")
    uu = np.atleast_1d(np.asarray(u, dtype=float))
    caps = getattr(path, "feed_cap", None)
    if caps is None or not hasattr(path, "piece_index") or all(c is None for c in caps):
        return np.full(uu.shape, np.inf)
    arr = np.array([np.inf if c is None else float(c) for c in caps])
    return arr[np.asarray(path.piece_index(uu, side), dtype=int)]


def joint_feed_caps(path: Any, u: Any) -> np.ndarray:
    """Per-piece feed cap [mm/s] at each u, the smaller of both sides at a joint, shape
    like ``u`` (at least 1-d): the feed is continuous inside a span, so at a joint it
    keeps the caps of both pieces that meet there. +inf where no cap applies."""
    return np.minimum(piece_feed_caps(path, u, "left"), piece_feed_caps(path, u, "right"))


class PieceCapped(Protocol):
    """A path of pieces with a feed cap per piece (a Composite, a span view of one)."""

    @property
    def feed_cap(self) -> Sequence[float | None]: ...

    def piece_index(self, u: Any, side: str = "right") -> np.ndarray: ...


def has_piece_caps(path: Any) -> TypeGuard[PieceCapped]:
    """Whether ``path`` carries a per-piece feed cap (a ``feed_cap`` entry not None)."""
    caps = getattr(path, "feed_cap", None)
    return caps is not None and hasattr(path, "piece_index") and any(
        c is not None for c in caps)


def path_sd2_cap(path: Any, limits: Limits, u: Any, derivs: np.ndarray | None = None,
                 side: str = "right") -> np.ndarray:
    """Upper bound on u-dot^2 [1/s^2] at each u, shape (n,): :func:`sd2_cap` (feed,
    per-axis velocity, chord error) and the per-piece feed caps of the path
    (:func:`joint_feed_caps`). ``derivs``: ``path.derivatives(u, side)`` when the caller
    has it, shape (4, n, dim)."""
    uu = np.atleast_1d(np.asarray(u, dtype=float))
    d = path.derivatives(uu, side) if derivs is None else derivs
    cap = sd2_cap(limits, d[1], d[2])
    if has_piece_caps(path):
        speed2 = np.einsum("ij,ij->i", d[1], d[1])
        with np.errstate(divide="ignore"):
            cap = np.minimum(cap, joint_feed_caps(path, uu) ** 2 / speed2)
    return cap


def caps_speed(path: Any, limits: Limits) -> bool:
    """Whether some bound besides vmax caps the speed along ``path`` (per-axis velocity,
    chord error or a per-piece feed cap): then :func:`path_sd2_cap` is the speed bound,
    else ``vmax`` alone."""
    return limits.has_speed_caps or has_piece_caps(path)


def composite_feed_caps(path: Any) -> tuple[np.ndarray, np.ndarray] | None:
    """The per-piece feed caps as ``(edges, caps)``: piece edges in u, shape (m + 1,),
    and caps [mm/s], shape (m,) (+inf where none), the form
    :func:`feedplan.reference.collocation_optimum` takes as ``feed_cap``; None when the
    path has no capped piece."""
    caps = getattr(path, "feed_cap", None)
    ranges = getattr(path, "piece_ranges", None)
    if caps is None or ranges is None or all(c is None for c in caps):
        return None
    edges = np.concatenate([np.asarray(ranges)[:, 0], np.asarray(ranges)[-1:, 1]])
    return edges.astype(float), np.array([np.inf if c is None else float(c) for c in caps])
