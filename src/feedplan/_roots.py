"""Vectorized bracketed root finding for monotone functions (safeguarded Newton)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

#: open elements at which :func:`solve_monotone` with ``scalar`` finishes in floats: an
#: array step costs about ten float steps of one element (fewer M instructions on
#: Example 2 and the rose petal at 6 than at 2, benchmarks/instructions_cj.py's method)
SCALAR_FINISH = 6


def solve_monotone(
    f: Callable[[np.ndarray], np.ndarray],
    df: Callable[[np.ndarray], np.ndarray],
    target: np.ndarray,
    lo: np.ndarray | float,
    hi: np.ndarray | float,
    *,
    xtol: float = 1e-15,
    maxiter: int = 100,
    f_ends: tuple[float, float] | None = None,
    scalar: tuple[Callable[[float], float], Callable[[float], float]] | None = None,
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
        Right-hand sides and brackets (lo <= hi); a float bracket end is broadcast.
    f_ends : (float, float), optional
        f(lo) and f(hi) where ``lo`` and ``hi`` are floats (the same bracket for every
        element), known to the caller: f is then not evaluated at the ends.
    scalar : (g, dg), optional
        f and df as float callables, rounding as f and df do: the last
        :data:`SCALAR_FINISH` open elements finish the same iteration in floats (an
        element near a double root takes 10-30 steps, and an array step costs about
        ten float steps).
    """
    target = np.atleast_1d(np.asarray(target, dtype=float))
    if target.size == 1:
        return np.array([_solve_scalar(f, df, float(target[0]), float(np.ravel(lo)[0]),
                                       float(np.ravel(hi)[0]), xtol, maxiter)])
    lo = np.broadcast_to(np.asarray(lo, dtype=float), target.shape)
    hi = np.broadcast_to(np.asarray(hi, dtype=float), target.shape)
    if f_ends is None:
        flo = f(lo) - target
        fhi = f(hi) - target
    else:
        flo = f_ends[0] - target
        fhi = f_ends[1] - target
    increasing, x = first_iterate(flo, fhi, lo, hi)
    # the open elements are worked on compacted (xi, loi, ...; idx their places in x,
    # None while every element is open): converged ones leave when they converge
    open_ = (flo != 0) & (fhi != 0)
    if open_.all():
        idx = None
        xi, loi, hii, ti, inc = x, lo, hi, target, increasing
    else:
        idx = np.nonzero(open_)[0]
        xi, loi, hii, ti, inc = x[idx], lo[idx], hi[idx], target[idx], increasing[idx]
    # brackets inside [-1, 1] (the path parameter's) keep every iterate there, where the
    # tolerance xtol * max(1, |x|) is xtol itself
    unit = bool(np.all(np.abs(lo) <= 1.0) and np.all(np.abs(hi) <= 1.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        for it in range(maxiter):
            if xi.size == 0:
                break
            if scalar is not None and xi.size <= SCALAR_FINISH:
                if idx is None:
                    idx = np.arange(x.size)
                for i in range(xi.size):
                    x[idx[i]] = _scalar_iterations(*scalar, float(ti[i]), float(xi[i]),
                                                   float(loi[i]), float(hii[i]), bool(inc[i]),
                                                   xtol, maxiter - it)
                return x
            tol = xtol if unit else xtol * np.maximum(1.0, np.abs(xi))
            xn, loi, hii, done = newton_step(xi, f(xi) - ti, df(xi), loi, hii, inc, tol)
            if done.any():
                if idx is None:
                    idx = np.arange(x.size)
                x[idx[done]] = xn[done]
                keep = ~done
                idx = idx[keep]
                xi, loi, hii, ti, inc = xn[keep], loi[keep], hii[keep], ti[keep], inc[keep]
            else:
                xi = xn
    if xi.size:  # out of iterations: the last iterates
        if idx is None:
            return xi
        x[idx] = xi
    return x


def first_iterate(flo: np.ndarray, fhi: np.ndarray, lo: np.ndarray, hi: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray]:
    """(increasing, first iterate) of the safeguarded Newton iteration from the residuals
    ``flo``, ``fhi`` at the brackets' ends: the secant's root, clipped to the bracket (an
    end where its residual is zero)."""
    increasing = fhi >= flo
    with np.errstate(divide="ignore", invalid="ignore"):
        frac = np.where(fhi != flo, -flo / (fhi - flo), 0.5)
    frac[np.isnan(frac)] = 0.5  # (+-inf are clipped to the bracket's ends below)
    x = lo + (hi - lo) * np.clip(frac, 0.0, 1.0)
    return increasing, np.where(flo == 0, lo, np.where(fhi == 0, hi, x))


def newton_step(xi: np.ndarray, fx: np.ndarray, dfx: np.ndarray, loi: np.ndarray,
                hii: np.ndarray, inc: np.ndarray, tol: Any
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """One safeguarded Newton step of the open elements: (next iterate, new bracket ends,
    converged), from the residual ``fx`` and derivative ``dfx`` at ``xi`` (call it under
    ``np.errstate(divide="ignore", invalid="ignore")``)."""
    zero = fx == 0
    below = (fx < 0) == inc  # the root lies above xi (fx = 0 ends below)
    loi = np.where(below, xi, loi)
    hii = np.where(below, hii, xi)
    xn = xi - fx / dfx
    # a step that leaves the bracket (or is not finite: NaN compares false) bisects, and
    # so does a step farther than tol onto the bracket's other end: where round-off
    # blurs f, Newton can jump to and fro between two iterates a few ulps apart that are
    # then the bracket's ends
    stuck = ((xn == loi) | (xn == hii)) & (np.abs(xn - xi) > tol)
    xn = np.where((xn >= loi) & (xn <= hii) & ~stuck, xn, 0.5 * (loi + hii))
    if zero.any():
        xn = np.where(zero, xi, xn)
    # (an element with fx = 0 has xn = xi: done by the first test)
    done = (np.abs(xn - xi) <= tol) | (hii - loi <= tol)
    return xn, loi, hii, done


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
                 lo: float, hi: float, *, xtol: float = 1e-15, maxiter: int = 100,
                 g_ends: tuple[float, float] | None = None) -> float:
    """Solve g(x) = target for x in [lo, hi], g monotone there, with float callables:
    the safeguarded Newton iteration of :func:`solve_monotone` for one element
    (``g_ends`` as its ``f_ends``)."""
    if g_ends is None:
        flo, fhi = g(lo) - target, g(hi) - target
    else:
        flo, fhi = g_ends[0] - target, g_ends[1] - target
    if flo == 0:
        return lo
    if fhi == 0:
        return hi
    inc = fhi > flo
    if fhi != flo:
        x = lo + (hi - lo) * min(max(-flo / (fhi - flo), 0.0), 1.0)
    else:
        x = 0.5 * (lo + hi)
    return _scalar_iterations(g, dg, target, x, lo, hi, inc, xtol, maxiter)


def _scalar_iterations(g: Callable[[float], float], dg: Callable[[float], float],
                       target: float, x: float, lo: float, hi: float, inc: bool,
                       xtol: float, maxiter: int) -> float:
    """The iterations of :func:`solve_scalar` from the iterate x in the bracket [lo, hi]
    (``inc``: g increases), the steps of :func:`newton_step` in floats."""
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
        scale = max(1.0, abs(x))
        if not (lo <= xn <= hi) or ((xn == lo or xn == hi) and abs(xn - x) > xtol * scale):
            xn = 0.5 * (lo + hi)  # (as solve_monotone: out of the bracket, or stuck)
        if abs(xn - x) <= xtol * scale or hi - lo <= xtol * scale:
            return xn
        x = xn
    return x
