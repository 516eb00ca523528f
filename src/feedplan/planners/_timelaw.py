"""The continuous time law of a station profile, and its certification against the limits.

A station profile (the grid optimizer's output, :class:`StationData` or any object with
``u``, ``sd2`` and ``sdd``) gives at stations u_0 < ... < u_n the squared parametric
speed a_i = u-dot^2 and the parametric acceleration b_i = u-ddot, with rest at both
ends (a_0 = a_n = 0, b_0 = b_n = 0) and the rows a_{i+1} - a_i = (b_i + b_{i+1}) du_i:
b is linear in u between stations and a quadratic, a' = 2 b.

Interior intervals (:class:`StationArc`). With gamma = (b_{i+1} - b_i) / du_i,
u-ddot = b_i + gamma (u - u_i) is a linear ODE in time. From (u_i, s_i = sqrt(a_i), b_i)

    u(tau) - u_i = s_i S1(tau) + b_i S2(tau),   u-dot = s_i C + b_i S1,
    u-ddot = gamma s_i S1 + b_i C,               u-dddot = gamma u-dot,

with C = cosh(k tau), S1 = sinh(k tau) / k, S2 = (cosh(k tau) - 1) / k^2 for
gamma = k^2 > 0, the circular forms for gamma < 0; all three are entire in gamma and are
summed as power series where |gamma| tau^2 is small (no cancellation). The energy
integral u-dot^2 = a_i + 2 b_i (u - u_i) + gamma (u - u_i)^2 is exactly the optimizer's
model, so the station rows hold at the stations; the interval's duration is the root
of u(tau) = u_{i+1} (safeguarded Newton, bracketed by the extremes of a on the
interval, which must be positive).

End intervals (:class:`RestArc`). At rest a = b = 0 is an equilibrium of the linear
ODE, which would never leave it. The first interval is instead the quintic in time
from rest, u - u_0 = du P(tau / T), P(p) = c3 p^3 + c4 p^4 + c5 p^5 (u, u-dot and
u-ddot zero at rest: no jump of the axis acceleration there), matching u, u-dot and
u-ddot at u_1; the last is its mirror image into rest. For a duration T = m du / s_1
the three coefficients are linear in the far state; m is free and is chosen as the
smallest value on a grid for which P' > 0 on (0, 1] and the interval keeps every
limit (a local repair: the optimizer's model says nothing about the interval's
inside, its time estimate is m = 2).

Certification (:func:`certify`). The chain of segments is sampled densely (every
interval on its own time grid, both sides of its joints and of the path's
breakpoints) and the peak ratios to the speed caps (feed, per-axis velocity, the
chord error's feed cap at the curvature, the piece's feed cap), acceleration and jerk
bounds are measured; a uniform time scaling by lam = max(r_v, sqrt(r_a), cbrt(r_j))
(station data a / lam^2, b / lam^2, the same u law) makes them hold with the binding
one met, since every speed scales as 1 / lam, acceleration as 1 / lam^2 and jerk as
1 / lam^3. Each sample of the scaled chain asks for exactly 1 / lam of what it asked
before, so the dense check is not repeated (the planners' final guard checks the
segments once more, on its own samples).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from math import factorial
from types import SimpleNamespace
from typing import Any, ClassVar

import numpy as np

from .._batched.forms import BatchForm, register_batch_form, stacked
from .._roots import solve_monotone
from ..arcs import Segment, State, register_segment_type
from ..errors import InfeasibleError, InvalidInputError
from ..kinematics import axis_kinematics
from ..limits import Limits
from ..paths.base import Path
from ..speed_caps import caps_speed, path_sd2_cap

#: |gamma| tau^2 below which S1, S2, C are summed as power series
SERIES_MAX = 0.5
#: terms of those series (the first omitted one is below 1e-22 of the sum)
SERIES_TERMS = 11
#: samples per interval of the certification's first pass
CHECK_POINTS = 12
#: samples per piece where the first pass is within REFINE_BAND of the peak, and on the
#: end quintics always (each spans several intervals: its first pass is the coarsest)
REFINE_POINTS = 129
REFINE_BAND = 1e-2
#: the certificate's scaling aims this much below every limit (round-off of the check)
CERT_MARGIN = 1e-9
#: interior intervals per StationArc segment
BLOCK = 64
#: candidate durations of an end interval, as m = T s_1 / du (the model's own is m = 2):
#: a coarse grid, then END_M_FINE values below the best coarse one
END_M_GRID = np.geomspace(1.4, 9.0, 40)
END_M_FINE = 8
#: refinement of each k's m of least need: END_REFINE_ROUNDS rounds, each sampling
#: END_REFINE_POINTS values inside the bracket about the best so far (every k in one
#: evaluation) and keeping the best's neighbours as the next bracket; the bracket
#: shrinks by 2 / (END_REFINE_POINTS + 1) a round (4 rounds of 8: 2.4e-3 of the grid
#: step, as 14 golden-section steps' 1.2e-3, in 4 evaluations instead of 15)
END_REFINE_ROUNDS = 4
END_REFINE_POINTS = 8
#: a k's refined need is hoped to be at least (1 - END_REFINE_SLACK) x its best on the
#: grid when it is decided whether refining it may pay (:func:`choose_ends`; on the
#: recorded spans of three programs it was at most 10.3 % below, 0.06 % at the median)
END_REFINE_SLACK = 0.25
#: ulps within which a u is at a station of a StationArc (its stations are rebuilt from
#: fractions of its u range: :meth:`StationArc.knots_u`)
STATION_ULPS = 8
#: peaks near the certificate's binding need are located closely: where an interval's
#: (or end quintic's) sampled need is within PEAK_BAND of it and the parabola through
#: its largest sample and their neighbours may rise to it, that bracket is sampled again
#: on PEAK_POINTS fractions, PEAK_ROUNDS times (each round narrows it PEAK_POINTS // 2
#: times). On REFINE_POINTS samples alone a smooth peak is missed by up to f'' h^2 / 8:
#: a Cereal chain's binding jerk need 1.0226701 against 1.0226806, and its plan went to
#: 1.00003 of the jerk bound
PEAK_BAND = 1e-3
PEAK_POINTS = 17
PEAK_ROUNDS = 3
#: samples per interval on which the brackets are found (the intervals' needs on
#: REFINE_POINTS are known already; a coarser grid costs a quarter to bracket them)
PEAK_GRID = 33
#: samples of an end interval when its m is chosen (the chosen one is checked again
#: on REFINE_POINTS)
END_POINTS = 41
#: most station intervals an end quintic may cover
END_K_MAX = 64
#: most times the end quintics are chosen again with fewer intervals, when the fine
#: check of a chosen one asks for much more than its choice did
END_RETRIES = 6

_C_COEF = np.array([1.0 / factorial(2 * n) for n in range(SERIES_TERMS)])
_S1_COEF = np.array([1.0 / factorial(2 * n + 1) for n in range(SERIES_TERMS)])
_S2_COEF = np.array([1.0 / factorial(2 * n + 2) for n in range(SERIES_TERMS)])


def _horner(coef: np.ndarray, x: np.ndarray) -> np.ndarray:
    out = np.full(np.shape(x), coef[-1])
    for c in coef[-2::-1]:
        out = out * x + c
    return out


def linear_ode_functions(gamma: Any, tau: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """C, S1, S2 of y'' = gamma y at times tau (broadcast): C(0) = 1, S1(0) = 0, S1'(0) = 1,
    S2 = int S1 (S2(0) = S2'(0) = 0); C = cosh(k tau), S1 = sinh(k tau) / k,
    S2 = (cosh(k tau) - 1) / k^2 with k^2 = gamma (the circular forms for gamma < 0).

    Parameters
    ----------
    gamma : float or ndarray [1/s^2]
    tau : float or ndarray [s]

    Returns
    -------
    C [-], S1 [s], S2 [s^2] : ndarray, the broadcast shape
    """
    g, t = np.broadcast_arrays(np.asarray(gamma, dtype=float), np.asarray(tau, dtype=float))
    x = g * t * t
    C = np.empty(x.shape)
    S1 = np.empty(x.shape)
    S2 = np.empty(x.shape)
    small = np.abs(x) < SERIES_MAX
    if small.any():
        xs, ts = x[small], t[small]
        C[small] = _horner(_C_COEF, xs)
        S1[small] = ts * _horner(_S1_COEF, xs)
        S2[small] = ts * ts * _horner(_S2_COEF, xs)
    pos = ~small & (g > 0)
    if pos.any():
        k = np.sqrt(g[pos])
        kt = k * t[pos]
        C[pos] = np.cosh(kt)
        S1[pos] = np.sinh(kt) / k
        S2[pos] = 2.0 * np.sinh(0.5 * kt) ** 2 / g[pos]
    neg = ~small & (g < 0)
    if neg.any():
        k = np.sqrt(-g[neg])
        kt = k * t[neg]
        C[neg] = np.cos(kt)
        S1[neg] = np.sin(kt) / k
        S2[neg] = 2.0 * np.sin(0.5 * kt) ** 2 / (-g[neg])
    return C, S1, S2


def _linear_state(s0, b0, gamma, tau):
    """(u - u_i, u-dot, u-ddot, u-dddot) of u-ddot = b0 + gamma (u - u_i) from (s0, b0)."""
    C, S1, S2 = linear_ode_functions(gamma, tau)
    sd = s0 * C + b0 * S1
    return s0 * S1 + b0 * S2, sd, gamma * s0 * S1 + b0 * C, gamma * sd


def _solve_tau(s0, b0, gamma, target, lo, hi, guess):
    """tau in [lo, hi] with u(tau) - u_i = target on intervals of u-ddot = b0 + gamma (u -
    u_i), elementwise (all arrays of one shape): safeguarded Newton, u-dot > 0 there.
    Converged elements (step or bracket below 4 ulp of tau, or a zero residual) leave
    the iteration."""
    s0, b0, gamma, target = np.broadcast_arrays(*(np.asarray(q, dtype=float) for q in
                                                  (s0, b0, gamma, target)))
    shape = target.shape
    s0, b0, gamma, target = (q.ravel() for q in (s0, b0, gamma, target))
    lo = np.broadcast_to(np.asarray(lo, dtype=float), shape).ravel().copy()
    hi = np.broadcast_to(np.asarray(hi, dtype=float), shape).ravel().copy()
    T = np.clip(np.broadcast_to(np.asarray(guess, dtype=float), shape).ravel(), lo, hi)
    out = T.copy()
    idx = np.arange(T.size)
    for _ in range(100):
        if not idx.size:
            break
        y, sd, _, _ = _linear_state(s0, b0, gamma, T)
        f = y - target
        lo = np.where(f < 0, T, lo)
        hi = np.where(f > 0, T, hi)
        with np.errstate(divide="ignore", invalid="ignore"):
            Tn = T - f / sd
        Tn = np.where((Tn >= lo) & (Tn <= hi), Tn, 0.5 * (lo + hi))
        tol = 4e-16 * np.maximum(Tn, 1e-300)
        done = (np.abs(Tn - T) <= tol) | (hi - lo <= tol) | (f == 0)
        out[idx] = Tn
        keep = ~done
        idx, T, lo, hi = idx[keep], Tn[keep], lo[keep], hi[keep]
        s0, b0, gamma, target = s0[keep], b0[keep], gamma[keep], target[keep]
    return out.reshape(shape)


@register_segment_type
@dataclass(eq=False, repr=False)
class StationArc(Segment):
    """A run of consecutive interior intervals of a station profile, on each of which
    u-ddot = w_i + gamma_i (u - u_i) (closed form: module docstring; u-dddot = gamma_i
    u-dot).

    One segment holds many intervals (the plan would otherwise carry a segment per
    station, and every consumer loops over segments). Inside, the intervals dispatch by
    ``searchsorted``; at an inner station the later interval wins, where both give the
    station's state (u, u-dot and u-ddot are continuous; u-dddot jumps).

    The stored fields do not depend on how u is parametrized: the stations as
    fractions of [u_start, u_end], and u-dot and u-ddot divided by u_end - u_start
    (an affine change of u, as from a composite's span view, maps only u_start, u_end
    and the boundary states; gamma [1/s^2] and the times are invariant).

    Attributes
    ----------
    fractions : ndarray, shape (m+1,)
        (u_i - u_start) / (u_end - u_start): 0, ..., 1.
    times : ndarray, shape (m+1,) [s]
        Local times at the stations: 0, ..., duration.
    rates, accels : ndarray, shape (m+1,) [1/s], [1/s^2]
        u-dot and u-ddot at the stations, divided by u_end - u_start.
    gamma : ndarray, shape (m,) [1/s^2]
        (w_{i+1} - w_i) / (u_{i+1} - u_i) per interval.
    """

    fractions: Any = None
    times: Any = None
    rates: Any = None
    accels: Any = None
    gamma: Any = None

    kind: ClassVar[str] = "station"

    def __post_init__(self) -> None:
        for name in ("fractions", "times", "rates", "accels", "gamma"):
            setattr(self, name, np.asarray(getattr(self, name), dtype=float))

    # (derived from the stored fields on use: a shifted or remapped copy stays exact)
    @property
    def knots_u(self) -> np.ndarray:
        """Stations, shape (m+1,)."""
        k = self.u_start + (self.u_end - self.u_start) * self.fractions
        k[0], k[-1] = self.u_start, self.u_end
        return k

    @property
    def knots_s(self) -> np.ndarray:
        """u-dot at the stations [1/s], shape (m+1,)."""
        return (self.u_end - self.u_start) * self.rates

    @property
    def knots_w(self) -> np.ndarray:
        """u-ddot at the stations [1/s^2], shape (m+1,)."""
        return (self.u_end - self.u_start) * self.accels

    @property
    def constants(self) -> dict[str, Any]:
        return {"intervals": int(self.gamma.size)}

    def interval_state(self, i: Any, tau: Any):
        """(u, s, w, z) of interval(s) ``i`` at local time(s) ``tau`` from its station
        (no clipping: the closed form itself, e.g. at tau = its duration)."""
        i = np.asarray(i)
        c = self.u_end - self.u_start
        y, sd, w, z = _linear_state(c * self.rates[i], c * self.accels[i], self.gamma[i], tau)
        return self.knots_u[i] + y, sd, w, z

    def _state(self, tau: np.ndarray):
        m = self.gamma.size
        i = np.clip(np.searchsorted(self.times, tau, side="right") - 1, 0, m - 1)
        ku = self.knots_u
        u, sd, w, z = self.interval_state(i, tau - self.times[i])
        return np.clip(u, ku[i], ku[i + 1]), sd, w, z

    def _time(self, u: np.ndarray) -> np.ndarray:
        m = self.gamma.size
        u = np.atleast_1d(u)
        ku, c = self.knots_u, self.u_end - self.u_start
        i = np.clip(np.searchsorted(ku, u, side="right") - 1, 0, m - 1)
        hi = self.times[i + 1] - self.times[i]
        width = ku[i + 1] - ku[i]
        target = np.clip(u - ku[i], 0.0, width)
        tau = _solve_tau(c * self.rates[i], c * self.accels[i], self.gamma[i], target,
                         np.zeros(u.shape), hi, target / width * hi)
        return self.times[i] + tau

    def to_dict(self) -> dict[str, Any]:
        d = super().to_dict()
        d.update({name: getattr(self, name).tolist()
                  for name in ("fractions", "times", "rates", "accels", "gamma")})
        return d


def _quintic(m: Any, R: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """c3, c4, c5 of P(p) = c3 p^3 + c4 p^4 + c5 p^5 with P(1) = 1, P'(1) = m, P''(1) = R."""
    m, R = np.asarray(m, dtype=float), np.asarray(R, dtype=float)
    c5 = 0.5 * R - 3.0 * m + 6.0
    c4 = 7.0 * m - R - 15.0
    return 1.0 - c4 - c5, c4, c5


def _quintic_monotone(c3, c4, c5) -> np.ndarray:
    """P' = p^2 (3 c3 + 4 c4 p + 5 c5 p^2) > 0 on (0, 1]: the quadratic positive on [0, 1]."""
    q0, q1 = 3 * c3, 3 * c3 + 4 * c4 + 5 * c5
    ok = (q0 > 0) & (q1 > 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        pv = -4 * c4 / (10 * c5)
        qv = 3 * c3 + 4 * c4 * pv + 5 * c5 * pv * pv
    inside = (c5 > 0) & (pv > 0) & (pv < 1)
    return ok & ~(inside & (qv <= 0))


@register_segment_type
@dataclass(eq=False, repr=False)
class RestArc(Segment):
    """An end interval from rest (``into_rest`` False) or into rest (True).

    From rest, u = u_start + du P(tau / T); into rest, u = u_end - du P(1 - tau / T),
    with du = u_end - u_start, T the duration and P(p) = c3 p^3 + c4 p^4 + c5 p^5
    (P(0) = P'(0) = P''(0) = 0, P(1) = 1, P' > 0 on (0, 1]).
    """

    c3: float = 0.0
    c4: float = 0.0
    c5: float = 0.0
    into_rest: bool = False

    kind: ClassVar[str] = "rest"

    @property
    def constants(self) -> dict[str, Any]:
        return {"c3": self.c3, "c4": self.c4, "c5": self.c5, "into_rest": self.into_rest}

    def _P(self, p, order: int):
        c3, c4, c5 = self.c3, self.c4, self.c5
        if order == 0:
            return p**3 * (c3 + p * (c4 + p * c5))
        if order == 1:
            return p**2 * (3 * c3 + p * (4 * c4 + p * 5 * c5))
        if order == 2:
            return p * (6 * c3 + p * (12 * c4 + p * 20 * c5))
        return 6 * c3 + p * (24 * c4 + p * 60 * c5)

    def _state(self, tau: np.ndarray):
        T, du = self.duration, self.u_end - self.u_start
        if self.into_rest:
            q = 1.0 - tau / T
            u = self.u_end - du * self._P(q, 0)
            sg = -1.0
        else:
            q = tau / T
            u = self.u_start + du * self._P(q, 0)
            sg = 1.0
        return (np.clip(u, self.u_start, self.u_end), du * self._P(q, 1) / T,
                sg * du * self._P(q, 2) / T**2, du * self._P(q, 3) / T**3)

    def _time(self, u: np.ndarray) -> np.ndarray:
        du = self.u_end - self.u_start
        frac = (self.u_end - u) / du if self.into_rest else (u - self.u_start) / du
        frac = np.atleast_1d(np.clip(frac, 0.0, 1.0))
        p = solve_monotone(lambda x: self._P(x, 0), lambda x: self._P(x, 1), frac,
                           np.zeros(frac.shape), np.ones(frac.shape))
        return self.duration * (1.0 - p if self.into_rest else p)

    def to_dict(self) -> dict[str, Any]:
        d = super().to_dict()
        d.update(c3=self.c3, c4=self.c4, c5=self.c5, into_rest=self.into_rest)
        return d


# ---------------------------------------------------------------------- batch forms
# (the classes' forms for a plan's batched evaluation, see feedplan._batched.forms)
@register_batch_form(RestArc)
class RestForm(BatchForm):
    """:class:`RestArc`: the quintic from or into rest."""

    def __init__(self, segments: list[Segment]) -> None:
        super().__init__(segments)
        self.u_start, self.u_end = stacked(segments, "u_start"), stacked(segments, "u_end")
        self.into = stacked(segments, "into_rest", bool)
        self.coef = SimpleNamespace(**{c: stacked(segments, c) for c in ("c3", "c4", "c5")})
        # duration, span and the powers of the duration as the arc's own Python floats
        self.T = np.array([s.duration for s in segments])
        self.du = np.array([s.u_end - s.u_start for s in segments])
        self.T2 = np.array([s.duration**2 for s in segments])
        self.T3 = np.array([s.duration**3 for s in segments])

    def state(self, rows: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, ...]:
        T, du, into = self.T[rows], self.du[rows], self.into[rows]
        u0, u1 = self.u_start[rows], self.u_end[rows]
        coef = SimpleNamespace(**{k: v[rows] for k, v in vars(self.coef).items()})
        q = np.where(into, 1.0 - tau / T, tau / T)

        def P(order: int) -> np.ndarray:
            return RestArc._P(coef, q, order)  # type: ignore[arg-type]

        P0 = P(0)
        u = np.where(into, u1 - du * P0, u0 + du * P0)
        sg = np.where(into, -1.0, 1.0)
        return (np.clip(u, u0, u1), du * P(1) / T, sg * du * P(2) / self.T2[rows],
                du * P(3) / self.T3[rows])


@register_batch_form(StationArc)
class StationForm(BatchForm):
    """:class:`StationArc`: its intervals' linear-ODE forms.

    The rows' station tables are concatenated; a sample's interval is found by one
    search over keys (row, local time), as complex numbers (numpy orders them by real,
    then imaginary part), which is each row's own ``searchsorted`` of its times."""

    def __init__(self, segments: list[Segment]) -> None:
        super().__init__(segments)
        segs: list[StationArc] = segments  # type: ignore[assignment]
        sizes = np.array([s.gamma.size for s in segs], dtype=np.intp)
        self.m = sizes
        self.first = np.r_[0, np.cumsum(sizes + 1)[:-1]]  # row's first station
        self.first_interval = np.r_[0, np.cumsum(sizes)[:-1]]
        self.times = np.concatenate([s.times for s in segs])
        self.keys = np.repeat(np.arange(len(segs), dtype=float), sizes + 1) + 1j * self.times
        self.knots_u = np.concatenate([s.knots_u for s in segs])
        self.rates = np.concatenate([s.rates for s in segs])
        self.accels = np.concatenate([s.accels for s in segs])
        self.gamma = np.concatenate([s.gamma for s in segs])
        self.c = np.array([s.u_end - s.u_start for s in segs])

    def state(self, rows: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, ...]:
        first = self.first[rows]
        found = np.searchsorted(self.keys, rows + 1j * tau, side="right") - first
        i = np.clip(found - 1, 0, self.m[rows] - 1)
        st, gi = first + i, self.first_interval[rows] + i
        c = self.c[rows]
        y, sd, w, z = _linear_state(c * self.rates[st], c * self.accels[st], self.gamma[gi],
                                    tau - self.times[st])
        u = self.knots_u[st] + y
        return np.clip(u, self.knots_u[st], self.knots_u[st + 1]), sd, w, z


# --------------------------------------------------------------------- station data
@dataclass(frozen=True)
class StationData:
    """Validated station data of one span.

    Attributes
    ----------
    u : ndarray, shape (n+1,)
        Stations, increasing, n >= 2.
    a : ndarray, shape (n+1,) [1/s^2]
        u-dot^2 at the stations: 0 at both ends, > 0 inside.
    b : ndarray, shape (n+1,) [1/s^2]
        u-ddot at the stations: 0 at both ends.
    """

    u: np.ndarray
    a: np.ndarray
    b: np.ndarray

    @classmethod
    def from_profile(cls, profile: Any) -> StationData:
        """From a StationProfile (``u``, ``sd2``, ``sdd``); checks shapes, rest, a > 0
        inside, and the rows a_{i+1} - a_i = (b_i + b_{i+1}) du_i to round-off."""
        u = np.asarray(profile.u, dtype=float)
        a = np.asarray(profile.sd2, dtype=float).copy()
        b = np.asarray(profile.sdd, dtype=float).copy()
        if u.ndim != 1 or u.size < 3 or a.shape != u.shape or b.shape != u.shape:
            raise InvalidInputError(f"station profile: u, sd2, sdd must be 1-D of one length "
                                    f">= 3; got shapes {u.shape}, {a.shape}, {b.shape}")
        if not (np.all(np.isfinite(u)) and np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
            raise InvalidInputError("station profile: u, sd2 and sdd must be finite")
        du = np.diff(u)
        if np.any(du <= 0):
            i = int(np.argmin(du))
            raise InvalidInputError(f"station profile: stations must increase; u[{i + 1}] = "
                                    f"{u[i + 1]!r} <= u[{i}] = {u[i]!r}")
        scale = float(np.max(np.abs(a))) + 1e-300
        if abs(a[0]) > 1e-9 * scale or abs(a[-1]) > 1e-9 * scale:
            raise InvalidInputError(f"station profile: sd2 must be 0 at both ends; got "
                                    f"{a[0]!r} and {a[-1]!r}")
        a[0] = a[-1] = 0.0
        b[0] = b[-1] = 0.0  # (the end intervals do not use them: the quintic from rest)
        if np.any(a[1:-1] <= 0):
            i = 1 + int(np.argmin(a[1:-1]))
            raise InfeasibleError(f"station profile: u-dot^2 = {a[i]!r} <= 0 at the interior "
                                  f"station u = {u[i]:.9g} (a stall)", step="time law",
                                  u=float(u[i]))
        rows = np.diff(a)[1:-1] - (b[1:-2] + b[2:-1]) * du[1:-1]
        bad = np.abs(rows) > 1e-7 * (scale + np.abs(b[1:-1]).max() * du.max())
        if bad.any():
            i = 1 + int(np.argmax(bad))
            raise InvalidInputError(
                f"station profile: the row a[{i + 1}] - a[{i}] = (b[{i}] + b[{i + 1}]) du "
                f"breaks by {rows[i - 1]:.3g} at u = {u[i]:.9g} (b must be linear in u)")
        return cls(u, a, b)

    @cached_property
    def intervals(self):
        """:func:`_all_intervals` of these data (computed once)."""
        return _all_intervals(self)

    def scaled(self, lam: float) -> StationData:
        """The same u law slower in time by ``lam``: a / lam^2, b / lam^2."""
        return StationData(self.u, self.a / lam**2, self.b / lam**2)


@dataclass(frozen=True)
class End:
    """How an end interval is laid: the quintic covers the first (or last) ``k``
    intervals of the stations, with duration T = m du / s at its far station."""

    k: int
    m: float


def _all_intervals(data: StationData):
    """Per interval i = 1 .. n-2 (those off the rest ends): (u0, du, s0, b0, gamma, T)."""
    u, a, b = data.u, data.a, data.b
    du = np.diff(u)[1:-1]
    a0, a1 = a[1:-2], a[2:-1]
    b0, b1 = b[1:-2], b[2:-1]
    gamma = (b1 - b0) / du
    # a on the interval, q(y) = a0 + 2 b0 y + gamma y^2: its extremes bracket the time
    with np.errstate(divide="ignore", invalid="ignore"):
        yv = np.where(gamma != 0, -b0 / gamma, -1.0)
    inside = (yv > 0) & (yv < du)
    qv = np.where(inside, a0 + 2 * b0 * yv + gamma * yv * yv, np.minimum(a0, a1))
    qmin = np.minimum(np.minimum(a0, a1), qv)
    qmax = np.maximum(np.maximum(a0, a1), qv)
    if np.any(qmin <= 0):
        i = int(np.argmin(qmin))
        raise InfeasibleError(
            f"station profile: u-dot^2 reaches {qmin[i]:.3g} <= 0 between the stations "
            f"u = {u[i + 1]:.9g} and {u[i + 2]:.9g} (a stall)", step="time law",
            u=float(u[i + 1]))
    s0, s1 = np.sqrt(a0), np.sqrt(a1)
    lo, hi = du / np.sqrt(qmax), du / np.sqrt(qmin)
    # where gamma < 0 the motion is circular: u turns back after its first turning
    # point (u-dot = 0 at omega tau = atan2(s0 omega, -b0)), and u - u_i = du a second
    # time on the way back, inside [lo, hi] where the turn lies just past the interval
    # (a1 small, b1 < 0): the bracket ends at the turn, so that the root is the first
    turn = gamma < 0
    if turn.any():
        om = np.sqrt(-gamma[turn])
        hi[turn] = np.maximum(lo[turn], np.minimum(hi[turn],
                                                   np.arctan2(s0[turn] * om, -b0[turn]) / om))
    T = _solve_tau(s0, b0, gamma, du, lo, hi, 2 * du / (s0 + s1))
    return u[1:-2], du, s0, b0, gamma, T


def _interior(data: StationData, ends: tuple[End, End]):
    """:func:`_all_intervals` restricted to those between the two end quintics."""
    n = data.u.size - 1
    full = data.intervals
    sel = slice(ends[0].k - 1, n - 1 - ends[1].k)
    return tuple(q[sel] for q in full)


def _end_state(data: StationData, into_rest: bool, k: int) -> tuple[float, float, float]:
    """(du, s, w) of an end quintic over ``k`` intervals at its far station, in the
    from-rest orientation (into rest: time reversed, w negated)."""
    if into_rest:
        return (float(data.u[-1] - data.u[-1 - k]), float(np.sqrt(data.a[-1 - k])),
                -float(data.b[-1 - k]))
    return float(data.u[k] - data.u[0]), float(np.sqrt(data.a[k])), float(data.b[k])


def _end_motion(du: float, s1: float, w1: float, m: np.ndarray, p: np.ndarray):
    """u - u_rest (from rest, p = tau / T), u-dot, u-ddot, u-dddot of the quintic for
    each m (rows) at fractions p (columns), and its coefficients and duration."""
    T = m * du / s1
    c3, c4, c5 = _quintic(m, w1 * T * T / du)
    c3c, c4c, c5c, Tc = c3[:, None], c4[:, None], c5[:, None], T[:, None]
    P0 = p**3 * (c3c + p * (c4c + p * c5c))
    P1 = p**2 * (3 * c3c + p * (4 * c4c + p * 5 * c5c))
    P2 = p * (6 * c3c + p * (12 * c4c + p * 20 * c5c))
    P3 = 6 * c3c + p * (24 * c4c + p * 60 * c5c)
    return du * P0, du * P1 / Tc, du * P2 / Tc**2, du * P3 / Tc**3, (c3, c4, c5, T)


def _end_points(data: StationData, into_rest: bool, end: End, p: np.ndarray):
    """(u, s, w, z) of an end quintic at fractions p of its time from rest."""
    du, s1, w1 = _end_state(data, into_rest, end.k)
    y, sd, w, z, _ = _end_motion(du, s1, w1, np.array([end.m]), p)
    if into_rest:
        return data.u[-1] - y[0], sd[0], -w[0], z[0]
    return data.u[0] + y[0], sd[0], w[0], z[0]


def _ratios(path: Path, limits: Limits, u, s, w, z, left: np.ndarray | None = None
            ) -> np.ndarray:
    """Per sample, the scaling lam each limit asks for: (r_v, sqrt(r_a), cbrt(r_j)) max.
    Samples flagged ``left`` take the path's derivatives from the left of a breakpoint
    (the right end of a piece: at a knot, the piece's own side)."""
    dim = path.dim
    u = np.atleast_1d(np.asarray(u, dtype=float))
    d = path.derivatives(u, "right")
    if left is not None and left.any():
        d = np.array(d)  # (a copy: a path may hand out its own table)
        d[:, left] = path.derivatives(u[left], "left")
    with np.errstate(invalid="ignore", over="ignore"):
        _, _, acc, jerk, feed = axis_kinematics(path, u, s, w, z, derivs=d)
    need = _speed_need(path, limits, u, s, feed, left, d)
    A = limits.acceleration(dim)
    if A is not None:
        need = np.maximum(need, np.sqrt(np.max(np.abs(acc) / A[None, :], axis=1)))
    J = limits.jerk(dim)
    if J is not None:
        need = np.maximum(need, np.cbrt(np.max(np.abs(jerk) / J[None, :], axis=1)))
    return need


def _speed_need(path: Path, limits: Limits, u, s, feed, left: np.ndarray | None = None,
                derivs: np.ndarray | None = None) -> np.ndarray:
    """Per sample, the scaling the speed caps ask for: feed / vmax, or with per-axis
    velocity, chord error or per-piece feed caps u-dot / sqrt(cap on u-dot^2)
    (:func:`~feedplan.speed_caps.path_sd2_cap`; the path's left derivatives where
    ``left``; ``derivs`` the path's derivatives at u, each sample from its side, when
    the caller has them). Each is a speed, so it scales as 1 / lam."""
    u = np.atleast_1d(np.asarray(u, dtype=float))
    if not caps_speed(path, limits):
        if limits.vmax is None:
            return np.zeros(u.shape)
        return np.asarray(feed, dtype=float) / limits.vmax
    if derivs is not None:  # (each sample's own side is in derivs: one call for all)
        cap = path_sd2_cap(path, limits, u, derivs)
    else:
        cap = np.empty(u.shape)
        flags = np.zeros(u.shape, dtype=bool) if left is None else np.asarray(left, bool)
        for side, m in (("right", ~flags), ("left", flags)):
            if m.any():
                cap[m] = path_sd2_cap(path, limits, u[m], side=side)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(np.isfinite(cap), np.abs(np.atleast_1d(s)) / np.sqrt(cap), 0.0)


def _end_candidates(n: int) -> np.ndarray:
    """How many intervals an end quintic may cover: 1, 2, 3, 4, 6, 8, ... up to END_K_MAX
    and a third of the intervals."""
    ks = np.unique(np.round(np.geomspace(1, END_K_MAX, 13)).astype(int))
    return ks[ks <= max(1, n // 3)]


def _end_needs(path: Path, limits: Limits, data: StationData, into_rest: bool, k: Any,
               m: Any, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(peak need, duration) of end quintics over k intervals with durations m (rows:
    k and m broadcast to one shape (R,)), sampled at fractions p (need inf where P' > 0
    fails)."""
    k, m = np.broadcast_arrays(np.atleast_1d(np.asarray(k, dtype=int)),
                               np.atleast_1d(np.asarray(m, dtype=float)))
    if into_rest:
        far = data.u.size - 1 - k
        du, s1, w1 = data.u[-1] - data.u[far], np.sqrt(data.a[far]), -data.b[far]
    else:
        du, s1, w1 = data.u[k] - data.u[0], np.sqrt(data.a[k]), data.b[k]
    T = m * du / s1
    c3, c4, c5 = _quintic(m, w1 * T * T / du)
    mono = _quintic_monotone(c3, c4, c5)
    c3c, c4c, c5c, Tc, duc = c3[:, None], c4[:, None], c5[:, None], T[:, None], du[:, None]
    y = duc * p**3 * (c3c + p * (c4c + p * c5c))
    sd = duc * p**2 * (3 * c3c + p * (4 * c4c + p * 5 * c5c)) / Tc
    w = duc * p * (6 * c3c + p * (12 * c4c + p * 20 * c5c)) / Tc**2
    z = duc * (6 * c3c + p * (24 * c4c + p * 60 * c5c)) / Tc**3
    uu = data.u[-1] - y if into_rest else data.u[0] + y
    # (from rest, p = 1 is the quintic's right end: its own side of a knot there)
    left = np.broadcast_to((p == 1.0) & (not into_rest), y.shape).ravel()
    need = _ratios(path, limits, np.clip(uu, data.u[0], data.u[-1]).ravel(), sd.ravel(),
                   (-w if into_rest else w).ravel(), z.ravel(), left).reshape(y.shape)
    return np.where(mono, np.nanmax(np.nan_to_num(need, nan=np.inf), axis=1), np.inf), T


class EndTable:
    """The end quintics of one side of a span, priced on demand: for every candidate k
    (:func:`_end_candidates`) and m on END_M_GRID, plus per k the m of least need
    (bracket refinement about the grid's best; the need is sharply V-shaped in m), the
    quintic's peak need on END_POINTS samples and its duration, each computed once for
    every choice of the ends (:func:`choose_ends`, its retries with fewer intervals).

    Attributes
    ----------
    ks : ndarray, shape (K,)
        The candidates.
    need, duration : ndarray, shape (K, M + 1) [-], [s]
        Column j < M: m = END_M_GRID[j]; column M: the refined m. need is inf where
        P' > 0 fails and where not computed yet (``gridded``, ``refined``); the
        durations are m du / s at the far station, known without the path (inf for a
        refined entry not computed yet).
    m : ndarray, shape (K, M + 1)
    gridded, refined : ndarray of bool, shape (K,)
        Which rows' grid and refined entries have been computed.
    """

    def __init__(self, path: Path, limits: Limits, data: StationData, into_rest: bool):
        self.path, self.limits, self.data, self.into_rest = path, limits, data, into_rest
        self.ks = _end_candidates(data.u.size - 1)
        K, M = self.ks.size, END_M_GRID.size
        far = data.u.size - 1 - self.ks if into_rest else self.ks
        du = data.u[-1] - data.u[far] if into_rest else data.u[self.ks] - data.u[0]
        #: duration per unit m [s]: T = m du / s_1
        self.per_m = du / np.sqrt(data.a[far])
        self.m = np.concatenate([np.broadcast_to(END_M_GRID, (K, M)), np.full((K, 1), np.nan)],
                                axis=1)
        self.need = np.full((K, M + 1), np.inf)
        self.duration = self.m * self.per_m[:, None]
        self.duration[:, M] = np.inf  # (until refined: an entry that is not there)
        self.gridded = np.zeros(K, dtype=bool)
        self.refined = np.zeros(K, dtype=bool)

    def _needs(self, rows: np.ndarray, ms: np.ndarray) -> np.ndarray:
        """The need of the quintics over ks[rows] with durations ms, shape (R, P)."""
        return _end_needs(self.path, self.limits, self.data, self.into_rest,
                          np.repeat(self.ks[rows], ms.shape[1]), ms.ravel(),
                          np.linspace(0.0, 1.0, END_POINTS))[0].reshape(ms.shape)

    def grid(self, rows: np.ndarray) -> None:
        """Compute the grid entries of ``rows`` (those not computed yet)."""
        rows = rows[~self.gridded[rows]]
        if rows.size:
            M = END_M_GRID.size
            self.need[rows, :M] = self._needs(rows, np.broadcast_to(END_M_GRID,
                                                                    (rows.size, M)))
            self.gridded[rows] = True

    def refine(self, rows: np.ndarray) -> None:
        """Compute the refined entries of ``rows`` (gridded ones not refined yet):
        END_REFINE_ROUNDS rounds of END_REFINE_POINTS values inside the bracket about
        the best so far, every row in one evaluation, the best's neighbours the next
        bracket."""
        rows = rows[self.gridded[rows] & ~self.refined[rows]]
        if not rows.size:
            return
        M, R = END_M_GRID.size, np.arange(rows.size)
        j = np.argmin(self.need[rows, :M], axis=1)
        best_m, best_n = END_M_GRID[j], self.need[rows, j]
        lo = END_M_GRID[np.maximum(j - 1, 0)]
        hi = END_M_GRID[np.minimum(j + 1, M - 1)]
        frac = np.linspace(0.0, 1.0, END_REFINE_POINTS + 2)[1:-1]
        for _ in range(END_REFINE_ROUNDS):
            ms = lo[:, None] + (hi - lo)[:, None] * frac[None, :]  # (rows, P)
            need = self._needs(rows, ms)
            # the new points, the best so far and the bracket's ends (never chosen), in
            # order of m: the best of them, and its neighbours as the next bracket
            xs = np.concatenate([lo[:, None], ms, best_m[:, None], hi[:, None]], axis=1)
            fs = np.concatenate([np.full((rows.size, 1), np.inf), need, best_n[:, None],
                                 np.full((rows.size, 1), np.inf)], axis=1)
            order = np.argsort(xs, axis=1, kind="stable")
            xs, fs = np.take_along_axis(xs, order, 1), np.take_along_axis(fs, order, 1)
            i = np.argmin(fs, axis=1)
            best_m, best_n = xs[R, i], fs[R, i]
            lo = xs[R, np.maximum(i - 1, 0)]
            hi = xs[R, np.minimum(i + 1, xs.shape[1] - 1)]
        self.m[rows, M] = best_m
        self.duration[rows, M] = best_m * self.per_m[rows]
        self.need[rows, M] = self._needs(rows, best_m[:, None])[:, 0]
        self.refined[rows] = True

    def hoped(self) -> tuple[np.ndarray, np.ndarray]:
        """Per row, the most its refined entry may be hoped to give before it is
        computed: need (1 - END_REFINE_SLACK) x the row's best on the grid, duration
        that of the grid value below the best (the bracket's end); computed entries as
        they are. Shapes (K,)."""
        M = END_M_GRID.size
        j = np.argmin(self.need[:, :M], axis=1)
        rows = np.arange(self.ks.size)
        need = np.where(self.refined, self.need[:, M],
                        (1.0 - END_REFINE_SLACK) * self.need[rows, j])
        dur = np.where(self.refined, self.duration[:, M],
                       self.duration[rows, np.maximum(j - 1, 0)])
        return need, dur


def _cost(e0: np.ndarray, d0: np.ndarray, e1: np.ndarray, d1: np.ndarray, Q: np.ndarray,
          S: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The scaled time of every combination of the ends' entries, and its need: the
    peak need max(e0, e1, Q) times the time d0 + d1 + S; e0, d0 shape (K0, M0), e1, d1
    (K1, M1), Q and S (K0, K1) (the intervals left between); both (K0, M0, K1, M1)."""
    need = np.maximum(np.maximum(e0[:, :, None, None], e1[None, None, :, :]),
                      Q[:, None, :, None])
    return need * (d0[:, :, None, None] + d1[None, None, :, :] + S[:, None, :, None]), need


def choose_ends(path: Path, limits: Limits, data: StationData,
                per_interval: np.ndarray | None = None,
                k_max: tuple[int | None, int | None] = (None, None),
                tables: tuple[EndTable, EndTable] | None = None) -> tuple[End, End]:
    """Both end quintics: how many intervals each covers (k) and its duration (m), for
    the least time of the whole chain once scaled to its limits.

    A uniform scaling multiplies the chain's time by its peak need, so a choice costs
    max(need of the start quintic, of the end quintic, of the intervals left between
    them) x (their times summed). The intervals' needs (``per_interval``, shape (n,),
    entries 1 .. n-2 used; measured here when not given) and durations do not depend on
    the choice; every combination of the candidates (:class:`EndTable`, ``tables`` of
    the start and the end when the caller keeps them) is priced and the cheapest taken,
    its m then refined (:func:`_refine_m`). This is the local repair of the ends: the
    model's first and last intervals, from and into rest, are its weakest place, and the
    quintic may take over as many intervals near rest as pays (at most ``k_max`` of each
    side, None: no limit besides the candidates').

    Entries that cannot win are not computed: the grid of a k whose every combination
    costs more than the cheapest priced so far, even at the least need (that of the
    intervals left) and the least duration of both quintics (m = END_M_GRID[0]), after
    the smaller half of the candidates is priced; the refined entry of a k whose hoped
    one (:meth:`EndTable.hoped`) cannot win either.
    """
    n = data.u.size - 1
    if per_interval is None:
        _, per_interval = peak_need(path, limits, data, (End(1, 3.0), End(1, 3.0)))
    if tables is None:
        tables = (EndTable(path, limits, data, False), EndTable(path, limits, data, True))
    start, end = tables
    rows = [np.flatnonzero(tb.ks <= max(1, km)) if km is not None else np.arange(tb.ks.size)
            for tb, km in zip(tables, k_max, strict=True)]
    k0s, k1s = start.ks[rows[0]], end.ks[rows[1]]
    Q, S = _between(np.asarray(per_interval, dtype=float)[1:-1], data.intervals[5], n,
                    k0s, k1s)

    def priced(need0, dur0, need1, dur1) -> tuple[np.ndarray, list[np.ndarray]]:
        """The cost of every combination of the gridded rows' entries (columns as
        given), and those rows."""
        on = [r[tb.gridded[r]] for tb, r in zip(tables, rows, strict=True)]
        at = np.ix_(*(np.searchsorted(r, o) for r, o in zip(rows, on, strict=True)))
        return _cost(need0[on[0]], dur0[on[0]], need1[on[1]], dur1[on[1]], Q[at],
                     S[at])[0], on

    for tb, r in zip(tables, rows, strict=True):
        tb.grid(r[:(r.size + 1) // 2])
    best = float(priced(start.need, start.duration, end.need, end.duration)[0].min())
    lb = Q * (END_M_GRID[0] * (start.per_m[rows[0]][:, None] + end.per_m[rows[1]][None, :])
              + S)
    start.grid(rows[0][lb.min(axis=1) <= best])
    end.grid(rows[1][lb.min(axis=0) <= best])
    if not (np.isfinite(start.need[rows[0]]).any() and np.isfinite(end.need[rows[1]]).any()):
        side = "start" if not np.isfinite(start.need[rows[0]]).any() else "end"
        raise InfeasibleError(f"no monotone quintic from rest to the station states at the "
                              f"span's {side}", step="time law",
                              u=float(data.u[0] if side == "start" else data.u[-1]))
    best = float(priced(start.need, start.duration, end.need, end.duration)[0].min())
    M = END_M_GRID.size
    (h0, g0), (h1, g1) = start.hoped(), end.hoped()
    hope, on = priced(np.concatenate([start.need[:, :M], h0[:, None]], axis=1),
                      np.concatenate([start.duration[:, :M], g0[:, None]], axis=1),
                      np.concatenate([end.need[:, :M], h1[:, None]], axis=1),
                      np.concatenate([end.duration[:, :M], g1[:, None]], axis=1))
    start.refine(on[0][hope[:, M].min(axis=(1, 2)) <= best])
    end.refine(on[1][hope[:, :, :, M].min(axis=(0, 1)) <= best])
    cost, need = _cost(start.need[rows[0]], start.duration[rows[0]], end.need[rows[1]],
                       end.duration[rows[1]], Q, S)
    a, i, b, j = (int(x) for x in np.unravel_index(int(np.argmin(cost)), cost.shape))
    lam = float(need[a, i, b, j])
    m0, m1 = start.m[rows[0]], end.m[rows[1]]
    return (_refine_m(path, limits, data, False, int(k0s[a]), float(m0[a, i]), lam),
            _refine_m(path, limits, data, True, int(k1s[b]), float(m1[b, j]), lam))


def _between(q: np.ndarray, t: np.ndarray, n: int, k0s: np.ndarray, k1s: np.ndarray
             ) -> tuple[np.ndarray, np.ndarray]:
    """The peak need Q and the time S of the intervals left between end quintics over
    k0 and k1 intervals (k0 .. n-1-k1, that is entries k0-1 .. n-2-k1 of the needs q
    and durations t of the intervals 1 .. n-2), each shape (K0, K1); Q = inf where the
    quintics overlap, 0 where no interval is left."""
    csum = np.concatenate([[0.0], np.cumsum(t)])
    Q = np.zeros((k0s.size, k1s.size))
    S = np.zeros((k0s.size, k1s.size))
    last = n - 2 - k1s  # the last entry left, per k1
    for a, k0 in enumerate(k0s.tolist()):
        left = last >= k0 - 1  # (else no interval is left between the quintics)
        if left.any():
            run = np.maximum.accumulate(q[k0 - 1:])
            Q[a, left] = run[last[left] - (k0 - 1)]
            S[a, left] = csum[last[left] + 1] - csum[k0 - 1]
        Q[a, k0 + k1s > n] = np.inf
    return Q, S


def _refine_m(path: Path, limits: Limits, data: StationData, into_rest: bool, k: int,
              m: float, lam: float) -> End:
    """The smallest m in [m / r, m] (r the grid's ratio) whose quintic needs no more
    than ``lam`` (the chain's scaling: a faster end is free up to it), else m."""
    r = END_M_GRID[1] / END_M_GRID[0]
    fine = np.geomspace(m / r, m, END_M_FINE + 1)
    need, _ = _end_needs(path, limits, data, into_rest, k, fine,
                         np.linspace(0.0, 1.0, END_POINTS))
    ok = need <= lam
    return End(k, float(fine[int(np.argmax(ok))] if ok.any() else m))


def _rest_arc(path: Path, data: StationData, into_rest: bool, end: End, t0: float,
              control: str) -> RestArc:
    du, s1, w1 = _end_state(data, into_rest, end.k)
    _, _, _, _, (c3, c4, c5, T) = _end_motion(du, s1, w1, np.array([end.m]), np.zeros(1))
    T = float(T[0])
    if into_rest:
        ua, ub = float(data.u[-1 - end.k]), float(data.u[-1])
        st0, st1 = State(ua, s1, -w1), State(ub, 0.0, 0.0)
    else:
        ua, ub = float(data.u[0]), float(data.u[end.k])
        st0, st1 = State(ua, 0.0, 0.0), State(ub, s1, w1)
    return RestArc(path, f"{control}{int(into_rest)}", t0, t0 + T, ua, ub, st0, st1,
                   c3=float(c3[0]), c4=float(c4[0]), c5=float(c5[0]), into_rest=into_rest)


def build_segments(path: Path, data: StationData, ends: tuple[End, End],
                   control: str = "LP") -> list[Segment]:
    """The chain of segments (times from 0) of the station data: a RestArc over the
    first ends[0].k intervals, StationArc segments of up to BLOCK intervals each, a
    RestArc over the last ends[1].k intervals."""
    u, a, b = data.u, data.a, data.b
    segs: list[Segment] = [_rest_arc(path, data, False, ends[0], 0.0, control)]
    t = segs[0].t_end
    _, _, _, _, gamma, Ts = _interior(data, ends)
    sq = np.sqrt(a)
    first = ends[0].k  # the station where the interior starts
    for lo in range(0, Ts.size, BLOCK):
        hi = min(lo + BLOCK, Ts.size)  # interior intervals lo .. hi-1
        kt = np.concatenate([[0.0], np.cumsum(Ts[lo:hi])])
        st = slice(first + lo, first + hi + 1)
        ua, ub = float(u[first + lo]), float(u[first + hi])
        frac = (u[st] - ua) / (ub - ua)
        frac[0], frac[-1] = 0.0, 1.0
        segs.append(StationArc(path, control, t, t + float(kt[-1]), ua, ub,
                               State(ua, float(sq[first + lo]), float(b[first + lo])),
                               State(ub, float(sq[first + hi]), float(b[first + hi])),
                               fractions=frac, times=kt, rates=sq[st] / (ub - ua),
                               accels=b[st] / (ub - ua), gamma=gamma[lo:hi].copy()))
        t = segs[-1].t_end
    segs.append(_rest_arc(path, data, True, ends[1], t, control))
    return segs


def _end_samples(end: End) -> int:
    """Samples of an end quintic in the certificate: REFINE_POINTS per interval it
    covers (its peak must be found as closely as an interval's), at most 8193."""
    return int(min(8193, (REFINE_POINTS - 1) * end.k + 1))


def _interval_points(data: StationData, i: Any, tau: Any):
    """(u, s, w, z) of the interior interval(s) ``i`` (stations i, i + 1; 1 .. n-2) at
    local times ``tau`` (broadcast against ``i``), u held inside the interval."""
    _, du, s0, b0, gamma, _ = data.intervals  # (row i - 1: interval i)
    r = np.asarray(i) - 1
    y, sd, w, z = _linear_state(s0[r], b0[r], gamma[r], tau)
    return np.minimum(data.u[i] + y, data.u[i] + du[r]), sd, w, z


def _sample(path: Path, data: StationData, ends: tuple[End, End], points: int,
            only: np.ndarray | None = None, fine_ends: bool = False):
    """(u, s, w, z, piece, left) on every piece's own time grid of ``points`` samples
    (ends included: both sides of every joint), closed forms vectorized; ``left`` flags
    the samples at a piece's right end (the path's derivatives are taken from the left
    there). Pieces: 0 the start quintic, 1 .. q the interior intervals, q + 1 the end
    quintic; ``only`` restricts to those pieces; ``fine_ends`` samples the end quintics
    on :func:`_end_samples` points instead."""
    _, _, s0, b0, gamma, T = _interior(data, ends)
    q = T.size
    want = np.ones(q + 2, dtype=bool) if only is None else np.isin(np.arange(q + 2), only)
    p = np.linspace(0.0, 1.0, points)
    parts = []
    for into_rest, idx in ((False, 0), (True, q + 1)):
        if want[idx]:
            end = ends[int(into_rest)]
            pe = np.linspace(0.0, 1.0, _end_samples(end)) if fine_ends else p
            parts.append((*_end_points(data, into_rest, end, pe),
                          np.full(pe.size, idx), (pe == 1.0) & (not into_rest)))
    sel = np.flatnonzero(want[1:-1])
    if sel.size:
        at = ends[0].k + sel  # (the intervals themselves)
        uu, sd, w, z = _interval_points(data, at[:, None], T[sel, None] * p[None, :])
        parts.append((uu.ravel(), sd.ravel(), w.ravel(), z.ravel(),
                      np.repeat(sel + 1, p.size), np.tile(p == 1.0, sel.size)))
        # u-dot's peak inside an interval, where u-ddot falls through 0 (gamma < 0:
        # s = s0 cos k tau + b0 sin k tau / k, largest at tan k tau = b0 / (k s0)): a
        # feed plateau under a speed cap bulges there, between the samples (a Cereal
        # chain: 4.5e-6 over its F cap at 0.78 of an interval whose stations were at
        # 0.72 and 0.98 of it, and no sample within REFINE_BAND of the peak)
        top = sel[(gamma[sel] < 0) & (b0[sel] > 0)]
        if top.size:
            k = np.sqrt(-gamma[top])
            t_top = np.arctan2(b0[top], k * s0[top]) / k
            inside = t_top < T[top]
            top, t_top = top[inside], t_top[inside]
        if top.size:
            parts.append((*_interval_points(data, ends[0].k + top, t_top), top + 1,
                          np.zeros(top.size, dtype=bool)))
    return tuple(np.concatenate([pt[k] for pt in parts]) for k in range(6))


def _one_sided_state(seg: Segment, u: np.ndarray, side: str):
    """(u, s, w, z) of ``seg`` at parameter values u from ``side``: inside a StationArc,
    at a station, the interval that ends there (left) or starts there (right)."""
    tau = seg.time_at(u) - seg.t_start
    if not isinstance(seg, StationArc):
        return seg._state(tau)
    m = seg.gamma.size
    ku = seg.knots_u
    # the stations are rebuilt from fractions of the segment's u range (knots_u): a
    # station of the profile (every path breakpoint is one) may lie an ulp or two off
    # its own u, on either side. Taken as inside the interval beyond, a breakpoint's
    # left state was the next interval's: the u-dddot of the other side, which a jerk
    # that jumps at the joint turned into a false need (a Cereal chain: 1.137 at a
    # Bezier-to-line joint, the whole span slowed 13.7 %)
    j = np.clip(np.searchsorted(ku, u), 1, m)  # ku[j - 1] < u <= ku[j], about
    at = np.where(np.abs(ku[j] - u) <= np.abs(u - ku[j - 1]), j, j - 1)  # nearest station
    on = np.abs(ku[at] - u) <= STATION_ULPS * np.spacing(np.maximum(np.abs(u), np.abs(ku[at])))
    i = np.where(on, at - 1 if side == "left" else at, j - 1)
    i = np.clip(i, 0, m - 1)
    return seg.interval_state(i, tau - seg.times[i])


def _breakpoint_needs(path: Path, limits: Limits, segs: list[Segment]) -> float:
    """The scaling asked for at the path's breakpoints inside the span, from both sides:
    the motion arriving (its own closed form, the path's left derivatives) and leaving
    (the right ones); the axis jerk and acceleration may jump there, between samples."""
    bp = np.asarray(path.breakpoints, dtype=float)
    bp = bp[(bp > segs[0].u_start) & (bp < segs[-1].u_end)]
    if not bp.size:
        return 0.0
    lo = np.array([g.u_start for g in segs])
    hi = np.array([g.u_end for g in segs])
    worst = 0.0
    for side in ("left", "right"):
        # the segment holding each breakpoint on that side
        idx = (np.searchsorted(hi, bp, side="left") if side == "left"
               else np.searchsorted(lo, bp, side="right") - 1)
        idx = np.clip(idx, 0, len(segs) - 1)
        for i in np.unique(idx).tolist():
            m = idx == i
            _, s, w, z = _one_sided_state(segs[i], bp[m], side)
            need = _ratios(path, limits, bp[m], s, w, z, np.full(bp[m].shape, side == "left"))
            worst = max(worst, float(np.nanmax(need)))
    return worst


def peak_need(path: Path, limits: Limits, data: StationData, ends: tuple[End, End],
              segs: list[Segment] | None = None) -> tuple[float, np.ndarray]:
    """The uniform time scaling the chain needs, max(r_v, sqrt(r_a), cbrt(r_j)), from a
    dense sample (CHECK_POINTS per piece; REFINE_POINTS per interval on the end
    quintics, and on the intervals within REFINE_BAND of the peak; both sides of joints,
    and of the path's breakpoints when ``segs`` is given); and that need per piece (see
    :func:`_sample`)."""
    per, _ = _piece_needs(path, limits, data, ends)
    peak = float(per.max())
    if segs is not None:
        peak = max(peak, _breakpoint_needs(path, limits, segs))
    return peak, per


def _piece_needs(path: Path, limits: Limits, data: StationData, ends: tuple[End, End]
                 ) -> tuple[np.ndarray, np.ndarray]:
    """The need of each piece of the chain (see :func:`_sample`) on CHECK_POINTS
    samples, and on REFINE_POINTS where that is within REFINE_BAND of the peak and on
    both end quintics; and which pieces were sampled finely."""
    u, s, w, z, idx, left = _sample(path, data, ends, CHECK_POINTS)
    per = np.zeros(int(idx.max()) + 1)
    need = _ratios(path, limits, u, s, w, z, left)
    np.maximum.at(per, idx, np.nan_to_num(need, nan=np.inf))
    near = np.flatnonzero(per >= float(per.max()) * (1 - REFINE_BAND))
    near = np.union1d(near, [0, per.size - 1])
    _refine(path, limits, data, ends, per, near)
    fine = np.zeros(per.size, dtype=bool)
    fine[near] = True
    return per, fine


def _refine(path: Path, limits: Limits, data: StationData, ends: tuple[End, End],
            per: np.ndarray, pieces: np.ndarray) -> None:
    """Raise ``per`` (in place) to the need of ``pieces`` on REFINE_POINTS samples (the
    end quintics on :func:`_end_samples`)."""
    if pieces.size:
        u, s, w, z, idx, left = _sample(path, data, ends, REFINE_POINTS, only=pieces,
                                        fine_ends=True)
        need = _ratios(path, limits, u, s, w, z, left)
        np.maximum.at(per, idx, np.nan_to_num(need, nan=np.inf))


def _inner_need(path: Path, limits: Limits, data: StationData, ends: tuple[End, End],
                per: np.ndarray, fine: np.ndarray) -> float:
    """The peak need of the station intervals between the chosen end quintics, each
    interval within REFINE_BAND of it sampled finely (``per`` and ``fine``, from
    :func:`_piece_needs` with other ends, are raised in place: an interval's need does
    not depend on the ends, its index does not either, since pieces 1 .. n-2 of
    :func:`_sample` under ends over one interval each are the intervals 1 .. n-2)."""
    n = data.u.size - 1
    lo, hi = ends[0].k, n - ends[1].k  # the intervals left: lo .. hi-1
    unit = (End(1, 3.0), End(1, 3.0))
    while hi > lo:
        inner = float(per[lo:hi].max())
        band = lo + np.flatnonzero(per[lo:hi] >= inner * (1 - REFINE_BAND))
        todo = band[~fine[band]]
        if not todo.size:
            return inner
        _refine(path, limits, data, unit, per, todo)
        fine[todo] = True
    return 0.0


def _brackets(p: np.ndarray, need: np.ndarray, peak: float
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rows of ``need`` (samples at fractions ``p``, one row per interval or quintic)
    whose largest sample may hide a need of ``peak`` or more between its neighbours: the
    parabola through the three samples rises above the sample by at least half of what
    ``peak`` asks (a sample at either end of a row is exact: not bracketed). Returns the
    rows and their brackets (the neighbours' fractions)."""
    j = np.argmax(need, axis=1)
    inner = (j > 0) & (j < p.size - 1)
    rows = np.flatnonzero(inner)
    j = j[rows]
    f0, f1, f2 = (need[rows, j + d] for d in (-1, 0, 1))
    curv = 2 * f1 - f0 - f2
    with np.errstate(divide="ignore", invalid="ignore"):
        rise = np.where(curv > 0, (f2 - f0) ** 2 / (8 * curv), 0.0)
    keep = np.isfinite(f1) & (f1 + 2 * rise >= peak)
    return rows[keep], p[j[keep] - 1], p[j[keep] + 1]


def _zoomed(need_at: Any, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Per bracket [lo, hi], the largest need on PEAK_POINTS fractions, the bracket
    narrowed about the best of them PEAK_ROUNDS times (``need_at``: fractions of shape
    (R, P) -> needs of that shape)."""
    best = np.zeros(lo.size)
    rows = np.arange(lo.size)
    for _ in range(PEAK_ROUNDS):
        pp = lo[:, None] + (hi - lo)[:, None] * np.linspace(0.0, 1.0, PEAK_POINTS)[None, :]
        vals = np.nan_to_num(need_at(pp), nan=np.inf)
        k = np.argmax(vals, axis=1)
        best = np.maximum(best, vals[rows, k])
        lo = pp[rows, np.maximum(k - 1, 0)]
        hi = pp[rows, np.minimum(k + 1, PEAK_POINTS - 1)]
    return best


def _peak_needs(path: Path, limits: Limits, data: StationData, ends: tuple[End, End],
                per: np.ndarray, fine: list[float], peak: float) -> tuple[float, float, float]:
    """The needs of the interior intervals between the end quintics (``per`` raised in
    place) and of the two end quintics (``fine``: their needs on :func:`_end_samples`),
    located closely wherever a peak near ``peak`` may lie between two samples
    (:func:`_brackets`, :func:`_zoomed`; candidates: sampled needs within PEAK_BAND of
    ``peak``): (interior, start, end)."""
    floor = peak * (1 - PEAK_BAND)
    n = data.u.size - 1
    lo, hi = ends[0].k, n - ends[1].k  # the intervals between the ends: lo .. hi-1
    T = data.intervals[5]  # (row i - 1: interval i)
    p = np.linspace(0.0, 1.0, PEAK_GRID)

    def interval_needs(i: np.ndarray, pp: np.ndarray) -> np.ndarray:
        uu, sd, w, z = _interval_points(data, i[:, None], T[i - 1, None] * pp)
        shape = np.broadcast_shapes(uu.shape, pp.shape)
        need = _ratios(path, limits, uu.ravel(), sd.ravel(), w.ravel(), z.ravel(),
                       np.broadcast_to(pp == 1.0, shape).ravel())
        return need.reshape(shape)

    cand = lo + np.flatnonzero(per[lo:hi] >= floor)
    if cand.size:
        rows, b_lo, b_hi = _brackets(p, interval_needs(cand, p[None, :]), peak)
        if rows.size:
            zoom = _zoomed(lambda pp: interval_needs(cand[rows], pp), b_lo, b_hi)
            np.maximum.at(per, cand[rows], zoom)
    out = [float(per[lo:hi].max()) if hi > lo else 0.0]
    for side, end in enumerate(ends):
        into_rest = bool(side)
        if fine[side] < floor:
            out.append(fine[side])
            continue

        def end_needs(pp: np.ndarray, into_rest: bool = into_rest, end: End = end
                      ) -> np.ndarray:
            u, s, w, z = _end_points(data, into_rest, end, pp.ravel())
            return _ratios(path, limits, u, s, w, z,
                           (pp.ravel() == 1.0) & (not into_rest)).reshape(pp.shape)

        pe = np.linspace(0.0, 1.0, _end_samples(end))
        rows, b_lo, b_hi = _brackets(pe, end_needs(pe[None, :]), peak)
        out.append(max(fine[side], *_zoomed(end_needs, b_lo, b_hi)) if rows.size
                   else fine[side])
    return out[0], out[1], out[2]


def certify(path: Path, limits: Limits, profile: Any, control: str = "LP"
            ) -> tuple[list[Segment], dict[str, Any]]:
    """Segments of a station profile that keep every limit, and what it took.

    The end quintics are chosen first (:func:`choose_ends`: how many intervals each
    covers and its duration, for the least time once scaled), the chain is sampled
    densely, and the uniform time
    scaling lam = max(r_v, sqrt(r_a), cbrt(r_j)) (times 1 + CERT_MARGIN) of the peak
    ratios is applied to the station data (a / lam^2, b / lam^2: the same u law, every
    time times lam), so that the binding limit is met and none is exceeded: lam > 1
    where a limit is exceeded, lam < 1 where the profile has room everywhere (the
    optimizer's own profile is tight at its stations, lam >= 1 in practice). The
    intervals between the chosen end quintics are sampled finely wherever they are
    within REFINE_BAND of their peak (:func:`_inner_need`), so the scaling law alone
    certifies the scaled chain.

    Returns
    -------
    segments : list of Segment
        Times from 0.
    info : dict
        ``lambda`` (the total scaling of the station data's time), ``need`` (the peak
        need of the chain as first built, end quintics at the data's own scale
        excepted),
        ``ends`` (the End of each side), ``time`` [s] (the chain's duration),
        ``time_unscaled`` [s] (the same chain at the data's own scale: time / lambda),
        ``interval_need`` (shape (n,): the need of each station interval at the data's
        own scale, the first and last as quintics over one interval).

    Raises
    ------
    InfeasibleError
        The station data stall inside (u-dot^2 <= 0), or the time law is not finite.
    """
    data = StationData.from_profile(profile)
    lam = 1.0
    # every interval's need once (the end quintics over one interval each meanwhile)
    per, fine_pieces = _piece_needs(path, limits, data, (End(1, 3.0), End(1, 3.0)))
    k_max: list[int | None] = [None, None]
    tables = (EndTable(path, limits, data, False), EndTable(path, limits, data, True))
    for _ in range(END_RETRIES + 1):
        ends = choose_ends(path, limits, data, per, (k_max[0], k_max[1]), tables)
        inner = _inner_need(path, limits, data, ends, per, fine_pieces)
        fine, coarse = ([float(_end_needs(path, limits, data, bool(side), e.k, e.m,
                                          np.linspace(0.0, 1.0, q(e)))[0][0])
                         for side, e in enumerate(ends)]
                        for q in (_end_samples, lambda e: END_POINTS))
        # an end quintic over many intervals is chosen on END_POINTS samples: where its
        # fine check asks for much more than the choice saw (a short sharp piece between
        # the samples, e.g. a G64 blend), it may cover fewer intervals
        chosen = max(inner, *coarse)
        long = [side for side in (0, 1) if ends[side].k > 1
                and fine[side] > (1 + REFINE_BAND) * chosen]
        if not long:
            break
        for side in long:
            k_max[side] = ends[side].k // 2
    segs = build_segments(path, data, ends, control)
    need = max(inner, fine[0], fine[1], _breakpoint_needs(path, limits, segs))
    # the needs near the binding one, located closely between samples (PEAK_BAND)
    need = max(need, *_peak_needs(path, limits, data, ends, per, fine, need))
    if not np.isfinite(need):
        raise InfeasibleError("the time law of the station profile is not finite",
                              step="time law", u=float(data.u[0]))
    first_need = need * lam
    if abs(need - 1.0) > CERT_MARGIN:  # (a profile with room everywhere is sped up)
        # The same u law, every time times lam: each sample's need divides by lam
        # exactly (speeds 1 / lam, accelerations 1 / lam^2, jerks 1 / lam^3), so the
        # dense check above holds for the scaled chain with CERT_MARGIN to spare for
        # round-off; the final guard checks the segments once more.
        step = need * (1.0 + CERT_MARGIN)
        lam *= step
        data = data.scaled(step)
        segs = build_segments(path, data, ends, control)
    return segs, {"lambda": lam, "need": first_need, "ends": ends, "time": segs[-1].t_end,
                  "time_unscaled": segs[-1].t_end / lam, "interval_need": per}
