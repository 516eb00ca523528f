"""Direct-transcription minimum-time optimum that knows nothing of the control structure.

Time-domain transcription of the rest-to-rest problem on a span [u_a, u_b]:

* N intervals of equal duration h = T / N; the parametric jerk z = d3u/dt3 is constant
  on each interval, so u(t) is exactly a cubic per interval and the nodal states
  (u, s, w) (s = du/dt, w = d2u/dt2) are linked by the exact Taylor update;
* at four points of every interval (tau = 0, h/3, 2h/3, h: the nodes from both sides,
  since the axis jerk jumps with z, and two interior points) the constraints
  |j_k| <= J_k, |a_k| <= A_k, (sigma s)^2 <= V^2 and s >= 0 are imposed, with
  a_k = x_k'' s^2 + x_k' w and j_k = x_k''' s^3 + 3 x_k'' s w + x_k' z;
* and, when given, the speed caps at the same points: |x_k' s| <= V_k (``axis_vmax``),
  the chord error (``chord_error``, ``period``, in the smooth form below) and a
  piecewise-constant feed cap in u (``feed_cap=(edges, caps)``, e.g. the F words of a
  G-code program's blocks);
* minimise T, with (u, s, w) = (u_a, 0, 0) at t = 0 and (u_b, 0, 0) at t = T.

A feed cap that changes in u (a step at a block's edge) would make the NLP
nonsmooth if it were imposed as a function of u (IPOPT does not converge); instead
the time is split into phases, one per run of pieces of equal cap, each with its own
duration and equal steps inside it, the node between two phases pinned to the edge
in u, and each phase's constant cap imposed on its own points. Without a feed cap
there is one phase, h = T / N.

The chord error bound in smooth form
------------------------------------
The cap v <= 4 / (kappa T) asin(sqrt(kappa delta / 2)) (:func:`feedplan.speed_caps.
chord_feed_cap`) is, with x = kappa v T / 4 in [0, pi/2] (where sin^2 is increasing),
sin^2 x <= kappa delta / 2. Neither form is smooth in the NLP's variables (kappa is
the square root of a smooth quantity, and the cap is +inf on lines), so both sides are
squared and written with kappa^2 = C / sigma^6, C = |r'|^2 |r''|^2 - (r' . r'')^2,
v = sigma s, and sinc as the entire function S(y) = sin(sqrt(y)) / sqrt(y) of y = x^2:

    y = C s^2 T^2 / (16 sigma^4) <= pi^2 / 4                   (the branch x <= pi/2)
    sin^4 x / (kappa delta / 2)^2 = C s^4 T^4 S(y)^4 / (64 sigma^2 delta^2) <= 1.

Both are smooth (polynomials in s and C, and sigma > 0 on a regular path), hold
trivially on lines (C = 0), and together are exactly v <= chord_feed_cap (the first
one is the whole cap, x = pi / 2, when kappa delta >= 2). S is its Taylor series to
y^12 (the omitted terms are below 1e-20 for y <= pi^2 / 4).

The path enters CasADi through Chebyshev interpolants of r', r'', r''' on each smooth
piece, built from ``Path.evaluate`` alone (exact for polynomial paths up to degree 64,
spectrally accurate otherwise). The NLP is solved by IPOPT for N = 100, 200, 400
(each warm-started exactly from the previous one: halving h keeps the old control
representable) and the optimal times are extrapolated to N -> infinity by Richardson
extrapolation with the observed convergence order.

CasADi is an optional dependency (extras ``dev`` and ``bench``).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import InfeasibleError, InvalidInputError
from ..limits import Limits, axis_name
from ..paths.base import Path
from ..speed_caps import chord_feed_cap, curvature_from_derivatives
from ..speed_caps import feed_cap as speed_feed_cap
from ._common import PathDerivatives, control_label, kinematics
from .shooting import Passage

#: Largest Chebyshev degree used for a derivative of the path on one smooth piece.
CHEB_MAX_DEGREE = 64
#: Chebyshev coefficients below this fraction of the largest are dropped.
CHEB_TRUNC = 1e-15
#: IPOPT convergence and constraint-violation tolerance (on the scaled NLP).
IPOPT_TOL = 1e-11
#: Terms of the Taylor series of sinc(sqrt(y)) in y used by the chord error constraint.
SINC_TERMS = 13


def sinc_sqrt(y: Any) -> Any:
    """S(y) = sin(sqrt(y)) / sqrt(y), an entire function of y, by its Taylor series
    (Horner, ``SINC_TERMS`` terms: sum (-y)^n / (2n+1)!). Arithmetic only, so it takes
    numpy arrays and CasADi expressions alike; accurate to round-off for
    0 <= y <= pi^2 / 4."""
    out = 1.0 / math.factorial(2 * SINC_TERMS - 1)
    for n in range(SINC_TERMS - 2, -1, -1):
        out = 1.0 / math.factorial(2 * n + 1) - y * out
    return out


def chord_constraints(n1: Any, n2: Any, dot: Any, s: Any, chord_error: float,
                      period: float) -> tuple[Any, Any]:
    """The two smooth terms of the chord error bound, each <= 1 where it holds.

    ``n1 = |r'|^2``, ``n2 = |r''|^2``, ``dot = r' . r''`` and ``s`` = du/dt at the
    points (numpy arrays or CasADi expressions). Returns ``(branch, ratio)``: branch =
    (kappa v T / 4)^2 / (pi/2)^2 and ratio = sin^4(kappa v T / 4) / (kappa delta / 2)^2
    (see the module docstring). Both <= 1 exactly when sigma s <= chord_feed_cap(kappa).
    """
    C = n1 * n2 - dot * dot
    T, d = period, chord_error
    y = C * s**2 * T**2 / (16 * n1**2)
    S = sinc_sqrt(y)
    ratio = C * s**4 * T**4 * S**4 / (64 * n1 * d * d)
    return y / (math.pi**2 / 4), ratio


def _import_casadi():
    try:
        import casadi
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError(
            "collocation_optimum needs CasADi: pip install 'feedplan[dev]' or pip install casadi"
        ) from exc
    return casadi


@dataclass
class CollocationResult:
    """Outcome of :func:`collocation_optimum`.

    Attributes
    ----------
    total_time : float [s]
        Richardson-extrapolated N -> infinity optimum.
    error_estimate : float [s]
        Size of the extrapolation correction (|total_time - times[-1]|, or the spread of
        the last times when the sequence is not monotone): a conservative error bound.
    order : float or None
        Observed convergence order p of T(N) - T* ~ C N^-p (None if not monotone).
    grids : list of int
        The N solved.
    times : list of float [s]
        Optimal T for each N.
    solve_seconds : list of float [s]
        Wall time of each IPOPT solve.
    t, u, s, w : ndarray, shape (N + 1,)
        Nodal solution of the finest grid: time [s], u, du/dt [1/s], d2u/dt2 [1/s^2].
    z : ndarray, shape (N,) [1/s^3]
        Piecewise-constant d3u/dt3 of the finest grid.
    path, limits, u_a, u_b, feed_cap
        The problem solved (``feed_cap`` as validated: (edges, caps) or None).
    """

    total_time: float
    error_estimate: float
    order: float | None
    grids: list[int]
    times: list[float]
    solve_seconds: list[float]
    t: np.ndarray
    u: np.ndarray
    s: np.ndarray
    w: np.ndarray
    z: np.ndarray
    path: Path = field(repr=False)
    limits: Limits = field(repr=False)
    u_a: float = 0.0
    u_b: float = 1.0
    feed_cap: tuple[np.ndarray, np.ndarray] | None = field(default=None, repr=False)

    def __repr__(self) -> str:
        ts = ", ".join(f"N={n}: {t:.10g}" for n, t in zip(self.grids, self.times, strict=True))
        return (f"CollocationResult(total_time={self.total_time:.10g} s "
                f"+- {self.error_estimate:.2g}, order={self.order}, {ts})")

    def interval_labels(self, rtol: float = 2e-3) -> list[str]:
        """Active-constraint label of each finest-grid interval, judged at its midpoint.

        ``"V"`` when the feed is within ``rtol`` of V, else (when those bounds are
        given) ``"Vx"``, ``"Vy"``, ... when an axis velocity is within ``rtol`` of its
        bound, ``"C"`` at the chord error's feed cap, ``"F"`` at the ``feed_cap`` of
        the interval's phase; else ``"+Ak"``/``"-Ak"`` when an axis acceleration is
        within ``rtol`` of its bound, else the jerk label of the axis whose |j_k| / J_k
        is largest. (:func:`shoot` knows the jerk, acceleration and ``V`` labels only.)
        """
        n = self.z.size
        tau = np.diff(self.t) / 2  # (the phases of a feed cap have their own steps)
        u = self.u[:-1] + self.s[:-1] * tau + self.w[:-1] * tau**2 / 2 + self.z * tau**3 / 6
        s = self.s[:-1] + self.w[:-1] * tau + self.z * tau**2 / 2
        w = self.w[:-1] + self.z * tau
        d = PathDerivatives(self.path)
        r1, r2, r3 = d.many(u)
        acc, jerk, feed, _ = kinematics(r1, r2, r3, s, w, self.z)
        dim = self.path.dim
        V = self.limits.vmax
        A = self.limits.acceleration(dim)
        J = self.limits.jerk(dim)
        caps = self._speed_cap_labels(u, r1, r2, s, feed, rtol)
        labels = []
        for i in range(n):
            if V is not None and feed[i] >= V * (1 - rtol):
                labels.append("V")
                continue
            if caps[i]:
                labels.append(caps[i])
                continue
            if A is not None:
                ra = np.abs(acc[i]) / A
                k = int(np.argmax(ra))
                if ra[k] >= 1 - rtol:
                    labels.append(control_label("A", k, int(np.sign(acc[i, k]))))
                    continue
            if J is None:
                labels.append("?")
                continue
            rj = np.abs(jerk[i]) / J
            k = int(np.argmax(rj))
            labels.append(control_label("J", k, int(np.sign(jerk[i, k]))))
        return labels

    def _speed_cap_labels(self, u: np.ndarray, r1: np.ndarray, r2: np.ndarray, s: np.ndarray,
                          feed: np.ndarray, rtol: float) -> list[str]:
        """"Vx", "C", "F" or "" per interval midpoint (see :meth:`interval_labels`)."""
        out = [""] * u.size
        Vax = self.limits.axis_velocity(self.path.dim)
        if Vax is not None:
            ratio = np.abs(r1 * s[:, None]) / Vax[None, :]
            for i in np.flatnonzero(ratio.max(axis=1) >= 1 - rtol):
                out[i] = f"V{axis_name(int(np.argmax(ratio[i])))}"
        if self.limits.chord_error is not None and self.limits.period is not None:
            cap = chord_feed_cap(curvature_from_derivatives(r1, r2), self.limits.chord_error,
                                 self.limits.period)
            for i in np.flatnonzero(feed >= cap * (1 - rtol)):
                out[i] = out[i] or "C"
        if self.feed_cap is not None:
            bounds, phase_caps = _phases(self.feed_cap, self.u_a, self.u_b)
            ph = np.clip(np.searchsorted(bounds, u, side="right") - 1, 0, phase_caps.size - 1)
            for i in np.flatnonzero(feed >= phase_caps[ph] * (1 - rtol)):
                out[i] = out[i] or "F"
        return out

    def structure(self, min_intervals: int = 2) -> tuple[list[str], np.ndarray]:
        """Control sequence and durations read from the finest grid.

        Runs of equal interval labels become segments; runs shorter than
        ``min_intervals`` (the intervals that straddle a switch) are merged into the
        preceding segment. The result is a good initial guess for :func:`shoot`.

        Returns
        -------
        controls : list of str
        durations : ndarray, shape (len(controls),) [s]
        """
        labels = self.interval_labels()
        hs = np.diff(self.t)
        runs: list[list[Any]] = []  # [label, intervals, duration]
        for lab, h in zip(labels, hs, strict=True):
            if runs and runs[-1][0] == lab:
                runs[-1][1] += 1
                runs[-1][2] += h
            else:
                runs.append([lab, 1, h])
        merged: list[list[Any]] = []
        for lab, cnt, dur in runs:
            if merged and (cnt < min_intervals or merged[-1][0] == lab):
                merged[-1][1] += cnt
                merged[-1][2] += dur
            else:
                merged.append([lab, cnt, dur])
        # a short first run cannot merge backwards: fold it into the second
        if len(merged) > 1 and merged[0][1] < min_intervals:
            merged[1][1] += merged[0][1]
            merged[1][2] += merged[0][2]
            merged.pop(0)
        out: list[list[Any]] = []
        for lab, cnt, dur in merged:
            if out and out[-1][0] == lab:
                out[-1][1] += cnt
                out[-1][2] += dur
            else:
                out.append([lab, cnt, dur])
        return [r[0] for r in out], np.array([r[2] for r in out])


    def shooting_guess(self, min_intervals: int = 2) -> dict[str, Any]:
        """Keyword arguments for :func:`~feedplan.reference.shoot` read off this solution.

        ``controls`` and ``durations_guess`` from :meth:`structure`, ``u_a``/``u_b``,
        ``switch_u_guess``, and a
        :class:`~feedplan.reference.shooting.Passage` for every point where a +-Jk
        segment crosses x_k' = 0, so that ``shoot(path, limits, **opt.shooting_guess())``
        works directly. ``min_intervals`` is passed to :meth:`structure` (use 1 when
        a real arc may be as short as one interval).
        """
        controls, durations = self.structure(min_intervals)
        starts = np.concatenate([[0.0], np.cumsum(durations)[:-1]])
        d = PathDerivatives(self.path)
        passages = []
        for i, (lab, t_a, dur) in enumerate(zip(controls, starts, durations, strict=True)):
            if lab[1:2] != "J":
                continue
            k = "xyzabcuvw".index(lab[2]) if not lab[2:].startswith("q") else int(lab[3:])
            ua, ub = np.interp([t_a, t_a + dur], self.t, self.u)
            g = np.linspace(ua, ub, 257)
            v = d.many(g)[0][:, k]
            for j in np.flatnonzero(np.sign(v[:-1]) * np.sign(v[1:]) < 0):
                ur = g[j] - v[j] * (g[j + 1] - g[j]) / (v[j + 1] - v[j])
                s_r = float(np.interp(ur, self.u, self.s))
                t_r = float(np.interp(ur, self.u, self.t)) - t_a
                passages.append(Passage(i, float(ur), s_r, t_r))
        switch_u = np.interp(np.cumsum(durations)[:-1], self.t, self.u)
        return {"controls": controls, "durations_guess": durations, "u_a": self.u_a,
                "u_b": self.u_b, "passages": passages,
                "switch_u_guess": [float(u) for u in switch_u]}


# ----------------------------------------------------------------------- path model
def _cheb_fits(path: Path) -> list[tuple[float, float, list[np.ndarray]]]:
    """Per smooth piece (a, b): Chebyshev coefficients of r', r'', r''' per axis.

    Each entry of the list of three is an array of shape (degree + 1, dim).
    """
    from numpy.polynomial import chebyshev as C

    # smooth pieces from the breakpoints (part of the Path protocol)
    pieces = np.concatenate([[0.0], np.asarray(path.breakpoints, dtype=float), [1.0]])
    out = []
    n = CHEB_MAX_DEGREE
    x = np.cos(np.pi * (np.arange(n + 1) + 0.5) / (n + 1))  # Chebyshev points of the 1st kind
    for a, b in zip(pieces[:-1], pieces[1:], strict=True):
        if b <= a:
            continue
        uu = 0.5 * (a + b) + 0.5 * (b - a) * x
        fits = []
        for order in (1, 2, 3):
            vals = path.evaluate(uu, order)
            coef = C.chebfit(x, vals, n)  # interpolation at n + 1 points: exact fit
            big = np.max(np.abs(coef)) if coef.size else 0.0
            keep = np.flatnonzero(np.max(np.abs(coef), axis=1) > CHEB_TRUNC * max(big, 1e-300))
            deg = int(keep[-1]) if keep.size else 0
            fits.append(coef[: deg + 1])
        out.append((float(a), float(b), fits))
    return out


def _casadi_path(ca, path: Path):
    """CasADi Function u -> (r', r'', r''') (each dim x 1) from the Chebyshev fits."""
    u = ca.SX.sym("u")
    fits = _cheb_fits(path)
    outs = []
    for order in range(3):
        expr = None
        for a, b, coefs in reversed(fits):
            c = coefs[order]
            x = (2 * u - a - b) / (b - a)
            # Clenshaw recurrence, all axes at once
            b1 = ca.SX.zeros(path.dim, 1)
            b2 = ca.SX.zeros(path.dim, 1)
            for k in range(c.shape[0] - 1, 0, -1):
                b1, b2 = ca.DM(c[k]) + 2 * x * b1 - b2, b1
            val = ca.DM(c[0]) + x * b1 - b2
            expr = val if expr is None else ca.if_else(u < b, val, expr)
        outs.append(expr)
    return ca.Function("pathd", [u], outs)


# ----------------------------------------------------------------------- feed caps in u
def check_feed_cap(feed_cap: Any) -> tuple[np.ndarray, np.ndarray]:
    """Validate a piecewise-constant feed cap ``(edges, caps)``.

    ``edges``: shape (m + 1,), strictly increasing values of u; ``caps``: shape (m,)
    [mm/s], each > 0 or +inf / None (no cap on that piece). Returns float arrays.
    """
    try:
        edges, caps = feed_cap
    except (TypeError, ValueError):
        raise InvalidInputError(
            f"feed_cap must be a pair (edges, caps) of u edges (m + 1 values) and caps "
            f"[mm/s] (m values); got {feed_cap!r}") from None
    e = np.asarray(edges, dtype=float).ravel()
    c = np.array([np.inf if v is None else v for v in np.ravel(np.asarray(caps, dtype=object))],
                 dtype=float)
    if e.size < 2 or c.size != e.size - 1:
        raise InvalidInputError(
            f"feed_cap needs m + 1 edges for m caps; got {e.size} edges and {c.size} caps")
    if not (np.all(np.isfinite(e)) and np.all(np.diff(e) > 0)):
        raise InvalidInputError(f"feed_cap edges must be finite and strictly increasing; got "
                                f"{e.tolist()}")
    bad = ~(c > 0) | np.isnan(c)
    if bad.any():
        i = int(np.argmax(bad))
        raise InvalidInputError(f"feed_cap[{i}] must be > 0 mm/s (or None / inf for no cap); "
                                f"got {c[i]!r}")
    return e, c


def _piecewise_cap(feed_cap: tuple[np.ndarray, np.ndarray], u: np.ndarray) -> np.ndarray:
    """The cap [mm/s] at u, shape like u: at an edge the smaller of its two sides;
    +inf outside [edges[0], edges[-1]]."""
    e, c = feed_cap
    u = np.asarray(u, dtype=float)
    right = np.clip(np.searchsorted(e, u, side="right") - 1, 0, c.size - 1)
    left = np.clip(np.searchsorted(e, u, side="left") - 1, 0, c.size - 1)
    out = np.minimum(c[right], c[left])
    return np.where((u < e[0]) | (u > e[-1]), np.inf, out)


# ----------------------------------------------------------------------- NLP
def _phases(feed_cap: tuple[np.ndarray, np.ndarray] | None, u_a: float,
            u_b: float) -> tuple[np.ndarray, np.ndarray]:
    """Phases of the transcription: u boundaries, shape (P + 1,), and the feed cap of
    each phase [mm/s], shape (P,) (+inf: none). One phase without a feed cap; with one,
    a phase per run of pieces of equal cap inside [u_a, u_b]."""
    if feed_cap is None:
        return np.array([u_a, u_b]), np.array([np.inf])
    e, c = feed_cap
    cuts = e[(e > u_a) & (e < u_b)]
    bounds = np.concatenate([[u_a], cuts, [u_b]])
    caps = _piecewise_cap(feed_cap, 0.5 * (bounds[:-1] + bounds[1:]))
    keep = np.concatenate([[True], caps[1:] != caps[:-1], [True]])  # merge equal caps
    return bounds[keep], caps[keep[:-1]]


def _initial_guess(path: Path, limits: Limits, u_a: float, u_b: float, n: int,
                   feed_cap: tuple[np.ndarray, np.ndarray] | None = None):
    """A smooth rest-to-rest profile (degree-7 smoothstep) and a time scale from the limits.

    Returns ``(Tp, u, s, w, z, counts)``: the phase durations [s], shape (P,), the nodal
    states on the phases' grids, the interval jerks, and the intervals per phase (about
    ``n`` in all, each phase taking its share of the guess's time, at least 4).
    """
    dim = path.dim
    L = path.arc_length(u_a, u_b)
    cand = []
    J = limits.jerk(dim)
    A = limits.acceleration(dim)
    if J is not None:
        cand.append(4 * (L / (2 * float(np.min(J)))) ** (1 / 3))
    if A is not None:
        cand.append(2 * np.sqrt(L / float(np.min(A))))
    if limits.vmax is not None:
        cand.append(L / limits.vmax)
    if limits.has_speed_caps or feed_cap is not None:
        # the time at the speed caps alone: int sigma / v_cap du
        uu = np.linspace(u_a, u_b, 401)
        d = path.derivatives(uu)
        cap = speed_feed_cap(limits, d[1], d[2])
        if feed_cap is not None:
            cap = np.minimum(cap, _piecewise_cap(feed_cap, uu))
        sig = np.linalg.norm(d[1], axis=1)
        with np.errstate(divide="ignore"):
            f = sig / cap
        cand.append(float(np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(uu))))
    T0 = 1.5 * max(cand)
    du = u_b - u_a

    # p(x) = 35x^4 - 84x^5 + 70x^6 - 20x^7 and its derivatives
    def p(x):
        return 35 * x**4 - 84 * x**5 + 70 * x**6 - 20 * x**7

    bounds, _ = _phases(feed_cap, u_a, u_b)
    xf = np.linspace(0.0, 1.0, 4001)
    xb = np.interp((bounds - u_a) / du, p(xf), xf)  # the guess's time fraction at each bound
    xb[0], xb[-1] = 0.0, 1.0
    counts = np.maximum(4, np.round(n * np.diff(xb))).astype(int)
    tt = np.concatenate([[0.0]] + [np.linspace(a, b, c + 1)[1:]
                                   for a, b, c in zip(xb[:-1], xb[1:], counts, strict=True)])
    p1 = 140 * tt**3 - 420 * tt**4 + 420 * tt**5 - 140 * tt**6
    p2 = 420 * tt**2 - 1680 * tt**3 + 2100 * tt**4 - 840 * tt**5
    tm = (tt[:-1] + tt[1:]) / 2
    p3 = 840 * tm - 5040 * tm**2 + 8400 * tm**3 - 4200 * tm**4
    u0 = u_a + du * p(tt)
    idx = np.concatenate([[0], np.cumsum(counts)])
    u0[idx] = bounds  # the phase boundaries exactly
    return (T0 * np.diff(xb), u0, du * p1 / T0, du * p2 / T0**2, du * p3 / T0**3, counts)


def _solve_nlp(ca, fpath, path: Path, limits: Limits, u_a: float, u_b: float, n: int,
               guess: tuple, t_scale: float, verbose: bool,
               feed_cap: tuple[np.ndarray, np.ndarray] | None = None):
    dim = path.dim
    J = limits.jerk(dim)
    A = limits.acceleration(dim)
    V = limits.vmax
    Tp0, u0, s0, w0, z0, counts = guess
    bounds, phase_caps = _phases(feed_cap, u_a, u_b)
    P = counts.size
    n = int(np.sum(counts))
    opti = ca.Opti()
    Tp = opti.variable(P)
    T = ca.sum1(Tp)
    U = opti.variable(n + 1)
    Sb = opti.variable(n + 1)
    Wb = opti.variable(n + 1)
    Zb = opti.variable(n)
    S, W, Z = Sb / t_scale, Wb / t_scale**2, Zb / t_scale**3
    # the step of each interval: its phase's duration over the phase's intervals
    ph = np.repeat(np.arange(P), counts)
    M = np.zeros((n, P))
    M[np.arange(n), ph] = 1.0 / counts[ph]
    h = ca.mtimes(ca.DM(M), Tp)
    Ui, Si, Wi = U[:-1], S[:-1], W[:-1]
    opti.subject_to(U[1:] == Ui + Si * h + Wi * h**2 / 2 + Z * h**3 / 6)
    opti.subject_to(Sb[1:] == (Si + Wi * h + Z * h**2 / 2) * t_scale)
    opti.subject_to(Wb[1:] == (Wi + Z * h) * t_scale**2)
    opti.subject_to([U[0] == u_a, Sb[0] == 0, Wb[0] == 0, U[n] == u_b, Sb[n] == 0, Wb[n] == 0])
    idx = np.cumsum(counts)[:-1]
    for i, ub in zip(idx, bounds[1:-1], strict=True):  # each phase ends on its bound
        opti.subject_to(U[int(i)] == ub)
    taus = [0.0, 1 / 3, 2 / 3, 1.0]
    up, sp, wp, zp = [], [], [], []
    for f in taus:
        tau = f * h
        up.append(Ui + Si * tau + Wi * tau**2 / 2 + Z * tau**3 / 6)
        sp.append(Si + Wi * tau + Z * tau**2 / 2)
        wp.append(Wi + Z * tau)
        zp.append(Z)
    up, sp, wp, zp = (ca.vertcat(*x) for x in (up, sp, wp, zp))
    m = 4 * n
    r1, r2, r3 = fpath.map(m)(up.T)  # each dim x m
    sp_t, wp_t, zp_t = sp.T, wp.T, zp.T
    for k in range(dim):
        if J is not None:
            jk = (r3[k, :] * sp_t**3 + 3 * r2[k, :] * sp_t * wp_t + r1[k, :] * zp_t) / J[k]
            opti.subject_to(opti.bounded(-1, jk, 1))
        if A is not None:
            ak = (r2[k, :] * sp_t**2 + r1[k, :] * wp_t) / A[k]
            opti.subject_to(opti.bounded(-1, ak, 1))
    sig2 = ca.sum1(r1**2)
    if V is not None:
        opti.subject_to(sig2 * sp_t**2 / V**2 <= 1)
    Vax = limits.axis_velocity(dim)
    if Vax is not None:
        for k in range(dim):
            opti.subject_to(opti.bounded(-1, r1[k, :] * sp_t / Vax[k], 1))
    if limits.chord_error is not None and limits.period is not None:
        branch, ratio = chord_constraints(sig2, ca.sum1(r2**2), ca.sum1(r1 * r2), sp_t,
                                          limits.chord_error, limits.period)
        opti.subject_to(branch <= 1)
        opti.subject_to(ratio <= 1)
    if np.any(np.isfinite(phase_caps)):
        # the phase's own cap at every point of its intervals: a constant per phase,
        # so the NLP stays smooth (a cap discontinuous in u(t) would not)
        inv2 = np.where(np.isfinite(phase_caps), 1.0 / phase_caps**2, 0.0)[ph]
        opti.subject_to(sig2 * sp_t**2 * ca.DM(np.tile(inv2, 4)).T <= 1)
    opti.subject_to(sp * t_scale >= 0)
    lo, hi = min(u_a, u_b), max(u_a, u_b)
    opti.subject_to(opti.bounded(lo, U, hi))
    opti.subject_to(Tp >= 1e-6 * float(np.sum(Tp0)))
    opti.minimize(T / t_scale)
    opti.set_initial(Tp, Tp0)
    opti.set_initial(U, u0)
    opti.set_initial(Sb, s0 * t_scale)
    opti.set_initial(Wb, w0 * t_scale**2)
    opti.set_initial(Zb, z0 * t_scale**3)
    opti.solver("ipopt", {"print_time": False},
                {"print_level": 5 if verbose else 0, "sb": "yes", "tol": IPOPT_TOL,
                 "constr_viol_tol": IPOPT_TOL, "max_iter": 3000, "mu_strategy": "adaptive"})
    try:
        sol = opti.solve()
    except RuntimeError as exc:
        raise InfeasibleError(
            f"collocation (N = {n}) failed: {opti.stats().get('return_status', exc)}",
            step="reference collocation",
        ) from None
    return (np.atleast_1d(np.asarray(sol.value(Tp), dtype=float)).ravel(),
            np.asarray(sol.value(U)).ravel(),
            np.asarray(sol.value(S)).ravel(), np.asarray(sol.value(W)).ravel(),
            np.asarray(sol.value(Z)).ravel())


def _steps(Tp: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """The step of every interval, shape (sum(counts),) [s]."""
    return np.repeat(np.asarray(Tp, dtype=float) / counts, counts)


def _refine(sol: tuple, counts: np.ndarray) -> tuple:
    """Exact warm start on the grid with half the step: each interval splits in two."""
    Tp, u, s, w, z = sol
    n = z.size
    h2 = _steps(Tp, counts) / 2
    um = u[:-1] + s[:-1] * h2 + w[:-1] * h2**2 / 2 + z * h2**3 / 6
    sm = s[:-1] + w[:-1] * h2 + z * h2**2 / 2
    wm = w[:-1] + z * h2

    def inter(a, b):
        out = np.empty(2 * n + 1)
        out[0::2] = a
        out[1::2] = b
        return out

    return Tp, inter(u, um), inter(s, sm), inter(w, wm), np.repeat(z, 2), 2 * counts


def richardson(grids: Sequence[int], times: Sequence[float]) -> tuple[float, float, float | None]:
    """Extrapolate T(N) to N -> infinity from the last three grids (each N doubling).

    Returns ``(T_inf, error_estimate, order)``. With d1 = T(N) - T(2N) and
    d2 = T(2N) - T(4N) of one sign and |d2| < |d1|, the observed order is
    p = log2(d1 / d2) and T_inf = T(4N) - d2 / (2^p - 1); the error estimate is the
    size of that correction. Otherwise T_inf = T(4N) and the estimate is max(|d1|, |d2|).
    """
    if len(times) < 3:
        d = abs(times[-1] - times[-2]) if len(times) > 1 else float("inf")
        return float(times[-1]), d, None
    t1, t2, t3 = times[-3:]
    d1, d2 = t1 - t2, t2 - t3
    if d1 * d2 > 0 and abs(d2) < abs(d1):
        p = float(np.log2(d1 / d2))
        corr = d2 / (2**p - 1)
        return float(t3 - corr), float(abs(corr)), p
    return float(t3), float(max(abs(d1), abs(d2))), None


def collocation_optimum(
    path: Path,
    limits: Limits,
    u_a: float = 0.0,
    u_b: float = 1.0,
    *,
    grids: Sequence[int] = (100, 200, 400),
    feed_cap: Any = None,
    verbose: bool = False,
) -> CollocationResult:
    """Minimum rest-to-rest time on [u_a, u_b] by direct transcription (CasADi + IPOPT).

    Parameters
    ----------
    path : Path
        Tool path r(u) [mm].
    limits : Limits
        Feed [mm/s], per-axis acceleration [mm/s^2] and jerk [mm/s^3] bounds; jmax is
        required (the problem is jerk-confined). ``axis_vmax`` [mm/s] and
        ``chord_error`` [mm] with ``period`` [s] are honoured when given.
    u_a, u_b : float
        The span, 0 <= u_a < u_b <= 1.
    grids : sequence of int
        Numbers of intervals, each the double of the previous one (default 100, 200,
        400). At least three are needed for the Richardson extrapolation.
    feed_cap : (edges, caps) or None
        A piecewise-constant feed cap in u: ``edges`` shape (m + 1,) strictly
        increasing, ``caps`` shape (m,) [mm/s] (None or inf: no cap on that piece), e.g.
        :func:`feedplan.speed_caps.composite_feed_caps` of a G-code program. At an edge
        the smaller cap holds. The grid is then split into phases (one per run of
        equal caps, about N intervals in all, at least 4 each; see the module docstring).
    verbose : bool
        Print IPOPT's iteration log.

    Returns
    -------
    CollocationResult
        ``total_time`` (extrapolated), ``error_estimate``, per-grid ``times``, and the
        finest nodal solution; ``structure()`` reads the control sequence off it.

    Raises
    ------
    InvalidInputError
        Bad span, grids or limits.
    InfeasibleError
        IPOPT failed on a grid.
    ImportError
        CasADi is not installed.
    """
    ca = _import_casadi()
    if not isinstance(path, Path):
        raise InvalidInputError(f"path must be a feedplan Path; got {type(path).__name__}")
    if not isinstance(limits, Limits):
        raise InvalidInputError(f"limits must be a feedplan Limits; got {type(limits).__name__}")
    limits.for_dim(path.dim)
    if limits.jmax is None:
        raise InvalidInputError("collocation_optimum needs a jerk bound; limits.jmax is None")
    if not (0.0 <= u_a < u_b <= 1.0):
        raise InvalidInputError(f"span must satisfy 0 <= u_a < u_b <= 1; got [{u_a}, {u_b}]")
    grids = [int(n) for n in grids]
    doubling = all(b == 2 * a for a, b in zip(grids[:-1], grids[1:], strict=True))
    if not grids or grids[0] < 4 or not doubling:
        raise InvalidInputError(
            f"grids must start at >= 4 intervals and double each time; got {grids}"
        )
    if feed_cap is not None:
        feed_cap = check_feed_cap(feed_cap)
    fpath = _casadi_path(ca, path)
    guess = _initial_guess(path, limits, u_a, u_b, grids[0], feed_cap)
    counts = guess[-1]
    t_scale = float(np.sum(guess[0]))
    times, secs = [], []
    sol = None
    for i, n in enumerate(grids):
        if i > 0:
            assert sol is not None  # solved on the previous grid
            guess = _refine(sol, counts)
            counts = guess[-1]
        t0 = time.perf_counter()
        sol = _solve_nlp(ca, fpath, path, limits, u_a, u_b, n, guess, t_scale, verbose,
                         feed_cap)
        secs.append(time.perf_counter() - t0)
        times.append(float(np.sum(sol[0])))
    T_inf, err, order = richardson(grids, times)
    assert sol is not None  # grids is not empty (checked above)
    Tp, u, s, w, z = sol
    t = np.concatenate([[0.0], np.cumsum(_steps(Tp, counts))])
    return CollocationResult(
        total_time=T_inf, error_estimate=err, order=order, grids=grids, times=times,
        solve_seconds=secs, t=t, u=u, s=s, w=w, z=z,
        path=path, limits=limits, u_a=float(u_a), u_b=float(u_b), feed_cap=feed_cap,
    )
