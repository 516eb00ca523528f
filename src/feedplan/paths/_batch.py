"""Many pieces of a chain evaluated at once, grouped by family.

A chain of lines, arcs and Bezier curves (a G-code program) is evaluated for every
sample in a few array operations instead of a loop over its pieces: lines and
arcs/helices share one closed form, Bezier pieces one batched Horner scheme, and only
the other families loop over the pieces present. Both the composite and a span view
of several of its pieces evaluate through this table.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .polynomial import Bezier
from .primitives import Line, _Circular

#: Rows per batch of the vectorized Bezier evaluation (bounds its temporary memory).
_BEZIER_CHUNK = 1 << 16


def groups_by_piece(idx: np.ndarray, mask: np.ndarray) -> list[np.ndarray]:
    """Positions where ``mask`` holds, grouped by piece index (sorted, stable)."""
    rows = np.nonzero(mask)[0]
    if rows.size == 0:
        return []
    order = rows[np.argsort(idx[rows], kind="stable")]
    return np.split(order, np.flatnonzero(np.diff(idx[order])) + 1)


class PieceBatch:
    """Parameter tables for evaluating the pieces ``pieces`` all at once.

    Lines and arcs/helices share one closed form, evaluated for every sample with
    no mask: r = C + f cos(th) e_a + f sin(th) e_b + LIN v with th = a0 + dth v and
    f = R (a line has R = dth = 0 and LIN = p1 - p0; an arc has LIN = rise along
    its normal axis, zero for a planar Arc). Its derivatives replace (cos, sin) by
    their k-th derivatives and f by R dth^k. The in-plane terms are written to one
    axis each (``ax_a``, ``ax_b``), so every sample costs a few scalar products
    whatever its family. Bezier pieces in power form (degree <= 5, see
    :class:`~feedplan.paths.polynomial.Bezier`) are evaluated by one batched Horner
    over their power coefficients, zero-padded at the high powers (a leading zero
    only adds 0 * v + 0, so each value is bit for bit the piece's own); other
    families by a loop over the pieces present. The coefficients of those pieces
    are zero in the closed form, which then leaves zeros in their rows before they
    are overwritten.
    """

    def __init__(self, pieces: list[Any], dim: int):
        n = len(pieces)
        self.pieces, self.dim = pieces, dim
        self.kind = np.zeros(n, dtype=np.int8)  # 0 generic, 1 line, 2 circular, 3 Bezier
        self.c = np.zeros((n, dim))  # C
        self.lin = np.zeros((n, dim))  # LIN
        self.r = np.zeros(n)  # R
        self.a0 = np.zeros(n)
        self.dth = np.zeros(n)
        self.ax_a = np.zeros(n, dtype=np.intp)
        self.ax_b = np.full(n, min(1, dim - 1), dtype=np.intp)
        i: int | np.integer  # a piece's index: from enumerate, then from np.nonzero
        for i, p in enumerate(pieces):
            if type(p) is Line:
                self.kind[i] = 1
                self.c[i], self.lin[i] = p.p0, p._delta
            elif isinstance(p, _Circular):
                self.kind[i] = 2
                self.c[i] = p._c
                self.r[i], self.a0[i], self.dth[i] = p._R, p._a0, p._dth
                self.ax_a[i], self.ax_b[i] = p._axes[0], p._axes[1]
                if len(p._axes) == 3:
                    self.lin[i, p._axes[2]] = p._rise
            elif type(p) is Bezier and p._power is not None:
                self.kind[i] = 3
        # pieces whose arc length is not L_i v (everything but lines and arcs)
        self.variable_speed = (self.kind == 0) | (self.kind == 3)
        self.has_other = bool(np.any(self.variable_speed))
        # Bezier pieces: their power coefficients per order, stacked (n, dim, width)
        bez = np.nonzero(self.kind == 3)[0]
        self.bez_power: list[np.ndarray] = []
        for order in range(4):
            width = max((pieces[i]._power._derived[order].shape[1] for i in bez), default=1)
            table = np.zeros((n, dim, width))
            for i in bez:
                c = pieces[i]._power._derived[order]
                table[i, :, :c.shape[1]] = c
            self.bez_power.append(table)

    def evaluate(self, idx: np.ndarray, v: np.ndarray, side: str, orders: tuple[int, ...],
                 scale: dict[int, np.ndarray], dtype: Any,
                 piece_first: bool = False) -> np.ndarray:
        """Derivatives of ``orders`` of piece ``idx[i]`` at its own parameter ``v[i]``,
        each times ``scale[k][i]`` (the chain rule's factor of order k; ``scale[1]``
        is always given); shape (len(orders), n, dim).

        With ``piece_first`` every value is the piece's own (its ``_evaluate``, bit for
        bit) times the factor, so one point evaluated by its piece alone rounds as it
        does here; without, an arc's factor is folded into its radius term first
        (R dth^k scale, then the rotation)."""
        n, dim = v.size, self.dim
        if n and self.kind[idx[0]] != 0 and self.kind[idx[0]] != 3 and idx[-1] == idx[0] \
                and bool((idx == idx[0]).all()):
            return self._one_closed_form(int(idx[0]), v, orders, scale, dtype, piece_first)
        out = np.empty((len(orders), n, dim), dtype=dtype)
        # lines and arcs (and zeros for the other families), every row at once
        R = self.r.take(idx)
        dth = self.dth.take(idx)
        th = self.a0.take(idx) + dth * v
        c, sn = np.cos(th), np.sin(th)
        rows = np.arange(n) * dim
        fa = rows + self.ax_a.take(idx)
        fb = rows + self.ax_b.take(idx)
        lin = self.lin.take(idx, axis=0)
        for j, k in enumerate(orders):
            o = out[j]
            flat = o.reshape(-1)
            o.fill(0.0)
            rot = [(c, sn), (-sn, c), (-c, -sn), (sn, -c)][k]
            if piece_first and k:
                f = R * dth**k
                flat[fa] = f * rot[0] * scale[k]
                flat[fb] = f * rot[1] * scale[k]
            else:
                f = R * dth**k * scale[k] if k else R
                flat[fa] = f * rot[0]
                flat[fb] = f * rot[1]
            if k == 0:
                o += lin * v[:, None]
                o += self.c.take(idx, axis=0)
            elif k == 1:
                o += lin * scale[1][:, None]
        if not self.has_other:
            return out
        kind = self.kind.take(idx)
        rows = np.nonzero(kind == 3)[0]
        if rows.size:  # Bezier pieces: batched Horner in chunks (Polynomial's arithmetic)
            for c0 in range(0, rows.size, _BEZIER_CHUNK):
                r = rows[c0:c0 + _BEZIER_CHUNK]
                i = idx[r]
                t = v[r][:, None]
                for j, k in enumerate(orders):
                    cb = self.bez_power[k][i].astype(dtype, copy=False)
                    acc = np.zeros(cb.shape[:2], dtype=dtype)
                    for m in range(cb.shape[2] - 1, -1, -1):
                        acc = acc * t + cb[:, :, m]
                    out[j, r] = acc * scale[k][r, None]
        for grp in groups_by_piece(idx, kind == 0):  # other families: loop over pieces
            p = self.pieces[int(idx[grp[0]])]
            if len(orders) == 4:
                d = p._derivatives(v[grp], side)
            else:
                d = np.stack([p._evaluate(v[grp], k, side) for k in orders])
            for j, k in enumerate(orders):
                out[j, grp] = d[k if len(orders) == 4 else j] * scale[k][grp, None]
        return out

    def _one_closed_form(self, i: int, v: np.ndarray, orders: tuple[int, ...],
                         scale: dict[int, np.ndarray], dtype: Any,
                         piece_first: bool) -> np.ndarray:
        """:meth:`evaluate` where every point lies on line or arc ``i``: the same
        arithmetic on that piece's row alone (one-element arrays broadcast where the
        full form gathers a row per point, so every value rounds as there), without the
        per-point gathers and index arithmetic."""
        sl = slice(i, i + 1)
        R, dth = self.r[sl], self.dth[sl]
        th = self.a0[sl] + dth * v
        c, sn = np.cos(th), np.sin(th)
        a, b = int(self.ax_a[i]), int(self.ax_b[i])
        lin = self.lin[i]
        out = np.empty((len(orders), v.size, self.dim), dtype=dtype)
        for j, k in enumerate(orders):
            o = out[j]
            o.fill(0.0)
            rot = [(c, sn), (-sn, c), (-c, -sn), (sn, -c)][k]
            if piece_first and k:
                f = R * dth**k
                o[:, a] = f * rot[0] * scale[k]
                o[:, b] = f * rot[1] * scale[k]
            else:
                f = R * dth**k * scale[k] if k else R
                o[:, a] = f * rot[0]
                o[:, b] = f * rot[1]
            if k == 0:
                o += lin * v[:, None]
                o += self.c[i]
            elif k == 1:
                o += lin * scale[1][:, None]
        return out

    def one_closed_form_axis(self, i: int, v: np.ndarray, order: int, factor: np.ndarray,
                             k: int) -> np.ndarray:
        """Axis ``k`` of :meth:`_one_closed_form` for one order, without piece_first
        (the composite's form; ``factor`` its chain-rule factor of ``order``), the same
        arithmetic on that axis alone."""
        a, b = int(self.ax_a[i]), int(self.ax_b[i])
        out = np.zeros(v.shape)
        if k == a or k == b:
            sl = slice(i, i + 1)
            R, dth = self.r[sl], self.dth[sl]
            th = self.a0[sl] + dth * v
            c, sn = np.cos(th), np.sin(th)
            rot = [(c, sn), (-sn, c), (-c, -sn), (sn, -c)][order]
            f = R * dth**order * factor if order else R
            out = f * rot[1] if k == b else f * rot[0]  # (b written after a, as there)
        if order == 0:
            out = out + self.lin[i, k] * v
            out = out + self.c[i, k]
        elif order == 1:
            out = out + self.lin[i, k] * factor
        return out
