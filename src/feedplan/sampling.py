"""Interpolation points of a plan at a fixed sampling period (paper section 4.2).

The paper computes the k-th interpolation point u_k from u_{k-1} by solving
T = integral_{u_{k-1}}^{u_k} du / u-dot. Every segment of a :class:`~feedplan.plan.Plan`
carries its time law in closed form (a jerk or acceleration arc is a polynomial in
time on its control axis, inverted through x_k(u); a speed arc is linear in arc
length), so u_k = u(k T) is evaluated directly, without accumulating the error of
a step-by-step solve. Axis kinematics then follow from the phase-space formulas of
:mod:`feedplan.kinematics`.

Time grid rule: t_k = k T for k = 0, 1, ..., floor(total_time / T). If total_time
is not a multiple of T, the end point t = total_time is appended as a last, shorter
step, so the last sample always lands exactly at the end of the plan. A grid point
within ``END_SNAP_RTOL * T`` of the end is replaced by total_time (round-off of the
division, not a shorter step).

The result, :class:`~feedplan.export.Samples`, is defined with its file formats in
:mod:`feedplan.export`.
"""

from __future__ import annotations

import numpy as np

from ._validate import as_positive_float
from .errors import InvalidInputError
from .export import Samples
from .kinematics import kinematics_at
from .plan import Plan

#: A grid point closer than this fraction of T to the end is the end (division round-off).
END_SNAP_RTOL = 1e-9

#: Most samples one call may produce (a guard against a mistyped period).
MAX_SAMPLES = 200_000_000


def sample_times(total_time: float, period: float) -> np.ndarray:
    """The sample grid k * period, k = 0..floor(total_time / period), plus the end.

    Returns
    -------
    ndarray, shape (n,) [s]
        Starts at 0, ends exactly at ``total_time``.
    """
    n = int(np.floor(total_time / period * (1 + 1e-15)))
    if n + 2 > MAX_SAMPLES:
        raise InvalidInputError(
            f"period {period!r} s gives {n + 1} samples over {total_time!r} s; "
            f"at most {MAX_SAMPLES} are allowed"
        )
    t = np.arange(n + 1, dtype=float) * period
    if total_time - t[-1] <= END_SNAP_RTOL * period:
        t[-1] = total_time
        if t.size > 1 and t[-1] <= t[-2]:  # pragma: no cover - guarded by the snap rule
            t = t[:-1]
            t[-1] = total_time
    else:
        t = np.append(t, total_time)
    return t


def sample(plan: Plan, period: float = 1e-3) -> Samples:
    """Interpolation points and axis kinematics of ``plan`` at the sampling period.

    Parameters
    ----------
    plan : Plan
        A plan from either planner (or built by hand from segments).
    period : float [s]
        Sampling period T > 0.

    Returns
    -------
    Samples
        ``t`` = k T (k = 0, 1, ...) with total_time appended when it is not a multiple
        of T; ``u`` with plan.t_at(u_k) = t_k; positions on the path; velocities,
        accelerations and jerks from the closed-form time law.

    Raises
    ------
    InvalidInputError
        ``period`` not a finite number > 0, or not a Plan.
    """
    if not isinstance(plan, Plan):
        raise InvalidInputError(f"plan must be a feedplan Plan; got {type(plan).__name__}")
    period = as_positive_float("sampling period", period)
    t = sample_times(plan.total_time, period)
    u, _, _, _, pos, vel, acc, jerk, feed = kinematics_at(plan, t)
    return Samples(
        t=t, u=u, position=pos, velocity=vel, acceleration=acc, jerk=jerk, feed=feed,
        period=period, stop_times=stop_times(plan), method=plan.method,
        limits=plan.limits, path=plan.path,
    )


def stop_times(plan: Plan) -> tuple[float, ...]:
    """Times [s] at which ``plan`` is at rest: 0, each interior stop, total_time."""
    interior = [float(u) for u in plan.stops if 0.0 < float(u) < 1.0]
    times = [0.0]
    if interior:
        times.extend(float(x) for x in np.atleast_1d(plan.t_at(np.array(interior))))
    times.append(plan.total_time)
    return tuple(times)
