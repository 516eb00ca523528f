"""Many pieces of a chain evaluated at once, grouped by family.

A chain of lines, arcs and Bezier curves (a G-code program) is evaluated for every
sample in a few array operations instead of a loop over its pieces: lines and
arcs/helices share one closed form, Bezier pieces one batched Horner scheme, and only
the other families loop over the pieces present. Both the composite and a span view
of several of its pieces evaluate through this table.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .polynomial import Bezier
from .primitives import _ROT_NEGATED, _TRIG, Line, _Circular

#: Rows per batch of the vectorized Bezier evaluation (bounds its temporary memory).
_BEZIER_CHUNK = 1 << 16

#: Points per block of the grouped evaluation (its temporaries a few hundred kB).
_CHUNK = 1 << 13

#: Fewest points per run of one family (on average in a block) for which the grouped
#: evaluation copies each run's values as a slice rather than by index.
_RUN_POINTS = 16


@dataclass(frozen=True)
class FixedAxes:
    """Per point (shape (n,) each) the constants of the one-axis form on its piece and
    axis (:meth:`PieceBatch.fixed_axes`), for the orders it was gathered for (the keys
    of ``factor``): the family, the point's entries of LIN and C, the chain-rule factor
    of each order; a line's value of each order but its order-0 terms in v (``line``:
    the rotation term, and at order 1 the whole value); an arc's angle law, its radius
    term of each order and whether the axis is its first or second (``on``); a Bezier
    piece's coefficient of each power on the axis, per order (``bez``)."""

    kind: np.ndarray
    lin: np.ndarray
    c: np.ndarray
    factor: dict[int, np.ndarray]
    line: dict[int, np.ndarray]
    a0: np.ndarray
    dth: np.ndarray
    radius: dict[int, np.ndarray]
    on: list[np.ndarray]
    bez: dict[int, list[np.ndarray]]


def _factors_positive(scale: dict[int, np.ndarray], orders: tuple[int, ...]) -> bool:
    """Whether the chain-rule factors of ``orders`` are finite and > 0 (they are: widths
    and span scales are positive; the lines' rotation terms are then the signed zeros of
    ``PieceBatch._line_zero``, not 0 * inf)."""
    for k in orders:
        f = scale[k]
        if k and f.size and not (float(f.min()) > 0.0 and float(f.max()) < np.inf):
            return False
    return True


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
        # the grouped evaluation's tables: R dth^k per piece and order (the closed form's
        # radius term before the factor), each Bezier power's coefficients for every
        # piece as one contiguous (n, dim) array per power, and a line's rotation terms
        # per order: f (cos, sin) rotated with f = R dth^k = 0 and th = 0 exactly, which
        # are zeros whose signs the rotation gives (b written after a, as there)
        self._r_dth = [self.r] + [self.r * self.dth**k for k in (1, 2, 3)]
        self._bez_cols = [[np.ascontiguousarray(t[:, :, m]) for m in range(t.shape[2])]
                          for t in self.bez_power]
        self._line_zero = []
        a, b = 0, min(1, dim - 1)
        for k in range(4):
            cos, sin = np.float64(1.0), np.float64(0.0)
            rot = [(cos, sin), (-sin, cos), (-cos, -sin), (sin, -cos)][k]
            z = np.zeros(dim)
            z[a], z[b] = 0.0 * rot[0], 0.0 * rot[1]
            self._line_zero.append(z)

    def __setstate__(self, state: dict[str, Any]) -> None:
        # (the tables are derived from the pieces: built again, as this version builds them)
        self.__init__(state["pieces"], state["dim"])  # type: ignore[misc]

    def evaluate(self, idx: np.ndarray, v: np.ndarray, side: str, orders: tuple[int, ...],
                 scale: dict[int, np.ndarray], dtype: Any,
                 piece_first: bool = False) -> np.ndarray:
        """Derivatives of ``orders`` of piece ``idx[i]`` at its own parameter ``v[i]``,
        each times ``scale[k][i]`` (the chain rule's factor of order k; ``scale[1]``
        is always given); shape (len(orders), n, dim).

        With ``piece_first`` every value is the piece's own (its ``_evaluate``, bit for
        bit) times the factor, so one point evaluated by its piece alone rounds as it
        does here; without, an arc's factor is folded into its radius term first
        (R dth^k scale, then the rotation).

        The points are grouped by family and each family evaluates only its own rows
        (:meth:`evaluate_all_rows` is the closed form on every row, then the other
        families over it: the same values bit for bit, which the grouped form keeps;
        it remains the form for complex parameters)."""
        n = v.size
        if n and self.kind[idx[0]] != 0 and self.kind[idx[0]] != 3 and idx[-1] == idx[0] \
                and bool((idx == idx[0]).all()):
            return self._one_closed_form(int(idx[0]), v, orders, scale, dtype, piece_first)
        if np.dtype(dtype) != np.float64 or not _factors_positive(scale, orders):
            return self.evaluate_all_rows(idx, v, side, orders, scale, dtype, piece_first)
        kind = self.kind.take(idx)
        count = np.bincount(kind, minlength=4)
        families = [k for k in (1, 2, 3) if count[k]]
        if count[0] == 0 and len(families) == 1 and n <= _CHUNK:  # one family, few points
            return self._family(families[0], idx, v, orders, scale, piece_first)
        out = np.empty((len(orders), n, self.dim))
        # in blocks of _CHUNK points: each family's temporaries stay in cache (and are
        # not fresh pages of memory at every call)
        for a in range(0, n, _CHUNK):
            b = min(a + _CHUNK, n)
            kc = kind[a:b]
            cnt = np.bincount(kc, minlength=4) if b - a < n else count
            # where the families come in long runs (sorted u), each run's block is
            # copied as a slice: a fancy-indexed copy costs more than the evaluation
            cuts = np.flatnonzero(kc[1:] != kc[:-1]) + 1
            runs = cuts.size < (b - a) // _RUN_POINTS
            starts, ends = np.r_[0, cuts] + a, np.r_[cuts + a, b]
            fam_of_run = kc.take(starts - a)
            for fam in (1, 2, 3):
                if not cnt[fam]:
                    continue
                if cnt[fam] == b - a:
                    out[:, a:b] = self._family(fam, idx[a:b], v[a:b], orders,
                                               {k: f[a:b] for k, f in scale.items()},
                                               piece_first)
                    break
                at = np.flatnonzero(kc == fam) + a
                sc = {k: f.take(at) for k, f in scale.items()}
                blk = self._family(fam, idx.take(at), v.take(at), orders, sc, piece_first)
                if not runs:
                    out[:, at] = blk
                    continue
                pos = 0
                mine = fam_of_run == fam
                for s0, s1 in zip(starts[mine].tolist(), ends[mine].tolist(), strict=True):
                    out[:, s0:s1] = blk[:, pos:pos + s1 - s0]
                    pos += s1 - s0
        for grp in groups_by_piece(idx, kind == 0):  # other families: loop over pieces
            self._generic(out, grp, idx, v, side, orders, scale)
        return out

    def _family(self, fam: int, idx: np.ndarray, v: np.ndarray, orders: tuple[int, ...],
                scale: dict[int, np.ndarray], piece_first: bool) -> np.ndarray:
        """:meth:`evaluate` on points all of family ``fam`` (1 line, 2 arc, 3 Bezier)."""
        if fam == 1:
            return self._lines(idx, v, orders, scale)
        if fam == 2:
            return self._arcs(idx, v, orders, scale, piece_first)
        return self._beziers(idx, v, orders, scale)

    def _lines(self, idx: np.ndarray, v: np.ndarray, orders: tuple[int, ...],
               scale: dict[int, np.ndarray]) -> np.ndarray:
        """Lines: the closed form's values, whose rotation terms are the signed zeros
        ``_line_zero`` (R = dth = 0 and th = 0 exactly; the factors are positive)."""
        out = np.empty((len(orders), v.size, self.dim))
        lin = self.lin.take(idx, axis=0)
        for j, k in enumerate(orders):
            o = out[j]
            if k == 0:
                np.multiply(lin, v[:, None], out=o)
                o += self._line_zero[0]
                o += self.c.take(idx, axis=0)
            elif k == 1:
                np.multiply(lin, scale[1][:, None], out=o)
                o += self._line_zero[1]
            else:
                o[...] = self._line_zero[k]
        return out

    def _arcs(self, idx: np.ndarray, v: np.ndarray, orders: tuple[int, ...],
              scale: dict[int, np.ndarray], piece_first: bool) -> np.ndarray:
        """Arcs and helices: the closed form on their rows (R dth^k per piece from
        ``_r_dth``, the same products as on gathered rows)."""
        n, dim = v.size, self.dim
        out = np.empty((len(orders), n, dim))
        th = self.a0.take(idx) + self.dth.take(idx) * v
        c, sn = np.cos(th), np.sin(th)
        a, b = self.ax_a.take(idx), self.ax_b.take(idx)
        one_plane = bool((a == a[0]).all() and (b == b[0]).all())
        if not one_plane:
            rows = np.arange(n) * dim
            fa, fb = rows + a, rows + b
        lin = self.lin.take(idx, axis=0)
        for j, k in enumerate(orders):
            o = out[j]
            o.fill(0.0)
            rot = [(c, sn), (-sn, c), (-c, -sn), (sn, -c)][k]
            if piece_first and k:
                f = self._r_dth[k].take(idx)
                ta, tb = f * rot[0] * scale[k], f * rot[1] * scale[k]
            else:
                f = self._r_dth[k].take(idx) * scale[k] if k else self.r.take(idx)
                ta, tb = f * rot[0], f * rot[1]
            if one_plane:
                o[:, a[0]] = ta
                o[:, b[0]] = tb
            else:
                flat = o.reshape(-1)
                flat[fa] = ta
                flat[fb] = tb
            if k == 0:
                o += lin * v[:, None]
                o += self.c.take(idx, axis=0)
            elif k == 1:
                o += lin * scale[1][:, None]
        return out

    def _beziers(self, idx: np.ndarray, v: np.ndarray, orders: tuple[int, ...],
                 scale: dict[int, np.ndarray]) -> np.ndarray:
        """Bezier pieces: Horner over their power coefficients, one power at a time
        (``_bez_cols``: the coefficients of a power for every piece, contiguous)."""
        out = np.empty((len(orders), v.size, self.dim))
        t = v[:, None]
        for j, k in enumerate(orders):
            acc = np.zeros((v.size, self.dim))
            for col in self._bez_cols[k][::-1]:
                acc *= t
                acc += col.take(idx, axis=0)
            np.multiply(acc, scale[k][:, None], out=out[j])
        return out

    def _generic(self, out: np.ndarray, grp: np.ndarray, idx: np.ndarray, v: np.ndarray,
                 side: str, orders: tuple[int, ...], scale: dict[int, np.ndarray]) -> None:
        """Rows ``grp`` of ``out``, all on one piece of another family: its own forms."""
        p = self.pieces[int(idx[grp[0]])]
        if len(orders) == 4:
            d = p._derivatives(v[grp], side)
        else:
            d = np.stack([p._evaluate(v[grp], k, side) for k in orders])
        for j, k in enumerate(orders):
            out[j, grp] = d[k if len(orders) == 4 else j] * scale[k][grp, None]

    def evaluate_axis(self, idx: np.ndarray, v: np.ndarray, order: int, factor: np.ndarray,
                      axes: np.ndarray | int) -> np.ndarray | None:
        """Axis ``axes[i]`` (one axis per point, or one for all) of :meth:`evaluate` of
        one order without piece_first (the composite's form; ``factor`` its chain-rule
        factor of ``order``), shape (n,): the same arithmetic on that axis alone, each
        family on its own rows (:meth:`evaluate_fixed` on the constants of
        :meth:`fixed_axes`). None where a point lies on a piece of another family (the
        caller evaluates those by :meth:`evaluate`)."""
        ax = np.broadcast_to(np.asarray(axes, dtype=np.intp), (v.size,))
        fx = self.fixed_axes(idx, ax, {order: factor})
        if fx is None:
            return None
        return self.evaluate_fixed(fx, order, v, np.arange(v.size))

    def fixed_axes(self, idx: np.ndarray, ax: np.ndarray,
                   factors: dict[int, np.ndarray]) -> FixedAxes | None:
        """The constants of :meth:`evaluate_axis` of the orders ``factors`` holds (each
        with its chain-rule factors) for points that stay on pieces ``idx`` and axes
        ``ax`` (shape (n,)) while their parameter changes (a root solve's iterates);
        None where a point lies on a piece of another family."""
        kind = self.kind.take(idx)
        if np.any(kind == 0) or not _factors_positive(factors, tuple(factors)):
            return None
        q = idx * self.dim + ax
        lin, c = self.lin.reshape(-1).take(q), self.c.reshape(-1).take(q)
        on_b = ax == self.ax_b.take(idx)
        line = {k: self._line_zero[k].take(ax) for k in factors}
        if 1 in factors:
            line[1] = line[1] + lin * factors[1]
        return FixedAxes(
            kind=kind, lin=lin, c=c, factor=factors, line=line,
            a0=self.a0.take(idx), dth=self.dth.take(idx),
            radius={k: self._r_dth[k].take(idx) * f if k else self.r.take(idx)
                    for k, f in factors.items()},
            on=[(ax == self.ax_a.take(idx)) & ~on_b, on_b],
            bez={k: [col.reshape(-1).take(q) for col in self._bez_cols[k]] for k in factors})

    def evaluate_fixed(self, fx: FixedAxes, order: int, v: np.ndarray,
                       at: np.ndarray) -> np.ndarray:
        """:meth:`evaluate_axis` of ``order`` (one of ``fx``'s) at the points ``at`` of ``fx``
        (sorted positions, shape (m,)), at their piece parameters ``v``: the same
        arithmetic, on the constants :meth:`fixed_axes` gathered once."""
        every = at.size == fx.kind.size  # (at is then every position, in order)
        kind = fx.kind if every else fx.kind.take(at)
        count = np.bincount(kind, minlength=4)
        out = np.empty(v.size)
        for fam in (1, 2, 3):
            if not count[fam]:
                continue
            if count[fam] == v.size:  # one family: no split
                return self._fixed_family(fx, fam, order, v, at, every)
            rows = np.flatnonzero(kind == fam)
            out[rows] = self._fixed_family(fx, fam, order, v.take(rows), at.take(rows),
                                           False)
        return out

    def _fixed_family(self, fx: FixedAxes, fam: int, order: int, v: np.ndarray,
                      pos: np.ndarray, every: bool) -> np.ndarray:
        """:meth:`evaluate_fixed` on points ``pos`` all of family ``fam``."""

        def g(a: np.ndarray) -> np.ndarray:
            return a if every else a.take(pos)

        if fam == 3:  # Horner, as _beziers on one column
            acc = np.zeros(v.size)
            for col in fx.bez[order][::-1]:
                acc *= v
                acc += g(col)
            return acc * g(fx.factor[order])
        if fam == 1:
            out = g(fx.line[order])
            if order:
                return out
        else:
            out = np.zeros(v.size)
            # the rotation's entry on axis a or b (b written after a, as there): one trig
            # function per point, negated as the rotated pair's entry is
            for second in (0, 1):
                sel = np.flatnonzero(g(fx.on[second]))
                if not sel.size:
                    continue
                p2 = pos.take(sel)
                th = fx.a0.take(p2) + fx.dth.take(p2) * v.take(sel)
                val = fx.radius[order].take(p2) * _TRIG[second ^ (order % 2)](th)
                out[sel] = -val if _ROT_NEGATED[second][order] else val
        if order == 0:
            out = out + g(fx.lin) * v
            return out + g(fx.c)
        if order == 1:
            return out + g(fx.lin) * g(fx.factor[1])
        return out

    def evaluate_all_rows(self, idx: np.ndarray, v: np.ndarray, side: str,
                          orders: tuple[int, ...], scale: dict[int, np.ndarray], dtype: Any,
                          piece_first: bool = False) -> np.ndarray:
        """:meth:`evaluate` with the line and arc closed form on every row (zeros on the
        other families' rows, then overwritten by theirs)."""
        n, dim = v.size, self.dim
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
            self._generic(out, grp, idx, v, side, orders, scale)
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
