"""Independent verification of a plan (or of samples) against machine limits.

Nothing here uses a planner's internals or the segments' closed-form derivatives.
From a :class:`~feedplan.plan.Plan` only the time law ``plan.u_at(t)`` and the path
``plan.path.evaluate`` are used; from :class:`~feedplan.export.Samples` only ``t``,
``u`` and ``position`` (and their path, when they carry it). The speed bounds below
read the path's geometry too (r', r'' for the curvature, its breakpoints and
per-piece feed caps), never a planner's caps. Axis positions x_k(t) = r_k(u(t)) are
differentiated numerically in time.

Finite differences
------------------
Order m = 1, 2, 3 (velocity, acceleration, jerk) uses the second-order central
stencils

* D1 = (x(t+h) - x(t-h)) / (2h),
* D2 = (x(t+h) - 2x(t) + x(t-h)) / h^2,
* D3 = (x(t+2h) - 2x(t+h) + 2x(t-h) - x(t-2h)) / (2h^3).

Each D_m equals the true derivative x^(m) averaged over [t - m' h, t + m' h] with a
non-negative kernel of unit mass (box, hat, and their convolution). So, whatever
the smoothness of x^(m) (the jerk of a bang-bang plan jumps), |D_m| never exceeds
the true peak of |x^(m)| on the stencil by more than the round-off of the stencil:
a ratio |D_m| / limit above 1 (beyond that round-off) is a real violation, of the
plan or, for Samples, of every motion through the samples that is at rest outside
[0, total_time]. The truncation error goes the other way: the true peak may lie
above the largest |D_m| (between samples), by about the error bound below.

Error bound per sample: E_m(t) = |D_m(h) - D_m(2h)| + 2 R_m(h). The first term is
three times the Richardson estimate of the O(h^2) truncation error (a bound with a
safety factor of 3 where x is smooth on the stencil); R_m(h) = c_m delta / h^m is
the round-off of the stencil (c = 1, 4, 3) with the position round-off
delta_k = ``POSITION_ROUNDOFF_ULPS`` * eps * (max |x_k| + max |r'|).

Step choice: h_m minimizes C_m M h^2 + c_m delta / h^m (C = 1/6, 1/12, 1/4), where
M is the scale of x^(m+2) from a pilot difference on the sampling grid (ten times
its median over the samples, so that the isolated spikes at switching points do
not drive the step to zero), clipped to [``MIN_STEP_FRACTION`` * period, period].
For Samples the step is the sampling period (the only grid there is).

Peaks: the largest |D_m| on the grid t = k * period, then (Plan input) refined on a
local grid of ``REFINE_POINTS`` over one period either side of it, so that a peak
between grid points is located to about period / 100.

Rule for ``ok``
---------------
For each limit and axis, max over samples of (|D_m| - 2 R_m) / limit (the
certified ratio: the reported ratio less the stencil's round-off) must be
<= 1 + ``VERIFY_RTOL`` (feed: the norm of the velocity estimate and the norm of
the per-axis round-off). So a printed ratio above 1 + rtol is a failure; a ratio
at or below it passes, with its error bound saying how much higher the true peak
between the samples may be. u must be non-decreasing on the grid. At t = 0, every stop
and the end, u-dot = 0 must hold within the bound of a one-sided stencil, and
u-ddot = 0 as well when the jerk is checked: an acceleration-confined plan
(FP_CA) starts and stops with a jump of u-ddot, so its jerk and its u-ddot at rest
are reported but not held to the rule (``check_jerk=None`` means "only for cj").
Outside [0, total_time] the machine is at rest (u(t) is clipped; Samples are
extended by their first and last position), which is what the stencils see near
the ends.

Speed bounds
------------
Beyond the feed, the velocity estimate D1 is checked against the speed bounds of
:class:`~feedplan.limits.Limits` and of the path:

* per-axis velocity (``axis_vmax``): |D1_k| / V_k, like the feed (quantity
  ``"velocity"``, one peak per axis);
* chord error (``chord_error`` delta at ``period`` T, quantity ``"chord error"``): for a
  Plan, and for Samples without their path, the sagitta of the chord over one period
  at the estimated feed, 2 / kappa sin^2(kappa |D1| T / 4)
  (:func:`feedplan.chord_error.chord_error_at_feed`; its error against the true
  deviation of a non-circular arc, at most |dkappa/ds| (v T)^3 / 24, is derived
  there), over delta; for Samples with their path, the measured deviation of every
  chord between consecutive samples from the curve (maximized over the arc between
  them, :func:`feedplan.chord_error.chord_deviations`) over delta: the samples are
  the interpolation points, so their own period is what counts there;
* per-piece feed caps of a composite (``feed_cap``, a G-code program's F words;
  quantity ``"feed cap"``): |D1| over the cap of the piece.

A cap that varies along u is compared over the window D1 averages: for a Plan the
curvature is the smallest over [u(t - h), u(t + h)] (breakpoints inside: both sides),
and the feed cap the largest of the pieces the window touches (for Samples, the
window of the neighbouring samples). Since |D1| is at most the true peak feed in the
window and the sagitta grows with the feed and (up to a third of a turn per chord)
with the curvature, a ratio above 1 is still a real violation; the price is a weaker
check within one step of a joint where the cap changes. The sagitta at the feed less
the round-off gives the certified ratio as for the other quantities, so the printed
ratio and ``ok`` differ by round-off only.

Coarse periods: a period longer than a tenth of the plan's time leaves peaks between
the samples unseen, and :func:`verify` warns (``CoarsePeriodWarning``); Samples with
fewer than 3 points (only the two rest points) hold no estimate of any derivative
and are refused (``InvalidInputError``).
"""

from __future__ import annotations

import functools
import math
import warnings
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ._validate import as_positive_float
from .chord_error import chord_deviations, chord_error_at_feed, curvature
from .errors import InvalidInputError
from .export import Samples
from .limits import Limits, axis_name
from .methods import jerk_confined
from .plan import Plan
from .sampling import sample_times
from .tolerances import VERIFY_RTOL

#: Position round-off in units of eps * (max |x_k| + max |r'|) (evaluation + time-law inversion).
POSITION_ROUNDOFF_ULPS = 8.0

#: The smallest finite-difference step, as a fraction of the verification period.
MIN_STEP_FRACTION = 1e-3

#: Points of the local grid (over one period either side) that refines each peak.
REFINE_POINTS = 201

#: Verification times per block of the time-law calls of the stencils (times all shifts).
SHIFT_BLOCK = 1 << 16

#: A verification period longer than this fraction of the plan's time warns.
COARSE_PERIOD_FRACTION = 0.1


class CoarsePeriodWarning(UserWarning):
    """The verification period is too long for the plan: peaks between samples are
    not seen, so a pass says little."""

# stencil constants: truncation C_m (error ~ C_m h^2 x^(m+2)), round-off c_m
_TRUNC = {1: 1 / 6, 2: 1 / 12, 3: 1 / 4}
_ROUND = {1: 1.0, 2: 4.0, 3: 3.0}
_QUANTITIES = {1: "feed", 2: "acceleration", 3: "jerk"}


@dataclass(frozen=True)
class Peak:
    """The peak of one limited quantity on one axis (``axis`` is "" for the feed).

    Attributes
    ----------
    quantity : str
        ``"feed"``, ``"velocity"``, ``"acceleration"``, ``"jerk"``, ``"chord error"``
        or ``"feed cap"``.
    axis : str
        Axis letter, or "" for the feed, the chord error and the feed cap.
    value : float [mm/s, mm/s^2, mm/s^3 or mm]
        Peak |estimate| over the samples (the chord error in mm).
    limit : float
        The bound it is checked against (for the feed cap: the cap at the peak).
    ratio : float
        value / limit. Every estimate is an average of the true derivative, so the
        true peak is at least this (to round-off).
    error_bound : float
        Finite-difference error bound at the peak sample (same unit as value): the
        true peak may be up to about this much higher (between samples).
    certified_ratio : float
        max over samples of (|estimate| - stencil round-off) / limit: the ratio
        that the data prove is reached (what ``ok`` is decided on; it differs
        from ``ratio`` by round-off only).
    t : float [s]
    u : float
        Where the peak occurs.
    ok : bool
        certified_ratio <= 1 + rtol.
    """

    quantity: str
    axis: str
    value: float
    limit: float
    ratio: float
    error_bound: float
    certified_ratio: float
    t: float
    u: float
    ok: bool

    def to_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)


@dataclass(frozen=True)
class RestCheck:
    """u-dot and u-ddot at a time where the plan must be at rest.

    ``u_dot`` [1/s] and ``u_ddot`` [1/s^2] are the largest one-sided estimates
    (feed / sigma and |axis acceleration| / sigma), with their bounds.
    """

    t: float
    u: float
    u_dot: float
    u_dot_bound: float
    u_ddot: float
    u_ddot_bound: float
    ok: bool

    def to_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)


@dataclass(eq=False)
class Verification:
    """Result of :func:`verify`.

    Attributes
    ----------
    ok : bool
        Every checked limit holds (see the module rule), u is monotone and the
        plan is at rest at its ends and stops.
    peaks : dict
        ``peaks["feed"][""]``, ``peaks["acceleration"]["x"]``, ... -> :class:`Peak`.
    steps : dict
        Finite-difference step [s] per quantity.
    error_bounds : dict
        Typical finite-difference error bound (the median over the samples) per
        quantity and axis; the bound at each peak is in the :class:`Peak`, and
        samples whose stencil straddles a switch have larger ones.
    monotone : bool
        u is non-decreasing on the grid.
    min_du : float
        Smallest step of u between consecutive samples.
    rest : list of RestCheck
        At t = 0, every stop and the end.
    position_error : float or None [mm]
        For Samples with a path: max |position - r(u)|.
    failures : list of str
        One message per failed check.
    """

    ok: bool
    peaks: dict[str, dict[str, Peak]]
    steps: dict[str, float]
    error_bounds: dict[str, dict[str, float]]
    monotone: bool
    min_du: float
    rest: list[RestCheck]
    limits: Limits
    period: float
    rtol: float
    position_error: float | None = None
    failures: list[str] = field(default_factory=list)

    def ratios(self) -> dict[str, dict[str, float]]:
        """Peak ratio per quantity and axis."""
        return {q: {a: p.ratio for a, p in d.items()} for q, d in self.peaks.items()}

    def worst(self) -> Peak | None:
        """The peak with the largest certified ratio."""
        all_peaks = [p for d in self.peaks.values() for p in d.values()]
        return max(all_peaks, key=lambda p: p.certified_ratio) if all_peaks else None

    def to_dict(self) -> dict[str, Any]:
        return {
            "ok": self.ok,
            "peaks": {q: {a: p.to_dict() for a, p in d.items()} for q, d in self.peaks.items()},
            "steps": dict(self.steps),
            "error_bounds": self.error_bounds,
            "monotone": self.monotone,
            "min_du": self.min_du,
            "rest": [r.to_dict() for r in self.rest],
            "limits": self.limits.to_dict(),
            "period": self.period,
            "rtol": self.rtol,
            "position_error": self.position_error,
            "failures": list(self.failures),
        }

    def __repr__(self) -> str:
        rows = [f"Verification(ok={self.ok})"]
        for q, d in self.peaks.items():
            for a, p in d.items():
                rows.append(f"  {q:<12s} {a or '-':>2s}  ratio {p.ratio:.6f} "
                            f"(peak up to +{p.error_bound / p.limit:.1e})  at t={p.t:.6f} s, "
                            f"u={p.u:.6f}{'' if p.ok else '  FAIL'}")
        rows.append(f"  u monotone: {self.monotone}; at rest: {all(r.ok for r in self.rest)}")
        if self.peaks:
            rows.append(f"  (ratio: largest finite difference / limit, a lower bound of the "
                        f"true peak: above 1 + {self.rtol:g}, beyond round-off, it fails; "
                        f"the true peak between samples may be higher by up to the figure "
                        f"in brackets)")
        rows.extend(f"  FAIL: {f}" for f in self.failures)
        return "\n".join(rows)


# --------------------------------------------------------------------------- helpers
def _fd_weights(offsets: np.ndarray, order: int) -> np.ndarray:
    """Weights w with sum w_i f(offset_i) ~ f^(order)(0) (exact for degree < len).

    Cached by the offsets' values (the rest checks of a program's stops share two
    stencils; solved again at every stop they were an eighth of verify's time on
    pcb2gcode's 5,880 stops)."""
    return _fd_weights_of(tuple(float(o) for o in offsets), order).copy()


@functools.lru_cache(maxsize=64)
def _fd_weights_of(offsets: tuple[float, ...], order: int) -> np.ndarray:
    n = len(offsets)
    V = np.vander(offsets, n, increasing=True).T  # V[p, i] = offset_i^p
    rhs = np.zeros(n)
    rhs[order] = float(np.prod(np.arange(1, order + 1)))
    return np.linalg.solve(V, rhs)


def _central(xm: dict[int, np.ndarray], h: float, m: int, scale: int = 1) -> np.ndarray:
    """Central stencil of order m with step scale*h from positions at offsets i*h."""
    H = scale * h
    if m == 1:
        return (xm[scale] - xm[-scale]) / (2 * H)
    if m == 2:
        return (xm[scale] - 2 * xm[0] + xm[-scale]) / H**2
    return (xm[2 * scale] - 2 * xm[scale] + 2 * xm[-scale] - xm[-2 * scale]) / (2 * H**3)


_OFFSETS = {1: (-2, -1, 1, 2), 2: (-2, -1, 0, 1, 2), 3: (-4, -2, -1, 1, 2, 4)}


def _pilot_scale(x: np.ndarray, p: float) -> np.ndarray:
    """Scale of x^(3), x^(4), x^(5) per axis from differences on a uniform grid.

    x : shape (n, dim), uniform step p. Returns shape (3, dim): ten times the median
    of |difference| (isolated switching spikes are excluded by the median).
    """
    n = x.shape[0]
    pad = np.concatenate([np.repeat(x[:1], 3, 0), x, np.repeat(x[-1:], 3, 0)])
    sl = {i: pad[3 + i: 3 + i + n] for i in range(-3, 4)}
    d3 = (sl[2] - 2 * sl[1] + 2 * sl[-1] - sl[-2]) / (2 * p**3)
    d4 = (sl[2] - 4 * sl[1] + 6 * sl[0] - 4 * sl[-1] + sl[-2]) / p**4
    d5 = (sl[3] - 4 * sl[2] + 5 * sl[1] - 5 * sl[-1] + 4 * sl[-2] - sl[-3]) / (2 * p**5)
    return np.stack([10 * np.median(np.abs(d), axis=0) for d in (d3, d4, d5)])


def _choose_step(m: int, M: np.ndarray, delta: np.ndarray, period: float) -> float:
    """h minimizing C_m M h^2 + c_m delta / h^m (smallest over axes), clipped."""
    with np.errstate(divide="ignore", invalid="ignore"):
        h = (m * _ROUND[m] * delta / (2 * _TRUNC[m] * M)) ** (1.0 / (m + 2))
    h = np.where(np.isfinite(h) & (h > 0), h, period)
    return float(np.clip(np.min(h), MIN_STEP_FRACTION * period, period))


# --------------------------------------------------------------------------- verify
def verify(
    plan_or_samples: Any,
    limits: Limits | None = None,
    period: float = 1e-4,
    *,
    check_jerk: bool | None = None,
    rtol: float = VERIFY_RTOL,
) -> Verification:
    """Check a plan (or samples) against limits by numerical differentiation.

    Parameters
    ----------
    plan_or_samples : Plan or Samples
        From a Plan only ``u_at`` / ``t_at`` and ``path.evaluate`` are used.
    limits : Limits, optional
        The limits to check against; defaults to the plan's (or samples') own.
    period : float [s]
        Spacing of the verification grid (Plan input only; Samples carry theirs).
    check_jerk : bool, optional
        Check the jerk limit and u-ddot = 0 at rest. Default: only for the
        jerk-confined methods ("auto", "cj", "lp").
    rtol : float
        Allowed relative excess after subtracting the error bound.

    Returns
    -------
    Verification

    Raises
    ------
    InvalidInputError
        Not a Plan or Samples, bad period, or limits that do not fit the axes.
    """
    period = as_positive_float("verification period", period)
    rtol = float(rtol)
    if isinstance(plan_or_samples, Plan):
        plan = plan_or_samples
        method = plan.method
        lim = plan.limits if limits is None else limits
        path = plan.path
        total = plan.total_time
        _warn_if_coarse(period, total, "verification period")
        interior = np.array([u for u in plan.stops if 0.0 < u < 1.0], dtype=float)
        stop_t = [0.0, *np.atleast_1d(plan.t_at(interior)).tolist(), total]

        def position_at(tt: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            uu = np.asarray(plan.u_at(np.clip(tt, 0.0, total)), dtype=float)
            return path.evaluate(uu), uu

        return _verify_callable(position_at, path, total, stop_t, lim, method, period,
                                check_jerk, rtol)
    if isinstance(plan_or_samples, Samples):
        smp = plan_or_samples
        lim = smp.limits if limits is None else limits
        if len(smp) < 3:
            raise InvalidInputError(
                f"verify needs at least 3 samples to estimate a derivative; got {len(smp)} "
                f"(sampling period {smp.period!r} s over {smp.total_time!r} s): sample "
                f"with a period of at most {COARSE_PERIOD_FRACTION * smp.total_time:.3g} s"
            )
        _warn_if_coarse(float(smp.period), smp.total_time, "sampling period")
        return _verify_samples(smp, lim, check_jerk, rtol)
    raise InvalidInputError(
        f"verify needs a feedplan Plan or Samples; got {type(plan_or_samples).__name__}"
    )


def _warn_if_coarse(period: float, total: float, what: str) -> None:
    if period > COARSE_PERIOD_FRACTION * total:
        warnings.warn(
            f"{what} {period:.3g} s is longer than a tenth of the plan's {total:.3g} s: "
            f"peaks between samples are not seen, so a pass says little; use a period of "
            f"at most {COARSE_PERIOD_FRACTION * total:.3g} s", CoarsePeriodWarning,
            stacklevel=3)


def _limit_arrays(lim: Limits, dim: int):
    if not isinstance(lim, Limits):
        raise InvalidInputError(f"limits must be a feedplan Limits; got {type(lim).__name__}")
    lim.for_dim(dim)
    return lim.vmax, lim.acceleration(dim), lim.jerk(dim)


def _values(est, err, m: int, k: int | None) -> tuple[np.ndarray, np.ndarray]:
    """|estimate| and its bound of order m on axis k (k None: the feed, a norm)."""
    if k is None:
        return np.linalg.norm(est[m], axis=1), np.linalg.norm(err[m], axis=1)
    return np.abs(est[m][:, k]), err[m][:, k]


def _roundoff(delta: np.ndarray, h: float, m: int) -> np.ndarray:
    """2 R_m: twice the round-off of the order-m stencil with step h, per axis."""
    return 2 * _ROUND[m] * delta / h**m


@dataclass(frozen=True)
class _Frame:
    """Estimates on a set of samples: ``est[m]``, ``err[m]`` (shape (n, dim)) per order,
    times ``t``, parameters ``u`` and the parameters ``u_lo``, ``u_hi`` at the ends of
    the velocity stencil (the window whose average the velocity estimate is)."""

    est: dict[int, np.ndarray]
    err: dict[int, np.ndarray]
    t: np.ndarray
    u: np.ndarray
    u_lo: np.ndarray
    u_hi: np.ndarray


def _window_curvature(path: Any, u_lo: np.ndarray, u: np.ndarray,
                      u_hi: np.ndarray) -> np.ndarray:
    """Smallest curvature [1/mm] over each window [u_lo, u_hi]: at its ends and middle
    and on both sides of every breakpoint inside (to O(window^2) inside a piece)."""
    uu = np.concatenate([u_lo, u, u_hi])
    kappa = curvature(path.evaluate(uu, 1), path.evaluate(uu, 2)).reshape(3, -1).min(axis=0)
    bp = np.asarray(path.breakpoints, dtype=float)
    if bp.size == 0:
        return kappa
    j0 = np.searchsorted(bp, u_lo, side="left")
    j1 = np.searchsorted(bp, u_hi, side="right")
    hit = np.nonzero(j1 > j0)[0]
    if hit.size == 0:
        return kappa
    kb = np.minimum(curvature(path.evaluate(bp, 1, "left"), path.evaluate(bp, 2, "left")),
                    curvature(path.evaluate(bp, 1, "right"), path.evaluate(bp, 2, "right")))
    kappa[hit] = np.minimum(kappa[hit], np.minimum(kb[j0[hit]], kb[j1[hit] - 1]))
    for i in hit[j1[hit] - j0[hit] > 2]:
        kappa[i] = min(kappa[i], float(kb[j0[i]:j1[i]].min()))
    return kappa


def _piece_caps(path: Any) -> np.ndarray | None:
    """The per-piece feed caps [mm/s] of a path (+inf where none), or None."""
    caps = getattr(path, "feed_cap", None)
    if caps is None or not hasattr(path, "piece_index") or all(c is None for c in caps):
        return None
    return np.array([np.inf if c is None else float(c) for c in caps])


def _window_cap(path: Any, caps: np.ndarray, u_lo: np.ndarray,
                u_hi: np.ndarray) -> np.ndarray:
    """Largest feed cap [mm/s] of the pieces each window [u_lo, u_hi] touches (a joint
    counts for both of its pieces)."""
    i0 = np.asarray(path.piece_index(u_lo, "left"), dtype=int)
    i1 = np.asarray(path.piece_index(u_hi, "right"), dtype=int)
    cap = np.maximum(caps[i0], caps[i1])
    for i in np.nonzero(i1 - i0 > 1)[0]:
        cap[i] = float(caps[i0[i]:i1[i] + 1].max())
    return cap


def _peaks(
    frame: _Frame, lim: Limits, dim: int, check_jerk: bool, rtol: float,
    rnd: dict[int, np.ndarray], local: Any = None, kappa: Any = None, feed_cap: Any = None,
) -> tuple[dict[str, dict[str, Peak]], dict[str, dict[str, float]]]:
    """Peaks per quantity and axis; ``rnd[m]`` (dim,) is the stencil round-off 2 R_m;
    ``local(t0)`` -> a :class:`_Frame` on a fine grid around t0 refines each peak
    between the grid samples (Plan input). ``kappa(frame)`` gives the curvature the
    chord error is evaluated with (None: no closed-form chord error here) and
    ``feed_cap(frame)`` the largest per-piece feed cap of each window (None: no caps).

    Each quantity is a function of a frame giving (value, error bound, limit, value
    less round-off) per sample; the peak is the largest value / limit."""
    vmax, A, J = _limit_arrays(lim, dim)
    V = lim.axis_velocity(dim)
    peaks: dict[str, dict[str, Peak]] = {}
    bounds: dict[str, dict[str, float]] = {}
    r_feed = float(np.linalg.norm(rnd[1]))

    def evaluated(quantity: Any, fr: _Frame) -> list[np.ndarray]:
        val, e, L, low = quantity(fr)
        return [val, e, np.broadcast_to(np.asarray(L, dtype=float), val.shape), low,
                fr.t, fr.u]

    def peak(q: str, k: int | None, quantity: Any) -> None:
        ax = "" if k is None else axis_name(k)
        cols = evaluated(quantity, frame)
        bounds.setdefault(q, {})[ax] = float(np.median(cols[1]))
        if local is not None:
            near = local(float(frame.t[int(np.argmax(cols[0] / cols[2]))]))
            cols = [np.concatenate(c) for c in zip(cols, evaluated(quantity, near),
                                                   strict=True)]
        val, e, L, low, t, u = cols
        ratio = val / L
        i = int(np.argmax(ratio))
        cert = float(np.max(low / L))
        peaks.setdefault(q, {})[ax] = Peak(q, ax, float(val[i]), float(L[i]),
                                           float(ratio[i]), float(e[i]), cert,
                                           float(t[i]), float(u[i]), cert <= 1 + rtol)

    def axis(m: int, k: int | None, bound: float) -> Any:
        r = r_feed if k is None else float(rnd[m][k])

        def quantity(fr: _Frame):
            val, e = _values(fr.est, fr.err, m, k)
            return val, e, bound, val - r
        return quantity

    def chord(fr: _Frame):
        assert lim.period is not None  # a chord error bound comes with period (Limits)
        feed, e = _values(fr.est, fr.err, 1, None)
        kap = kappa(fr)
        val = chord_error_at_feed(kap, feed, lim.period)
        low = chord_error_at_feed(kap, np.maximum(feed - r_feed, 0.0), lim.period)
        with np.errstate(divide="ignore", invalid="ignore"):  # de/dv = 2 e / v
            eb = np.where(feed > 0, 2 * val / feed * e, 0.0)
        return val, eb, lim.chord_error, low

    def capped(fr: _Frame):
        feed, e = _values(fr.est, fr.err, 1, None)
        return feed, e, feed_cap(fr), feed - r_feed

    if vmax is not None:
        peak("feed", None, axis(1, None, vmax))
    if V is not None:
        for k in range(dim):
            peak("velocity", k, axis(1, k, V[k]))
    if A is not None:
        for k in range(dim):
            peak("acceleration", k, axis(2, k, A[k]))
    if J is not None and check_jerk:
        for k in range(dim):
            peak("jerk", k, axis(3, k, J[k]))
    if lim.chord_error is not None and kappa is not None:
        peak("chord error", None, chord)
    if feed_cap is not None:
        peak("feed cap", None, capped)
    return peaks, bounds


def _measured_chord_peak(smp: Samples, lim: Limits, delta: np.ndarray,
                         rtol: float) -> Peak:
    """The largest measured deviation of the samples' chords from their path."""
    assert lim.chord_error is not None  # measured under a chord error bound only
    dev, far = chord_deviations(smp.path, smp.u, smp.position, largest_only=True)
    k = int(np.argmax(dev))
    rnd = 2 * float(np.linalg.norm(delta))  # the rounding of the point and of the chord
    cert = float(np.max(dev) - rnd) / lim.chord_error
    return Peak("chord error", "", float(dev[k]), float(lim.chord_error),
                float(dev[k] / lim.chord_error), rnd, cert, float(smp.t[k]), float(far[k]),
                cert <= 1 + rtol)


@functools.lru_cache(maxsize=64)
def _rest_stencils(off: tuple[float, ...]) -> tuple[Any, ...]:
    """The weights of :func:`_rest_check`'s stencils at offsets ``off`` [s] (four):
    w1, w2 (on the first three), w3 (on all four), the largest |offset| and
    sum |w1|, sum |w2| (a program's stops share two sets of offsets)."""
    o = np.array(off)
    w1, w2, w3 = _fd_weights(o[:3], 1), _fd_weights(o[:3], 2), _fd_weights(o, 3)
    return (w1, w2, w3, float(np.max(np.abs(o))), np.sum(np.abs(w1)), np.sum(np.abs(w2)))


def _norm(x: np.ndarray) -> float:
    """|x| of a 1-D array: ``np.linalg.norm``'s sqrt(x . x), without its dispatch."""
    return math.sqrt(float(x.dot(x)))


def _rest_check(
    ts: float, side_positions: list[tuple[np.ndarray, np.ndarray]], u_s: float, path,
    delta: np.ndarray, check_jerk: bool,
) -> RestCheck:
    """One-sided estimates of velocity and acceleration at a rest time.

    side_positions: per side, (offsets [s] from ts, shape (4,); positions at those
    offsets, shape (4, dim)); the nearest offset first.
    """
    sigma = _norm(path.evaluate(u_s, 1)) if path is not None else 1.0
    v_max = a_max = vb_max = ab_max = 0.0
    for off, x in side_positions:
        w1, w2, w3, hmax, s1, s2 = _rest_stencils(tuple(off.tolist()))
        v = np.abs(w1 @ x[:3])
        a = np.abs(w2 @ x[:3])
        x3 = np.abs(w3 @ x)  # local third derivative, for the truncation bound
        # three-point stencils: exact for quadratics; truncation <= hmax^k |x'''| (safety 2)
        vb = 2 * hmax**2 * x3 + s1 * delta
        ab = 2 * hmax * x3 + s2 * delta
        v_max = max(v_max, _norm(v))
        a_max = max(a_max, _norm(a))
        vb_max = max(vb_max, _norm(vb))
        ab_max = max(ab_max, _norm(ab))
    ud, udb, udd, uddb = v_max / sigma, vb_max / sigma, a_max / sigma, ab_max / sigma
    ok = ud <= udb and (udd <= uddb or not check_jerk)
    return RestCheck(float(ts), float(u_s), ud, udb, udd, uddb, bool(ok))


def _verify_callable(position_at, path, total, stop_t, lim, method, period, check_jerk, rtol):
    dim = path.dim
    if check_jerk is None:
        check_jerk = jerk_confined(method)
    t = sample_times(total, period)
    x, u = position_at(t)
    du = np.diff(u)
    min_du = float(du.min()) if du.size else 0.0
    # positions on the uniform pilot grid (extended by rest outside [0, total]); it is
    # the verification grid but for its last point, so only the points that differ
    # are evaluated
    tp = np.arange(t.size) * period
    xp = x.copy()
    other = np.nonzero(tp != t)[0]
    if other.size:
        xp[other] = position_at(tp[other])[0]
    sig_max = float(np.max(np.linalg.norm(path.evaluate(u, 1), axis=1)))
    delta = POSITION_ROUNDOFF_ULPS * np.finfo(float).eps * (np.max(np.abs(x), axis=0) + sig_max)
    M = _pilot_scale(xp, period)
    orders = (1, 2, 3) if check_jerk else (1, 2)
    steps = {_QUANTITIES[m]: _choose_step(m, M[m - 1], delta, period) for m in orders}

    def estimates(tt: np.ndarray, x0: np.ndarray | None = None, u0: np.ndarray | None = None,
                  extra: Any = None) -> tuple[_Frame, tuple[np.ndarray, np.ndarray]]:
        """The estimates at ``tt``, and the positions and u at the times ``extra``
        (evaluated in the same time-law calls)."""
        est: dict[int, np.ndarray] = {}
        err: dict[int, np.ndarray] = {}
        if x0 is None or u0 is None:
            x0, u0 = position_at(tt)
        # every stencil shift i * h of every order, each distinct one once (orders with
        # equal steps share their points), all of them in one time-law call per block
        shifts = list(dict.fromkeys(i * steps[_QUANTITIES[m]] for m in orders
                                    for i in _OFFSETS[m] if i))
        shifted, shifted_u, more = _shifted_positions(position_at, tt, shifts, extra)
        window = {}
        for m in orders:
            h = steps[_QUANTITIES[m]]
            xm = {i: (x0 if i == 0 else shifted[i * h]) for i in _OFFSETS[m]}
            if m == 1:  # the window the velocity estimate averages over
                window = {"u_lo": shifted_u[-h], "u_hi": shifted_u[h]}
            d1 = _central(xm, h, m, 1)
            est[m] = d1
            err[m] = np.abs(d1 - _central(xm, h, m, 2)) + _roundoff(delta, h, m)
        return _Frame(est, err, tt, u0, **window), more

    def local(t0: float) -> _Frame:
        # REFINE_POINTS points over one grid step either side of a peak sample
        tt = np.clip(t0 + np.linspace(-period, period, REFINE_POINTS), 0.0, total)
        return estimates(tt)[0]

    # rest checks: one-sided stencils into the motion on each side of every rest time
    # (their times are evaluated with the grid's stencils: on a program of many stops,
    # one time-law call per segment instead of one per stop)
    hr = steps["acceleration"] if "acceleration" in steps else steps["feed"]
    off = np.array([0.0, 1.0, 2.0, 3.0]) * hr
    signs = [(1.0,) if i == 0 else (-1.0,) if i == len(stop_t) - 1 else (1.0, -1.0)
             for i in range(len(stop_t))]
    tr = np.concatenate([ts + sgn * off for ts, sg in zip(stop_t, signs, strict=True)
                         for sgn in sg])
    frame, (xr, ur) = estimates(t, x, u, tr)
    rnd = {m: _roundoff(delta, steps[_QUANTITIES[m]], m) for m in orders}
    caps = _piece_caps(path)
    peaks, bounds = _peaks(
        frame, lim, dim, bool(check_jerk), rtol, rnd, local,
        kappa=lambda fr: _window_curvature(path, fr.u_lo, fr.u, fr.u_hi),
        feed_cap=None if caps is None else (lambda fr: _window_cap(path, caps, fr.u_lo,
                                                                    fr.u_hi)))
    rest = []
    k = 0
    for ts, sg in zip(stop_t, signs, strict=True):
        sides = []
        for sgn in sg:
            xs, us = xr[k:k + off.size], ur[k:k + off.size]
            k += off.size
            sides.append((sgn * off, xs))
        rest.append(_rest_check(ts, sides, float(us[0]), path, delta, bool(check_jerk)))
    return _finish(peaks, steps, bounds, du, min_du, rest, lim, period, rtol, None)


def _shifted_positions(position_at, tt: np.ndarray, shifts: list[float], extra: Any = None
                       ) -> tuple[dict, dict, tuple[np.ndarray, np.ndarray]]:
    """({shift: positions at ``tt + shift``, shape (n, dim)}, {shift: u there, shape
    (n,)}, (positions, u) at the times ``extra``) from ``position_at``, called once per
    block of ``SHIFT_BLOCK`` times for all the shifts together (and the extra times in
    that block's time range): the time law is evaluated segment by segment, so one call
    for all of them costs little more than one call for one (on a long program, most of
    the cost is per segment and call)."""
    extra = np.empty(0) if extra is None else np.asarray(extra, dtype=float)
    starts = np.arange(0, max(tt.size, 1), SHIFT_BLOCK)
    block_of = np.clip(np.searchsorted(tt[starts], extra, side="right") - 1, 0,
                       starts.size - 1) if tt.size else np.zeros(extra.size, dtype=int)
    out: dict[float, np.ndarray] = {}
    out_u: dict[float, np.ndarray] = {}
    x_extra = u_extra = None
    for b, a in enumerate(starts):
        block = tt[a:a + SHIFT_BLOCK]
        mine = np.nonzero(block_of == b)[0]
        xs, us = position_at(np.concatenate([block + h for h in shifts] + [extra[mine]]))
        if x_extra is None:
            x_extra, u_extra = np.empty((extra.size, xs.shape[1])), np.empty(extra.size)
        for j, h in enumerate(shifts):
            if h not in out:
                out[h], out_u[h] = np.empty((tt.size, xs.shape[1])), np.empty(tt.size)
            out[h][a:a + block.size] = xs[j * block.size:(j + 1) * block.size]
            out_u[h][a:a + block.size] = us[j * block.size:(j + 1) * block.size]
        n = len(shifts) * block.size
        assert u_extra is not None  # set with x_extra
        x_extra[mine], u_extra[mine] = xs[n:], us[n:]
    assert x_extra is not None and u_extra is not None  # starts holds 0: one block at least
    return out, out_u, (x_extra, u_extra)


def _verify_samples(smp: Samples, lim, check_jerk, rtol):
    dim = smp.dim
    if check_jerk is None:
        check_jerk = jerk_confined(smp.method)
    t, u, x = smp.t, smp.u, smp.position
    h = float(smp.period)
    n_uni = t.size if t.size < 2 or abs((t[-1] - t[-2]) - h) <= 1e-9 * h else t.size - 1
    xu = x[:n_uni]
    du = np.diff(u)
    min_du = float(du.min()) if du.size else 0.0
    pos_err = None
    sig_max = float(np.max(np.abs(np.diff(x, axis=0)))) / max(float(np.max(np.abs(du))), 1e-300)
    if smp.path is not None:
        pos_err = float(np.max(np.abs(smp.path.evaluate(u) - x)))
        sig_max = float(np.max(np.linalg.norm(smp.path.evaluate(u, 1), axis=1)))
    delta = POSITION_ROUNDOFF_ULPS * np.finfo(float).eps * (np.max(np.abs(x), axis=0) + sig_max)
    pad = 4
    # at rest outside [0, total_time]: every grid point past the last uniform sample is
    # at the final position x[-1] (when the last step is shorter, that is the sample at
    # total_time, not the last uniform one: the plan is still moving there)
    ext = np.concatenate([np.repeat(xu[:1], pad, 0), xu, np.repeat(x[-1:], pad, 0)])
    xm = {i: ext[pad + i: pad + i + n_uni] for i in range(-pad, pad + 1)}
    est, err, rnd = {}, {}, {}
    for m in (1, 2, 3):
        d1 = _central(xm, h, m, 1)
        d2 = _central(xm, h, m, 2)
        est[m] = d1
        rnd[m] = _roundoff(delta, h, m)
        err[m] = np.abs(d1 - d2) + rnd[m]
    steps = {q: h for q in _QUANTITIES.values()}
    ue = np.concatenate([u[:1], u[:n_uni], u[-1:]])
    frame = _Frame(est, err, t[:n_uni], u[:n_uni], ue[:n_uni], ue[2:n_uni + 2])
    caps = None if smp.path is None else _piece_caps(smp.path)
    measured = smp.path is not None and lim.chord_error is not None
    peaks, bounds = _peaks(
        frame, lim, dim, bool(check_jerk), rtol, rnd,
        # without the path: the curvature of the finite differences themselves
        kappa=None if measured else (lambda fr: curvature(fr.est[1], fr.est[2])),
        feed_cap=None if caps is None else (lambda fr: _window_cap(smp.path, caps, fr.u_lo,
                                                                    fr.u_hi)))
    if measured:
        peaks["chord error"] = {"": _measured_chord_peak(smp, lim, delta, rtol)}
    rest = []
    for i, ts in enumerate(smp.stop_times):
        sides = []
        for sgn in ((1.0,) if i == 0 else (-1.0,) if i == len(smp.stop_times) - 1
                    else (1.0, -1.0)):
            # the four samples nearest ts on that side (ts itself when on the grid)
            if sgn > 0:
                j = int(np.searchsorted(t, ts - 1e-12 * max(1.0, ts), side="left"))
                idx = np.arange(j, min(j + 4, t.size))
            else:
                j = int(np.searchsorted(t, ts + 1e-12 * max(1.0, ts), side="right"))
                idx = np.arange(max(j - 4, 0), j)[::-1]
            if idx.size < 4:
                continue
            sides.append((t[idx] - ts, x[idx]))
        j0 = int(np.argmin(np.abs(t - ts)))
        rest.append(_rest_check(ts, sides, float(u[j0]), smp.path, delta, bool(check_jerk)))
    return _finish(peaks, steps, bounds, du, min_du, rest, lim, h, rtol, pos_err)


def _finish(peaks, steps, bounds, du, min_du, rest, lim, period, rtol, pos_err):
    failures = []
    for d in peaks.values():
        for p in d.values():
            if not p.ok:
                failures.append(
                    f"{p.quantity}{' on axis ' + p.axis if p.axis else ''}: peak "
                    f"{p.value:.6g} exceeds the limit {p.limit:.6g} (ratio {p.ratio:.6f}, "
                    f"error bound {p.error_bound:.2g}) at t = {p.t:.6f} s, u = {p.u:.6f}"
                )
    monotone = bool(du.size == 0 or min_du >= 0.0)
    if not monotone:
        k = int(np.argmin(du))
        failures.append(f"u decreases by {-min_du:.3g} between samples {k} and {k + 1}")
    for r in rest:
        if not r.ok:
            failures.append(
                f"not at rest at t = {r.t:.6f} s (u = {r.u:.6f}): u_dot = {r.u_dot:.3g} 1/s "
                f"(bound {r.u_dot_bound:.2g}), u_ddot = {r.u_ddot:.3g} 1/s^2 "
                f"(bound {r.u_ddot_bound:.2g})"
            )
    if pos_err is not None and pos_err > 1e-9:
        failures.append(f"sample positions are off the path by up to {pos_err:.3g} mm")
    return Verification(not failures, peaks, steps, bounds, monotone, min_du, rest, lim,
                        period, rtol, pos_err, failures)
