"""B-spline and NURBS paths.

The spline is converted once, at construction, to a piecewise polynomial: on every
nonempty knot interval [t_i, t_{i+1}) the homogeneous coordinates (w P, w) are a
polynomial in (u - t_i), whose Taylor coefficients come from
``scipy.interpolate.BSpline`` derivatives at t_i. Evaluation is then a vectorized
Horner scheme with an explicit choice of the interval, so ``side="left"`` at a knot
uses the polynomial of the interval to the left exactly.

For a NURBS, r = A / W with A = sum w_i P_i N_i and W = sum w_i N_i; derivatives up
to order 3 follow from Leibniz's rule A^(k) = sum_j C(k, j) W^(j) r^(k-j) (the
quotient rule on homogeneous coordinates).
"""

from __future__ import annotations

from bisect import bisect_left, bisect_right
from math import comb, factorial
from typing import Any

import numpy as np
from scipy.interpolate import BSpline as _SciPyBSpline

from .._validate import as_finite_array
from ..errors import InvalidInputError
from .base import Path, continuity_order


class BSpline(Path):
    """B-spline curve, or NURBS when ``weights`` are given, u in [0, 1] [mm].

    Parameters
    ----------
    control_points : array_like, shape (n, dim) [mm]
        At least ``degree + 1`` points.
    degree : int
        Polynomial degree p >= 1 (3 = cubic).
    knots : array_like, shape (n + p + 1,), optional
        Non-decreasing knot vector. Without it the spline is clamped and uniform.
        The domain [t_p, t_n] is mapped affinely onto [0, 1] (the stored ``knots``
        are the normalized ones). Interior knots may repeat at most p times.
    weights : array_like, shape (n,), optional
        Positive weights: the curve is then a NURBS (rational B-spline).

    Attributes
    ----------
    breakpoints : ndarray, shape (m,)
        The distinct interior knots (normalized to (0, 1)).
    stops : tuple of float
        Interior knots where the curve is not C^2 (jerk would be unbounded there at
        nonzero feed).
    """

    def __init__(self, control_points: Any, degree: int = 3, knots: Any = None,
                 weights: Any = None):
        p = as_finite_array("BSpline control_points", control_points)
        if p.ndim != 2 or p.shape[1] < 1:
            raise InvalidInputError(
                f"BSpline control_points must have shape (n, dim); got shape {p.shape}"
            )
        if isinstance(degree, bool) or not isinstance(degree, int | np.integer) or degree < 1:
            raise InvalidInputError(f"BSpline degree must be an integer >= 1; got {degree!r}")
        deg = int(degree)
        n, dim = p.shape
        if n < deg + 1:
            raise InvalidInputError(
                f"BSpline control polygon has {n} points but degree {deg} needs at least "
                f"degree + 1 = {deg + 1}"
            )
        if knots is None:
            inner = np.linspace(0.0, 1.0, n - deg + 1)
            t = np.concatenate([np.zeros(deg), inner, np.ones(deg)])
        else:
            t = as_finite_array("BSpline knots", knots, ndim=1)
            if t.size != n + deg + 1:
                raise InvalidInputError(
                    f"BSpline knots must have n + degree + 1 = {n + deg + 1} values for "
                    f"{n} control points of degree {deg}; got {t.size}"
                )
            dec = np.nonzero(np.diff(t) < 0)[0]
            if dec.size:
                i = int(dec[0])
                raise InvalidInputError(
                    f"BSpline knots must be non-decreasing; knot {i + 1} = {float(t[i + 1])!r} < "
                    f"knot {i} = {float(t[i])!r}"
                )
            lo, hi = t[deg], t[n]
            if not hi > lo:
                raise InvalidInputError(
                    f"BSpline knots: the domain [t_p, t_n] = [{float(lo)!r}, {float(hi)!r}] is "
                    f"empty (zero-length curve)"
                )
            if lo != 0.0 or hi != 1.0:
                t = (t - lo) / (hi - lo)
                t[deg], t[n] = 0.0, 1.0
        interior, counts = np.unique(t[(t > 0.0) & (t < 1.0)], return_counts=True)
        if np.any(counts > deg):
            i = int(np.argmax(counts > deg))
            raise InvalidInputError(
                f"BSpline knot {float(interior[i])!r} repeats {counts[i]} times; an interior knot "
                f"may repeat at most degree = {deg} times (more breaks the curve)"
            )
        if weights is None:
            w = None
        else:
            w = as_finite_array("BSpline weights", weights, ndim=1)
            if w.size != n:
                raise InvalidInputError(
                    f"BSpline weights must have one value per control point ({n}); got {w.size}"
                )
            bad = np.nonzero(w <= 0)[0]
            if bad.size:
                raise InvalidInputError(
                    f"BSpline weights must be > 0; weight {int(bad[0])} is {float(w[bad[0]])!r}"
                )
        self.control_points = p
        self.degree = deg
        self.knots = t
        self.weights = w
        self.dim = dim
        self.breakpoints = interior.astype(float)
        self._build()
        self._check_regular("NURBS" if w is not None else "BSpline")
        self._stops = self._find_stops()

    # ------------------------------------------------------------------ construction
    def _build(self) -> None:
        deg, t = self.degree, self.knots
        hom = self.control_points if self.weights is None else np.column_stack(
            [self.control_points * self.weights[:, None], self.weights])
        spl = _SciPyBSpline(t, hom, deg, extrapolate=False)
        starts = np.concatenate([[0.0], self.breakpoints])
        # Taylor coefficients at the left end of each interval, highest power first;
        # scipy evaluates right-continuously, i.e. on the interval starting at t_i.
        coef = np.stack([spl(starts, nu=j) / factorial(j) for j in range(deg, -1, -1)], axis=1)
        self._starts = starts
        self._coef = [coef]  # (m, deg + 1, D), then the derivative polynomials
        for _ in range(3):
            c = self._coef[-1]
            q = c.shape[1] - 1  # current degree
            if q == 0:
                self._coef.append(np.zeros_like(c))
            else:
                self._coef.append(c[:, :-1] * np.arange(q, 0, -1)[None, :, None])
        if self.weights is not None:  # (the tables of _rational)
            # orders 0..3 in one table, the lower powers' rows padded with leading zeros
            # (a Horner step 0 x + c is c exactly): one gather per call for all orders
            P = self._coef[0].shape[1]
            self._coef_all = np.zeros((starts.size, 4, P, hom.shape[1]))
            for k, c in enumerate(self._coef):
                self._coef_all[:, k, P - c.shape[1]:] = c
            # and per axis with the weight (a NURBS's one-axis evaluations)
            self._coef_axis = [np.ascontiguousarray(self._coef_all[..., [k, -1]])
                               for k in range(self.dim)]
        # the same tables as floats, [order][interval][axis] -> powers from the highest
        # (the planner's single-point evaluations, without numpy's per-call cost)
        self._starts_list = self._starts.tolist()
        self._coef_lists = [c.transpose(0, 2, 1).tolist() for c in self._coef]

    def _find_stops(self) -> tuple[float, ...]:
        if not self.breakpoints.size:
            return ()
        left = self._derivatives(self.breakpoints, "left")
        right = self._derivatives(self.breakpoints, "right")
        cls = continuity_order(left, right, self.length)
        return tuple(float(b) for b in self.breakpoints[cls < 2])

    @property
    def stops(self) -> tuple[float, ...]:
        return self._stops

    # ------------------------------------------------------------------ evaluation
    def _interval(self, u: np.ndarray, side: str) -> np.ndarray:
        ur = np.real(u)
        # (searchsorted gives 0 .. m, so only the lower end needs clipping)
        i = np.searchsorted(self._starts, ur, side="left" if side == "left" else "right") - 1
        return np.maximum(i, 0, out=i)

    def _homogeneous(self, u: np.ndarray, order: int, side: str) -> np.ndarray:
        i = self._interval(u, side)
        c = self._coef[order]  # (m, q + 1, D); gather one power at a time (memory n x D)
        x = (u - self._starts[i])[:, None]
        out = c[i, 0].astype(np.result_type(u, float))
        for j in range(1, c.shape[1]):
            out = out * x + c[i, j]
        return out

    def _interval_at(self, u: float, side: str) -> int:
        """:meth:`_interval` at one float u."""
        find = bisect_left if side == "left" else bisect_right
        return min(max(find(self._starts_list, u) - 1, 0), len(self._starts_list) - 1)

    def _evaluate_axis(self, u: float, order: int, side: str, k: int) -> float:
        if self.weights is not None:
            return self._rational_at(u, side, order, k)[order][0]
        i = self._interval_at(u, side)
        x = u - self._starts_list[i]
        row = self._coef_lists[order][i][k]
        acc = row[0]  # _homogeneous's Horner, in floats
        for ci in row[1:]:
            acc = acc * x + ci
        return acc

    def _derivatives_at(self, u: float, side: str) -> list[list[float]]:
        if self.weights is not None:
            return self._rational_at(u, side, 3, None)
        i = self._interval_at(u, side)
        x = u - self._starts_list[i]
        out = []
        for table in self._coef_lists:
            vals = []
            for row in table[i]:
                acc = row[0]
                for ci in row[1:]:
                    acc = acc * x + ci
                vals.append(acc)
            out.append(vals)
        return out

    def _evaluate_axes(self, u: np.ndarray, order: int, side: str, k: int) -> np.ndarray:
        if self.weights is not None:
            return self._rational(u, side, order, axis=k)[order][:, 0]
        i = self._interval(u, side)
        c = self._coef[order][:, :, k]
        x = u - self._starts[i]
        out = c[i, 0].astype(np.result_type(u, float))
        for j in range(1, c.shape[1]):  # _homogeneous's Horner, one axis
            out = out * x + c[i, j]
        return out

    def _evaluate(self, u: np.ndarray, order: int, side: str) -> np.ndarray:
        if self.weights is None:
            return self._homogeneous(u, order, side)
        return self._rational(u, side, order)[order]

    def _derivatives(self, u: np.ndarray, side: str) -> np.ndarray:
        if self.weights is not None:
            return self._rational(u, side, 3)
        # _homogeneous of each order, the interval found once
        i = self._interval(u, side)
        x = (u - self._starts[i])[:, None]
        out = np.empty((4, u.size, self.dim), dtype=np.result_type(u, float))
        for k, c in enumerate(self._coef):
            acc = c[i, 0].astype(out.dtype)
            for j in range(1, c.shape[1]):
                acc = acc * x + c[i, j]
            out[k] = acc
        return out

    def _rational(self, u: np.ndarray, side: str, kmax: int,
                  axis: int | None = None) -> np.ndarray:
        """NURBS derivatives of order 0..kmax by Leibniz's rule; shape (kmax + 1, n, dim),
        or (kmax + 1, n, 1) of one ``axis`` (each axis's recursion is its own, so the
        one-axis values are the all-axes ones exactly)."""
        i = self._interval(u, side)
        table = self._coef_all if axis is None else self._coef_axis[axis]
        c = table[i, :kmax + 1]  # (n, orders, powers, axes and the weight)
        x = (u - self._starts[i])[:, None, None]
        h = c[:, :, 0].astype(np.result_type(u, float))  # _homogeneous's Horner
        for j in range(1, c.shape[2]):
            h = h * x + c[:, :, j]
        r: list[np.ndarray] = []
        for k in range(kmax + 1):
            acc = h[:, k, :-1].copy()
            for j in range(1, k + 1):
                acc -= comb(k, j) * h[:, j, -1:] * r[k - j]
            r.append(acc / h[:, 0, -1:])
        return np.stack(r)

    def _rational_at(self, u: float, side: str, kmax: int,
                     axis: int | None) -> list[list[float]]:
        """:meth:`_rational` at one float u, in floats with the same roundings: per order
        the list of every axis's value (or of ``axis``'s alone)."""
        i = self._interval_at(u, side)
        x = u - self._starts_list[i]
        axes = range(self.dim) if axis is None else (axis,)
        h = []  # per order: the homogeneous numerators of ``axes``, then the weight
        for table in self._coef_lists[:kmax + 1]:
            vals = []
            for row in [table[i][a] for a in axes] + [table[i][-1]]:
                acc = row[0]
                for ci in row[1:]:
                    acc = acc * x + ci
                vals.append(acc)
            h.append(vals)
        w0 = h[0][-1]
        r: list[list[float]] = []
        for k in range(kmax + 1):
            out = []
            for a in range(len(axes)):
                acc = h[k][a]
                for j in range(1, k + 1):
                    acc -= comb(k, j) * h[j][-1] * r[k - j][a]
                out.append(acc / w0)
            r.append(out)
        return r

    def congruence_key(self) -> tuple[Any, ...] | None:
        if self.weights is not None:  # (a NURBS's derivatives depend on its position)
            return None
        return ("BSpline", self._coef[1].shape, self._starts.tobytes(),
                self._coef[1].tobytes())

    # ------------------------------------------------------------------ serialization
    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {"type": "BSpline", "control_points": self.control_points.tolist(),
                             "degree": self.degree, "knots": self.knots.tolist()}
        if self.weights is not None:
            d["weights"] = self.weights.tolist()
        return d
