"""Chains of paths reparametrized onto [0, 1], and what happens at each joint.

Reparametrization: piece i (of length L_i) covers [u_i, u_{i+1}] of the combined
parameter with u_i = (L_0 + ... + L_{i-1}) / L, i.e. the split is proportional to
the pieces' arc lengths. Inside piece i the local parameter is
v = (u - u_i) / (u_{i+1} - u_i), so d^k r / du^k = r_i^(k)(v) / (u_{i+1} - u_i)^k
(chain rule). A chain of constant-speed pieces (lines, arcs, helices) therefore has
the constant combined speed L, and a tangent (G1) joint between them is C1.

At a joint u_i, ``side="right"`` evaluates piece i and ``side="left"`` piece i - 1.
"""

from __future__ import annotations

import math
from bisect import bisect_left, bisect_right
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from ..errors import InvalidInputError
from ..tolerances import DERIVATIVE_JUMP_RTOL, POSITION_GAP_TOL, TANGENT_GAP_TOL
from ._batch import PieceBatch, groups_by_piece
from .base import Path, checked_arc_length, continuity_order, path_to_dict


@dataclass(frozen=True)
class Joint:
    """Geometric and parametric continuity of the joint between two pieces.

    Attributes
    ----------
    index : int
        The joint between piece ``index - 1`` and piece ``index`` (1 .. n_pieces - 1).
    u : float
        Combined parameter of the joint.
    position_gap : float [mm]
        |r_left - r_right| (at most ``POSITION_GAP_TOL``; larger gaps are rejected).
    tangent_gap : float [rad]
        Angle between the unit tangents on both sides.
    curvature_gap : float [1/mm]
        |k_left - k_right| of the curvature vectors k = (r'' - (r''.t) t) / |r'|^2.
    continuity : int
        Parametric class C^k (0..3) in the combined parameter (3 means C^3 or better).
    geometric : int
        Geometric class G^k (0..2).
    stop : bool
        Whether the feed must come to rest here.
    """

    index: int
    u: float
    position_gap: float
    tangent_gap: float
    curvature_gap: float
    continuity: int
    geometric: int
    stop: bool


#: the attributes :meth:`Composite._build_batches` sets (not pickled: rebuilt)
_DERIVED = frozenset({"_batch", "_variable_speed", "_width_powers", "_lut_g", "_lut",
                      "_edges_list"})


def _curvature_vector(d1: np.ndarray, d2: np.ndarray) -> np.ndarray:
    """Curvature vectors (r'' - (r''.t) t) / |r'|^2 of rows of r', r''; shape (n, dim)."""
    n1 = np.einsum("ij,ij->i", d1, d1)[:, None]
    return (d2 - np.einsum("ij,ij->i", d2, d1)[:, None] / n1 * d1) / n1


class Composite(Path):
    """A chain of paths, reparametrized onto u in [0, 1] (split by arc length).

    Parameters
    ----------
    pieces : sequence of Path
        At least one path; all with the same ``dim``. Consecutive pieces must meet:
        a position gap larger than ``POSITION_GAP_TOL`` (1e-9 mm) is an error.
    stop_at_joints : bool
        When True every joint is a stop. By default the stops are the joints that are
        not C^2 in the combined parameter (plus the pieces' own stops).
    feed_cap : sequence of (float [mm/s] or None), optional
        Per-piece feed caps (for example the F word of a G-code block), aligned with
        ``pieces``; all None by default. Planners may read ``feed_cap``.

    Attributes
    ----------
    piece_ranges : ndarray, shape (n_pieces, 2)
        [u_i, u_{i+1}] of each piece in the combined parameter.
    joints : list of Joint
        Continuity report of every joint, in order.
    """

    def __init__(self, pieces: Any, stop_at_joints: bool = False, feed_cap: Any = None):
        if not isinstance(pieces, list | tuple) or len(pieces) == 0:
            raise InvalidInputError(
                f"Composite pieces must be a non-empty list of paths; got {pieces!r}"
            )
        for i, p in enumerate(pieces):
            if not isinstance(p, Path):
                raise InvalidInputError(
                    f"Composite piece {i} must be a Path; got {type(p).__name__}"
                )
            if isinstance(p, Composite):
                raise InvalidInputError(
                    f"Composite piece {i} is itself a Composite; pass its pieces instead"
                )
            if p.dim != pieces[0].dim:
                raise InvalidInputError(
                    f"Composite piece {i} has dim {p.dim} but piece 0 has dim {pieces[0].dim}; "
                    f"all pieces must have the same number of axes"
                )
        self.pieces = list(pieces)
        self.stop_at_joints = bool(stop_at_joints)
        self.dim = pieces[0].dim
        n = len(pieces)
        if feed_cap is None:
            self.feed_cap: list[float | None] = [None] * n
        else:
            caps = list(feed_cap)
            if len(caps) != n:
                raise InvalidInputError(
                    f"Composite feed_cap must have one entry per piece ({n}); got {len(caps)}"
                )
            for i, c in enumerate(caps):
                try:
                    ok = c is None or (not isinstance(c, bool) and np.isfinite(float(c))
                                       and float(c) > 0)
                except (TypeError, ValueError):
                    ok = False
                if not ok:
                    raise InvalidInputError(
                        f"Composite feed_cap[{i}] must be > 0 mm/s or None; got {c!r}"
                    )
            self.feed_cap = [None if c is None else float(c) for c in caps]
        self._lengths = np.array([p.length for p in pieces], dtype=float)
        cum = np.concatenate([[0.0], np.cumsum(self._lengths)])
        self._cum_length = cum
        edges = cum / cum[-1]
        edges[0], edges[-1] = 0.0, 1.0
        self._edges = edges
        self._width = np.diff(edges)
        if np.any(self._width <= 0):
            i = int(np.argmax(self._width <= 0))
            raise InvalidInputError(
                f"Composite piece {i} is negligibly short ({self._lengths[i]!r} mm of "
                f"{cum[-1]!r} mm) and cannot be given a parameter range"
            )
        self.piece_ranges = np.column_stack([edges[:-1], edges[1:]])
        self._build_batches()
        bps = [edges[1:-1]]
        for i, p in enumerate(pieces):
            if len(p.breakpoints):
                bps.append(edges[i] + self._width[i] * np.asarray(p.breakpoints, dtype=float))
        self.breakpoints = np.unique(np.concatenate(bps))
        self.joints = self._analyse_joints()
        stops = {j.u for j in self.joints if j.stop}
        for i, p in enumerate(pieces):
            stops.update(float(edges[i] + self._width[i] * s) for s in p.stops)
        self._stops = tuple(sorted(stops))

    # ------------------------------------------------------------------ structure
    @property
    def n_pieces(self) -> int:
        return len(self.pieces)

    @property
    def stops(self) -> tuple[float, ...]:
        return self._stops

    def piece_index(self, u: Any, side: str = "right") -> np.ndarray:
        """Index of the piece that ``u`` belongs to (vectorized; joints follow ``side``)."""
        uu = np.real(np.asarray(u)).astype(float)  # the real part (complex-step callers)
        sd: Literal["left", "right"] = "left" if side == "left" else "right"
        if uu.shape == (1,):  # one point (root finders, rest checks): a bisection
            find = bisect_left if sd == "left" else bisect_right
            i1 = find(self._edges_list, float(uu[0])) - 1
            return np.array([min(max(i1, 0), self.n_pieces - 1)], dtype=np.intp)
        if uu.ndim != 1 or uu.size < 64:
            i = np.searchsorted(self._edges, uu, side=sd) - 1
            return np.minimum(np.maximum(i, 0), self.n_pieces - 1)  # (np.clip's values)
        G = self._lut_g
        if not (uu.min() >= 0.0 and uu.max() <= 1.0):  # (NaN too) outside [0, 1]: search
            i = np.searchsorted(self._edges, uu, side=sd) - 1
            return np.minimum(np.maximum(i, 0), self.n_pieces - 1)
        # the lookup table answers where no edge lies in u's bucket floor(u G) (u G is
        # exact: G a power of two); the rest goes through searchsorted
        lut = self._lut[sd]
        b = (uu * G).astype(np.intp)
        np.minimum(b, G - 1, out=b)
        lo = lut.take(b)
        hard = np.flatnonzero(lo != lut.take(b + 1))
        i = lo.astype(np.intp)
        if hard.size:
            i[hard] = np.searchsorted(self._edges, uu.take(hard), side=sd)
        i -= 1
        np.maximum(i, 0, out=i)
        np.minimum(i, self.n_pieces - 1, out=i)
        return i

    def _analyse_joints(self) -> list[Joint]:
        if self.n_pieces == 1:
            return []
        L = float(self._cum_length[-1])
        uj = self._edges[1:-1]
        left = self._derivatives(uj, "left")  # (4, n_joints, dim), combined parameter
        right = self._derivatives(uj, "right")
        gap = np.linalg.norm(left[0] - right[0], axis=1)
        if np.any(gap > POSITION_GAP_TOL):
            j = int(np.argmax(gap > POSITION_GAP_TOL))
            raise InvalidInputError(
                f"Composite joint {j + 1} (end of piece {j} to start of piece {j + 1}): "
                f"position gap {gap[j]:.3g} mm exceeds {POSITION_GAP_TOL:g} mm; consecutive "
                f"pieces must meet"
            )
        t1 = left[1] / np.linalg.norm(left[1], axis=1, keepdims=True)
        t2 = right[1] / np.linalg.norm(right[1], axis=1, keepdims=True)
        tangent_gap = 2.0 * np.arcsin(np.minimum(1.0, np.linalg.norm(t1 - t2, axis=1) / 2.0))
        k1 = _curvature_vector(left[1], left[2])
        k2 = _curvature_vector(right[1], right[2])
        curvature_gap = np.linalg.norm(k1 - k2, axis=1)
        kscale = np.maximum(np.maximum(np.linalg.norm(k1, axis=1), np.linalg.norm(k2, axis=1)),
                            1.0 / L)
        geometric = np.where(tangent_gap > TANGENT_GAP_TOL, 0,
                             np.where(curvature_gap > DERIVATIVE_JUMP_RTOL * kscale, 1, 2))
        cont = np.maximum(0, continuity_order(left, right, L))
        stop = self.stop_at_joints | (cont < 2)
        return [Joint(j + 1, float(uj[j]), float(gap[j]), float(tangent_gap[j]),
                      float(curvature_gap[j]), int(cont[j]), int(geometric[j]), bool(stop[j]))
                for j in range(uj.size)]

    def __getstate__(self) -> dict[str, Any]:
        # (what _build_batches derives is not sent: rebuilt on arrival)
        return {k: v for k, v in self.__dict__.items() if k not in _DERIVED}

    def __setstate__(self, state: dict[str, Any]) -> None:
        # the batch tables and lookup table are derived from the pieces: rebuilt, so a
        # composite pickled by another version evaluates with this one's tables
        self.__dict__.update(state)
        self._build_batches()

    # ------------------------------------------------------------------ evaluation
    def _build_batches(self) -> None:
        """The pieces' batch tables (:class:`~feedplan.paths._batch.PieceBatch`) and the
        piece lookup table."""
        self._batch = PieceBatch(self.pieces, self.dim)
        # the chain rule's factors w^-k of each piece (orders 0..3)
        self._width_powers = [self._width**-k for k in range(4)]
        # pieces whose arc length is not L_i v (everything but lines and arcs)
        self._variable_speed = self._batch.variable_speed
        # piece lookup table: bucket b = floor(u G) of [0, 1]; where no edge falls in
        # [b / G, (b + 1) / G] the piece is known without a search (G a power of two,
        # so u G and b / G are exact)
        # (64 buckets a piece: the samples of a plan crowd where its pieces are short
        # and slow, and a bucket holding an edge costs a search; 2^19 int32 entries are
        # 2 MB a side)
        G = 1 << int(min(19, max(10, math.ceil(math.log2(64 * self.n_pieces)))))
        grid = np.arange(G + 1, dtype=float) / G
        self._lut_g = G
        self._lut = {side: np.searchsorted(self._edges, grid, side=side).astype(np.int32)
                     for side in ("left", "right")}
        self._edges_list = self._edges.tolist()

    def _derivs_by_piece(self, u: np.ndarray, side: str, orders: tuple[int, ...]) -> np.ndarray:
        dtype = np.result_type(u, float)
        idx = self.piece_index(u, side)
        if u.size == 1:  # one point (root finders): skip the batch bookkeeping
            ip = int(idx[0])
            w1 = self._width[ip]
            v1 = (u - self._edges[ip]) / w1
            v1 = np.clip(np.real(v1), 0.0, 1.0) + (1j * np.imag(v1) if np.iscomplexobj(v1) else 0)
            p = self.pieces[ip]
            if len(orders) == 4:
                return p._derivatives(v1, side) / (w1 ** np.arange(4))[:, None, None]
            return np.stack([p._evaluate(v1, k, side) / w1**k for k in orders])
        v, _ = self._on_pieces(u, idx)
        # (w^-k per piece, then per point: the same powers as of the points' widths)
        scale = {k: self._width_powers[k].take(idx) for k in set(orders) | {1}}
        return self._batch.evaluate(idx, v, side, orders, scale, dtype)

    def _on_pieces(self, u: np.ndarray, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Each point's parameter on its piece ``idx`` (clipped to [0, 1]) and the
        piece's width in u."""
        w = self._width.take(idx)
        v = (u - self._edges.take(idx)) / w
        vr = np.clip(np.real(v), 0.0, 1.0)
        return (vr + 1j * np.imag(v) if np.iscomplexobj(v) else vr), w

    def _evaluate(self, u: np.ndarray, order: int, side: str) -> np.ndarray:
        return self._derivs_by_piece(u, side, (order,))[0]

    def _evaluate_axes(self, u: np.ndarray, order: int, side: str, k: int) -> np.ndarray:
        # points on one line or arc (a segment's time-law solve): that axis alone, as
        # the batch computes it; on several pieces the batch's one-axis form; elsewhere
        # column k of _evaluate
        if u.size > 1 and not np.iscomplexobj(u):
            idx = self.piece_index(u, side)
            i = int(idx[0])
            v, w = self._on_pieces(u, idx)
            if (idx[-1] == i and self._batch.kind[i] in (1, 2)
                    and bool((idx == i).all())):
                return self._batch.one_closed_form_axis(i, v, order, w**-order, k)
            out = self._batch.evaluate_axis(idx, v, order,
                                            self._width_powers[order].take(idx), k)
            if out is not None:
                return out
        return self._evaluate(u, order, side)[:, k]

    def _evaluate_axes_each(self, u: np.ndarray, order: int, side: str,
                            axes: np.ndarray) -> np.ndarray:
        # (the batch's one-axis form is the same on any subset of the points: all at
        # once, where each axis has two points at least, as the subsets had)
        if u.size > 1 and not np.iscomplexobj(u) and not np.any(
                np.bincount(axes, minlength=self.dim) == 1):
            idx = self.piece_index(u, side)
            v, _ = self._on_pieces(u, idx)
            out = self._batch.evaluate_axis(idx, v, order,
                                            self._width_powers[order].take(idx), axes)
            if out is not None:
                return out
        return super()._evaluate_axes_each(u, order, side, axes)

    def _axis_forms(self, axes: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                    side: str = "right") -> list[Any]:
        # a bracket inside one piece (both ends found on it) keeps every point of it
        # there: its piece, and what the one-axis form reads of it, looked up once, not
        # at every iterate
        base = super()._axis_forms(axes, lo, hi, side)
        if lo.size < 2:
            return base
        piece = self.piece_index(lo, side)
        fixed = piece == self.piece_index(hi, side)
        fx = self._batch.fixed_axes(piece, axes, {k: self._width_powers[k].take(piece)
                                                  for k in (0, 1)})
        if fx is None:
            return base
        edge, width = self._edges.take(piece), self._width.take(piece)

        def form(order: int) -> Any:
            def f(uu: np.ndarray, at: np.ndarray) -> np.ndarray:
                if (uu.size > 1 and bool(fixed.take(at).all())
                        and not np.any(np.bincount(axes.take(at), minlength=self.dim) == 1)
                        and bool(np.all((uu >= lo.take(at)) & (uu <= hi.take(at))))):
                    # (_on_pieces' v on the points' pieces)
                    v = np.clip((uu - edge.take(at)) / width.take(at), 0.0, 1.0)
                    return self._batch.evaluate_fixed(fx, order, v, at)
                return base[order](uu, at)
            return f
        return [form(0), form(1)]

    def _derivatives(self, u: np.ndarray, side: str) -> np.ndarray:
        return self._derivs_by_piece(u, side, (0, 1, 2, 3))

    # ------------------------------------------------------------------ arc length
    def arc_length(self, u0: float = 0.0, u1: float = 1.0) -> float:
        if u1 < u0:
            return -self.arc_length(u1, u0)
        return float(self.arc_length_at(u1) - self.arc_length_at(u0))

    @property
    def length(self) -> float:
        return float(self._cum_length[-1])

    def arc_length_at(self, u: Any) -> np.ndarray:
        uu = np.clip(np.asarray(u, dtype=float), 0.0, 1.0)
        flat = np.atleast_1d(uu).ravel()
        idx = self.piece_index(flat)
        v = np.clip((flat - self._edges[idx]) / self._width[idx], 0.0, 1.0)
        # constant-speed pieces (lines and arcs, kinds 1, 2): local length is L_i v
        out = self._cum_length[idx] + self._lengths[idx] * v
        for grp in self._groups(idx, self._variable_speed[idx]):
            i = int(idx[grp[0]])
            out[grp] = self._cum_length[i] + self.pieces[i].arc_length_at(v[grp])
        return out.reshape(uu.shape) if uu.ndim else out[0]

    _groups = staticmethod(groups_by_piece)

    def u_at_arc_length(self, s: Any) -> np.ndarray:
        L = self.length
        ss = checked_arc_length(s, L)
        flat = np.clip(np.atleast_1d(ss).ravel(), 0.0, L)
        idx = np.clip(np.searchsorted(self._cum_length, flat, side="right") - 1, 0,
                      self.n_pieces - 1)
        local = np.clip(flat - self._cum_length[idx], 0.0, self._lengths[idx])
        v = np.clip(local / self._lengths[idx], 0.0, 1.0)  # exact for constant speed
        for grp in self._groups(idx, self._variable_speed[idx]):
            v[grp] = self.pieces[int(idx[grp[0]])].u_at_arc_length(local[grp])
        out = self._edges[idx] + self._width[idx] * v
        return out.reshape(ss.shape) if ss.ndim else out[0]

    # ------------------------------------------------------------------ serialization
    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {"type": "Composite",
                             "pieces": [path_to_dict(p) for p in self.pieces],
                             "stop_at_joints": self.stop_at_joints}
        if any(c is not None for c in self.feed_cap):
            d["feed_cap"] = list(self.feed_cap)
        return d

    def __repr__(self) -> str:
        return f"Composite(dim={self.dim}, {self.n_pieces} pieces, stops={len(self.stops)})"
