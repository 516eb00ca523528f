"""The u - u' - u'' phase space of one span: bounds on the parametric jerk, margins.

Notation: s = du/dt, w = d2u/dt2, z = d3u/dt3; primes are d/du. For axis k,
N_k = x_k''' s^3 + 3 x_k'' s w, so the axis jerk is j_k = N_k + x_k' z and
|j_k| <= J_k is the z-interval [f_k, g_k] (paper eq. 31) when x_k' != 0. The
intersection over axes is [J-, J+] (eq. 32); it is empty beyond VLS1. Where
x_k' = 0 the bound is |N_k| <= J_k, a condition on (s, w) alone (VSC1).

For every axis the two one-sided jerk margins are

* ``up_k = J_k - sgn(x_k') j_k``  (>= 0 iff z <= g_k),
* ``lo_k = J_k + sgn(x_k') j_k``  (>= 0 iff z >= f_k),

so on a maximal-jerk (J+) arc an ``up`` margin reaching zero is a control-axis
switch (CASS) and a ``lo`` margin reaching zero is VLS1; on a minimal-jerk (J-)
arc the roles swap.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import optimize

from ..arcs import speed_arc_state
from ..errors import InvalidInputError
from ..limits import Limits
from ..paths.base import Path

#: |x_k'| below this fraction of max |r'| counts as x_k' = 0 (VSC1 handling)
ZERO_SLOPE_RTOL = 1e-10


@dataclass(frozen=True)
class Control:
    """What holds on an arc: a jerk bound ('J'), an acceleration bound ('A') or the feed ('V').

    ``axis`` is the axis index (None for 'V'); ``sign`` is the sign of the held axis
    jerk (for 'J') or acceleration (for 'A').
    """

    kind: str
    axis: int | None = None
    sign: int = 0


class SpanModel:
    """Limits and path geometry of the span [u_a, u_b] of ``path``."""

    def __init__(self, path: Path, limits: Limits, u_a: float, u_b: float):
        self.path = path
        self.dim = path.dim
        J = limits.jerk(path.dim)
        if J is None:
            raise InvalidInputError("FP_CJ needs jmax (per-axis jerk bound); got jmax=None")
        self.J = J
        self.A = limits.acceleration(path.dim)
        self.V = limits.vmax
        self.u_a, self.u_b = float(u_a), float(u_b)
        grid = np.linspace(self.u_a, self.u_b, 2001)
        d1 = path.evaluate(grid, 1)
        self.sigma_max = float(np.max(np.linalg.norm(d1, axis=1)))
        self.eps_slope = ZERO_SLOPE_RTOL * self.sigma_max
        self.active = np.max(np.abs(d1), axis=0) > 1e-9 * self.sigma_max
        # the same as lists of floats, for the planner's scalar margin evaluations
        self.J_list = [float(q) for q in self.J]
        self.A_list = None if self.A is None else [float(q) for q in self.A]
        self.active_list = [bool(q) for q in self.active]
        bp = np.asarray(path.breakpoints, dtype=float)
        self.breaks = np.sort(bp[(bp > self.u_a) & (bp < self.u_b)])
        # constant-speed jerk arcs exist where x_k''' is constant (cubic spans): see
        # planners.cj.CSJ_LABEL
        self.csj_arcs = self._cubic_spans(grid)
        self.crit = [self._zeros(k, grid, d1[:, k]) if self.active[k] else np.empty(0)
                     for k in range(self.dim)]
        length = path.arc_length(self.u_a, self.u_b)
        self.length = length
        # time and speed scales for tolerances
        jmin = float(np.min(self.J[self.active])) if self.active.any() else float(np.min(self.J))
        self.t_scale = (max(length, 1e-12) / jmin) ** (1.0 / 3.0)
        self.s_scale = 1.0 / self.t_scale

    def _zeros(self, k: int, grid: np.ndarray, d1k: np.ndarray) -> np.ndarray:
        """Zeros of x_k'(u) in (u_a, u_b): sign changes, then brentq; and touching zeros.

        Where x_k' vanishes on a run of grid points (a piece of a composite span on
        which axis k does not move, such as a line along another axis), x_k' is zero
        on the whole piece and axis k's jerk there is zero too: only the run's two
        ends count, not every point inside it (each of which once cost a bounded
        minimization of scalar evaluations)."""
        # (the float form of path.evaluate(u, 1)[k], the same roundings)
        f = lambda u: self.path._evaluate_axis(float(u), 1, "right", k)  # noqa: E731
        roots = []
        sgn = np.sign(d1k)
        for i in np.nonzero(sgn[:-1] * sgn[1:] < 0)[0]:
            roots.append(optimize.brentq(f, grid[i], grid[i + 1], xtol=1e-15, rtol=1e-15))
        zero = sgn == 0
        inside = np.zeros_like(zero)  # inside a run of zeros: both neighbours zero too
        inside[1:-1] = zero[1:-1] & zero[:-2] & zero[2:]
        for i in np.nonzero(zero & ~inside)[0]:
            roots.append(grid[i])
        a = np.abs(d1k)
        inner = a[1:-1]  # touching zeros: local minima of |x_k'| near 0, not on a plateau
        # (a line piece whose small slope along axis k is constant has every point a
        # minimum, and no zero: 1,700 minimizations on one span of a G64 chain)
        touch = ((inner <= a[:-2]) & (inner <= a[2:]) & (inner < 1e-3 * self.sigma_max)
                 & ((inner < a[:-2]) | (inner < a[2:])) & ~inside[1:-1])
        for m in (np.nonzero(touch)[0] + 1).tolist():  # m: the minimum's grid index
            res = optimize.minimize_scalar(lambda u: abs(f(u)), bounds=(grid[m - 1], grid[m + 1]),
                                           method="bounded", options={"xatol": 1e-14})
            if abs(res.fun) < self.eps_slope:
                roots.append(float(res.x))
        r = np.unique(np.round(np.array(roots, dtype=float), 14))
        return r[(r > self.u_a + 1e-13) & (r < self.u_b - 1e-13)]

    def _cubic_spans(self, grid: np.ndarray) -> bool:
        """Whether every active axis has x_k''' constant on each smooth piece of the span
        and some axis has it non-zero (a cubic polynomial, Bezier or B-spline)."""
        inner = grid[1:-1]  # the span's own pieces (a joint's other side is not)
        d3 = self.path.evaluate(inner, 3, "right")
        edges = np.concatenate([[self.u_a], self.breaks, [self.u_b]])
        piece = np.clip(np.searchsorted(edges, inner, side="right") - 1, 0, len(edges) - 2)
        scale = float(np.max(np.abs(d3[:, self.active]))) if self.active.any() else 0.0
        if scale == 0.0:
            return False
        for i in np.unique(piece):
            vals = d3[piece == i][:, self.active]
            if np.max(np.ptp(vals, axis=0)) > 1e-9 * scale:
                return False
        return True

    def csj_speed(self, x3: np.ndarray) -> np.ndarray:
        """s*(u) = min_k (J_k / |x_k'''|)^(1/3) over the active axes, from x''' (n, dim);
        +inf where every x_k''' is zero."""
        with np.errstate(divide="ignore"):
            each = np.cbrt(self.J[None, :] / np.abs(x3))
        each = np.where(self.active[None, :], each, np.inf)
        return np.min(each, axis=1)

    def next_stop(self, u0: float, axis: int | None) -> tuple[float, str]:
        """The next u > u0 where an arc controlled by ``axis`` must end, and why."""
        best, why = self.u_b, "end"
        for b in self.breaks:
            if b > u0 + 1e-14:
                if b < best:
                    best, why = float(b), "break"
                break
        if axis is not None:
            for c in self.crit[axis]:
                if c > u0 + 1e-14:
                    if c < best:
                        best, why = float(c), "crit"
                    break
        if axis is not None and why == "end":
            x1 = float(self.path.evaluate(self.u_b, 1, "left")[axis])
            if abs(x1) < self.eps_slope:
                why = "crit"
        return best, why

    # ---------------------------------------------------------------- pointwise
    def geometry(self, u: np.ndarray, side: str = "right"):
        d = self.path.derivatives(u, side)
        return d[1], d[2], d[3]

    def z_interval(self, u, s, w, side: str = "right", skip_hi: int | None = None,
                   skip_lo: int | None = None, geometry=None):
        """(zlo, klo, zhi, khi): J- and J+ and their binding axes, vectorized.

        ``skip_hi`` / ``skip_lo``: an axis whose upper / lower z-bound is left out.
        ``geometry``: ``self.geometry(u, side)`` where the caller has it already."""
        u = np.atleast_1d(u)
        s = np.atleast_1d(s)[:, None]
        w = np.atleast_1d(w)[:, None]
        x1, x2, x3 = self.geometry(u, side) if geometry is None else geometry
        N = x3 * s**3 + 3 * x2 * s * w
        ok = (np.abs(x1) > self.eps_slope) & self.active[None, :]
        with np.errstate(divide="ignore", invalid="ignore"):
            b1 = (self.J[None, :] - N) / x1
            b2 = (-self.J[None, :] - N) / x1
        hi = np.where(ok, np.maximum(b1, b2), np.inf)
        lo = np.where(ok, np.minimum(b1, b2), -np.inf)
        if skip_hi is not None:
            hi[:, skip_hi] = np.inf
        if skip_lo is not None:
            lo[:, skip_lo] = -np.inf
        khi = np.argmin(hi, axis=1)
        klo = np.argmax(lo, axis=1)
        rows = np.arange(len(u))
        return lo[rows, klo], klo, hi[rows, khi], khi

    def kinematics(self, u, s, w, z, side: str = "right", geometry=None):
        """Axis jerk j (n, dim), acceleration a (n, dim), feed (n,), slopes x1 (n, dim), N.

        ``geometry``: ``self.geometry(u, side)`` where the caller has it already.
        A state at infinite u-dot (a quotient by x_k' = 0) gives NaN (inf * 0) quietly:
        the callers read NaN as a crossing."""
        x1, x2, x3 = self.geometry(u, side) if geometry is None else geometry
        s2 = s[:, None]
        w2 = w[:, None]
        with np.errstate(invalid="ignore"):
            N = x3 * s2**3 + 3 * x2 * s2 * w2
            j = N + x1 * z[:, None]
            a = x2 * s2**2 + x1 * w2
        feed = np.linalg.norm(x1, axis=1) * s
        return j, a, feed, x1, N

    def feed_rate(self, u: float, s: float, w: float, geometry=None) -> float:
        """d(feed)/dt = sigma' s^2 + sigma w at one state (``geometry``: the rows of
        ``self.geometry(np.array([u]))`` where the caller has them already)."""
        x1, x2, _ = (d[0] for d in self.geometry(np.array([u]))) if geometry is None else geometry
        sig = float(np.linalg.norm(x1))
        sig1 = float(x1 @ x2) / sig
        return sig1 * s * s + sig * w

    def z_speed_arc(self, u: float) -> float:
        """The z that keeps the feed at V at u (on ITR3)."""
        assert self.V is not None  # the speed arc exists only under a feed bound
        return float(speed_arc_state(self.path, self.V, np.array([u]))[2][0])
