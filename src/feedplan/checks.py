"""The sampled check of a plan's segments against a list of bounds.

Each segment is sampled densely in time on its closed form (its interior: at an end
on a VSC1 passage u-dddot is 0/0), u must not decrease between samples, and every
:class:`~feedplan.constraints.Constraint`'s worst ratio must stay within
``1 + GUARD_RTOL``. The driver's final guard runs it on every span with the bounds
of the limits (:func:`~feedplan.constraints.constraints_of`); :func:`check_segments`
runs it on any segments with any bounds, a caller's own among them::

    bounds = constraints_of(plan.limits, plan.path, jerk_confined(plan.method))
    check_segments(plan.path, plan.segments, [*bounds, SlowZone()])
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from ._batched.table import SegmentTable
from .constraints import Constraint
from .errors import InfeasibleError
from .kinematics import SampleKinematics
from .paths.base import Path
from .tolerances import GUARD_RTOL

#: Samples per segment: this many over the whole span, in proportion to the segment's
#: share of the span's u-range, within [SAMPLES_MIN, SAMPLES_MAX].
SAMPLES_PER_SPAN = 2000
SAMPLES_MIN = 17
SAMPLES_MAX = 2001


@dataclass(frozen=True)
class Violation:
    """The first breach the sampled check finds: what (the refusal's text) and where
    (the u where its segment starts, in the checked path's parameter)."""

    why: str
    u: float


def find_violation(path: Path, segments: Sequence, constraints: Sequence[Constraint],
                   u_a: float, u_b: float,
                   to_u: Callable[[float], float] | None = None) -> Violation | None:
    """The first violation on ``segments`` (a plan of [u_a, u_b] on ``path``) of u
    increasing or of one of ``constraints`` (in their order), or None.

    Every segment's samples are evaluated in one batch (the segments' closed forms by
    :class:`~feedplan._batched.table.SegmentTable`, the path's derivatives and each
    bound's ratios once); the segments are then judged in time order, each on u first
    and then on the bounds in their order, so the violation reported is the first one a
    segment-by-segment check meets.

    ``to_u`` maps ``path``'s parameter to the one the text reports (a span view's to
    its program's).
    """
    U = to_u or (lambda x: x)
    live = [g for g in segments if g.duration > 0]
    if not live:
        return None
    times = []
    for g in live:
        frac = abs(g.u_end - g.u_start) / max(u_b - u_a, 1e-300)
        n = int(np.clip(SAMPLES_PER_SPAN * frac, SAMPLES_MIN, SAMPLES_MAX))
        times.append(g.t_start + g.duration * np.linspace(1e-4, 1 - 1e-4, n))
    counts = np.array([t.size for t in times])
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    idx = np.repeat(np.arange(len(live)), counts)
    u, sd, w, z = SegmentTable(live).state(idx, np.concatenate(times))
    step = np.diff(u)
    step[starts[1:] - 1] = 0.0  # (between two segments)
    decreasing = np.zeros(len(live), dtype=bool)
    decreasing[idx[1:][step < -1e-12]] = True
    worst, breaks = [], []  # per bound: each segment's worst ratio, whether it breaks it
    with np.errstate(invalid="ignore", over="ignore"):
        kin = SampleKinematics.of(path, u, sd, w, z)
        for c in constraints:
            r = np.fmax.reduceat(np.asarray(c.ratios(path, kin), dtype=float), starts)
            r = np.where(np.isnan(r), np.inf, r)  # (no finite ratio on the segment)
            worst.append(r)
            breaks.append(~np.isfinite(r) | (r > 1 + GUARD_RTOL))
    bad = decreasing | np.logical_or.reduce(breaks) if breaks else decreasing
    if not bad.any():
        return None
    i = int(np.argmax(bad))
    g = live[i]
    if decreasing[i]:
        return Violation(f"u decreases inside {g.control}", g.u_start)
    k = next(k for k, b in enumerate(breaks) if b[i])
    return Violation(f"{constraints[k].name} reaches {worst[k][i]:.6g} x its bound on "
                     f"{g.control} at u in [{U(g.u_start):.6g}, {U(g.u_end):.6g}]", g.u_start)


def check_segments(path: Path, segments: Sequence, constraints: Sequence[Constraint],
                   u_a: float | None = None, u_b: float | None = None) -> None:
    """Raise :class:`~feedplan.errors.InfeasibleError` (step ``"sampled check"``) where
    ``segments`` break a bound of ``constraints`` or u decreases.

    Parameters
    ----------
    path : Path
        The path the segments move on (a plan's ``path``).
    segments : sequence of Segment
        In time order (a plan's ``segments``, or one span's).
    constraints : sequence of Constraint
        The bounds, checked in this order; the limits' own are
        ``constraints_of(limits, path, jerk_confined)``.
    u_a, u_b : float, optional
        The u-range the segments cover (they share out the samples); by default the
        first segment's start and the last one's end.
    """
    if not segments:
        return
    a = segments[0].u_start if u_a is None else u_a
    b = segments[-1].u_end if u_b is None else u_b
    v = find_violation(path, segments, constraints, a, b)
    if v is not None:
        raise InfeasibleError(f"refusing the plan of [{a:.6g}, {b:.6g}]: {v.why}",
                              step="sampled check", u=v.u)
