"""Corner look-ahead on a chain of lines and arcs: S-curves on the lines and arcs, a
constant u-dot through the corners between them.

A G64 chain of a G-code program (pcb2gcode's traces, a CAM pocket) is mostly lines
joined by the short quintic blends of :mod:`feedplan.blend`, here and there an arc.
The controller's classical plan for it is the look-ahead: a speed per corner, an
S-curve on each line between the speeds at its two ends. This module writes that
plan in closed form, without an optimizer:

* **Lines.** On a line piece of the span the view's parameter x moves uniformly
  (r' constant, the composite splits u by arc length), so the per-axis bounds are
  bounds on x's own derivatives: x-dot <= v (feed, per-axis velocity, the piece's
  F), |x-ddot| <= a = min_k A_k / |r'_k|, |x-dddot| <= j = min_k J_k / |r'_k|. From
  x-dot = c_0 to c_1, both with x-ddot = 0, over a distance D the time-optimal
  motion is the S-curve that rises to a peak v_p (jerk, [acceleration], jerk),
  cruises there if v_p = v, and falls (:func:`ramp_distance`, :func:`line_profile`).
* **Arcs and helices.** On a circular piece x moves uniformly too, but the curvature
  adds to each axis's acceleration and jerk terms in the speed and its rate; bounds on
  x-dot, x-ddot and x-dddot that keep every axis within its own for any motion under
  them are derived in :func:`arc_bounds`, and the piece ramps under them as a line
  does. They are conservative (they take the arc's top speed for the curvature's
  terms throughout), by ``arc_gap`` in the plan's time.
* **Corners.** The pieces between two ramp pieces (quintic blends) are crossed at
  one constant x-dot c: every axis then moves with velocity r'_k c, acceleration
  r''_k c^2 and jerk r'''_k c^3, and c is the largest value for which these and the
  speed caps hold on every point of the run (:func:`corner_caps`, sampled and
  zoomed onto the tightest point, then lowered by ``CORNER_MARGIN``). At the joint
  of a ramp piece and a corner x-ddot = 0 on both sides and the blend's r'' is its
  neighbour's (0 on a line; the blends are C2), so the axis acceleration is
  continuous there; the jerk jumps by a finite amount.
* **Look-ahead.** The speeds at the corners are lowered until every piece can change
  from the speed at its start to the speed at its end within its length: a backward
  pass from rest at the span's end, then a forward one from rest at its start
  (:func:`reach`: the highest speed a line reaches from a given one).

The plan is exact (every segment a cubic in time, :class:`._cubic_law.CubicArc`),
starts and ends at rest and keeps every bound; the caller's final guard checks it.
It is not the time-optimal plan of the chain: through a corner the optimum changes
its speed, here it is constant at the corner's tightest point. On pcb2gcode's traces,
whose corners are a few hundredths of a millimetre long, the difference is measured
in ``benchmarks/REPORT.md``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy.optimize import brentq

from ..arcs import Segment, State
from ..errors import InfeasibleError
from ..limits import Limits
from ..paths.base import Path
from ..paths.polynomial import Bezier
from ..paths.primitives import Arc, Helix, Line
from ..speed_caps import path_sd2_cap
from ._cubic_law import cubic_phase
from ._scurve import ramp_durations
from ._view import SpanView

#: samples per curved piece of the corner speed's first pass, and of each zoom
CORNER_POINTS = 33
ZOOM_POINTS = 17
ZOOM_ROUNDS = 3
#: the corner speed is this share below the least allowed speed found on the samples
#: (the least between them is lower by less than this after the zooms)
CORNER_MARGIN = 1e-4
#: the samples' inset from a piece's ends, as a share of its width
CORNER_INSET = 1e-7
#: the curved pieces a corner may hold: the quintic blends of :mod:`feedplan.blend`.
#: Not arcs and helices: a corner's one speed is its tightest point's, and a blend
#: into an arc is much tighter than the arc (on Cereal's chains of lines, blends and
#: helices such plans took 1.9-4.9 times the optimizer's). Arcs and helices are ramp
#: pieces, like lines (:func:`arc_bounds`)
BLEND_DEGREE = 5
#: a circular piece's top speed is at most this share of the speed it allows at a
#: constant feed, so that its ramps keep room in the acceleration and jerk bounds
ARC_TOP_SHARE = 0.9
#: the acceleration bounds tried for a circular piece's ramps, as shares of the largest
#: (the one that leaves the jerk no room); the one whose ramp from rest to the top speed
#: is the shortest is kept
ARC_SHARES = np.geomspace(1e-3, 1.0, 49)
#: relative tolerance of a line's distance check (round-off of the passes)
DISTANCE_RTOL = 1e-9


def applies(path: Any, u_a: float, u_b: float) -> bool:
    """Whether the span is a chain this construction plans: a span view of several
    pieces, lines at both ends, every other piece a line or a quintic blend."""
    if not isinstance(path, SpanView) or (u_a, u_b) != (0.0, 1.0) or len(path.pieces) < 2:
        return False
    pieces = path.pieces
    if not (_ramps_on(pieces[0]) and _ramps_on(pieces[-1])):
        return False
    return all(_ramps_on(p) or (isinstance(p, Bezier) and p.degree == BLEND_DEGREE)
               for p in pieces)


def _ramps_on(piece: Path) -> bool:
    """Whether the construction ramps on ``piece`` (a line, an arc or a helix: the
    pieces of constant speed and curvature) rather than crossing it at one speed."""
    return isinstance(piece, Line | Arc | Helix)


# ------------------------------------------------------------------ one line, closed form
def ramp_time(dv: float, a: float, j: float) -> float:
    """Duration [s] of the S-curve ramp that changes x-dot by ``dv`` >= 0 from and to
    x-ddot = 0 under |x-ddot| <= a (inf allowed) and |x-dddot| <= j."""
    if dv * j >= a * a:
        return dv / a + a / j
    return 2.0 * math.sqrt(dv / j)


def ramp_distance(v0: float, v1: float, a: float, j: float) -> float:
    """Distance the ramp from x-dot ``v0`` to ``v1`` covers: by the symmetry of its
    acceleration in time, its mean speed is (v0 + v1) / 2 (inf where v1 is)."""
    if math.isinf(v1):
        return math.inf
    return 0.5 * (v0 + v1) * ramp_time(abs(v1 - v0), a, j)


def reach(v0: float, D: float, a: float, j: float, vcap: float) -> float:
    """The highest x-dot <= ``vcap`` a ramp from ``v0`` reaches within distance ``D``.

    With dv the rise: where the ramp keeps below the acceleration bound (dv < a^2/j),
    D = (2 v0 + dv) sqrt(dv / j) is a depressed cubic in y = sqrt(dv),
    y^3 + 2 v0 y - D sqrt(j) = 0, with one real root (Cardano's, in a form without
    cancellation); beyond, D = (2 v0 + dv)(dv / a + a / j) / 2 is a quadratic in dv."""
    if D <= 0.0:
        return min(v0, vcap)
    if ramp_distance(v0, vcap, a, j) <= D:
        return vcap
    if math.isinf(a) or D <= ramp_distance(v0, v0 + a * a / j, a, j):
        P, S = 2.0 * v0 / 3.0, 0.5 * D * math.sqrt(j)  # y^3 + 3 P y - 2 S = 0
        w2 = (S + math.sqrt(S * S + P**3)) ** (2.0 / 3.0)
        y = 2.0 * S / (w2 + P + P * P / w2)
        dv = y * y
    else:
        B, C = a * a / j + 2.0 * v0, 2.0 * a * (v0 * a / j - D)  # dv^2 + B dv + C = 0
        dv = -2.0 * C / (B + math.sqrt(B * B - 4.0 * C))
    return min(v0 + dv, vcap)


def line_profile(v0: float, v1: float, D: float, a: float, j: float, vcap: float
                 ) -> tuple[float, float]:
    """(peak x-dot, cruise duration [s]) of the fastest motion over distance ``D`` from
    ``v0`` to ``v1`` (both at x-ddot = 0): rise to the peak, cruise where the peak is
    ``vcap``, fall. Needs ramp_distance(v0, v1) <= D (to round-off)."""
    lo = max(v0, v1)
    if math.isfinite(vcap):
        used = ramp_distance(v0, vcap, a, j) + ramp_distance(vcap, v1, a, j)
        if used <= D:
            return vcap, (D - used) / vcap

    def excess(vp: float) -> float:
        return ramp_distance(v0, vp, a, j) + ramp_distance(vp, v1, a, j) - D

    if excess(lo) >= 0.0:
        return lo, 0.0
    # every ramp of rise dv covers at least dv^1.5 / sqrt(j): a bracket from above
    hi = min(vcap, lo + (D * D * j) ** (1.0 / 3.0))
    if excess(hi) <= 0.0:
        return hi, 0.0
    return brentq(excess, lo, hi, xtol=1e-15 * hi, rtol=4 * np.finfo(float).eps), 0.0


def _ramp_phases(v_from: float, v_to: float, a: float, j: float
                 ) -> list[tuple[str, float, float, bool]]:
    """(control, x-dddot, duration, ends the ramp) of the ramp's phases."""
    dv = abs(v_to - v_from)
    if dv == 0.0:
        return []
    up = v_to > v_from
    sj = j if up else -j
    name = ("J+", "J-") if up else ("J-", "J+")
    t_j, t_a = ramp_durations(dv, a, j)
    phases = [(name[0], sj, t_j), ("A+" if up else "A-", 0.0, t_a), (name[1], -sj, t_j)]
    kept = [p for p in phases if p[2] > 0.0]
    return [(*p, m == len(kept) - 1) for m, p in enumerate(kept)]


# ------------------------------------------------------------------ the chain's bounds
def line_bounds(path: SpanView, limits: Limits, lines: list[int]
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(v, a, j) of each line piece in the view's parameter (see the module's
    docstring), each shape (len(lines),)."""
    e = path._x_edges
    mid = np.array([0.5 * (e[i] + e[i + 1]) for i in lines])
    D = path.derivatives(mid)
    v = np.sqrt(path_sd2_cap(path, limits, mid, D))
    r1 = np.abs(D[1])

    def per_u(bound: np.ndarray | None) -> np.ndarray:
        if bound is None:
            return np.full(len(lines), np.inf)
        with np.errstate(divide="ignore"):
            return np.min(np.where(r1 > 0, bound[None, :] / np.where(r1 > 0, r1, 1.0),
                                   np.inf), axis=1)

    return v, per_u(limits.acceleration(path.dim)), per_u(limits.jerk(path.dim))


def arc_bounds(path: SpanView, limits: Limits, arcs: list[int]
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                          np.ndarray]:
    """(v, a, j) of each circular piece ``arcs`` in the view's parameter, and the
    optimistic (v, a, j) of :func:`plan_span`'s ``arc_gap``; six arrays of shape
    (len(arcs),).

    On a circle of radius R with theta = theta_0 + w s (w = |dtheta| / length per mm of
    path) and a rise h per mm along the linear axis, a motion s(t) moves each axis of
    the circle's plane by x = R cos(theta) (or sin), so, with c = R w,

        |x-ddot|  = c |cos(theta) w s-dot^2 + sin(theta) s-ddot|
                 <= c sqrt(s-ddot^2 + w^2 s-dot^4),
        |x-dddot| = c |sin(theta) (s-dddot - w^2 s-dot^3) + 3 cos(theta) w s-dot s-ddot|
                 <= c sqrt((|s-dddot| + w^2 s-dot^3)^2 + 9 w^2 s-dot^2 s-ddot^2),

    and the linear axis by h s-ddot and h s-dddot. With s-dot <= v (the top speed: the
    piece's speed caps, and ``ARC_TOP_SHARE`` of what it allows at a constant feed),
    |s-ddot| <= a and |s-dddot| <= j, every axis keeps its bounds where
    a^2 + w^2 v^4 <= (A_p / c)^2 and (j + w^2 v^3)^2 + 9 w^2 v^2 a^2 <= (J_p / c)^2
    (A_p, J_p: the smaller bound of the plane's two axes), h a <= A_k and h j <= J_k:
    of the pairs (a, j) this leaves, the one of the shortest ramp from rest to v is kept
    (``ARC_SHARES``). The optimistic triple drops the curvature's terms: the top speed is
    the constant-feed one, a = min(A_p / c, A_k / h), j = min(J_p / c, J_k / h). Per-axis
    velocity bounds are taken on the whole circle (v <= V_p / c, V_k / h)."""
    e = path._x_edges
    mid = np.array([0.5 * (e[i] + e[i + 1]) for i in arcs])
    D = path.derivatives(mid)
    sigma = np.linalg.norm(D[1], axis=1)  # mm per unit of x
    v_feed = np.sqrt(path_sd2_cap(path, limits, mid, D)) * sigma
    dim = path.dim
    inf = np.full(dim, np.inf)
    A = limits.acceleration(dim)
    J = limits.jerk(dim)
    V = limits.axis_velocity(dim)
    A, V = (inf if A is None else A), (inf if V is None else V)
    assert J is not None  # (plan_span refuses a chain without jmax)
    out = np.zeros((6, len(arcs)))
    for m, i in enumerate(arcs):
        piece = path.pieces[i]
        assert isinstance(piece, Arc | Helix)
        R, dth, rise, axes = piece.circle_terms()
        length = math.hypot(R * dth, rise)
        w, c, h = abs(dth) / length, R * abs(dth) / length, abs(rise) / length
        plane = list(axes[:2])
        Ap, Jp = float(np.min(A[plane])) / c, float(np.min(J[plane])) / c
        vf = min(float(v_feed[m]), float(np.min(V[plane])) / c)
        Ak = Jk = math.inf
        if len(axes) == 3 and h > 0.0:
            k = axes[2]
            Ak, Jk, vf = float(A[k]) / h, float(J[k]) / h, min(vf, float(V[k]) / h)
        v_const = min(math.sqrt(Ap / w), (Jp / (w * w)) ** (1.0 / 3.0))
        out[3:, m] = min(vf, v_const), min(Ap, Ak), min(Jp, Jk)
        vt = min(vf, ARC_TOP_SHARE * v_const)
        a_top = min(math.sqrt(max(Ap * Ap - (w * vt * vt) ** 2, 0.0)), Ak,
                    Jp / (3.0 * w * vt) if vt > 0.0 else math.inf)
        a = a_top * ARC_SHARES
        j = np.minimum(np.sqrt(np.maximum(Jp * Jp - 9.0 * (w * vt * a) ** 2, 0.0))
                       - w * w * vt**3, Jk)
        ok = j > 0.0
        if not np.any(ok) or not vt > 0.0:
            out[:3, m] = vt, a_top, 0.0  # (no ramp fits: plan_span refuses the chain)
            continue
        times = [ramp_time(vt, float(ak), float(jk)) if good else math.inf
                 for ak, jk, good in zip(a, j, ok, strict=True)]
        best = int(np.argmin(times))
        out[:3, m] = vt, a[best], j[best]
    out /= sigma[None, :]
    return out[0], out[1], out[2], out[3], out[4], out[5]


def _allowed(path: SpanView, limits: Limits, x: np.ndarray) -> np.ndarray:
    """The largest constant x-dot at each x of a curved piece, shape (n,)."""
    D = path.derivatives(x)
    c = np.sqrt(path_sd2_cap(path, limits, x, D))
    with np.errstate(divide="ignore"):
        for order, bound, root in ((2, limits.acceleration(path.dim), np.sqrt),
                                   (3, limits.jerk(path.dim), np.cbrt)):
            if bound is not None:
                c = np.minimum(c, root(np.min(bound[None, :] / np.abs(D[order]), axis=1)))
    return c


def corner_caps(path: SpanView, limits: Limits, curved: list[int]) -> np.ndarray:
    """The largest constant x-dot on each curved piece ``curved``, shape (m,).

    Sampled at ``CORNER_POINTS`` points of each piece, then ``ZOOM_ROUNDS`` times at
    ``ZOOM_POINTS`` points between the neighbours of the tightest sample (one batch
    over every piece per round); lowered by ``CORNER_MARGIN``."""
    e = path._x_edges
    lo = np.array([e[i] for i in curved])
    hi = np.array([e[i + 1] for i in curved])
    # just inside the piece (a joint belongs to its other piece), by more than the
    # rounding of the view's x to the program's u; the speed allowed there differs from
    # the end's by far less than the margin
    inset = CORNER_INSET * (hi - lo)
    lo_in, hi_in = lo + inset, hi - inset
    best = np.full(len(curved), np.inf)
    a, b = lo_in, hi_in
    for n in (CORNER_POINTS, *([ZOOM_POINTS] * ZOOM_ROUNDS)):
        p = np.linspace(0.0, 1.0, n)
        x = a[:, None] + (b - a)[:, None] * p[None, :]
        c = _allowed(path, limits, x.ravel()).reshape(x.shape)
        k = np.argmin(c, axis=1)
        rows = np.arange(len(curved))
        best = np.minimum(best, c[rows, k])
        h = (b - a) / (n - 1)
        at = x[rows, k]
        a, b = np.maximum(at - h, lo_in), np.minimum(at + h, hi_in)
    return best * (1.0 - CORNER_MARGIN)


# ------------------------------------------------------------------ the construction
def _node_speeds(cap: np.ndarray, D: np.ndarray, a: np.ndarray, j: np.ndarray,
                 v: np.ndarray) -> np.ndarray:
    """The speeds at the nodes (rest at both ends, the corners' caps ``cap`` between
    the ramp pieces), lowered until each ramp piece can change its speed within its
    length: a backward pass from the end, a forward one from the start."""
    c = cap.copy()
    n = len(D)
    for i in range(n - 1, -1, -1):
        c[i] = min(c[i], reach(c[i + 1], D[i], a[i], j[i], v[i]))
    for i in range(n):
        c[i + 1] = min(c[i + 1], reach(c[i], D[i], a[i], j[i], v[i]))
    return c


def _chain_time(c: np.ndarray, D: np.ndarray, a: np.ndarray, j: np.ndarray, v: np.ndarray,
                corner_length: np.ndarray) -> float:
    """The duration [s] of the construction for node speeds ``c`` and the ramp pieces'
    bounds (a, j, v), without its segments: each ramp piece's rise, cruise and fall,
    each corner's length at its node's speed (``arc_gap``'s optimistic chain)."""
    total = float(np.sum(corner_length[1:-1] / np.where(corner_length[1:-1] > 0, c[1:-1],
                                                          1.0)))
    for i in range(len(D)):
        vp, cruise = line_profile(float(c[i]), float(c[i + 1]), D[i], a[i], j[i], v[i])
        total += (cruise + ramp_time(vp - float(c[i]), a[i], j[i])
                  + ramp_time(vp - float(c[i + 1]), a[i], j[i]))
    return total


def plan_span(path: Path, limits: Limits, u_a: float = 0.0, u_b: float = 1.0
              ) -> tuple[list[Segment], dict[str, Any]]:
    """The look-ahead plan of the chain [u_a, u_b] = [0, 1] of a span view.

    Returns
    -------
    segments : list of Segment
        :class:`._cubic_law.CubicArc` phases, from rest to rest.
    diagnostics : dict
        ``lines``, ``arcs`` (circular pieces) and ``corners`` (how many),
        ``corner_speed`` (the slowest corner's feed [mm/s], None without corners) and
        ``arc_gap``: the plan's time over that of the same construction with the
        circular pieces' optimistic bounds (:func:`arc_bounds`: not a plan, since it
        drops their curvature's terms), less 1; 0.0 on a chain of lines. The default
        method runs the optimizer too where it is large.

    Raises
    ------
    InfeasibleError
        The span is not such a chain (:func:`applies`), or a corner admits no speed.
    """
    if not isinstance(path, SpanView) or not applies(path, u_a, u_b):
        raise InfeasibleError("look-ahead: the span is not a chain of lines, arcs and "
                              "corners with a line or an arc at both ends",
                              step="look-ahead", u=u_a)
    if limits.jmax is None:
        raise InfeasibleError("look-ahead: needs jmax", step="look-ahead", u=u_a)
    e = path._x_edges
    ramps = [i for i, p in enumerate(path.pieces) if _ramps_on(p)]
    curved = [i for i, p in enumerate(path.pieces) if not _ramps_on(p)]
    lines = [m for m, i in enumerate(ramps) if isinstance(path.pieces[i], Line)]
    arcs = [m for m, i in enumerate(ramps) if not isinstance(path.pieces[i], Line)]
    n = len(ramps)
    v, a, j = np.zeros(n), np.zeros(n), np.zeros(n)
    if lines:
        v[lines], a[lines], j[lines] = line_bounds(path, limits, [ramps[m] for m in lines])
    v_opt, a_opt, j_opt = v.copy(), a.copy(), j.copy()
    if arcs:
        bounds = arc_bounds(path, limits, [ramps[m] for m in arcs])
        v[arcs], a[arcs], j[arcs] = bounds[:3]
        v_opt[arcs], a_opt[arcs], j_opt[arcs] = bounds[3:]
        bad = [ramps[m] for m in arcs if not j[m] > 0.0]
        if bad:
            raise InfeasibleError(f"look-ahead: the arc at x = {e[bad[0]]:.9g} leaves its "
                                  f"ramps no room in the jerk bound", step="look-ahead",
                                  u=e[bad[0]])
    piece_cap = dict(zip(curved, corner_caps(path, limits, curved), strict=True)) if curved \
        else {}
    # node i: between ramp piece i - 1 and ramp piece i (0 and n: rest at the span's ends)
    cap, cap_opt, corner_length = np.zeros(n + 1), np.zeros(n + 1), np.zeros(n + 1)
    for i in range(1, n):
        run = range(ramps[i - 1] + 1, ramps[i])
        corner = [piece_cap[k] for k in run]
        c = min([v[i - 1], v[i], *corner])
        if not c > 0.0:
            raise InfeasibleError(f"look-ahead: no positive speed through the corner at "
                                  f"x = {e[ramps[i]]:.9g}", step="look-ahead", u=e[ramps[i]])
        cap[i], cap_opt[i] = c, min([v_opt[i - 1], v_opt[i], *corner])
        corner_length[i] = e[ramps[i]] - e[ramps[i - 1] + 1]
    D = np.array([e[i + 1] - e[i] for i in ramps])
    c = _node_speeds(cap, D, a, j, v)
    segs: list[Segment] = []
    t = 0.0
    st = State(0.0, 0.0, 0.0)
    for i, piece in enumerate(ramps):
        if i > 0 and piece > ramps[i - 1] + 1:  # the corner's constant speed
            x0, x1 = e[ramps[i - 1] + 1], e[piece]
            g = cubic_phase(path, "C", t, State(x0, c[i], 0.0), (x1 - x0) / c[i], 0.0,
                            end_u=x1, end_w=0.0)
            segs.append(g)
            t = g.t_end
        st = State(e[piece], c[i], 0.0)
        v0, v1 = float(c[i]), float(c[i + 1])
        if ramp_distance(v0, v1, a[i], j[i]) > D[i] * (1 + DISTANCE_RTOL):
            raise InfeasibleError(f"look-ahead: the piece at x = {e[piece]:.9g} cannot "
                                  f"change its speed from {v0:.9g} to {v1:.9g} within its "
                                  f"length (the passes' round-off)", step="look-ahead",
                                  u=e[piece])
        vp, cruise = line_profile(v0, v1, D[i], a[i], j[i], v[i])
        phases = _ramp_phases(v0, vp, a[i], j[i])
        if cruise > 0.0:
            phases.append(("V", 0.0, cruise, True))
        phases += _ramp_phases(vp, v1, a[i], j[i])
        for m, (name, z, dur, w_zero) in enumerate(phases):
            last = m == len(phases) - 1
            g = cubic_phase(path, name, t, st, dur, z, end_u=e[piece + 1] if last else None,
                            end_w=0.0 if w_zero else None)
            segs.append(g)
            t, st = g.t_end, g.end
    arc_gap = 0.0
    if arcs:  # (the plan's own time against the optimistic bounds' chain)
        c_opt = _node_speeds(cap_opt, D, a_opt, j_opt, v_opt)
        arc_gap = t / _chain_time(c_opt, D, a_opt, j_opt, v_opt, corner_length) - 1.0
    speeds = [float(c[i]) for i in range(1, n) if ramps[i] > ramps[i - 1] + 1]
    scale = float(np.linalg.norm(path.derivatives(np.array([e[ramps[0]] + 0.5 * D[0]]))[1]))
    corner_speed = min(speeds) * scale if speeds else None
    return segs, {"lines": len(lines), "arcs": len(arcs), "corners": len(speeds),
                  "corner_speed": corner_speed, "arc_gap": float(arc_gap)}
