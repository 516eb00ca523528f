"""FP_CA: the exact time-optimal acceleration-confined feedrate (phase plane).

The problem: along r(u), u in [u_a, u_b], from rest to rest, minimise the time under
|a_k| <= A_k on every axis, |r'| s <= V and (when ``axis_vmax`` is given) |x_k' s| <= V_k,
where s = du/dt. It is solved in the (u, s) phase plane after Bobrow, Shiller-Lu and
Farouki-Timar, with closed-form arcs only:

* on an acceleration arc axis k runs at a_k = +-A_k, so (x_k' s)^2 = 2 a x_k + C0
  (paper eq. 29) and Delta t = Delta(x_k' s) / a;
* on a feed arc sigma s = V and Delta t = Delta(arc length) / V;
* on an axis velocity arc (label ``Vx``, ...) x_k' s = +-V_k: axis k moves linearly in
  time and Delta t = Delta x_k / (+-V_k).

The chord error bound (``chord_error``) is refused (InvalidInputError): its feed cap
varies with the curvature, and no closed-form arc follows it.

How the switching points are found
----------------------------------
With w = d2u/dt2 = s ds/du, axis k bounds w by (+-A_k - x_k'' s^2) / x_k'. Where the
bounds of two axes meet, s reaches the velocity limit curve (VLC); in closed form,
for the pair (k, m)::

    s_acc^2 = (A_k |x_m'| + A_m |x_k'|) / |x_k'' x_m' - x_m'' x_k'|

(which is A_k / |x_k''| at a zero-inertia point x_k' = 0). The VLC is the minimum of
s_acc over the pairs and of the speed caps V / sigma and V_k / |x_k'|. A sweep follows
the VLC by its slope, in the form s ds/du = (1/2) d(s^2)/du: -V^2 sigma' / sigma^3 on the
feed cap, -V_k^2 x_k'' / x_k'^3 on axis k's (d(V_k^2 / x_k'^2)/du = -2 V_k^2 x_k'' / x_k'^3).

Two sweeps give the answer without a separate list of candidate switching points:

* forward from (u_a, 0): the upper boundary alpha(u) of the states reachable from
  rest. It follows maximal-acceleration arcs; where it meets the VLC it stays on the
  VLC while the maximal acceleration can keep up with the VLC's slope, and leaves it
  on a maximal-acceleration arc where it cannot;
* backward from (u_b, 0): the upper boundary beta(u) of the states from which rest
  at u_b can be reached, built the same way from maximal-braking arcs.

The time-optimal profile is s*(u) = min(alpha, beta). The points where a sweep leaves
the VLC are exactly the switching points of the classical algorithm, all three kinds:
tangent points (where the slope condition changes sign continuously), zero-inertia
points x_k' = 0 (where the VLC has a corner and the condition jumps) and breakpoints
where x'' jumps (and the VLC with it). Events (bounds of other axes, the feed bound,
the VLC slope condition, crossings of alpha and beta) are found by a sign change on a
grid of u and then ``brentq`` on the closed forms to ``U_TOL``.

Where both sweeps run on the feed part of the VLC the optimum is a feed arc
(:class:`~feedplan.arcs.SpeedArc`, label ``V``): both slope conditions hold there,
i.e. the w it needs, -V^2 sigma' / sigma^3, lies within every axis's bounds (on an
axis velocity cap likewise, an axis velocity arc; a run on the speed caps is split
where the lowest cap changes, by brentq on log q_a - log q_b). Both
sweeps on the acceleration part of the VLC over an interval would be a singular
acceleration arc; it has not been met on any test curve and raises
:class:`~feedplan.errors.InfeasibleError` rather than being approximated.

Segments: :class:`AccelerationArc` (an :class:`~feedplan.arcs.AxisMotionArc` with
j = 0, label ``+Ax``, ``-Ay``, ...: the sign is the sign of the axis acceleration) and
``SpeedArc``. An arc through a zero-inertia point of its own axis (the axis reverses
there at constant acceleration) is split at that point so that the axis is monotone
on each segment.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from scipy.optimize import brentq

from .._batched.axis import AxisMotionForm
from .._batched.forms import register_batch_form
from .._roots import solve_monotone
from ..arcs import (
    AxisMotionArc,
    Segment,
    SpeedArc,
    State,
    register_segment_type,
    speed_arc_state,
)
from ..errors import InfeasibleError, InvalidInputError
from ..limits import Limits, axis_name
from ..paths.base import Path
from ..tolerances import LIMIT_RTOL, U_TOL, VERIFY_RTOL

#: default number of grid cells per span used to bracket events (refined by brentq)
DEFAULT_GRID = 1200
#: |x_k'| below this fraction of sigma counts as a zero-inertia point of axis k
_ZERO_INERTIA_RTOL = 1e-12
#: within this distance in u of its own zero-inertia point an arc's radicand is
#: evaluated by its Taylor series (cancellation would otherwise eat its digits)
_TAYLOR_DU = 3e-5
#: step, as a fraction of an acceleration arc's span, of the difference of the third
#: derivative that gives the fourth at the arc's own zero of x_k' (for d3u/dt3 there)
_X4_STEP = 1e-5
#: safety cap on the number of arcs per sweep
_MAX_STEPS = 20000


def _sgn(x: float) -> float:
    return 1.0 if x > 0 else (-1.0 if x < 0 else 0.0)


def _rownorm(a: np.ndarray) -> np.ndarray:
    """|a_i| for the rows of a 2-D array (cheaper than np.linalg.norm on tiny arrays)."""
    return np.sqrt(np.einsum("ij,ij->i", a, a))


@register_segment_type
@dataclass(eq=False, repr=False)
class AccelerationArc(AxisMotionArc):
    """Acceleration arc (ITR2): axis ``axis`` at a_k = a0 = +-A_k, j = 0.

    The same closed form as :class:`~feedplan.arcs.AxisMotionArc` (x_k quadratic in
    time, (x_k' s)^2 = 2 a0 x_k + C0), evaluated through the axis velocity
    v_k = x_k' s instead of the axis position: v_k(tau) = v0 + a0 tau is linear in
    time, and v_k(u) = sgn sqrt(2 a0 (x_k(u) - x0) + v0^2) is monotone with
    dv_k/du = a0 / s, so u(t) is well conditioned even where the axis reverses
    (x_k' = 0, where inverting x_k(u) loses half the digits). The time at u is closed
    form: tau = (v_k(u) - v0) / a0.

    ``u_zero`` is the segment end where x_k' = 0, if any; near it the radicand is
    evaluated from its Taylor series (it vanishes there). Segments without one are
    evaluated by the base class (inverting x_k(u), equally well conditioned there).
    """

    u_zero: float | None = None

    kind: ClassVar[str] = "acceleration"

    def _sign(self) -> float:
        um = 0.5 * (self.u_start + self.u_end)
        return float(np.sign(self.path.evaluate(np.array([um]), 1)[0, self.axis]) or 1.0)

    def _rad(self, u: np.ndarray, D: np.ndarray) -> np.ndarray:
        k, a = self.axis, self.a0
        x0, x1, x2, x3 = D[0][:, k], D[1][:, k], D[2][:, k], D[3][:, k]
        rad = 2 * a * (x0 - self.x0) + self.v0**2
        if self.u_zero is not None:
            dl = self.u_zero - u
            tay = -2 * a * (x1 * dl + x2 * dl**2 / 2 + x3 * dl**3 / 6)
            rad = np.where(np.abs(dl) < _TAYLOR_DU, tay, rad)
        return np.maximum(rad, 0.0)

    def _q(self, u: np.ndarray, D: np.ndarray) -> np.ndarray:
        x1 = D[1][:, self.axis]
        with np.errstate(divide="ignore", invalid="ignore"):
            q = self._rad(u, D) / x1**2
        if self.u_zero is not None:
            q = np.where(u == self.u_zero, self.a0 / D[2][:, self.axis], q)
        return np.maximum(q, 0.0)

    def _v_of_u(self, u: np.ndarray) -> np.ndarray:
        D = self.path.derivatives(u)
        return self._sign() * np.sqrt(self._rad(u, D))

    def _state(self, tau: np.ndarray):
        if self.u_zero is None:  # the axis does not reverse: invert x_k(u)
            return super()._state(tau)
        k, a = self.axis, self.a0
        v = self.v0 + a * tau
        lo = np.full(tau.shape, self.u_start)
        hi = np.full(tau.shape, self.u_end)

        def dv(u: np.ndarray) -> np.ndarray:
            q = self._q(u, self.path.derivatives(u))
            with np.errstate(divide="ignore"):
                return a / np.sqrt(q)

        u = solve_monotone(self._v_of_u, dv, v, lo, hi)
        D = self.path.derivatives(u)
        q = self._q(u, D)
        s = np.sqrt(q)
        x1, x2, x3 = D[1][:, k], D[2][:, k], D[3][:, k]
        sig = _rownorm(D[1])
        near = np.abs(x1) <= 1e-7 * sig
        with np.errstate(divide="ignore", invalid="ignore"):
            w = np.where(near, -x3 * q / (3 * x2), (a - x2 * q) / x1)
            z = -(x3 * s**3 + 3 * x2 * s * w) / x1
        if near.any():
            # the quotient is 0/0 there (it gave +-inf or round-off, and inf * 0 in the
            # axis jerk): its limit instead
            z[near] = self._z_at_zero(x2[near])
        return u, s, w, z

    def _z_at_zero(self, x2: np.ndarray) -> np.ndarray:
        """d3u/dt3 [1/s^3] at the arc's own zero of x_k' (the limit of the quotient).

        With q = s^2 as a function of u, w = q'/2 and z = s q''/2; the series of
        q = 2 a (x_k - x_k(u0)) / x_k'^2 about the zero u0 gives q = a / x2 and
        q'' = 4 a / x2^2 (5 x3^2 / (24 x2) - x4 / 8) (xn: the n-th derivative of x_k
        at u0). x3 and x4 (paths give orders 0..3) come from the third derivative at
        two points inside the segment, ``_X4_STEP`` and twice that of its span from u0
        (its own piece, whichever side a joint at u0 evaluates to): exact on polynomial
        pieces of degree <= 3, elsewhere O(step) in those terms.
        """
        uz = float(self.u_zero)  # type: ignore[arg-type]
        span = self.u_end - self.u_start
        step = _X4_STEP * span if uz <= self.u_start else -_X4_STEP * span
        d3 = self.path.evaluate(np.array([uz + step, uz + 2 * step]), 3)[:, self.axis]
        x4 = (d3[1] - d3[0]) / step
        x3 = d3[0] - step * x4
        a = self.a0
        s = np.sqrt(np.maximum(a / x2, 0.0))
        return 2 * a * s / x2**2 * (5 * x3**2 / (24 * x2) - x4 / 8)

    def _time(self, u: np.ndarray) -> np.ndarray:
        if self.u_zero is None:
            return super()._time(u)
        return (self._v_of_u(u) - self.v0) / self.a0

    def to_dict(self) -> dict[str, Any]:
        d = super().to_dict()
        d.update(u_zero=self.u_zero)
        return d


# a plan's batched evaluation: the axis arcs' form, which leaves an arc with u_zero to
# its own state (the others evaluate as the base class)
register_batch_form(AccelerationArc)(AxisMotionForm)


@dataclass(frozen=True)
class _Arc:
    """Piece of a sweep on the acceleration arc a_k = a: (x_k' s)^2 = 2 a x_k + C0."""

    axis: int
    a: float
    C0: float
    lo: float
    hi: float
    #: zero-inertia points of the arc's own axis that it passes through (at its ends)
    uz: tuple[float, ...] = ()


@dataclass(frozen=True)
class _Ceiling:
    """Piece of a sweep that runs on the velocity limit curve."""

    lo: float
    hi: float


_Piece = _Arc | _Ceiling


class _Span:
    """The phase-plane problem on one stop-to-stop span [u_a, u_b]."""

    def __init__(self, path: Path, limits: Limits, u_a: float, u_b: float, grid: int):
        self.path = path
        self.dim = path.dim
        A = limits.acceleration(path.dim)
        if A is None:
            raise InvalidInputError(
                "FP_CA needs amax (per-axis acceleration bounds); got amax=None"
            )
        self.A = A
        self.A_list = [float(v) for v in A]
        self.V = limits.vmax
        self.Vax = limits.axis_velocity(path.dim)
        self.Vax_list = None if self.Vax is None else [float(v) for v in self.Vax]
        self.u_a, self.u_b = float(u_a), float(u_b)
        self._memo: dict[tuple[float, str], np.ndarray] = {}
        self._grid_D: tuple[np.ndarray, np.ndarray] | None = None
        self._vmemo: dict[tuple[float, str], float] = {}
        bps = np.asarray(path.breakpoints, dtype=float)
        inner = bps[(bps > self.u_a) & (bps < self.u_b)]
        self.edges = np.concatenate([[self.u_a], inner, [self.u_b]])
        nodes = []
        for a, b in zip(self.edges[:-1], self.edges[1:], strict=True):
            n = max(16, int(np.ceil(grid * (b - a) / (self.u_b - self.u_a))))
            nodes.append(np.linspace(a, b, n + 1))
        g = np.unique(np.concatenate(nodes))
        self.zeros = self._zero_inertia_points(g)
        allz = np.concatenate([z for z in self.zeros] + [g])
        self.g = np.unique(allz)
        # derivatives on both sides of every node; they differ only at piece edges
        # (and the span's ends take the span's own piece)
        self.DR = self._derivs(self.g, "right")
        e_idx = np.searchsorted(self.g, self.edges)
        self.DR[:, -1] = self._derivs(self.g[-1:], "left")[:, 0]
        self.DL = self.DR.copy()
        if e_idx.size > 2:
            self.DL[:, e_idx[1:-1]] = self._derivs(self.g[e_idx[1:-1]], "left")
        self._grid_D = (self.DR, self.DL)
        self.vlc_R = self._vlc(self.DR)
        # slope condition of a sweep on the VLC, at every node, per direction and side
        self.cond = {}
        for d in (1, -1):
            cr = self._cond(self.DR, self.vlc_R, d)
            cl = cr.copy()
            if e_idx.size > 2:
                De = self.DL[:, e_idx[1:-1]]
                cl[e_idx[1:-1]] = self._cond(De, self._vlc(De), d)
            self.cond[(d, "right")] = cr
            self.cond[(d, "left")] = cl

    # ------------------------------------------------------------------ geometry
    def _derivs(self, u: np.ndarray, side: str) -> np.ndarray:
        return self.path._derivatives(np.clip(np.asarray(u, dtype=float), 0.0, 1.0), side)

    def _d1(self, u: float, side: str) -> np.ndarray:
        """Derivatives at one u, shape (4, 1, dim) (memoized: events revisit points)."""
        # the span's own piece at its ends (its ends may be joints of a Composite)
        if u >= self.u_b:
            side = "left"
        elif u <= self.u_a:
            side = "right"
        key = (float(u), side)
        D = self._memo.get(key)
        if D is None:
            grid = self._grid_D
            if grid is not None:  # a grid node: already evaluated
                i = int(np.searchsorted(self.g, u))
                if i < self.g.size and self.g[i] == u:
                    D = (grid[0] if side == "right" else grid[1])[:, i:i + 1]
            if D is None:
                D = self.path._derivatives(np.array([min(max(float(u), 0.0), 1.0)]), side)
            self._memo[key] = D
        return D

    def _zero_inertia_points(self, g: np.ndarray) -> list[np.ndarray]:
        """Roots of x_k'(u) inside the span, per axis (sign change, then Newton)."""
        d1 = self.path._derivatives(g, "right")[1]
        d1[-1] = self.path._derivatives(g[-1:], "left")[1][0]
        out: list[np.ndarray] = []
        for k in range(self.dim):
            v = d1[:, k]
            roots = list(g[v == 0.0])
            idx = np.nonzero(np.sign(v[:-1]) * np.sign(v[1:]) < 0)[0]
            for i in idx:
                # safeguarded Newton from the secant guess, to machine precision: arcs
                # through u_z are evaluated relative to it, and an error e in u_z
                # costs a relative (e / (u - u_z))^2 in s nearby
                a, b = float(g[i]), float(g[i + 1])
                fa, fb = float(v[i]), float(v[i + 1])
                r = a - fa * (b - a) / (fb - fa)
                for _ in range(8):
                    D = self.path._derivatives(np.array([r]), "right")
                    fr, dr = float(D[1, 0, k]), float(D[2, 0, k])
                    if fr == 0.0 or dr == 0.0:
                        break
                    if (fr < 0) == (fa < 0):
                        a, fa = r, fr
                    else:
                        b, fb = r, fr
                    step = fr / dr
                    rn = r - step if a <= r - step <= b else 0.5 * (a + b)
                    done = abs(rn - r) <= 1e-15
                    r = rn
                    if done:
                        break
                roots.append(r)
            # an axis constant on the whole span has no zero-inertia point
            zk = np.array(sorted(roots))
            if np.all(np.abs(v) == 0.0):
                zk = np.empty(0)
            out.append(zk)
        return out

    def _vlc(self, D: np.ndarray) -> dict[str, np.ndarray]:
        """Velocity limit curve and its slope at derivatives ``D`` (shape (4, n, dim)).

        Returns s (the VLC), ssp = s ds/du along it, speed (True where a speed cap,
        the feed or an axis velocity, is below the acceleration VLC), cap (which speed
        cap is the lowest: -1 the feed, k the velocity of axis k), w (the unique w on
        the acceleration VLC), q_acc and q_v (s^2 on the acceleration VLC and on the
        lowest speed cap).
        """
        x1, x2, x3 = D[1], D[2], D[3]
        n = x1.shape[0]
        A = self.A
        q = np.full(n, np.inf)
        dq = np.zeros(n)
        w_acc = np.zeros(n)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            for k in range(self.dim):
                for m in range(k + 1, self.dim):
                    Dkm = x2[:, k] * x1[:, m] - x2[:, m] * x1[:, k]
                    absD = np.abs(Dkm)
                    sD = np.sign(Dkm)
                    N = A[k] * np.abs(x1[:, m]) + A[m] * np.abs(x1[:, k])
                    qq = np.where(absD > 0, N / absD, np.inf)
                    dN = A[k] * np.sign(x1[:, m]) * x2[:, m] + A[m] * np.sign(x1[:, k]) * x2[:, k]
                    dD = sD * (x3[:, k] * x1[:, m] - x3[:, m] * x1[:, k])
                    dqq = (dN * absD - N * dD) / absD**2
                    ak = sD * np.sign(x1[:, m])
                    am = -sD * np.sign(x1[:, k])
                    ww = (x2[:, k] * am * A[m] - x2[:, m] * ak * A[k]) / Dkm
                    better = qq < q
                    q = np.where(better, qq, q)
                    dq = np.where(better, dqq, dq)
                    w_acc = np.where(better, ww, w_acc)
        ssp = 0.5 * dq
        q_acc = q
        # the speed caps: the feed (q = V^2 / sigma^2, s ds/du = -V^2 sigma' / sigma^3)
        # and each axis velocity (q = V_k^2 / x_k'^2, s ds/du = -V_k^2 x_k'' / x_k'^3);
        # ``cap`` says which is the lowest: -1 the feed, k axis k
        qv = np.full(n, np.inf)
        sspv = np.zeros(n)
        cap = np.full(n, -1)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            if self.V is not None:
                sig2 = np.einsum("ij,ij->i", x1, x1)
                sig = np.sqrt(sig2)
                sig1 = np.einsum("ij,ij->i", x1, x2) / sig
                qv = self.V**2 / sig2
                sspv = -(self.V**2) * sig1 / sig**3
            if self.Vax is not None:
                for k in range(self.dim):
                    qk = np.where(x1[:, k] != 0, self.Vax[k] ** 2 / x1[:, k] ** 2, np.inf)
                    lower = qk < qv
                    qv = np.where(lower, qk, qv)
                    sspv = np.where(lower, -(self.Vax[k] ** 2) * x2[:, k] / x1[:, k] ** 3, sspv)
                    cap = np.where(lower, k, cap)
        speed_kind = np.isfinite(qv) & (qv <= q)
        q = np.where(speed_kind, qv, q)
        ssp = np.where(speed_kind, sspv, ssp)
        return {"s": np.sqrt(q), "q": q, "ssp": ssp, "speed": speed_kind, "w": w_acc,
                "q_acc": q_acc, "q_v": qv, "cap": cap}

    def _w_bounds(self, D: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(w_lo, w_hi) from every axis at s^2 = q, shape (n,) each."""
        x1, x2 = D[1], D[2]
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            base = -x2 * q[:, None] / x1
            half = self.A[None, :] / np.abs(x1)
            lo = np.where(x1 != 0, base - half, -np.inf)
            hi = np.where(x1 != 0, base + half, np.inf)
        return lo.max(axis=1), hi.min(axis=1)

    def _cond(self, D: np.ndarray, vl: dict[str, np.ndarray], d: int) -> np.ndarray:
        """>= 0 where a sweep in direction ``d`` can stay on the VLC."""
        ssp = vl["ssp"]
        w_lo, w_hi = self._w_bounds(D, vl["q"])
        w_lo = np.where(vl["speed"], w_lo, vl["w"])
        w_hi = np.where(vl["speed"], w_hi, vl["w"])
        return w_hi - ssp if d > 0 else ssp - w_lo

    def _vlc_point(self, u: float, side: str) -> tuple[float, float, float, bool]:
        """(q, s ds/du, w on the acceleration VLC, feed-bound kind) at one u, in floats."""
        D = self._d1(u, side)[:, 0, :].tolist()
        x1, x2, x3 = D[1], D[2], D[3]
        A = self.A_list
        q, dq, w_acc = math.inf, 0.0, 0.0
        for k in range(self.dim):
            for m in range(k + 1, self.dim):
                Dkm = x2[k] * x1[m] - x2[m] * x1[k]
                if Dkm == 0.0:
                    continue
                absD = abs(Dkm)
                sD = 1.0 if Dkm > 0 else -1.0
                N = A[k] * abs(x1[m]) + A[m] * abs(x1[k])
                qq = N / absD
                if qq < q:
                    dN = A[k] * _sgn(x1[m]) * x2[m] + A[m] * _sgn(x1[k]) * x2[k]
                    dD = sD * (x3[k] * x1[m] - x3[m] * x1[k])
                    q, dq = qq, (dN * absD - N * dD) / absD**2
                    ak, am = sD * _sgn(x1[m]), -sD * _sgn(x1[k])
                    w_acc = (x2[k] * am * A[m] - x2[m] * ak * A[k]) / Dkm
        ssp = 0.5 * dq
        qv, sspv = math.inf, 0.0
        if self.V is not None:
            sig2 = sum(v * v for v in x1)
            sig = math.sqrt(sig2)
            sig1 = sum(a * b for a, b in zip(x1, x2, strict=True)) / sig
            qv, sspv = self.V**2 / sig2, -(self.V**2) * sig1 / sig**3
        if self.Vax_list is not None:
            for k, vk in enumerate(self.Vax_list):
                if x1[k] != 0.0 and vk * vk / (x1[k] * x1[k]) < qv:
                    qv, sspv = vk * vk / (x1[k] * x1[k]), -(vk * vk) * x2[k] / x1[k] ** 3
        if qv <= q and math.isfinite(qv):
            return qv, sspv, w_acc, True
        return q, ssp, w_acc, False

    def _cond1(self, u: float, d: int, side: str) -> float:
        """:meth:`_cond` at one u, in plain floats (it is called inside root finding)."""
        q, ssp, w_acc, speed = self._vlc_point(u, side)
        if speed:
            D = self._d1(u, side)[:, 0, :].tolist()
            x1, x2, A = D[1], D[2], self.A_list
            lo, hi = -math.inf, math.inf
            for k in range(self.dim):
                if x1[k] != 0.0:
                    base = -x2[k] * q / x1[k]
                    half = A[k] / abs(x1[k])
                    lo, hi = max(lo, base - half), min(hi, base + half)
            return hi - ssp if d > 0 else ssp - lo
        return w_acc - ssp if d > 0 else ssp - w_acc

    def vlc1(self, u: float, side: str) -> float:
        key = (float(u), side)
        v = self._vmemo.get(key)
        if v is None:
            v = math.sqrt(self._vlc_point(u, side)[0])
            self._vmemo[key] = v
        return v

    # ------------------------------------------------------------------ arcs
    def arc_rad(self, arc: _Arc, D: np.ndarray, u: Any) -> np.ndarray:
        """(x_k' s)^2 = 2 a x_k + C0 on ``arc`` at derivatives D (at parameters u).

        Near a zero-inertia point u_z of the arc's own axis the arc passes through
        (x_k' s)^2 = 0 there, and 2 a x_k + C0 loses all its digits to cancellation;
        it is then 2 a (x_k(u) - x_k(u_z)) with the difference from the Taylor series
        at u (exact for cubics, O(delta^4) otherwise).
        """
        k = arc.axis
        x0, x1, x2, x3 = D[0][:, k], D[1][:, k], D[2][:, k], D[3][:, k]
        rad = 2 * arc.a * x0 + arc.C0
        for uz in arc.uz:
            dl = uz - np.asarray(u, dtype=float)
            tay = -2 * arc.a * (x1 * dl + x2 * dl**2 / 2 + x3 * dl**3 / 6)
            rad = np.where(np.abs(dl) < _TAYLOR_DU, tay, rad)
        return rad

    def arc_q(self, arc: _Arc, D: np.ndarray, u: Any,
              rad: np.ndarray | None = None) -> np.ndarray:
        """s^2 on ``arc`` at derivatives D; the zero-inertia limit a / x_k'' where x_k' = 0."""
        k = arc.axis
        x1, x2 = D[1][:, k], D[2][:, k]
        if rad is None:
            rad = self.arc_rad(arc, D, u)
        sig = _rownorm(D[1])
        with np.errstate(divide="ignore", invalid="ignore"):
            q = np.where(np.abs(x1) > _ZERO_INERTIA_RTOL * sig, rad / x1**2, arc.a / x2)
        return np.maximum(q, 0.0)

    def arc_w(self, arc: _Arc, D: np.ndarray, q: np.ndarray) -> np.ndarray:
        k = arc.axis
        x1, x2, x3 = D[1][:, k], D[2][:, k], D[3][:, k]
        sig = _rownorm(D[1])
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            return np.where(np.abs(x1) > _ZERO_INERTIA_RTOL * sig, (arc.a - x2 * q) / x1,
                            -x3 * q / (3 * x2))

    def _arc_events(self, arc: _Arc, D: np.ndarray, u: Any, d: int,
                    exact: bool) -> np.ndarray:
        """Event functions on ``arc`` at D, shape (n, 2 dim + 2); an event where one is < 0.

        Columns: 0 the radicand, 1 the feed bound, 2 .. dim + 1 the acceleration bounds
        of the other axes, dim + 2 .. 2 dim + 1 the axis velocity bounds (every axis).
        ``exact=False`` adds the bookkeeping slack LIMIT_RTOL (used for detection).
        """
        k = arc.axis
        slack = 1.0 if exact else 1.0 + LIMIT_RTOL
        rad = self.arc_rad(arc, D, u)
        q = self.arc_q(arc, D, u, rad)
        w = self.arc_w(arc, D, q)
        acc = D[2] * q[:, None] + D[1] * w[:, None]
        e = np.full((q.size, 2 * self.dim + 2), np.inf)
        scale = max(abs(arc.C0), abs(2 * arc.a * float(np.max(np.abs(D[0][:, k])))), 1e-300)
        e[:, 0] = rad / scale + (0.0 if exact else 1e-13)
        if self.V is not None:
            e[:, 1] = self.V * slack - _rownorm(D[1]) * np.sqrt(q)
        else:
            e[:, 1] = np.inf
        e[:, 2:2 + self.dim] = self.A[None, :] * slack - np.abs(acc)
        e[:, 2 + k] = np.inf
        if self.Vax is not None:
            e[:, 2 + self.dim:] = self.Vax[None, :] * slack - np.abs(D[1] * np.sqrt(q)[:, None])
        return e

    def is_acc_col(self, col: int) -> bool:
        """Whether column ``col`` of :meth:`_arc_events` is an axis acceleration bound."""
        return 2 <= col < 2 + self.dim

    def is_zero(self, k: int, u: float) -> bool:
        """Whether u is a zero-inertia point of axis k (x_k'(u) = 0, found to U_TOL)."""
        z = self.zeros[k]
        return bool(z.size) and bool(np.min(np.abs(z - u)) <= 10 * U_TOL)

    def _arc_event1(self, arc: _Arc, D: np.ndarray, u: float, col: int | np.integer,
                    exact: bool) -> float:
        """Column ``col`` of :meth:`_arc_events` at one u, in plain floats."""
        k, a = arc.axis, arc.a
        x0, x1, x2, x3 = (float(v) for v in D[:, 0, k])
        rad = 2 * a * x0 + arc.C0
        for uz in arc.uz:
            dl = uz - u
            if abs(dl) < _TAYLOR_DU:
                rad = -2 * a * (x1 * dl + x2 * dl**2 / 2 + x3 * dl**3 / 6)
        slack = 1.0 if exact else 1.0 + LIMIT_RTOL
        if col == 0:
            scale = max(abs(arc.C0), abs(2 * a * x0), 1e-300)
            return rad / scale + (0.0 if exact else 1e-13)
        r1 = D[1, 0, :].tolist()
        sig = math.sqrt(sum(v * v for v in r1))
        if abs(x1) > _ZERO_INERTIA_RTOL * sig:
            q = max(rad / x1**2, 0.0)
            w = (a - x2 * q) / x1
        else:
            q = max(a / x2, 0.0)
            w = -x3 * q / (3 * x2)
        if col == 1:
            return self.V * slack - sig * math.sqrt(q) if self.V is not None else math.inf
        if col >= 2 + self.dim:
            m = col - 2 - self.dim
            if self.Vax_list is None:
                return math.inf
            return self.Vax_list[m] * slack - abs(r1[m]) * math.sqrt(q)
        m = col - 2
        if m == k:
            return math.inf
        return self.A_list[m] * slack - abs(float(D[2, 0, m]) * q + r1[m] * w)

    def make_arc(self, k: int, u: float, s: float, d: int, side: str, lo: float,
                 hi: float) -> _Arc | None:
        D = self._d1(u, side)
        x0, x1, x2 = D[0, 0, k], D[1, 0, k], D[2, 0, k]
        if not self.is_zero(k, u):
            sgn = np.sign(x1)
        elif x2 != 0:
            sgn = np.sign(d * x2)
        else:
            return None
        a = d * self.A[k] * sgn
        C0 = (x1 * s) ** 2 - 2 * a * x0
        return _Arc(k, float(a), float(C0), lo, hi, (float(u),) if self.is_zero(k, u) else ())


# ---------------------------------------------------------------------- sweeps
def _sweep(P: _Span, d: int) -> list[_Piece]:
    """Forward (d = +1, maximal acceleration from rest at u_a) or backward (d = -1,
    maximal braking to rest at u_b) upper boundary, as a list of pieces sorted in u."""
    edges = P.edges
    u = P.u_a if d > 0 else P.u_b
    goal = P.u_b if d > 0 else P.u_a
    into = "right" if d > 0 else "left"  # the side of a node facing the motion
    back = "left" if d > 0 else "right"
    s = 0.0
    pieces: list[_Piece] = []
    on_ceiling = False
    stalls = 0
    for _ in range(_MAX_STEPS):
        ahead = edges[(edges - u) * d > U_TOL]
        if (goal - u) * d <= 0 or not len(ahead):  # at the goal (to within U_TOL)
            break
        stop = float(ahead[0] if d > 0 else ahead[-1])
        u_prev = u
        if on_ceiling:
            u_e = _follow(P, u, stop, d)
            pieces.append(_Ceiling(min(u, u_e), max(u, u_e)))
            u = u_e
            if u_e == stop:
                s_in = P.vlc1(stop, back)
                if stop == goal:
                    break
                s_out = P.vlc1(stop, into)
                on_ceiling = s_out <= s_in * (1 + LIMIT_RTOL)
                s = min(s_in, s_out)
            else:
                s = P.vlc1(u_e, into)
                on_ceiling = False
        else:
            arc, u_e, kind = _next_arc(P, u, s, d, stop)
            pieces.append(arc)
            u = u_e
            q = P.arc_q(arc, P._d1(u, back), u)[0]
            s = float(np.sqrt(q))
            if kind == "ceiling":
                on_ceiling = True
            elif kind == "edge":
                if u == goal:
                    break
                s_out = P.vlc1(u, into)
                if s >= s_out * (1 - LIMIT_RTOL):
                    s, on_ceiling = s_out, True
            elif kind == "zero":
                s_v = P.vlc1(u, into)
                if s >= s_v * (1 - 1e-7):
                    s, on_ceiling = min(s, s_v), True
        if abs(u - u_prev) <= U_TOL:
            stalls += 1
            if stalls > 50:
                raise InfeasibleError(
                    f"FP_CA {'forward' if d > 0 else 'backward'} sweep makes no progress at "
                    f"u = {u:.12g} (s = {s:.6g} 1/s): unresolved switching structure",
                    step="forward sweep" if d > 0 else "backward sweep", u=u)
        else:
            stalls = 0
    else:
        raise InfeasibleError("FP_CA sweep did not finish within the step cap",
                              step="sweep", u=u)
    return sorted(pieces, key=lambda p: p.lo) if d < 0 else pieces


def _nodes_between(P: _Span, u: float, stop: float, d: int) -> np.ndarray:
    """Indices of grid nodes strictly after u (by more than U_TOL) up to ``stop``."""
    g = P.g
    if d > 0:
        i0 = np.searchsorted(g, u + U_TOL, side="right")
        i1 = np.searchsorted(g, stop, side="right")
        return np.arange(i0, i1)
    i0 = np.searchsorted(g, stop, side="left")
    i1 = np.searchsorted(g, u - U_TOL, side="left")
    return np.arange(i1 - 1, i0 - 1, -1)


def _node_derivs(P: _Span, idx: np.ndarray, stop: float, d: int) -> np.ndarray:
    """Derivatives at nodes ``idx``, the last one (``stop``) taken on the side facing u."""
    D = P.DR[:, idx].copy()
    if idx.size and P.g[idx[-1]] == stop and d > 0:
        D[:, -1] = P.DL[:, idx[-1]]
    if d < 0:
        D = P.DL[:, idx].copy()
        if idx.size and P.g[idx[-1]] == stop:
            D[:, -1] = P.DR[:, idx[-1]]
    return D


def _first_sign_change(f_nodes: np.ndarray) -> int:
    neg = np.nonzero(f_nodes < 0)[0]
    return int(neg[0]) if neg.size else -1


def _follow(P: _Span, u: float, stop: float, d: int) -> float:
    """Where a sweep on the VLC from u must leave it (the first u with cond < 0), or stop."""
    idx = _nodes_between(P, u, stop, d)
    if idx.size == 0:
        return stop
    # interior nodes on either side, the stop node on the side facing u
    c = P.cond[(d, "right" if d > 0 else "left")][idx].copy()
    if P.g[idx[-1]] == stop:
        c[-1] = P.cond[(d, "left" if d > 0 else "right")][idx[-1]]
    j = _first_sign_change(c)
    ev = _cap_switch_exit(P, u, idx, j if j >= 0 else idx.size - 1, d)
    if ev is not None:
        return ev
    if j < 0:
        return stop
    into = "right" if d > 0 else "left"
    lo = u if j == 0 else float(P.g[idx[j - 1]])
    hi = float(P.g[idx[j]])
    f = lambda x: P._cond1(x, d, into)  # noqa: E731
    if f(lo) < 0:
        return lo
    if f(hi) >= 0:  # the negative value came from the one-sided stop node
        return hi
    # the condition jumps (instead of crossing zero) at zero-inertia points, which are
    # grid nodes, and where the VLC changes from the feed to the acceleration bound:
    # locate those directly, brentq would crawl to a jump by bisection
    def at_zero(x: float) -> bool:
        return any(z.size and np.min(np.abs(z - x)) <= 10 * U_TOL for z in P.zeros)

    if at_zero(lo) and f(lo + d * 1e-9 * abs(hi - lo)) < 0:
        return lo
    if at_zero(hi) and f(hi - d * 1e-9 * abs(hi - lo)) >= 0:
        return hi
    kl = P._vlc(P._d1(lo, into))
    kh = P._vlc(P._d1(hi, into))
    if (P.V is not None or P.Vax is not None) and bool(kl["speed"][0]) != bool(kh["speed"][0]):
        def gap(x: float) -> float:
            v = P._vlc(P._d1(x, into))
            return float(np.log(v["q_v"][0]) - np.log(v["q_acc"][0]))

        uc = float(brentq(gap, min(lo, hi), max(lo, hi), xtol=U_TOL,
                          rtol=4 * np.finfo(float).eps))
        eps_u = 1e-9 * abs(hi - lo)
        if f(uc - d * eps_u) < 0:
            hi = uc - d * eps_u
        elif f(uc + d * eps_u) < 0:
            return uc
        else:
            lo = uc + d * eps_u
    r = float(brentq(f, min(lo, hi), max(lo, hi), xtol=U_TOL, rtol=4 * np.finfo(float).eps))
    # the condition jumps at zero-inertia points: leave exactly there
    for z in P.zeros:
        if z.size:
            zz = z[np.argmin(np.abs(z - r))]
            if abs(zz - r) <= 10 * U_TOL:
                return float(zz)
    return r


def _cap_switch_exit(P: _Span, u: float, idx: np.ndarray, upto: int, d: int) -> float | None:
    """Where a sweep on the speed caps must leave them just before the lowest cap
    changes (the feed, an axis velocity, another), or None.

    The slope condition jumps where the lowest cap changes, and a jump upwards can
    hide from the nodes a zero crossing just before it. Between consecutive nodes up to
    ``idx[upto]`` whose lowest caps differ, the switch is located (brentq on
    log q_a - log q_b) and the condition taken on the approaching side; if it is
    negative there, the sweep leaves at its root before the switch. Only with axis
    velocity bounds (with the feed alone there is one speed cap).
    """
    if P.Vax is None or idx.size == 0:
        return None
    into = "right" if d > 0 else "left"
    v0 = P._vlc(P._d1(u, into))
    kinds = np.concatenate([[int(v0["cap"][0]) if bool(v0["speed"][0]) else -2],
                            np.where(P.vlc_R["speed"][idx], P.vlc_R["cap"][idx], -2)])
    us = np.concatenate([[u], P.g[idx]])
    f = lambda x: P._cond1(x, d, into)  # noqa: E731
    for i in range(min(upto + 1, idx.size)):
        ka, kb = int(kinds[i]), int(kinds[i + 1])
        if ka == kb or ka < -1 or kb < -1:
            continue
        a, b = float(us[i]), float(us[i + 1])

        def gap(x: float, ka: int = ka, kb: int = kb) -> float:
            return math.log(_cap_q(P, ka, x, into)) - math.log(_cap_q(P, kb, x, into))

        ga, gb = gap(a), gap(b)
        if not (np.isfinite(ga) and np.isfinite(gb)) or ga * gb >= 0:
            continue
        uc = float(brentq(gap, min(a, b), max(a, b), xtol=U_TOL, rtol=4 * np.finfo(float).eps))
        before = uc - d * 1e-9 * abs(b - a)
        if f(before) >= 0:
            continue
        if f(a) < 0:
            return a
        return float(brentq(f, min(a, before), max(a, before), xtol=U_TOL,
                            rtol=4 * np.finfo(float).eps))
    return None


def _next_arc(P: _Span, u: float, s: float, d: int, stop: float) -> tuple[_Arc, float, str]:
    """Choose the extremal arc from (u, s) in direction d and run it to its first event."""
    into = "right" if d > 0 else "left"
    idx = _nodes_between(P, u, stop, d)
    nxt = float(P.g[idx[0]]) if idx.size else stop
    h = 0.25 * abs(nxt - u)
    probe = u + d * h
    Dp = P._d1(probe, into)
    best: tuple[float, _Arc] | None = None
    for k in range(P.dim):
        arc = P.make_arc(k, u, s, d, into, u, u)
        if arc is None:
            continue
        qp = float(P.arc_q(arc, Dp, probe)[0])
        rad = 2 * arc.a * Dp[0, 0, k] + arc.C0
        if not np.isfinite(qp) or rad < -1e-12 * max(abs(arc.C0), 1.0):
            continue
        if P.is_zero(k, u) and s > 0:
            # zero-inertia candidate: every arc of axis k has s^2 = a / x_k'' at u_z;
            # it is a candidate only if that is the current state
            x2 = float(P._d1(u, into)[2, 0, k])
            if abs(arc.a / x2 - s * s) > 1e-6 * s * s:
                continue
        if best is None or qp < best[0]:
            best = (qp, arc)
    if best is None:
        raise InfeasibleError(f"FP_CA: no admissible arc from u = {u:.12g}, s = {s:.6g}",
                              step="arc choice", u=u)
    arc = best[1]
    k = arc.axis
    # the arc's own zero-inertia point ends it (the axis reverses there)
    z = P.zeros[k]
    zin = z[(z - u) * d > U_TOL]
    zin = zin[(zin - stop) * d < 0]
    end, end_kind = stop, "edge"
    if zin.size:
        end, end_kind = float(zin[0] if d > 0 else zin[-1]), "zero"
        idx = idx[(P.g[idx] - end) * d <= 0]
    if idx.size == 0 or P.g[idx[-1]] != end:
        raise InfeasibleError(f"FP_CA internal: grid does not contain the event u = {end}",
                              step="grid", u=end)
    D = _node_derivs(P, idx, end, d)
    e = P._arc_events(arc, D, P.g[idx], d, exact=False)
    bad = np.any(e < 0, axis=1)
    hit = np.nonzero(bad)[0]
    if hit.size == 0:
        if end_kind == "zero":
            Dz = P._d1(end, into)
            if abs(2 * arc.a * Dz[0, 0, k] + arc.C0) <= 1e-6 * (abs(arc.C0) + 1.0):
                arc = _Arc(arc.axis, arc.a, arc.C0, arc.lo, arc.hi, (*arc.uz, end))
        return _finish(arc, u, end), end, end_kind
    j = int(hit[0])
    lo = u if j == 0 else float(P.g[idx[j - 1]])
    hi = float(P.g[idx[j]])
    side_hi = into if not (hi == end) else ("left" if d > 0 else "right")
    cols = np.nonzero(e[j] < 0)[0]
    best_u, best_c = hi, int(cols[0])
    for c in cols:
        def f(x: float, c: int | np.integer = c, exact: bool = True) -> float:
            sd = side_hi if x == hi else into
            return P._arc_event1(arc, P._d1(x, sd), x, c, exact)

        if f(lo) < 0:
            # the exact bound is met (to round-off) at lo already; at the start of the
            # arc (a state on the VLC) take the slack crossing to make progress instead
            if f(lo, exact=False) < 0 or lo != u:
                r = lo
            else:
                r = brentq(lambda x: f(x, exact=False), min(lo, hi), max(lo, hi),
                           xtol=U_TOL, rtol=4 * np.finfo(float).eps)
        elif f(hi) >= 0:
            r = hi
        else:
            r = brentq(f, min(lo, hi), max(lo, hi), xtol=U_TOL, rtol=4 * np.finfo(float).eps)
        # at a tie an acceleration bound (a switch) wins over a speed cap (a ceiling)
        if (r - best_u) * d < 0 or (r == best_u and c != best_c and not P.is_acc_col(best_c)
                                    and P.is_acc_col(int(c))):
            best_u, best_c = float(r), int(c)
    if best_c == 0:
        raise InfeasibleError(
            f"FP_CA: the {'accelerating' if d > 0 else 'braking'} arc of axis "
            f"{axis_name(k)} comes to rest at u = {best_u:.12g} (no admissible motion)",
            step="forward sweep" if d > 0 else "backward sweep", u=best_u)
    if not P.is_acc_col(best_c):  # the feed or an axis velocity: on the VLC
        kind = "ceiling"
    else:
        m = best_c - 2
        Dm = P._d1(best_u, into)
        q = P.arc_q(arc, Dm, best_u)
        w = P.arc_w(arc, Dm, q)
        acc_m = float(Dm[2, 0, m] * q[0] + Dm[1, 0, m] * w[0])
        kind = "switch" if np.sign(acc_m) * np.sign(Dm[1, 0, m]) * d > 0 else "ceiling"
    return _finish(arc, u, best_u), best_u, kind


def _finish(arc: _Arc, u0: float, u1: float) -> _Arc:
    return _Arc(arc.axis, arc.a, arc.C0, min(u0, u1), max(u0, u1), arc.uz)


# ---------------------------------------------------------------------- min(alpha, beta)
def _piece_s(P: _Span, p: _Piece, D: np.ndarray, u: Any) -> np.ndarray:
    if isinstance(p, _Arc):
        return np.sqrt(P.arc_q(p, D, u))
    return P._vlc(D)["s"]


def _piece_at(pieces: list[_Piece], u: float) -> _Piece:
    for p in pieces:
        if p.lo <= u <= p.hi:
            return p
    return pieces[-1]


def _lower_envelope(P: _Span, fw: list[_Piece],
                    bw: list[_Piece]) -> list[tuple[_Piece, float, float]]:
    """min(alpha, beta) as (piece, lo, hi) runs, crossings refined by brentq."""
    cuts = np.unique(np.concatenate([[p.lo for p in fw], [p.hi for p in fw],
                                     [p.lo for p in bw], [p.hi for p in bw]]))
    runs: list[tuple[_Piece, float, float]] = []

    def add(p: _Piece, lo: float, hi: float) -> None:
        if hi <= lo:
            return
        if runs and runs[-1][0] is p and runs[-1][2] == lo:
            runs[-1] = (p, runs[-1][1], hi)
        else:
            runs.append((p, lo, hi))

    for c0, c1 in zip(cuts[:-1], cuts[1:], strict=True):
        if c1 <= c0:
            continue
        mid = 0.5 * (c0 + c1)
        pf, pb = _piece_at(fw, mid), _piece_at(bw, mid)
        if pf is pb:
            add(pf, c0, c1)
            continue
        i0, i1 = np.searchsorted(P.g, [c0 + U_TOL, c1 - U_TOL])
        ii = np.arange(i0, i1)
        inner = P.g[ii]
        # a cut shorter than a grid cell is compared at its middle as well: an arc
        # between two contacts with the VLC (e.g. where the lowest speed cap changes)
        # touches it at both ends, and would otherwise be taken for the VLC
        um = [0.5 * (c0 + c1)] if ii.size == 0 else []
        us = np.concatenate([[c0], inner, um, [c1]])

        def s_of(p: _Piece, ii: np.ndarray = ii, c0: float = c0, c1: float = c1,
                 um: list[float] = um) -> np.ndarray:
            if isinstance(p, _Arc):
                mid_s = np.sqrt(P.arc_q(p, P.DR[:, ii], P.g[ii]))
                mid_s = np.concatenate([mid_s, [np.sqrt(P.arc_q(p, P._d1(x, "right"), x)[0])
                                                for x in um]])
                ends = (np.sqrt(P.arc_q(p, P._d1(c0, "right"), c0)[0]),
                        np.sqrt(P.arc_q(p, P._d1(c1, "left"), c1)[0]))
            else:
                mid_s = np.concatenate([P.vlc_R["s"][ii], [P.vlc1(x, "right") for x in um]])
                ends = (P.vlc1(c0, "right"), P.vlc1(c1, "left"))
            return np.concatenate([[ends[0]], mid_s, [ends[1]]])

        diff = s_of(pf) - s_of(pb)

        def f(x: float, pf: _Piece = pf, pb: _Piece = pb, c1: float = c1) -> float:
            # the same scalar evaluations as the run's end values above
            side = "right" if x < c1 else "left"
            Dx = P._d1(x, side)

            def one(p: _Piece) -> float:
                if isinstance(p, _Arc):
                    return float(np.sqrt(P.arc_q(p, Dx, x)[0]))
                return P.vlc1(x, side)

            return one(pf) - one(pb)

        start = c0
        nz = np.nonzero(diff)[0]
        first = diff[nz[0]] if nz.size else 0.0
        cur = pf if first < 0 else pb
        # runs of one sign (exact zeros belong to the run before them)
        sgn = np.sign(diff[nz])
        flips = nz[1:][sgn[1:] != sgn[:-1]]
        for i in flips:
            a, b = us[i - 1], us[i]
            fa, fb = f(a), f(b)
            if fa * fb < 0:
                r = brentq(f, a, b, xtol=U_TOL, rtol=4 * np.finfo(float).eps)
            else:  # a touch at round-off level: at the end where the curves meet
                r = a if abs(fa) <= abs(fb) else b
            add(cur, start, float(r))
            start = float(r)
            cur = pb if cur is pf else pf
        add(cur, start, c1)
    return runs


# ---------------------------------------------------------------------- segments
def _arc_state(P: _Span, arc: _Arc, u: float, side: str) -> tuple[float, float]:
    """(s, w) on ``arc`` at u."""
    D = P._d1(u, side)
    q = P.arc_q(arc, D, u)
    w = P.arc_w(arc, D, q)
    return float(np.sqrt(q[0])), float(w[0])


#: a run on the VLC shorter than this (in u) is a point contact, not a segment
_POINT_CONTACT_DU = 1e-9


def _absorb_point_contacts(P: _Span, runs: list[tuple[_Piece, float, float]]
                           ) -> list[tuple[_Piece, float, float]]:
    """Replace VLC runs of negligible length by the meeting point of their neighbours.

    At a switching point both sweeps touch the VLC and the envelope may keep a sliver
    of VLC there (round-off in the event locations). The arcs on either side pass
    through the contact point; they are joined where they cross inside the sliver
    (or at its middle), so that no VLC sliver (whose w is not an arc's) remains.
    """
    out = list(runs)
    i = 0
    while i < len(out):
        p, lo, hi = out[i]
        if not (isinstance(p, _Ceiling) and hi - lo < _POINT_CONTACT_DU and len(out) > 1):
            i += 1
            continue
        prev = out[i - 1] if i > 0 else None
        nxt = out[i + 1] if i + 1 < len(out) else None
        uj = 0.5 * (lo + hi)
        if prev is not None and nxt is not None and isinstance(prev[0], _Arc) \
                and isinstance(nxt[0], _Arc):
            def gap(x: float, a: _Arc = prev[0], b: _Arc = nxt[0]) -> float:
                D = P._d1(x, "right")
                return float(P.arc_q(a, D, x)[0] - P.arc_q(b, D, x)[0])

            ga, gb = gap(lo), gap(hi)
            if ga * gb < 0:
                uj = float(brentq(gap, lo, hi, xtol=U_TOL * 1e-3, rtol=4 * np.finfo(float).eps))
        if prev is None:
            uj = lo
        if nxt is None:
            uj = hi
        if prev is not None:
            out[i - 1] = (prev[0], prev[1], uj)
        if nxt is not None:
            out[i + 1] = (nxt[0], uj, nxt[2])
        del out[i]
    return out


def _cap_q(P: _Span, cap: int, u: float, side: str) -> float:
    """s^2 at the speed cap ``cap`` (-1 the feed, k the velocity of axis k) at u."""
    r1 = P._d1(u, side)[1, 0]
    if cap < 0:
        return float(P.V**2 / np.dot(r1, r1)) if P.V is not None else math.inf
    if P.Vax is None or r1[cap] == 0:
        return math.inf
    return float(P.Vax[cap] ** 2 / r1[cap] ** 2)


def _cap_runs(P: _Span, lo: float, hi: float) -> list[tuple[int, float, float]]:
    """A run on the speed part of the VLC split where its lowest cap changes (the feed,
    one axis velocity, another): (cap, lo, hi) pieces, the switches by brentq on
    log q_a - log q_b."""
    inner = P.g[(P.g > lo) & (P.g < hi)]
    us = np.concatenate([[lo], inner, [hi]])
    mids = 0.5 * (us[:-1] + us[1:])
    caps = P._vlc(P._derivs(mids, "right"))["cap"]
    out: list[tuple[int, float, float]] = []
    start = lo
    for i in np.flatnonzero(caps[1:] != caps[:-1]):
        a, b = int(caps[i]), int(caps[i + 1])

        def gap(x: float, a: int = a, b: int = b) -> float:
            return math.log(_cap_q(P, a, x, "right")) - math.log(_cap_q(P, b, x, "right"))

        x0, x1 = float(mids[i]), float(mids[i + 1])
        r = float(brentq(gap, x0, x1, xtol=U_TOL, rtol=4 * np.finfo(float).eps)) \
            if gap(x0) * gap(x1) < 0 else float(us[i + 1])
        out.append((a, start, r))
        start = r
    out.append((int(caps[-1]), start, hi))
    return out


def _speed_segment(P: _Span, cap: int, lo: float, hi: float, t: float) -> Segment:
    """The segment on one speed cap over [lo, hi] from time t: a feed arc (label ``V``)
    or axis ``cap`` at its velocity bound (label ``Vx``, ...: an AxisMotionArc with
    a0 = j = 0, x_k linear in time; on it x_k' s = +-V_k, so w = -V_k^2 x_k'' / x_k'^3)."""
    path = P.path
    V, Vax = P.V, P.Vax
    if (V is None if cap < 0 else Vax is None):
        raise InfeasibleError(f"FP_CA internal: a run on the speed cap {cap} that is not given "
                              f"over u in [{lo:.9g}, {hi:.9g}]", step="segments", u=lo)
    if cap < 0:
        assert V is not None  # (checked above; for the type checker)
        L0, L1 = path.arc_length_at(np.array([lo, hi]))
        dt = float(L1 - L0) / V
        s_, w_, _ = speed_arc_state(path, V, np.array([lo, hi]))
        return SpeedArc(
            path=path, control="V", t_start=t, t_end=t + dt, u_start=lo, u_end=hi,
            start=State(lo, float(s_[0]), float(w_[0])),
            end=State(hi, float(s_[1]), float(w_[1])), feed=V,
        )
    assert Vax is not None
    k, vk = cap, float(Vax[cap])
    Dlo, Dhi = P._d1(lo, "right")[:, 0, k], P._d1(hi, "left")[:, 0, k]
    v0 = vk * float(np.sign(P._d1(0.5 * (lo + hi), "right")[1, 0, k]))
    dt = float(Dhi[0] - Dlo[0]) / v0
    if dt < 0:
        raise InfeasibleError(
            f"FP_CA internal: axis {axis_name(k)} reverses on its velocity bound over u in "
            f"[{lo:.9g}, {hi:.9g}]", step="segments", u=lo)

    def state(D: np.ndarray, u: float) -> State:
        x1, x2 = float(D[1]), float(D[2])
        return State(u, vk / abs(x1), -(vk * vk) * x2 / x1**3)

    return AxisMotionArc(
        path=path, control=f"V{axis_name(k)}", t_start=t, t_end=t + dt, u_start=lo,
        u_end=hi, start=state(Dlo, lo), end=state(Dhi, hi),
        axis=k, x0=float(Dlo[0]), v0=v0, a0=0.0, j=0.0,
    )


def _build_segments(P: _Span, runs: list[tuple[_Piece, float, float]]) -> list[Segment]:
    path = P.path
    segs: list[Segment] = []
    t = 0.0
    # drop runs of (near) zero length, keeping the u ranges contiguous
    kept: list[tuple[_Piece, float, float]] = []
    for p, lo, hi in runs:
        if hi - lo <= 10 * U_TOL and runs:
            if kept:
                kept[-1] = (kept[-1][0], kept[-1][1], hi)
            continue
        if kept:
            lo = kept[-1][2]
        kept.append((p, lo, hi))
    if not kept:
        kept = list(runs)
    kept = _absorb_point_contacts(P, kept)
    for p, lo, hi in kept:
        if isinstance(p, _Ceiling):
            Dm = P._d1(0.5 * (lo + hi), "right")
            vm = P._vlc(Dm)
            if bool(vm["speed"][0]):
                for cap, c_lo, c_hi in _cap_runs(P, lo, hi):
                    seg = _speed_segment(P, cap, c_lo, c_hi, t)
                    segs.append(seg)
                    t = seg.t_end
                continue
            if hi - lo > 1e-7:
                raise InfeasibleError(
                    f"FP_CA: the optimum runs on the acceleration limit curve over "
                    f"u in [{lo:.9g}, {hi:.9g}] (a singular arc), which is not resolved",
                    step="singular arc", u=lo)
            # a point-like contact: carry it on the acceleration arc of the stiffer axis
            s_lo = P.vlc1(lo, "right")
            k = int(np.argmax(np.abs(Dm[1, 0])))
            arc = P.make_arc(k, lo, s_lo, +1, "right", lo, hi)
            if arc is None:
                continue
            p = arc
        k, a = p.axis, p.a
        Dlo, Dhi = P._d1(lo, "right"), P._d1(hi, "left")
        Dmid = P._d1(0.5 * (lo + hi), "right")
        sgn = np.sign(Dmid[1, 0, k])
        v0 = sgn * np.sqrt(max(float(P.arc_rad(p, Dlo, lo)[0]), 0.0))
        v1 = sgn * np.sqrt(max(float(P.arc_rad(p, Dhi, hi)[0]), 0.0))
        dt = (v1 - v0) / a
        if dt < -1e-12 * max(1.0, t):
            raise InfeasibleError(
                f"FP_CA internal: negative duration {dt:.3g} s on the arc of axis "
                f"{axis_name(k)} over u in [{lo:.9g}, {hi:.9g}]", step="segments", u=lo)
        dt = max(dt, 0.0)
        s0, w0 = _arc_state(P, p, lo, "right")
        s1, w1 = _arc_state(P, p, hi, "left")
        label = f"{'+' if a > 0 else '-'}A{axis_name(k)}"
        u_zero = hi if P.is_zero(k, hi) else (lo if P.is_zero(k, lo) else None)
        segs.append(AccelerationArc(
            path=path, control=label, t_start=t, t_end=t + dt, u_start=lo, u_end=hi,
            start=State(lo, s0, w0), end=State(hi, s1, w1),
            axis=k, x0=float(Dlo[0, 0, k]), v0=float(v0), a0=float(a), j=0.0,
            u_zero=u_zero,
        ))
        t += dt
    # rest at both ends of the span, exactly
    first, last = segs[0], segs[-1]
    first.start = State(first.start.u, 0.0, first.start.w)
    last.end = State(last.end.u, 0.0, last.end.w)
    return segs


def _check_segments(P: _Span, segs: list[Segment]) -> None:
    """Raise InfeasibleError if a boundary state breaks a limit or u-dot jumps between
    segments (never return such a plan).

    A cheap last guard on the planner's own bookkeeping, at every segment boundary
    from both sides, with the slack ``VERIFY_RTOL``.
    """
    for a, b in zip(segs[:-1], segs[1:], strict=True):
        if abs(b.start.s - a.end.s) > 1e-7 * max(a.end.s, b.start.s, 1e-300):
            raise InfeasibleError(
                f"FP_CA: u-dot jumps from {a.end.s:.9g} to {b.start.s:.9g} 1/s at "
                f"u = {a.u_end:.12g} ({a.control} -> {b.control}); refusing to return it",
                step="final check", u=float(a.u_end))
    u = np.array([x for sg in segs for x in (sg.u_start, sg.u_end)])
    st = [x for sg in segs for x in (sg.start, sg.end)]
    s = np.array([x.s for x in st])
    w = np.array([x.w for x in st])
    D = np.stack([P._d1(x, "right" if i % 2 == 0 else "left")[:, 0] for i, x in enumerate(u)],
                 axis=1)
    acc = D[2] * (s**2)[:, None] + D[1] * w[:, None]
    ratio = np.abs(acc) / P.A[None, :]
    finite = np.isfinite(ratio)
    bad = finite & (ratio > 1 + VERIFY_RTOL)
    if P.V is not None:
        feed = _rownorm(D[1]) * s
        fbad = feed > P.V * (1 + VERIFY_RTOL)
    else:
        fbad = np.zeros(u.size, dtype=bool)
    if P.Vax is not None:
        vratio = np.abs(D[1] * s[:, None]) / P.Vax[None, :]
        vbad = (vratio > 1 + VERIFY_RTOL).any(axis=1)
    else:
        vratio = np.zeros_like(ratio)
        vbad = np.zeros(u.size, dtype=bool)
    if bad.any() or fbad.any() or vbad.any():
        i = int(np.nonzero(bad.any(axis=1) | fbad | vbad)[0][0])
        raise InfeasibleError(
            f"FP_CA: the plan breaks a limit at u = {u[i]:.12g} (acceleration ratios "
            f"{np.round(ratio[i], 9).tolist()}, axis velocity ratios "
            f"{np.round(vratio[i], 9).tolist()}, feed "
            f"{float(np.linalg.norm(D[1][i]) * s[i]):.6g} mm/s); refusing to return it",
            step="final check", u=float(u[i]))


def _switching_points(P: _Span, runs, tol: float = 1e-7) -> list[dict[str, Any]]:
    """Where the optimum touches the VLC between arcs, with the kind of each point."""
    out = []
    for (p0, _lo0, hi0), (p1, _lo1, _hi1) in zip(runs[:-1], runs[1:], strict=True):
        u = hi0
        if isinstance(p0, _Ceiling) and isinstance(p1, _Ceiling):
            continue
        s = float(np.sqrt(P.arc_q(p0, P._d1(u, "left"), u)[0])) if isinstance(p0, _Arc) \
            else P.vlc1(u, "left")
        sv = min(P.vlc1(u, "left"), P.vlc1(u, "right"))
        if s < sv * (1 - tol):
            continue
        if np.any(np.abs(P.edges[1:-1] - u) <= U_TOL * 10):
            kind = "breakpoint"
        elif any(np.any(np.abs(z - u) <= 1e-9) for z in P.zeros):
            kind = "zero-inertia"
        else:
            kind = "tangent"
        out.append({"u": float(u), "s": s, "kind": kind})
    return out


def _sample_pieces(P: _Span, pieces: list[_Piece], n: int = 24) -> tuple[np.ndarray, np.ndarray]:
    us, ss = [], []
    for p in pieces:
        if p.hi <= p.lo:
            continue
        i0, i1 = np.searchsorted(P.g, [p.lo, p.hi])
        idx = np.arange(i0, min(i1 + 1, P.g.size))
        idx = idx[P.g[idx] <= p.hi]
        us.append(P.g[idx])
        if isinstance(p, _Arc):
            ss.append(np.sqrt(P.arc_q(p, P.DR[:, idx], P.g[idx])))
        else:
            ss.append(P.vlc_R["s"][idx])
    if not us:
        return np.empty(0), np.empty(0)
    return np.concatenate(us), np.concatenate(ss)


def plan_span(path: Path, limits: Limits, u_a: float, u_b: float,
              **options: Any) -> tuple[list[Segment], dict[str, Any]]:
    """Time-optimal acceleration-confined feedrate on the span [u_a, u_b], rest to rest.

    Parameters
    ----------
    path : Path
    limits : Limits
        ``amax`` is required [mm/s^2]; ``vmax`` and ``axis_vmax`` [mm/s] are optional;
        ``jmax`` is ignored; ``chord_error`` is refused.
    u_a, u_b : float
        The span, 0 <= u_a < u_b <= 1.
    grid : int, optional
        Number of grid cells per span used to bracket events (default 1200). Every
        event is then refined by ``brentq`` to U_TOL; the grid only has to be fine
        enough not to step over a pair of events.

    Returns
    -------
    segments : list of Segment
        AxisMotionArc (j = 0, a0 = +-A_k, labels '+Ax', '-Ay', ...; a0 = 0 on an axis
        velocity bound, labels 'Vx', 'Vy', ...) and SpeedArc ('V'), contiguous in u,
        times from 0.
    diagnostics : dict
        ``forward``/``backward``: the two sweeps sampled as (u, s) arrays;
        ``vlc``: (u, s) of the velocity limit curve on the grid; ``switching_points``:
        list of {u, s, kind} with kind 'tangent', 'zero-inertia' or 'breakpoint';
        ``forward_pieces``/``backward_pieces``: the sweeps' pieces.

    Raises
    ------
    InvalidInputError
        ``amax`` missing, ``chord_error`` given, bad span or options.
    InfeasibleError
        The case cannot be resolved (says which step and where).
    """
    unknown = set(options) - {"grid"}
    if unknown:
        raise InvalidInputError(f"FP_CA: unknown option(s) {sorted(unknown)}; known: ['grid']")
    grid = options.get("grid", DEFAULT_GRID)
    if isinstance(grid, bool) or not isinstance(grid, int | np.integer) or grid < 16:
        raise InvalidInputError(f"FP_CA option grid must be an integer >= 16; got {grid!r}")
    if limits.amax is None:
        raise InvalidInputError("FP_CA needs amax (per-axis acceleration bounds); got amax=None")
    if limits.chord_error is not None:
        raise InvalidInputError(
            f"FP_CA does not honour chord_error = {limits.chord_error!r} mm (period "
            f"{limits.period!r} s): that feed cap varies with the curvature along the path, "
            f"and FP_CA's segments hold a constant feed or an axis at a bound; use "
            f"method='auto' or 'lp', which honour it")
    if not (0.0 <= u_a < u_b <= 1.0):
        raise InvalidInputError(f"span must satisfy 0 <= u_a < u_b <= 1; got [{u_a}, {u_b}]")
    P = _Span(path, limits, u_a, u_b, int(grid))
    fw = _sweep(P, +1)
    bw = _sweep(P, -1)
    runs = _lower_envelope(P, fw, bw)
    segs = _build_segments(P, runs)
    _check_segments(P, segs)
    diag = {
        "forward": _sample_pieces(P, fw),
        "backward": _sample_pieces(P, bw),
        "vlc": (P.g.copy(), P.vlc_R["s"].copy()),
        "switching_points": _switching_points(P, runs),
        "forward_pieces": fw,
        "backward_pieces": bw,
        "zero_inertia": {axis_name(k): z.tolist() for k, z in enumerate(P.zeros)},
    }
    return segs, diag
