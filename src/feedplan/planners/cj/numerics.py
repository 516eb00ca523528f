"""The scalar numerics of the construction.

Real roots of the arcs' polynomials, bracketed roots and bounded minima of margins,
the edge of a search function's domain.
"""

from __future__ import annotations

import numpy as np
from scipy import optimize


def _poly_roots(coeffs: list[float]) -> np.ndarray:
    """The real roots of the polynomial ``coeffs`` (highest power first): np.roots's
    companion-matrix eigenvalues, the same matrix built in floats (np.roots's own checks
    cost twice its eigenvalue solve on these 2 x 2 and 3 x 3 matrices), zero roots for
    trailing zeros, complex roots dropped unless their imaginary part is round-off."""
    first = next((i for i, c in enumerate(coeffs) if abs(c) > 0), None)
    if first is None:
        return np.empty(0)
    last = max(i for i, c in enumerate(coeffs) if c != 0)  # NaN counts, as in np.roots
    p = [float(c) for c in coeffs[first:last + 1]]
    n = len(p) - 1
    roots: list = []
    if n > 0:
        companion = np.zeros((n, n))
        companion[0] = [-c / p[0] for c in p[1:]]
        for i in range(1, n):
            companion[i, i - 1] = 1.0
        roots = np.linalg.eigvals(companion).tolist()
    roots += [0.0] * (len(coeffs) - 1 - last)
    return np.array([r if type(r) is float else r.real for r in roots
                     if type(r) is float or abs(r.imag) <= 1e-9 * max(1.0, abs(r))])


def _brentq(f, a: float, b: float, xtol: float) -> float:
    """brentq to rtol 1e-15 that returns its last bracketed estimate where it runs out
    of iterations instead of raising: the functions bracketed here (a run's margin as a
    function of its start) are round-off noisy at that tolerance, and Brent's steps can
    stall on the noise (scipy raised RuntimeError once in the first 131 problems of the
    large property profile). What the estimate is used for is checked afterwards (the touch's
    acceptance, the final check), so an unconverged last digit cannot pass a violation."""
    root, _ = optimize.brentq(f, a, b, xtol=xtol, rtol=1e-15, maxiter=200,
                              full_output=True, disp=False)
    return float(root)


class _Settled(Exception):
    """An iterate of :func:`_brentq_settled` where the function is within its tolerance."""

    def __init__(self, x: float):
        super().__init__(x)
        self.x = x


def _brentq_settled(f, a: float, b: float, xtol: float, ftol: float) -> float:
    """:func:`_brentq` that stops at the first iterate x with |f(x)| <= ``ftol``.

    For the back-off searches, whose every evaluation is a whole trial run: their
    functions are normalized margins, round-off noisy at about 1e-15, and Brent's last
    two or three steps at xtol ~ 1e-16 refine that noise (a touch is accepted within
    TOUCH_TOL = 1e-6, the final check allows 1e-7 over a bound); ``ftol`` stops there."""

    def g(x: float) -> float:
        v = f(x)
        if abs(v) <= ftol:
            raise _Settled(x)
        return v

    try:
        return _brentq(g, a, b, xtol)
    except _Settled as hit:
        return float(hit.x)


def _minimize(f, lo: float, hi: float, xatol: float):
    """scipy's bounded minimize_scalar on [lo, hi]. The margins minimized here are +inf
    where their limit does not apply (an axis at x_k' = 0, no backward run over u);
    the method's parabolic step is then inf - inf and it takes a golden-section step
    instead, as it should; numpy's warning about that NaN is not for the user."""
    with np.errstate(invalid="ignore", over="ignore"):
        return optimize.minimize_scalar(f, bounds=(lo, hi), method="bounded",
                                        options={"xatol": xatol})


_FLOAT_MAX = float(np.finfo(float).max)


def _nan_to_num(v: float) -> float:
    """np.nan_to_num(v, nan=-1.0) of one float: NaN -> -1, +-inf -> +-the largest float."""
    if v != v:
        return -1.0
    if v == np.inf:
        return _FLOAT_MAX
    if v == -np.inf:
        return -_FLOAT_MAX
    return v


def _domain_edge(defined, lo: float, hi: float, iterations: int) -> float:
    """The last point of [lo, hi] where ``defined`` holds, by bisection (it holds at lo,
    not at hi)."""
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        if mid <= lo or mid >= hi:
            break
        if defined(mid):
            lo = mid
        else:
            hi = mid
    return lo
