"""Polynomial paths: power basis (:class:`Polynomial`) and Bernstein basis (:class:`Bezier`)."""

from __future__ import annotations

from math import comb
from typing import Any

import numpy as np

from .._validate import as_finite_array
from ..errors import InvalidInputError
from ..tolerances import CUSP_RTOL
from .base import Path


class Polynomial(Path):
    """r_k(u) = sum_i c[k][i] u^i, u in [0, 1] [mm].

    Parameters
    ----------
    coefficients : sequence of sequences of float
        One list per axis, ascending powers: ``[[0, 10], [0, 0, 10]]`` is (10u, 10u^2).
    """

    def __init__(self, coefficients: Any):
        if not isinstance(coefficients, list | tuple | np.ndarray) or len(coefficients) == 0:
            raise InvalidInputError(
                f"Polynomial coefficients must be a non-empty list (one list per axis); "
                f"got {coefficients!r}"
            )
        rows = []
        for k, c in enumerate(coefficients):
            arr = as_finite_array(f"Polynomial coefficients of axis {k}", c)
            if arr.ndim != 1 or arr.size == 0:
                raise InvalidInputError(
                    f"Polynomial coefficients of axis {k} must be a non-empty 1-D list; "
                    f"got shape {arr.shape}"
                )
            rows.append(arr)
        deg = max(len(r) for r in rows)
        self.coefficients = np.zeros((len(rows), max(deg, 4)))
        for k, r in enumerate(rows):
            self.coefficients[k, : len(r)] = r
        self.dim = len(rows)
        self.breakpoints = np.empty(0)
        self._derived = [self.coefficients]
        c = self.coefficients
        for _ in range(3):
            n = c.shape[1]
            c = c[:, 1:] * np.arange(1, n)[None, :] if n > 1 else np.zeros_like(c)
            self._derived.append(c)
        # orders 0..3 in one (4 dim, n) table, zero-padded at the high powers: Horner on
        # it gives each order's values bit for bit (the padding only adds 0 * u + 0)
        n = self.coefficients.shape[1]
        self._stacked = np.vstack([np.pad(d, ((0, 0), (0, n - d.shape[1]))) for d in self._derived])
        # per order and axis, the coefficients from the highest power down, as floats
        self._horner = [[[float(v) for v in row[::-1]] for row in d] for d in self._derived]
        self._check_regular("Polynomial")

    def _evaluate(self, u: np.ndarray, order: int, side: str) -> np.ndarray:
        if u.size == 1:  # the planner's root solves: Horner in floats (the same roundings)
            x = float(u[0])
            out = np.empty((1, self.dim))
            for k, row in enumerate(self._horner[order]):
                acc = 0.0
                for ci in row:
                    acc = acc * x + ci
                out[0, k] = acc
            return out
        c = self._derived[order]
        out = np.zeros((u.size, self.dim))
        for i in range(c.shape[1] - 1, -1, -1):  # Horner, all axes at once
            out = out * u[:, None] + c[:, i][None, :]
        return out

    def _derivatives_at(self, u: float, side: str) -> list[list[float]]:
        out = []
        for rows in self._horner:  # the floats of _evaluate's one-element case
            vals = []
            for row in rows:
                acc = 0.0
                for ci in row:
                    acc = acc * u + ci
                vals.append(acc)
            out.append(vals)
        return out

    def _derivatives(self, u: np.ndarray, side: str) -> np.ndarray:
        if u.size == 1:  # the planner's single-point evaluations
            return np.array(self._derivatives_at(float(u[0]), side))[:, None, :]
        c = self._stacked
        out = np.zeros((u.size, c.shape[0]))
        for i in range(c.shape[1] - 1, -1, -1):  # _evaluate's Horner, all orders at once
            out = out * u[:, None] + c[:, i][None, :]
        return np.ascontiguousarray(out.reshape(u.size, 4, self.dim).transpose(1, 0, 2))

    def _evaluate_axes(self, u: np.ndarray, order: int, side: str, k: int) -> np.ndarray:
        row = self._derived[order][k]
        out = np.zeros(u.size)
        for i in range(row.size - 1, -1, -1):  # _evaluate's Horner, one axis
            out = out * u + row[i]
        return out

    def _evaluate_axis(self, u: float, order: int, side: str, k: int) -> float:
        acc = 0.0
        for ci in self._horner[order][k]:  # as the one-element case of _evaluate
            acc = acc * u + ci
        return acc

    def congruence_key(self) -> tuple[Any, ...]:
        # (the derivatives' coefficient tables: every coefficient but the constant one)
        return ("Polynomial", self.coefficients.shape, self._derived[1].tobytes())

    def to_dict(self) -> dict[str, Any]:
        return {"type": "Polynomial", "coefficients": self.coefficients.tolist()}


def bernstein_to_power(control_points: np.ndarray) -> np.ndarray:
    """Power-basis coefficients, shape (dim, n + 1), of the Bezier curve of degree n.

    c_j = C(n, j) sum_i (-1)^(j - i) C(j, i) P_i, summed exactly and rounded once, so
    each coefficient is the float nearest to its exact value. Every float is an integer
    over a power of two: per axis the points are written over their common denominator
    and summed as integers; Python's integer division rounds correctly.
    """
    p = np.asarray(control_points, dtype=float)
    n = p.shape[0] - 1
    weights = [[comb(n, j) * (-1) ** (j - i) * comb(j, i) for i in range(j + 1)]
               for j in range(n + 1)]
    out = np.empty((p.shape[1], n + 1))
    for k in range(p.shape[1]):
        ratios = [float(v).as_integer_ratio() for v in p[:, k]]
        den = max(d for _, d in ratios)
        num = [a * (den // d) for a, d in ratios]
        for j in range(n + 1):
            out[k, j] = sum(w * q for w, q in zip(weights[j], num[:j + 1], strict=True)) / den
    return out


#: highest Bezier degree evaluated through its power form (on [0, 1] the power form's
#: error grows like 2^n times the control net's; de Casteljau's above it)
POWER_FORM_MAX_DEGREE = 5


class Bezier(Path):
    """Bezier curve r(u) = sum_i B_{i,n}(u) P_i, u in [0, 1] [mm].

    Up to degree ``POWER_FORM_MAX_DEGREE`` it is evaluated as the :class:`Polynomial`
    of its exact power form (:func:`bernstein_to_power`): the planners' roundings, and
    so their plans, do not depend on which of the two one curve is written as. Above
    it, by de Casteljau's algorithm (vectorized over u) on the control net and on its
    difference nets for the derivatives: r^(k) is the Bezier curve of degree n - k
    with control points n!/(n-k)! Delta^k P_i.

    Parameters
    ----------
    control_points : array_like, shape (n + 1, dim) [mm]
        At least 2 points (degree n >= 1).
    """

    def __init__(self, control_points: Any):
        p = as_finite_array("Bezier control_points", control_points)
        if p.ndim != 2 or p.shape[0] < 2 or p.shape[1] < 1:
            raise InvalidInputError(
                f"Bezier control_points must have shape (n + 1, dim) with at least 2 points "
                f"(degree + 1 for degree >= 1); got shape {p.shape}"
            )
        self.control_points = p
        self.degree = p.shape[0] - 1
        self.dim = p.shape[1]
        self.breakpoints = np.empty(0)
        nets = [p]
        for k in range(1, 4):
            prev = nets[-1]
            if prev.shape[0] > 1:
                nets.append((self.degree - k + 1) * np.diff(prev, axis=0))
            else:
                nets.append(np.zeros((1, self.dim)))
        self._nets = nets
        self._net_lists = [net.T.tolist() for net in nets]  # [order][axis]: floats
        self._power: Polynomial | None = None
        self._check_regular("Bezier")
        if self.degree <= POWER_FORM_MAX_DEGREE:
            self._power = Polynomial(bernstein_to_power(p))

    @staticmethod
    def _casteljau(net: np.ndarray, u: np.ndarray) -> np.ndarray:
        b = np.broadcast_to(net[None, :, :], (u.size, *net.shape)).astype(np.result_type(u, float))
        t = u[:, None, None]
        for _ in range(net.shape[0] - 1):  # loop over the degree, never over points
            b = b[:, :-1] + t * (b[:, 1:] - b[:, :-1])
        return b[:, 0]

    @staticmethod
    def _casteljau_at(b: list[float], t: float) -> float:
        """:meth:`_casteljau` of one axis at one t, in floats (the same roundings)."""
        for _ in range(len(b) - 1):
            b = [lo + t * (hi - lo) for lo, hi in zip(b[:-1], b[1:], strict=True)]
        return b[0]

    def _evaluate(self, u: np.ndarray, order: int, side: str) -> np.ndarray:
        if self._power is not None:
            return self._power._evaluate(u, order, side)
        return self._casteljau(self._nets[order], u)

    def _evaluate_axis(self, u: float, order: int, side: str, k: int) -> float:
        if self._power is not None:
            return self._power._evaluate_axis(u, order, side, k)
        return self._casteljau_at(self._net_lists[order][k], u)

    def _derivatives_at(self, u: float, side: str) -> list[list[float]]:
        if self._power is not None:
            return self._power._derivatives_at(u, side)
        return [[self._casteljau_at(b, u) for b in axes] for axes in self._net_lists]

    def _derivatives(self, u: np.ndarray, side: str) -> np.ndarray:
        if self._power is not None:
            return self._power._derivatives(u, side)
        return np.stack([self._evaluate(u, k, side) for k in range(4)])

    def _evaluate_axes(self, u: np.ndarray, order: int, side: str, k: int) -> np.ndarray:
        if self._power is not None:
            return self._power._evaluate_axes(u, order, side, k)
        return self._casteljau(self._nets[order][:, k:k + 1], u)[:, 0]

    def _check_regular(self, name: str | None = None) -> None:
        """The cusp check, with a rigorous shortcut for the common regular curve.

        Between two of n uniform samples |r'| can fall below the smaller sample by
        at most max|r''| du / 2, and max|r''| is at most the largest control point of
        the second hodograph (convex hull). When that bound keeps the speed above
        ``CUSP_RTOL`` times its mean the curve has no cusp and the (slower) search of
        :meth:`Path._check_regular` is skipped; otherwise that search decides.
        """
        n = 257
        with np.errstate(all="ignore"):
            sp = np.linalg.norm(self._casteljau(self._nets[1], np.linspace(0.0, 1.0, n)), axis=1)
            bound = float(np.max(np.linalg.norm(self._nets[2], axis=1))) / (2 * (n - 1))
            mean = float(np.mean(sp))
        if np.isfinite(mean) and np.isfinite(bound) and mean > 0 and \
                float(np.min(sp)) - bound > CUSP_RTOL * mean:
            return
        super()._check_regular(name)

    def congruence_key(self) -> tuple[Any, ...]:
        if self._power is not None:  # (evaluated as its power form)
            return ("Bezier", *self._power.congruence_key())
        return ("Bezier", self.control_points.shape, self._nets[1].tobytes())

    def to_dict(self) -> dict[str, Any]:
        return {"type": "Bezier", "control_points": self.control_points.tolist()}
