"""A stop-to-stop span of a composite as a path of its own, and the map back.

FP_CJ evaluates the path point by point many times, and a view of a span's own pieces
is much cheaper than the whole chain; a view also costs only its span to send to a
worker process. The view keeps the composite's own parametrization, stretched
affinely onto [0, 1], so a plan on it maps back exactly (:func:`remap_segment`).
"""

from __future__ import annotations

from bisect import bisect_left, bisect_right
from dataclasses import fields
from typing import Any

import numpy as np

from ..arcs import segment_from_dict
from ..errors import InvalidInputError
from ..paths._batch import PieceBatch
from ..paths.base import Path, checked_arc_length
from ..paths.composite import Composite


def _clip01(x: np.ndarray) -> np.ndarray:
    """np.clip(x, 0, 1) as the same values, without np.clip's per-call cost."""
    return np.minimum(np.maximum(x, 0.0), 1.0)


class SpanView(Path):
    """The span [a, b] of a composite as a path of its own, x in [0, 1].

    r_view(x) = r(a + (b - a) x): the composite's own parametrization, restricted
    and stretched affinely, so a plan on the view maps back exactly (u = a + (b - a)
    x, u-dot = (b - a) x-dot, and so on). It holds only the span's pieces, so
    sending it to a worker process costs as much as the span, not the program.
    """

    def __init__(self, path: Composite, a: float, b: float):
        i0 = int(path.piece_index(a, "right"))
        i1 = int(path.piece_index(b, "left"))
        self.pieces = path.pieces[i0:i1 + 1]
        self._edges = np.array(path._edges[i0:i1 + 2], dtype=float)
        self._width = np.diff(self._edges)
        self._cum = np.array(path._cum_length[i0:i1 + 2], dtype=float)
        self.a, self.b = float(a), float(b)
        self.scale = self.b - self.a
        self.dim = path.dim
        bps = np.asarray(path.breakpoints, dtype=float)
        inner = bps[(bps > a) & (bps < b)]
        self.breakpoints = np.clip((inner - a) / self.scale, 0.0, 1.0)
        # the pieces' feed caps and their edges in x (the joints computed as the
        # breakpoints are, so a station on a breakpoint is on the joint exactly)
        self.feed_cap = list(path.feed_cap[i0:i1 + 1])
        inner_edges = np.clip((self._edges[1:-1] - a) / self.scale, 0.0, 1.0)
        self._x_edges = np.concatenate([[0.0], inner_edges, [1.0]])
        # one piece: the view's x maps to the piece's own parameter affinely, from the
        # piece parameters of a and b (exact: x = 0 and 1 give them without the
        # cancellation of a + (b - a) x - edge, which costs digits far along a program)
        w0 = self._width[0]
        self._v0 = float(np.clip((self.a - self._edges[0]) / w0, 0.0, 1.0))
        self._v1 = float(np.clip((self.b - self._edges[0]) / w0, 0.0, 1.0))
        # the chain-rule factors r**k of one piece (the floats _derivs's orders use)
        r = self._v1 - self._v0
        self._r_powers = np.array([r**k for k in range(4)]).reshape(4, 1, 1)
        self._batch = PieceBatch(self.pieces, self.dim) if len(self.pieces) > 1 else None
        self._edges_list = self._edges.tolist()
        self._s0 = self._arc_at_global(np.array([self.a]))[0]
        self._s1 = self._arc_at_global(np.array([self.b]))[0]

    def piece_index(self, x: Any, side: str = "right") -> np.ndarray:
        """Index (into the view's own pieces) of the piece that ``x`` belongs to; a joint
        belongs to the piece on ``side``."""
        xx = np.real(np.asarray(x)).astype(float)
        i = np.searchsorted(self._x_edges, xx, side="left" if side == "left" else "right")
        return np.clip(i - 1, 0, len(self.pieces) - 1)

    def _global(self, x: np.ndarray) -> np.ndarray:
        u = self.a + self.scale * x
        return np.where(x >= 1.0, self.b, np.where(x <= 0.0, self.a, u))

    def _index(self, u: np.ndarray, side: str) -> np.ndarray:
        i = np.searchsorted(self._edges, u, side="left" if side == "left" else "right")
        return np.clip(i - 1, 0, len(self.pieces) - 1)

    def _derivs(self, x: np.ndarray, side: str, orders: tuple[int, ...]) -> np.ndarray:
        if len(self.pieces) == 1 and not np.iscomplexobj(x):  # one piece: affine map only
            r = self._v1 - self._v0
            v = _clip01(self._v0 + r * _clip01(x))
            p = self.pieces[0]
            if orders == (0, 1, 2, 3):  # (each family's all-orders form rounds as its
                # one-order forms: test_paths); order k scaled by r**k, one product each
                return p._derivatives(v, side) * self._r_powers
            return np.stack([p._evaluate(v, k, side) * r**k for k in orders])
        # several pieces: all at once, through the batch tables of the view's pieces
        u = self._global(np.real(x)) + (1j * self.scale * np.imag(x) if np.iscomplexobj(x)
                                        else 0.0)
        idx = self._index(np.real(u), side)
        if x.size == 1:  # one point (root finders): its piece alone
            i = int(idx[0])
            v = (u - self._edges[i]) / self._width[i]
            vr = _clip01(np.real(v))
            v = vr + 1j * np.imag(v) if np.iscomplexobj(v) else vr
            p, f1 = self.pieces[i], self.scale / self._width[i]
            d = (p._derivatives(v, side) if orders == (0, 1, 2, 3)
                 else [p._evaluate(v, k, side) for k in orders])
            return np.stack([d[j] * f1**k for j, k in enumerate(orders)])
        v, f = self._on_pieces(u, idx)
        scale = {k: f**k for k in set(orders) | {1}}
        one = self._one_piece(idx)
        if one is not None and not np.iscomplexobj(v):  # every point on one piece: its own
            p = self.pieces[one]  # forms (the batch's piece_first values, bit for bit)
            d = (p._derivatives(v, side) if orders == (0, 1, 2, 3)
                 else [p._evaluate(v, k, side) for k in orders])
            return np.stack([d[j] * scale[k][:, None] for j, k in enumerate(orders)])
        assert self._batch is not None  # (several pieces)
        return self._batch.evaluate(idx, v, side, orders, scale, np.result_type(x, float),
                                    piece_first=True)

    def _on_pieces(self, u: np.ndarray, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Several pieces: each point's parameter on its piece ``idx`` (clipped to
        [0, 1]) and the chain-rule factor d(piece parameter) / dx, from the program's u."""
        w = self._width.take(idx)
        v = (u - self._edges.take(idx)) / w
        vr = _clip01(np.real(v))
        return (vr + 1j * np.imag(v) if np.iscomplexobj(v) else vr), self.scale / w

    @staticmethod
    def _one_piece(idx: np.ndarray) -> int | None:
        """The piece index when every entry of ``idx`` is the same one, else None."""
        i = int(idx[0])
        return i if idx[-1] == i and (idx.size < 3 or bool((idx == i).all())) else None

    def _evaluate(self, u: np.ndarray, order: int, side: str) -> np.ndarray:
        return self._derivs(u, side, (order,))[0]

    # the planner's float forms: the piece's own, through the same affine map and
    # scaling as _derivs (the same roundings; test_paths checks them bit for bit)
    def _piece_at(self, x: float) -> float:
        r = self._v1 - self._v0
        return min(max(self._v0 + r * min(max(x, 0.0), 1.0), 0.0), 1.0)

    def _piece_of(self, x: float, side: str) -> tuple[int, float, Any]:
        """Several pieces, one float x: (piece, its parameter, the chain-rule factor),
        as _derivs computes them for a one-point array (the factor a numpy scalar, so
        its powers round as there)."""
        u = self.b if x >= 1.0 else (self.a if x <= 0.0 else self.a + self.scale * x)
        find = bisect_left if side == "left" else bisect_right
        i = min(max(find(self._edges_list, u) - 1, 0), len(self.pieces) - 1)
        v = min(max((u - self._edges_list[i]) / self._width[i], 0.0), 1.0)
        return i, float(v), self.scale / self._width[i]

    def _evaluate_axis(self, u: float, order: int, side: str, k: int) -> float:
        if len(self.pieces) != 1:
            i, v, f1 = self._piece_of(u, side)
            return float(self.pieces[i]._evaluate_axis(v, order, side, k) * f1**order)
        r = self._v1 - self._v0
        return self.pieces[0]._evaluate_axis(self._piece_at(u), order, side, k) * r**order

    def _derivatives_at(self, u: float, side: str) -> list[list[float]]:
        if len(self.pieces) != 1:
            i, v, f1 = self._piece_of(u, side)
            d = self.pieces[i]._derivatives_at(v, side)
            return [[float(q * f1**k) for q in row] for k, row in enumerate(d)]
        r = self._v1 - self._v0
        d = self.pieces[0]._derivatives_at(self._piece_at(u), side)
        return [[q * r**k for q in row] for k, row in enumerate(d)]

    def _evaluate_axes(self, u: np.ndarray, order: int, side: str, k: int) -> np.ndarray:
        if np.iscomplexobj(u):
            return super()._evaluate_axes(u, order, side, k)
        if len(self.pieces) != 1:
            g = self._global(u)
            idx = self._index(g, side)
            i = self._one_piece(idx) if u.size > 1 else None
            if i is None:
                return super()._evaluate_axes(u, order, side, k)
            # every point on one piece: its own one-axis form, as _derivs rounds
            v, f = self._on_pieces(g, idx)
            return self.pieces[i]._evaluate_axes(v, order, side, k) * f**order
        r = self._v1 - self._v0
        v = _clip01(self._v0 + r * _clip01(u))
        return self.pieces[0]._evaluate_axes(v, order, side, k) * r**order

    def _derivatives(self, u: np.ndarray, side: str) -> np.ndarray:
        return self._derivs(u, side, (0, 1, 2, 3))

    def _arc_at_global(self, u: np.ndarray) -> np.ndarray:
        out = np.empty(u.shape)
        idx = self._index(u, "right")
        for i in np.unique(idx):
            m = idx == i
            v = np.clip((u[m] - self._edges[i]) / self._width[i], 0.0, 1.0)
            out[m] = self._cum[i] + self.pieces[i].arc_length_at(v)
        return out

    def arc_length_at(self, u: Any) -> np.ndarray:
        x = np.clip(np.asarray(u, dtype=float), 0.0, 1.0)
        flat = np.atleast_1d(x).ravel()
        out = self._arc_at_global(self._global(flat)) - self._s0
        return out.reshape(x.shape) if x.ndim else out[0]

    def arc_length(self, u0: float = 0.0, u1: float = 1.0) -> float:
        return float(self.arc_length_at(u1) - self.arc_length_at(u0))

    @property
    def length(self) -> float:
        return float(self._s1 - self._s0)

    def u_at_arc_length(self, s: Any) -> np.ndarray:
        L = self.length
        ss = checked_arc_length(s, L)
        g = np.clip(np.atleast_1d(ss).ravel(), 0.0, L) + self._s0
        idx = np.clip(np.searchsorted(self._cum, g, side="right") - 1, 0, len(self.pieces) - 1)
        out = np.empty(g.shape)
        for i in np.unique(idx):
            m = idx == i
            local = np.clip(g[m] - self._cum[i], 0.0, self.pieces[i].length)
            v = self.pieces[i].u_at_arc_length(local)
            out[m] = self._edges[i] + self._width[i] * v
        x = np.clip((out - self.a) / self.scale, 0.0, 1.0)
        return x.reshape(ss.shape) if ss.ndim else x[0]

    def congruence_key(self) -> tuple[Any, ...] | None:
        """Equal for spans whose pieces are the same up to a translation (their own
        keys) with the same feed caps; None where a piece has no key. Such spans are
        congruent where they also lie on x alike (:meth:`same_layout`)."""
        keys = tuple(p.congruence_key() for p in self.pieces)
        if any(k is None for k in keys):
            return None
        return keys, tuple(self.feed_cap)

    def layout(self) -> np.ndarray:
        """How the pieces lie on x: per piece its first x and its width in x, then the
        piece parameters where the span starts and ends (shape (2 n + 2,))."""
        if len(self.pieces) == 1:
            return np.array([0.0, 1.0, self._v0, self._v1])
        wx = np.diff(self._x_edges)
        first = (self.a - self._edges[0]) / self._width[0]
        last = (self.b - self._edges[-2]) / self._width[-1]
        return np.concatenate([np.column_stack([self._x_edges[:-1], wx]).ravel(),
                               [first, last]])

    @staticmethod
    def same_layout(a: np.ndarray, b: np.ndarray, rtol: float) -> bool:
        """Whether two :meth:`layout` arrays put every point of x on the same piece
        parameter to ``rtol`` (the joints and widths to rtol of the piece's width, the
        span's ends to rtol on their pieces). The views' joints come from the program's
        u, whose round-off grows along the program: two repeats of one pass agree to
        about 1e-12 relative on long pieces but 1e-9 on a short blend far along."""
        if a.shape != b.shape:
            return False
        wa = a[1:-2:2]
        return bool(np.all(np.abs(a[:-2] - b[:-2]).reshape(-1, 2) <= rtol * wa[:, None])
                    and np.all(np.abs(a[-2:] - b[-2:]) <= rtol))

    def to_dict(self) -> dict[str, Any]:
        raise InvalidInputError("a SpanView is a planning helper and is not serialized")


#: Segment fields that hold a curve parameter (mapped from the view to the program).
U_FIELDS = ("u_start", "u_end", "u_zero")


def remap_segment(seg: Any, path: Path, a: float, b: float) -> Any:
    """A segment planned on ``SpanView(path, a, b)`` rebuilt on ``path`` itself.

    Axis and speed closed forms are physical (mm, s) and carry over unchanged; the
    curve-parameter fields (``U_FIELDS``) map by u = a + (b - a) x and the states'
    s and w scale by (b - a).
    """
    c = b - a

    def g(x: float) -> float:
        return b if x >= 1.0 else (a if x <= 0.0 else a + c * x)

    d = {f.name: getattr(seg, f.name) for f in fields(seg) if f.name != "path"}
    d["type"] = type(seg).__name__
    for k in U_FIELDS:
        if d.get(k) is not None:
            d[k] = g(d[k])
    for k in ("start", "end"):
        x, sd, w = d[k].as_tuple()
        d[k] = [g(x), c * sd, c * w]
    return segment_from_dict(path, d)


def pieces_in(path: Path, u_a: float, u_b: float) -> int:
    """How many pieces of a composite the span [u_a, u_b] covers (1 for other paths; a
    span view holds its span's pieces)."""
    if isinstance(path, SpanView):
        return len(path.pieces)
    if isinstance(path, Composite):
        return int(path.piece_index(u_b, "left")) - int(path.piece_index(u_a, "right")) + 1
    return 1
