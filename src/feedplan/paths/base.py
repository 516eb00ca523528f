"""The protocol every tool path shares.

A path is a parametric curve r(u), u in [0, 1], in ``dim`` axes (mm). Subclasses
implement :meth:`Path._evaluate` (vectorized numpy over a 1-D array of u, no loop
over points) and may override :meth:`Path._derivatives` where computing orders 0..3
together is cheaper; everything else (validation of u, speed, curvature, arc length
and its inverse, cusp detection) is derived here once. The public ``evaluate`` and
``derivatives`` validate u once and call the private hooks.

At a breakpoint (where a higher derivative may jump) ``evaluate`` uses the piece to
the right (``side="right"``, the default) except at u = 1; ``side="left"`` takes the
piece to the left (except at u = 0).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from functools import cached_property
from typing import Any

import numpy as np
from scipy import optimize

from ..errors import InvalidInputError
from ..tolerances import (
    ARC_LENGTH_RTOL,
    CUSP_RTOL,
    DERIVATIVE_JUMP_RTOL,
    POSITION_GAP_TOL,
)

_GL_X, _GL_W = np.polynomial.legendre.leggauss(12)
_GL15_X, _GL15_W = np.polynomial.legendre.leggauss(15)
#: bisection rounds of the adaptive arc-length quadrature
_MAX_BISECTIONS = 40
#: most intervals alive at once in the adaptive arc-length quadrature
_MAX_INTERVALS = 200_000
#: relative error below which a non-shrinking quadrature estimate counts as round-off
_ARC_LENGTH_NOISE_RTOL = 1e-11
#: sub-intervals per smooth piece of the arc-length table
_TABLE_CELLS = 128
#: most local minima of the sampled speed refined by the cusp check
_MAX_CUSP_CANDIDATES = 256
#: safety factor on the sampled |r''| when bounding how far |r'| can fall in one grid step
CUSP_SLOPE_MARGIN = 4.0


def _hermite_inverse(d: np.ndarray, width: np.ndarray, m0: np.ndarray,
                     m1: np.ndarray) -> np.ndarray:
    """t in [0, 1] where the cubic Hermite H(t) (H(0) = 0, H(1) = ``width``, slopes
    ``m0`` and ``m1``) is ``d``: Newton's iteration from the linear guess, three steps,
    clipped to [0, 1] (the start of an iteration on the true function)."""
    with np.errstate(all="ignore"):
        t = np.where(width > 0, d / np.where(width > 0, width, 1.0), 0.0)
        a = m0 + m1 - 2.0 * width  # H(t) = ((a t + b) t + m0) t
        b = 3.0 * width - 2.0 * m0 - m1
        for _ in range(3):
            h = ((a * t + b) * t + m0) * t - d
            dh = (3.0 * a * t + 2.0 * b) * t + m0
            t = np.clip(np.where(dh > 0, t - h / np.where(dh > 0, dh, 1.0), t), 0.0, 1.0)
    return np.where(np.isfinite(t), t, 0.0)


def _hermite_inverse_at(d: float, width: float, m0: float, m1: float) -> float:
    """:func:`_hermite_inverse` at one point, in floats (the same operations)."""
    t = d / width if width > 0 else 0.0
    a, b = m0 + m1 - 2.0 * width, 3.0 * width - 2.0 * m0 - m1
    for _ in range(3):
        h = ((a * t + b) * t + m0) * t - d
        dh = (3.0 * a * t + 2.0 * b) * t + m0
        if dh > 0:
            t = min(max(t - h / dh, 0.0), 1.0)
    return t if t == t else 0.0


def checked_arc_length(s: Any, length: float) -> np.ndarray:
    """``s`` as a float array, or InvalidInputError when it leaves [0, length] [mm]."""
    ss = np.asarray(s, dtype=float)
    if np.any(ss < -1e-9 * length) or np.any(ss > length * (1 + 1e-9)):
        raise InvalidInputError(
            f"arc length must lie in [0, {length!r}] mm; got values in "
            f"[{np.min(ss)!r}, {np.max(ss)!r}]"
        )
    return ss


class Path(ABC):
    """A parametric tool path r(u), u in [0, 1], in ``dim`` axes [mm].

    Attributes
    ----------
    dim : int
        Number of axes (>= 1).
    breakpoints : ndarray, shape (m,)
        Sorted interior parameter values in (0, 1) where a derivative may jump.
    """

    dim: int
    breakpoints: np.ndarray

    @property
    def stops(self) -> tuple[float, ...]:
        """Interior parameter values where the feed must come to rest (none by default)."""
        return ()

    # ------------------------------------------------------------------ evaluation
    @abstractmethod
    def _evaluate(self, u: np.ndarray, order: int, side: str) -> np.ndarray:
        """Derivative of ``order`` at the 1-D array ``u``; shape (n, dim)."""

    def _evaluate_axis(self, u: float, order: int, side: str, k: int) -> float:
        """:meth:`_evaluate` of one axis at one u, as a float (the planner's scalar root
        solves); override where a float evaluation is cheaper, with the same roundings."""
        return float(self._evaluate(np.array([u]), order, side)[0, k])

    def _derivatives_at(self, u: float, side: str) -> list[list[float]]:
        """:meth:`_derivatives` at one u, as lists of floats per order (the planner's
        single-point margins); override where floats are cheaper, with the same roundings."""
        return self._derivatives(np.array([u]), side)[:, 0].tolist()

    def _evaluate_axes(self, u: np.ndarray, order: int, side: str, k: int) -> np.ndarray:
        """Column ``k`` of :meth:`_evaluate` (the planner's root solves on one axis);
        override where one axis is cheaper, with the same roundings."""
        return self._evaluate(u, order, side)[:, k]

    def _evaluate_axes_each(self, u: np.ndarray, order: int, side: str,
                            axes: np.ndarray) -> np.ndarray:
        """Axis ``axes[i]`` of :meth:`_evaluate` at ``u[i]`` (the grouped root solves of
        many segments, each on its own axis), shape (n,): :meth:`_evaluate_axes` on the
        points of each axis together; override where all at once is cheaper, with the
        same roundings."""
        first = int(axes[0])
        if np.all(axes == first):
            return self._evaluate_axes(u, order, side, first)
        out = np.empty(u.size)
        for k in np.unique(axes).tolist():
            m = axes == k
            out[m] = self._evaluate_axes(u[m], order, side, k)
        return out

    def _axis_forms(self, axes: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                    side: str = "right") -> list[Any]:
        """The array forms of orders 0 and 1 of the grouped root solves on one axis per
        point: ``forms[order](u, at)`` is axis ``axes[at]`` of :meth:`_evaluate` at ``u``
        (shapes (m,)), every ``u`` in its bracket ``[lo[at], hi[at]]`` (``axes``, ``lo``,
        ``hi`` shape (n,)); :meth:`_evaluate_axes_each`. Override where what the
        brackets tell saves work, with the same roundings."""

        def form(order: int) -> Any:
            return lambda uu, at: self._evaluate_axes_each(uu, order, side, axes[at])
        return [form(0), form(1)]

    def evaluate(self, u: Any, order: int = 0, side: str = "right") -> np.ndarray:
        """The ``order``-th derivative d^k r / du^k at ``u`` (order 0..3).

        Parameters
        ----------
        u : float or array_like, shape (n,)
            Parameter values in [0, 1].
        order : int
            0 (position, mm), 1, 2 or 3 (mm per unit u^k).
        side : {"right", "left"}
            Which piece wins at a breakpoint.

        Returns
        -------
        ndarray, shape (dim,) for a scalar ``u``, (n, dim) for an array.
        """
        if order not in (0, 1, 2, 3):
            raise InvalidInputError(f"order must be 0, 1, 2 or 3; got {order!r}")
        scalar, uu = self._prepare(u, side)
        out = self._evaluate(uu, order, side)
        return out[0] if scalar else out

    def derivatives(self, u: Any, side: str = "right") -> np.ndarray:
        """All derivatives of order 0..3 at once.

        Returns
        -------
        ndarray, shape (4, n, dim) for an array ``u`` (or (4, dim) for a scalar):
            ``d[k]`` is d^k r / du^k [mm per unit u^k].
        """
        scalar, uu = self._prepare(u, side)
        out = self._derivatives(uu, side)
        return out[:, 0] if scalar else out

    def _derivatives(self, u: np.ndarray, side: str) -> np.ndarray:
        """Orders 0..3 at the 1-D array ``u``; shape (4, n, dim). Override when cheaper."""
        return np.stack([self._evaluate(u, k, side) for k in range(4)])

    @staticmethod
    def _prepare(u: Any, side: str) -> tuple[bool, np.ndarray]:
        """Validate ``u`` and ``side``; return (is_scalar, u as a clipped 1-D float array)."""
        if side not in ("right", "left"):
            raise InvalidInputError(f"side must be 'right' or 'left'; got {side!r}")
        if isinstance(u, float) and 0.0 <= u <= 1.0:  # fast path for the common scalar call
            return True, np.array([u])
        scalar = np.ndim(u) == 0
        uu = np.atleast_1d(np.asarray(u, dtype=float)).ravel()
        if uu.size and uu.min() >= 0.0 and uu.max() <= 1.0:  # the common case (no NaN)
            return scalar, uu.copy()
        if not np.all(np.isfinite(uu)):
            raise InvalidInputError("u must be finite")
        if uu.size and (uu.min() < -1e-12 or uu.max() > 1 + 1e-12):
            raise InvalidInputError(
                f"u must lie in [0, 1]; got values in [{uu.min()!r}, {uu.max()!r}]"
            )
        return scalar, np.clip(uu, 0.0, 1.0)

    # ------------------------------------------------------------------ geometry
    def speed(self, u: Any) -> np.ndarray:
        """Parametric speed sigma(u) = |r'(u)| [mm per unit u]."""
        return np.linalg.norm(self.evaluate(u, 1), axis=-1)

    def curvature(self, u: Any) -> np.ndarray:
        """Curvature kappa(u) = |r' x r''| / |r'|^3 [1/mm] (any dimension)."""
        d1 = np.atleast_2d(self.evaluate(u, 1))
        d2 = np.atleast_2d(self.evaluate(u, 2))
        n1 = np.einsum("ij,ij->i", d1, d1)
        n2 = np.einsum("ij,ij->i", d2, d2)
        dot = np.einsum("ij,ij->i", d1, d2)
        cross2 = np.maximum(n1 * n2 - dot * dot, 0.0)  # |r' x r''|^2 by Lagrange's identity
        k = np.sqrt(cross2) / n1**1.5
        return k[0] if np.ndim(u) == 0 else k

    @property
    def smooth_edges(self) -> np.ndarray:
        """Boundaries of the smooth pieces: [0, breakpoints..., 1]."""
        return np.concatenate([[0.0], np.asarray(self.breakpoints, dtype=float), [1.0]])

    def arc_length(self, u0: float = 0.0, u1: float = 1.0) -> float:
        """Arc length between u0 and u1 [mm] by adaptive quadrature on each smooth piece.

        Vectorized adaptive Gauss-Legendre: every interval (initially the smooth pieces
        inside [u0, u1]) is integrated with 15 nodes whole and on its two halves; where
        the two disagree by more than ``ARC_LENGTH_RTOL`` relative the halves are
        refined again. The integrand |r'| is positive, so the per-interval relative test
        bounds the relative error of the sum. An interval whose estimate stops shrinking
        while already below ``_ARC_LENGTH_NOISE_RTOL`` relative is at the round-off floor
        of the evaluation and is accepted. Negative when u1 < u0.
        """
        u0, u1 = float(u0), float(u1)
        if u1 < u0:
            return -self.arc_length(u1, u0)
        edges = self.smooth_edges
        cuts = np.concatenate([[u0], edges[(edges > u0) & (edges < u1)], [u1]])
        a, b = cuts[:-1], cuts[1:]
        keep = b > a
        a, b = a[keep], b[keep]
        total = 0.0
        whole = self._gl_length(a, b)
        parent_err = np.full(a.size, np.inf)
        for _ in range(_MAX_BISECTIONS):
            if a.size == 0:
                break
            m = 0.5 * (a + b)
            left, right = self._gl_length(a, m), self._gl_length(m, b)
            halves = left + right
            err = np.abs(halves - whole)
            done = err <= ARC_LENGTH_RTOL * np.abs(halves)
            # round-off floor (e.g. a NURBS with large coordinates): the estimate has
            # stopped shrinking although it is already tiny; splitting cannot help
            done |= (err >= 0.25 * parent_err) & (err <= _ARC_LENGTH_NOISE_RTOL * np.abs(halves))
            done |= (b - a) <= 1e-14 * np.maximum(1.0, np.abs(a))  # cannot split further
            if 2 * np.count_nonzero(~done) > _MAX_INTERVALS:
                done[:] = True
            total += float(np.sum(halves[done]))
            keep = ~done
            a, b, m = a[keep], b[keep], m[keep]
            a, b = np.concatenate([a, m]), np.concatenate([m, b])
            whole = np.concatenate([left[keep], right[keep]])
            parent_err = np.concatenate([err[keep], err[keep]])
        if a.size:
            total += float(np.sum(whole))
        return total

    def _gl_length(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """15-point Gauss-Legendre arc length of each interval [a_i, b_i]; shape (n,)."""
        half = 0.5 * (b - a)
        nodes = (0.5 * (a + b))[:, None] + half[:, None] * _GL15_X[None, :]
        d1 = self._evaluate(nodes.ravel(), 1, "right")  # nodes are interior: any side
        sp = np.linalg.norm(d1, axis=1).reshape(nodes.shape)
        return half * (sp @ _GL15_W)

    @property
    def length(self) -> float:
        """Total arc length [mm]."""
        return self._length

    @cached_property
    def _length(self) -> float:
        return self.arc_length(0.0, 1.0)

    @cached_property
    def _arc_table(self) -> tuple[np.ndarray, np.ndarray]:
        """Cell edges and cumulative arc length at them (composite 12-point Gauss-Legendre).

        Every smooth piece gets ``_TABLE_CELLS`` cells, fewer (at least 16) when the path
        has so many pieces that the table would exceed about 2^17 cells.
        """
        a, b = self.smooth_edges[:-1], self.smooth_edges[1:]
        cells = int(np.clip(2**17 // max(a.size, 1), 16, _TABLE_CELLS))
        frac = np.linspace(0.0, 1.0, cells + 1)[:-1]
        e = np.concatenate([(a[:, None] + (b - a)[:, None] * frac).ravel(), [1.0]])
        lo, hi = e[:-1], e[1:]
        cell = np.empty(lo.size)
        for k in range(0, lo.size, 2**15):  # bounded memory on long paths
            sl = slice(k, k + 2**15)
            half = 0.5 * (hi[sl] - lo[sl])
            nodes = (0.5 * (hi[sl] + lo[sl]))[:, None] + half[:, None] * _GL_X[None, :]
            d1 = self._evaluate(nodes.ravel(), 1, "right")  # nodes are interior: any side
            sp = np.linalg.norm(d1, axis=1).reshape(nodes.shape)
            cell[sl] = half * (sp @ _GL_W)
        return e, np.concatenate([[0.0], np.cumsum(cell)])

    def _partial_cell(self, u: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """For :meth:`arc_length_at`: the table's arc length at the start of u's cell,
        the half width of [cell start, u] and the Gauss-Legendre nodes on it (shape
        u.shape + (12,))."""
        e, cum = self._arc_table
        uu = np.clip(np.asarray(u, dtype=float), 0.0, 1.0)
        i = np.clip(np.searchsorted(e, uu, side="right") - 1, 0, len(e) - 2)
        lo = e[i]
        half = 0.5 * (uu - lo)
        return cum[i], half, (0.5 * (uu + lo))[..., None] + half[..., None] * _GL_X

    def arc_length_at(self, u: Any) -> np.ndarray:
        """Vectorized cumulative arc length L(u) from u = 0 [mm]."""
        base, half, nodes = self._partial_cell(u)
        sp = self.speed(nodes.ravel()).reshape(nodes.shape)
        return base + half * (sp @ _GL_W)

    def _arc_length_and_speed(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`arc_length_at` and :meth:`speed` at ``u`` (in [0, 1]) from one
        evaluation of the path's first derivative (the quadrature nodes and u together:
        each value rounds as the two calls give it)."""
        base, half, nodes = self._partial_cell(u)
        sp = self.speed(np.concatenate([nodes.ravel(), np.ravel(u)]))
        k = nodes.size
        return (base + half * (sp[:k].reshape(nodes.shape) @ _GL_W),
                sp[k:].reshape(np.shape(u)))

    @cached_property
    def _arc_table_speeds(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per cell of :attr:`_arc_table`: |r'| at its start and at its end (each from
        inside the cell), for the start of :meth:`u_at_arc_length`'s iteration, and
        kappa, the bound of its Newton error after a step (about (|r'|' / 2|r'|) step^2):
        ten times the cell's mean relative change of speed, and 100 / width."""
        e, _ = self._arc_table
        with np.errstate(all="ignore"):
            lo = np.linalg.norm(self._evaluate(e[:-1], 1, "right"), axis=1)
            hi = np.linalg.norm(self._evaluate(e[1:], 1, "left"), axis=1)
            kappa = (10.0 * np.abs(hi - lo) / np.minimum(lo, hi) + 100.0) / np.diff(e)
        return lo, hi, kappa

    def u_at_arc_length(self, s: Any) -> np.ndarray:
        """Inverse of :meth:`arc_length_at`: the u where L(u) = s (vectorized).

        In the table's cell of s, Newton's iteration on L(u) - s from the inverse of the
        cell's cubic Hermite interpolant of L (its ends' lengths and speeds, within about
        1e-9 of the cell's width); each value stops on its own, where its step was below
        1e-15 of u or so small that the next one would be, so it does not depend on the
        others: one or two evaluations of L where the linear start took three or four."""
        e, cum = self._arc_table
        sp_lo, sp_hi, kappa_cell = self._arc_table_speeds
        ss = np.clip(checked_arc_length(s, cum[-1]), 0.0, cum[-1])
        shape, flat = ss.shape, ss.ravel()
        i = np.clip(np.searchsorted(cum, flat, side="right") - 1, 0, len(e) - 2)
        lo, hi = e[i], e[i + 1]
        if flat.size == 1:  # (the planners' one-point states: the same start, in floats)
            k, w = int(i[0]), float(hi[0] - lo[0])
            t = _hermite_inverse_at(float(flat[0] - cum[k]), float(cum[k + 1] - cum[k]),
                                    float(sp_lo[k]) * w, float(sp_hi[k]) * w)
            u = np.array([float(lo[0]) + w * t])
        else:
            u = lo + (hi - lo) * _hermite_inverse(flat - cum[i], cum[i + 1] - cum[i],
                                                  sp_lo[i] * (hi - lo), sp_hi[i] * (hi - lo))
        kappa = kappa_cell[i]  # (Newton's error after a step is below kappa step^2)
        todo = np.arange(flat.size)
        for _ in range(30):  # safeguarded Newton inside the cell
            length, sp = self._arc_length_and_speed(u[todo])
            f = length - flat[todo]
            step = np.where(sp > 0, f / np.where(sp > 0, sp, 1.0), 0.0)
            u_new = np.clip(u[todo] - step, lo[todo], hi[todo])
            tol = 1e-15 * np.maximum(1.0, np.abs(u[todo]))
            # done: the step was below round-off, or so small that the next one would be
            # (and inside the cell)
            done = (np.abs(u_new - u[todo]) <= tol) | (
                (kappa[todo] * step * step <= tol) & (u_new == u[todo] - step))
            u[todo] = u_new
            todo = todo[~done]
            if not todo.size:
                break
        return u.reshape(shape)

    # ------------------------------------------------------------------ checks
    def _check_regular(self, name: str | None = None) -> None:
        """Raise InvalidInputError for a zero-length path or a cusp (|r'(u)| = 0).

        |r'| is sampled on a grid of every smooth piece (one-sided at the piece ends);
        each discrete local minimum of the samples (up to ``_MAX_CUSP_CANDIDATES``, the
        smallest first) is refined by a bounded scalar minimization of |r'|^2 between its
        neighbours. A minimum below ``CUSP_RTOL`` times the mean speed is a cusp. Refining
        every local minimum (not only the smallest samples) finds a sharp interior cusp
        even when a slow but regular stretch elsewhere has smaller samples.
        """
        label = name or type(self).__name__
        grid_per_piece = 257
        edges = self.smooth_edges
        a, b = edges[:-1], edges[1:]
        keep = b > a
        g = (a[keep, None] + (b - a)[keep, None] * np.linspace(0.0, 1.0, grid_per_piece))
        flat = g.ravel()
        with np.errstate(all="ignore"):
            sp = np.linalg.norm(self._evaluate(flat, 1, "right"), axis=1).reshape(g.shape)
            sp[:, -1] = np.linalg.norm(self._evaluate(g[:, -1], 1, "left"), axis=1)
        mean = float(np.mean(sp))
        if not np.isfinite(mean):
            raise InvalidInputError(f"{label}: derivative is not finite on [0, 1]")
        chord = float(np.linalg.norm(self._evaluate(np.array([1.0]), 0, "left")
                                     - self._evaluate(np.array([0.0]), 0, "right")))
        if mean <= 1e-12 * max(1.0, chord):
            raise InvalidInputError(f"{label}: zero-length curve (|r'(u)| = 0 on all of [0, 1])")
        pad = np.pad(sp, ((0, 0), (1, 1)), constant_values=np.inf)
        is_min = (sp <= pad[:, :-2]) & (sp <= pad[:, 2:])
        rows, cols = np.nonzero(is_min)
        # a minimum that cannot fall to the cusp threshold within one grid step of its
        # sample is not refined: |r'| moves by at most h max |r''| there, with max |r''|
        # taken as CUSP_SLOPE_MARGIN times the largest of the three samples around it
        with np.errstate(all="ignore"):
            acc = np.linalg.norm(self._evaluate(flat, 2, "right"), axis=1).reshape(g.shape)
        acc = np.where(np.isfinite(acc), acc, np.inf)
        apad = np.pad(acc, ((0, 0), (1, 1)), mode="edge")
        near = np.maximum(np.maximum(apad[rows, cols], apad[rows, cols + 1]),
                          apad[rows, cols + 2])
        step = ((b - a)[keep] / (grid_per_piece - 1))[rows]
        reach = sp[rows, cols] - CUSP_SLOPE_MARGIN * step * near
        cand = np.nonzero(reach <= CUSP_RTOL * mean)[0]
        rows, cols = rows[cand], cols[cand]
        order = np.argsort(sp[rows, cols])[:_MAX_CUSP_CANDIDATES]
        for r, j in zip(rows[order], cols[order], strict=True):
            lo, hi = g[r, max(j - 1, 0)], g[r, min(j + 1, grid_per_piece - 1)]
            side = "left" if j == grid_per_piece - 1 else "right"
            res = optimize.minimize_scalar(
                lambda x, side=side: float(np.sum(self._evaluate(np.array([x]), 1, side)[0] ** 2)),
                bounds=(lo, hi), method="bounded", options={"xatol": 1e-13},
            )
            refined = float(np.sqrt(max(res.fun, 0.0)))
            smin, where = (refined, float(res.x)) if refined <= sp[r, j] else (
                float(sp[r, j]), float(g[r, j]))
            if smin <= CUSP_RTOL * mean:
                raise InvalidInputError(
                    f"{label}: cusp at u = {where:.12g}: |r'(u)| = {smin:.3g} is zero "
                    f"(a tool path must have nonzero speed everywhere in [0, 1])"
                )

    # ------------------------------------------------------------------ congruence
    def congruence_key(self) -> tuple[Any, ...] | None:
        """A key two paths share only where their derivatives of orders 1 to 3 are the
        same functions of u, bit for bit: the paths differ by a translation at most, so
        a plan of one, its axis positions moved, is a plan of the other (the driver
        plans such spans of a program once). None: no key (the family's derivatives
        depend on where the curve lies, as a NURBS's do, or it has none written)."""
        return None

    # ------------------------------------------------------------------ serialization
    @abstractmethod
    def to_dict(self) -> dict[str, Any]:
        """JSON-ready description with a ``"type"`` field."""

    def __repr__(self) -> str:
        return f"{type(self).__name__}(dim={self.dim})"


def path_to_dict(path: Path) -> dict[str, Any]:
    """The JSON-ready description of ``path`` (with its ``"type"`` field).

    Defined with the protocol, below the path families, since a composite writes its
    pieces with it; :mod:`feedplan.paths.io` exports it with the readers."""
    if not isinstance(path, Path):
        raise InvalidInputError(f"path_to_dict needs a Path; got {type(path).__name__}")
    return path.to_dict()


def continuity_order(left: np.ndarray, right: np.ndarray, length: float) -> Any:
    """Parametric continuity class C^k (k = -1..3) between one-sided derivatives.

    Parameters
    ----------
    left, right : ndarray, shape (4, dim) or (4, n, dim)
        Derivatives of order 0..3 from the left and from the right [mm per unit u^k].
    length : float [mm]
        Length scale of the curve; a position gap above ``POSITION_GAP_TOL`` is C^-1,
        and a jump of order k >= 1 counts when it exceeds ``DERIVATIVE_JUMP_RTOL``
        times max(|left_k|, |right_k|, length) (the floor keeps round-off on vanishing
        derivatives, such as r'' of a line, from counting as a jump).

    Returns
    -------
    int, or ndarray of int, shape (n,)
        The largest k such that orders 0..k agree (-1 when the positions differ).
    """
    lft, rgt = np.asarray(left, dtype=float), np.asarray(right, dtype=float)
    single = lft.ndim == 2
    if single:
        lft, rgt = lft[:, None], rgt[:, None]
    jump = np.linalg.norm(lft - rgt, axis=2)  # (4, n)
    scale = np.maximum(np.maximum(np.linalg.norm(lft, axis=2), np.linalg.norm(rgt, axis=2)),
                       length)
    ok = np.empty_like(jump, dtype=bool)
    ok[0] = jump[0] <= POSITION_GAP_TOL
    ok[1:] = jump[1:] <= DERIVATIVE_JUMP_RTOL * scale[1:]
    # first failing order minus one (3 when all agree)
    k = np.where(ok.all(axis=0), 3, np.argmin(ok, axis=0) - 1)
    return int(k[0]) if single else k
