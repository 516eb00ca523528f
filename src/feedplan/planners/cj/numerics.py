"""The scalar numerics of the construction.

Real roots of the arcs' polynomials, bracketed roots and bounded minima of margins,
the edge of a search function's domain.
"""

from __future__ import annotations

import math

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


def _quadratic_root_settled(f, a: float, b: float, xtol: float, ftol: float,
                            flat: float) -> float:
    """A root of ``f`` bracketed by [a, b], by quadratic steps, to |f| <= ``ftol`` or a
    bracket of ``xtol``; for the touch back-off, whose every evaluation is a trial run.

    Its function (the back-off's phi) is near a touch of a jerk arc's run close to
    quadratic in the back-off time (phi = 1 - 2 x^2 across the first arc of a run from
    rest), where Brent's inverse quadratic steps on x(phi) converge late; and it is
    ``flat`` (exactly) where the run stays clear of the limit, a value that bounds the
    root but says nothing of where it is. Each step: the root of the parabola through
    the last three values other than ``flat`` (Muller's step), the secant through two
    where there are only two, across the bracket where there is one; bisection where
    that step leaves the bracket or two steps in a row have not halved the least |f|;
    a step of ``xtol`` past the better end where the model's step is shorter than that.
    Returns the first point with |f| <= ``ftol``, else the end of the last bracket with
    the smaller |f|. Raises ValueError where f(a) and f(b) have the same sign (as
    scipy's brentq)."""
    fa, fb = f(a), f(b)
    if abs(fa) <= ftol:
        return a
    if abs(fb) <= ftol:
        return b
    if (fa > 0.0) == (fb > 0.0):
        raise ValueError("f(a) and f(b) must have different signs")
    known = [(x, v) for x, v in ((a, fa), (b, fb)) if v != flat]
    known.sort(key=lambda p: -abs(p[1]))  # (the better value last: the model's newest)
    lo, f_lo, hi, f_hi = a, fa, b, fb
    least, slow = min(abs(fa), abs(fb)), 0
    for _ in range(200):
        left, right = min(lo, hi), max(lo, hi)
        if right - left <= xtol:
            break
        x = _model_root(known) if slow < 2 else None
        if x is None and slow < 2:
            x = hi - f_hi * (hi - lo) / (f_hi - f_lo)
        best = lo if abs(f_lo) < abs(f_hi) else hi
        if x is not None and abs(x - best) < xtol:
            # the model has converged on one side: a step of xtol past the best point
            # towards the other end closes the bracket there (as Brent's minimal step)
            x = best + (xtol if best == left else -xtol)
        if x is None or not left < x < right:
            x, slow = 0.5 * (lo + hi), 0
        x = min(max(x, left + 0.5 * xtol), right - 0.5 * xtol)
        v = f(x)
        if abs(v) <= ftol:
            return x
        if (v > 0.0) == (f_lo > 0.0):
            lo, f_lo = x, v
        else:
            hi, f_hi = x, v
        if v == flat:
            slow += 1
            continue
        known.append((x, v))
        slow = 0 if abs(v) < 0.5 * least else slow + 1
        least = min(least, abs(v))
    return lo if abs(f_lo) < abs(f_hi) else hi


def _model_root(known: list[tuple[float, float]]) -> float | None:
    """The next iterate from the last points (x, f) of ``known``: the root of the
    parabola through three, nearer the last one (Muller's step), or the secant's
    through two; None where they give none."""
    if len(known) >= 3:
        (x0, f0), (x1, f1), (x2, f2) = known[-3:]
        if x0 != x1 and x1 != x2 and x0 != x2:
            d01, d12 = (f1 - f0) / (x1 - x0), (f2 - f1) / (x2 - x1)
            c2 = (d12 - d01) / (x2 - x0)
            c1 = d12 + c2 * (x2 - x1)  # the parabola's slope at x2
            disc = c1 * c1 - 4.0 * f2 * c2
            if disc >= 0.0:
                den = c1 + math.copysign(math.sqrt(disc), c1)
                if den != 0.0:
                    return x2 - 2.0 * f2 / den
    if len(known) >= 2:
        (x1, f1), (x2, f2) = known[-2:]
        if f2 != f1:
            return x2 - f2 * (x2 - x1) / (f2 - f1)
    return None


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
