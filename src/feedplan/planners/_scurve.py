"""The time-optimal rest-to-rest S-curve on a straight, uniformly parametrized span.

On r(u) = p0 + u L d (|d| = 1) every axis moves in proportion, so the per-axis bounds
are bounds on u's own derivatives: u-dot <= V / L, |u-ddot| <= min_k A_k / (L |d_k|),
|u-dddot| <= min_k J_k / (L |d_k|). The time-optimal motion over a distance D under
such bounds is the classical seven-phase profile +J, [A], -J, [V], -J, [-A], +J (the
bracketed phases only when that bound is reached). FP_CJ's greedy construction finds
the same profile (every VLS is a plane there); this module writes it in closed form.
"""

from __future__ import annotations

import math

import numpy as np

from ..paths.primitives import Line
from ._view import SpanView


def ramp_durations(dv: float, a: float, j: float) -> tuple[float, float]:
    """(t_j, t_a): the jerk phases' and the constant-acceleration phase's durations [s]
    of the ramp that changes the speed by ``dv`` >= 0 from and to zero acceleration
    under |acceleration| <= a (inf allowed) and |jerk| <= j (t_a = 0 where a is not
    reached)."""
    if dv * j >= a * a:
        return a / j, dv / a - a / j
    return math.sqrt(dv / j), 0.0


def scurve_phases(D: float, v: float, a: float, j: float) -> list[tuple[int, str, float]]:
    """(sign, kind, duration) of each nonempty phase: kind "J" (u-dddot = sign j),
    "A" (u-ddot = sign a) or "V" (u-dot = v); distance D, bounds v, a, j (inf allowed
    for v and a, j finite)."""
    # the acceleration half reaching peak u-dot vp (ramp_durations from 0 to vp) covers
    # vp (2 t_j + t_a) / 2
    if np.isfinite(v):
        t_j, t_a = ramp_durations(v, a, j)
        if v * (2 * t_j + t_a) <= D:  # the feed bound is reached: cruise between halves
            return _phases(t_j, t_a, (D - v * (2 * t_j + t_a)) / v)
    # the two halves meet at the peak u-dot vp
    vp = (D * D * j / 4) ** (1 / 3)
    if vp * j >= a * a:  # the acceleration bound is reached on the way
        vp = 0.5 * a * (-a / j + np.sqrt((a / j) ** 2 + 4 * D / a))
    return _phases(*ramp_durations(vp, a, j), 0.0)


def _phases(t_j: float, t_a: float, t_v: float) -> list[tuple[int, str, float]]:
    phases = [(1, "J", t_j), (1, "A", t_a), (-1, "J", t_j), (1, "V", t_v),
              (-1, "J", t_j), (-1, "A", t_a), (1, "J", t_j)]
    return [p for p in phases if p[2] > 0]


def straight_span(path, u_a: float, u_b: float) -> np.ndarray | None:
    """r'(u) on [u_a, u_b] when the span is a straight line traversed uniformly (a
    ``Line``, or a composite's span view of one ``Line`` piece); else None."""
    one_line = isinstance(path, SpanView) and len(path.pieces) == 1 and isinstance(
        path.pieces[0], Line)
    if not (one_line or isinstance(path, Line)):
        return None
    return np.asarray(path.derivatives(0.5 * (u_a + u_b))[1], dtype=float)
