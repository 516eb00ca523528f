"""Vectorized bracketed root finding for monotone functions (safeguarded Newton)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np


def solve_monotone(
    f: Callable[[np.ndarray], np.ndarray],
    df: Callable[[np.ndarray], np.ndarray],
    target: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    *,
    xtol: float = 1e-15,
    maxiter: int = 100,
) -> np.ndarray:
    """Solve f(x) = target for x in [lo, hi], elementwise, f monotone on each bracket.

    Newton steps that leave the current bracket are replaced by bisection, so the
    iteration always converges; the bracket shrinks on every step. Only the elements
    not yet converged are evaluated again.

    Parameters
    ----------
    f, df : callables
        Vectorized function and derivative.
    target, lo, hi : ndarray, shape (n,)
        Right-hand sides and brackets (lo <= hi).
    """
    target = np.atleast_1d(np.asarray(target, dtype=float))
    if target.size == 1:
        return np.array([_solve_scalar(f, df, float(target[0]), float(np.ravel(lo)[0]),
                                       float(np.ravel(hi)[0]), xtol, maxiter)])
    lo = np.broadcast_to(np.asarray(lo, dtype=float), target.shape).copy()
    hi = np.broadcast_to(np.asarray(hi, dtype=float), target.shape).copy()
    flo = f(lo) - target
    fhi = f(hi) - target
    increasing = fhi >= flo
    with np.errstate(divide="ignore", invalid="ignore"):
        frac = np.where(fhi != flo, -flo / (fhi - flo), 0.5)
    frac[np.isnan(frac)] = 0.5  # (+-inf are clipped to the bracket's ends below)
    x = lo + (hi - lo) * np.clip(frac, 0.0, 1.0)
    x = np.where(flo == 0, lo, np.where(fhi == 0, hi, x))
    idx = np.nonzero((flo != 0) & (fhi != 0))[0]
    with np.errstate(divide="ignore", invalid="ignore"):
        for _ in range(maxiter):
            if idx.size == 0:
                break
            full = idx.size == target.size  # no gathering while every element is open
            if full:
                xi, loi, hii, ti, inc = x, lo, hi, target, increasing
            else:
                xi, loi, hii, ti, inc = x[idx], lo[idx], hi[idx], target[idx], increasing[idx]
            fx = f(xi) - ti
            zero = fx == 0
            below = (fx < 0) == inc  # the root lies above xi (fx = 0 ends below)
            loi = np.where(below, xi, loi)
            hii = np.where(below, hii, xi)
            xn = xi - fx / df(xi)
            # a step that leaves the bracket (or is not finite: NaN compares false) bisects
            xn = np.where((xn >= loi) & (xn <= hii), xn, 0.5 * (loi + hii))
            xn = np.where(zero, xi, xn)
            tol = xtol * np.maximum(1.0, np.abs(xi))
            done = (np.abs(xn - xi) <= tol) | (hii - loi <= tol) | zero
            if full:
                x, lo, hi = xn, loi, hii
            else:
                x[idx], lo[idx], hi[idx] = xn, loi, hii
            idx = idx[~done]
    return x


def _solve_scalar(f, df, target: float, lo: float, hi: float, xtol: float, maxiter: int) -> float:
    """The one-element case of :func:`solve_monotone`, in plain floats."""
    one = np.empty(1)

    def g(x: float) -> float:
        one[0] = x
        return float(f(one)[0])

    def dg(x: float) -> float:
        one[0] = x
        return float(df(one)[0])

    return solve_scalar(g, dg, target, lo, hi, xtol=xtol, maxiter=maxiter)


def solve_scalar(g: Callable[[float], float], dg: Callable[[float], float], target: float,
                 lo: float, hi: float, *, xtol: float = 1e-15, maxiter: int = 100) -> float:
    """Solve g(x) = target for x in [lo, hi], g monotone there, with float callables:
    the safeguarded Newton iteration of :func:`solve_monotone` for one element."""
    flo, fhi = g(lo) - target, g(hi) - target
    if flo == 0:
        return lo
    if fhi == 0:
        return hi
    inc = fhi > flo
    x = lo + (hi - lo) * min(max(-flo / (fhi - flo), 0.0), 1.0) if fhi != flo else 0.5 * (lo + hi)
    for _ in range(maxiter):
        fx = g(x) - target
        if fx == 0:
            return x
        if (fx < 0) == inc:
            lo = x
        else:
            hi = x
        d = dg(x)
        xn = x - fx / d if d != 0 else np.nan
        if not (lo <= xn <= hi):
            xn = 0.5 * (lo + hi)
        scale = max(1.0, abs(x))
        if abs(xn - x) <= xtol * scale or hi - lo <= xtol * scale:
            return xn
        x = xn
    return x
