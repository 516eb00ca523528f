"""Grid optimizer of the jerk-confined time-optimal problem on one span, rest to rest.

A structure-agnostic numerical core: it knows nothing of arcs or switching points. The
unknowns live at stations u_0 < ... < u_n of the span [u_a, u_b]:

* a_i = u-dot^2 [1/s^2] and b_i = u-ddot [1/s^2];
* on an interior interval b is linear in u (so a is quadratic in u) and
  a_{i+1} - a_i = (b_i + b_{i+1}) du_i exactly;
* on the two **rest intervals** (the first and the last) the law is the constant
  u-dddot motion from (to) rest, u - u_0 = j t^3 / 6: b grows as (u - u_0)^(1/3),
  a as (u - u_0)^(4/3), so a_1 = 1.5 b_1 du_0, the interval's time is 3 du_0 / sqrt(a_1)
  and db/du at u_1 is b_1 / (3 du_0). A b linear in u cannot leave rest in finite time
  (a = c u^2 gives u-dot = sqrt(c) u), and its secant slope overstates db/du at u_1 by
  a factor 3, so the rest intervals need this law of their own.

Rows, all at stations (each interval uses its own side's path derivatives at a knot):

* speed caps: a_i <= the cap on u-dot^2 of the feed V, the per-axis velocity V_k, the
  chord error at the interpolation period and the piece's feed cap F
  (:func:`feedplan.speed_caps.path_sd2_cap`; at a knot each side's derivatives and at
  a joint of pieces both F, the smaller): a column bound; and the same cap at each
  interior interval's midpoint, where a = (a_i + a_{i+1}) / 2 + du_i (b_i - b_{i+1}) / 4
  (a row: without it b may zigzag on a plateau at the cap, the station rows holding
  whatever b does, and a bulges above the cap between stations);
* acceleration per axis: |x_k'' a_i + x_k' b_i| <= A_k;
* with ``dips`` (the planner's fourth try), u-dot^2 >= 0 between the stations of an
  interior interval, a_i + b_i du_i >= 0 (the middle Bernstein coefficient of the
  quadratic a; lazy: in an LP only where one of its solutions dips to a <= 0 between
  two stations);
* jerk per axis, on every interval at both of its ends e, with that interval's slope
  b' = db/du: |x_k''' a_e + 3 x_k'' b_e + x_k' b'| <= J_k / sqrt(a_e); at a rest end
  (a = b = 0) the jerk of the rest law is x_k' j with j = a_1^(3/2) / (4.5 du_0^2), a
  column bound on a_1 (with the rest law's speed and acceleration along the interval).

J a^(-1/2) is convex in a, so its tangent at a reference a_ref lies below it: with the
tangent the jerk rows become linear and *conservative* (an inner convex approximation
of the feasible set; it contains a = b = 0, so every such LP is feasible). The
objective, the station time T(a) (the sum of 2 du_i / (sqrt(a_i) + sqrt(a_{i+1})) on the
interior intervals and 3 du / sqrt(a) on the rest intervals), is convex in a. Each
iteration minimizes the linearization of T at a_ref over the inner approximation (one
LP, HiGHS), then minimizes the true T along the segment from a_ref to the LP solution
(every point of it lies in the convex inner set, so it is feasible), and re-linearizes
there. T decreases monotonically; the iteration stops when the relative decrease is
below ``tol``. A fixed point is a KKT point of the station problem (the tangent rows
have the true rows' gradients at a_ref).

Stations (``stations=None`` or an int): ``stations=None`` is ``DEFAULT_STATIONS``; in
the fourth try (``dips``) ``STATIONS_PER_CORNER`` per corner blend of a chain where that
is more (:func:`default_stations`). A coarse solve on ``COARSE_STATIONS`` stations first, then
the fine grid: the rest intervals sized from the coarse solution
(``REST_FRACTION`` of the first jerk phase, where b first peaks), graded away from them
geometrically, and in between a density of arc length plus turning angle, with every
knot of the path a station; the coarse solution is the first reference of the fine
level. An array gives the stations exactly.

LPs: HiGHS's dual simplex through ``highspy``, one model per grid with a fixed CSC
pattern (only the jerk rows' values change with the reference). Row generation: the
first LP of a grid gets the equality rows, the jerk rows of each interval end's leading
axis and the rows nearly active at the reference; violated rows are appended with their
neighbourhood. Later LPs start from the previous basis (a few pivots each). After a
coarse level the LPs carry an upper trust box a <= (1 + box) a_ref (doubled after a
full step) so that the LP's vertex stays near the reference, and after a level's first
LP a lower one, a >= (1 - lower) a_ref (``LOWER_BOX``); both shrink after a step the
line search cut short (``SHORT_STEP``). The first LP of a grid is
a cold solve whose cost grows about as n^2 (n stations); the later LPs about as n.

The final profile is scaled in time (a, b -> a / lam^2, b / lam^2, lam - 1 of the order
of HiGHS's feasibility tolerance) so that every true station row holds to round-off.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import highspy  # HiGHS directly: ranged rows, the model passed as CSC arrays
import numpy as np

from ..errors import InfeasibleError, InvalidInputError
from ..paths.primitives import Line, _Circular
from ..speed_caps import path_sd2_cap

#: first LPs of a level with the station time's gradient as the objective, each after a
#: stall (u-dot = 0 at a station) with the stalled stations' reference lowered tenfold
FIRST_TRIES = 5
#: then, where the caller asks (``relative``; the planner's last try of a span), first
#: LPs with the relative weights -1 / a_ref (from the first reference again): on
#: pcb2gcode's spans of short G64 blends the stall moved from station to station under
#: the gradient (65 of its 68 failed planning tasks); these planned 11 of 13
RELATIVE_TRIES = 5
#: stations of the default (fine) grid: DEFAULT_STATIONS; in the fourth try (``dips``)
#: STATIONS_PER_CORNER per corner blend of a chain (:func:`_corners`) where that is more,
#: up to MAX_STATIONS (:func:`default_stations`). At a fixed 301 a whole G64 chain planned
#: slower than its halves split at a joint, each with 301 of its own: pcb2gcode's 25
#: chains that only the fourth try plans whole took 126.1 s whole at 301 against 94.4 s
#: split;
#: lines 198-221 (14 corners) 2.6296 s whole at 301, 2.5712 s at 448, 2.5807 s split.
#: Per corner, not per piece: the blends of a chain of tangent arcs are no corners, and
#: arcspiral's 1,999-piece span (15 corners; every knot is a station anyway) planned
#: 0.4 % slower at 16 or 20 stations a piece (the 2,401 cap: 253.130 -> 254.133 s),
#: 253.125 s by corners.
#: Cereal (chains of up to 27 corners) 219.972 -> 217.625 s machining, plan CPU
#: 62.3 -> 69.7 s; the CamBam turtle (at most 9 corners a chain) unchanged. On every
#: span that grown count cost pcb2gcode's program 17 % more plan CPU for 1.6 % less
#: machining; in the fourth try only, its failed spans 52 -> 11 and the plan's time
#: 255.833 -> 255.048 s at the same CPU (243.3 / 253.4 s, one run each, side by side)
DEFAULT_STATIONS = 301
STATIONS_PER_CORNER = 32
#: (pcb2gcode's largest chains, 75-124 corners: 2,401 stations cost 10-13 s a span)
MAX_STATIONS = 2401
#: stations of the coarse grid solved first (placement and first reference)
COARSE_STATIONS = 61
#: relative decrease of T that ends the coarse level (its solution only places the fine
#: stations and gives the fine level its first reference)
COARSE_TOL = 1e-4
#: fewest stations: two rest intervals and at least one interior interval
MIN_STATIONS = 4
#: rest interval length as a fraction of the coarse solution's first jerk phase
REST_FRACTION = 0.3
#: geometric growth of the intervals next to a rest interval. Near rest the optimum's
#: u-ddot grows as (u - u_0)^(1/3), which b linear in u follows with an error of the
#: order of du / (u - u_0) = GRADING_RATIO - 1 on every graded interval, however many
#: stations the density gives (the loss does not fall with the station count there).
#: Measured on the suite at 301 stations (gaps to the collocation optimum): 1.15 gave
#: the cubic Bezier S-curve +0.225 % and Example 1 +0.270 %, 1.08 +0.182 % and +0.210 %
#: with 5-20 % more stations, 1.04 +0.153 % and +0.161 % with 20-45 % more
GRADING_RATIO = 1.08
#: the same growth on the coarse level, which only places the fine stations and gives
#: their first reference: there the graded stations (about ln(spacing / rest interval)
#: / ln(ratio) at each end) would otherwise be most of the coarse grid where the rest
#: estimate is small (a helix whose first rest interval was 1e-4 of the spacing had a
#: coarse grid of 349 stations at 1.08, and its first LP found no profile)
COARSE_GRADING_RATIO = 1.15
#: weight of the turning angle (against arc length) in the station density
TURNING_WEIGHT = 0.5
#: default relative decrease of T below which the iteration stops
DEFAULT_TOL = 1e-6
#: default most LPs per level
DEFAULT_MAX_ITER = 60
#: samples of the span for the station density
_DENSITY_SAMPLES = 2049
#: a station closer to a knot than this fraction of the local spacing is dropped
_KNOT_MERGE = 0.3
#: fewest station intervals of a corner blend and of the pieces beside it, where the
#: stations of the density alone failed (``corners``): a G64 blend of a tenth of a
#: millimetre between long lines is short, so the density gives it one station or none,
#: while its jerk rows need several, and the lines beside it too (with fewer, the first
#: LP of a 39-piece Cereal span found no profile with u-dot > 0 at every station; with
#: the blends alone filled, a generated chain of such blends still did). Not the
#: default: on arcspiral the filled corners left a local jerk peak between stations that
#: the uniform certificate scaling made 0.9 % of the whole span's time.
PIECE_INTERVALS = 8
#: the turning of a piece's tangent [rad] above which a varying-curvature piece is a
#: corner for PIECE_INTERVALS
CORNER_ANGLE = 0.1
#: points along a rest interval where its law is checked (caps on a_1)
_REST_SAMPLES = 33
#: points of each round of the line search's grid
_LINE_SEARCH_POINTS = 17
#: smallest accepted line-search step (below it the iteration has converged)
_MIN_STEP = 1e-12
#: HiGHS options. Pricing: none (the dual simplex's own choice was as fast as any fixed
#: one over the suite; Dantzig pricing was 2x faster on one case and 10x slower on
#: another). Primal feasibility 1e-9 (default 1e-7, absolute): the time law needs the
#: equality rows to ~1e-7 of a's scale, and a u-dot^2 plateau at a slow feed cap (a
#: G-code block at a tenth of its neighbours' F) left them 3.6e-8 off at a = 0.17
HIGHS_OPTIONS: dict[str, Any] = {"primal_feasibility_tolerance": 1e-9}
#: HiGHS's simplex strategies: its default choice (the dual simplex here), and the
#: primal simplex, run once from scratch where an LP ends without an optimal status
DEFAULT_SIMPLEX_STRATEGY = 1
RETRY_SIMPLEX_STRATEGY = 4
#: where the primal simplex ends without an optimal status too: HiGHS's interior point
#: method (with its crossover to a basis), once more from scratch. On pcb2gcode's long
#: G64 chains (78-249 pieces) both simplex runs ended 'unknown' on six first LPs of a
#: level; the interior point method solved five
RETRY_SOLVER = "ipm"
#: trust region of the LPs that start from a coarse solution: a <= (1 + box) a_ref,
#: box doubled after each full step (no lower bound: a = b = 0 stays feasible)
TRUST_BOX = 0.25
#: lower trust box of the later LPs of a level: a >= (1 - lower) a_ref (the reference is
#: the iterate, feasible for its own tangent rows, so the LP stays feasible). Without it
#: the linearized objective lets the LP's vertex drop u-dot^2 at stations that weigh
#: little in it; the line search then cuts every step short (pcb2gcode's G64 chains:
#: median step 0.34 of the LP's, a quarter of them below 0.1, 15-60 LPs a level)
LOWER_BOX = 0.5
#: the lower box after a full step grows by this factor, up to LOWER_BOX_MAX
LOWER_BOX_GROWTH = 1.5
LOWER_BOX_MAX = 0.9
#: after a step the line search cut below SHORT_STEP of the LP's, both boxes shrink by
#: BOX_SHRINK (not below BOX_FLOOR). On the 20 optimizer spans of a 300-line pcb2gcode
#: excerpt: 602 -> 425 LPs, every span's station time equal or shorter (by up to 9.5e-5
#: relative); on the suite's eleven curves the same LPs and times
SHORT_STEP = 0.5
BOX_SHRINK = 0.25
BOX_FLOOR = 1e-3
#: rows within this fraction of their bound at the reference enter the first LP
ROW_KEEP = 0.8
#: a violated row brings in every row of the stations this close to its own
ROW_NEIGHBOURS = 3
#: violation (rows normalized to bounds of order 1) above which a left-out row is added;
#: above HiGHS's own feasibility tolerance (1e-7), or round-off on rows parallel to
#: passed ones would add rows forever (the final time scaling removes what is left)
ROW_CHECK_TOL = 1e-6

_INF = float("inf")


@dataclass(frozen=True)
class StationProfile:
    """The optimized station values of one span.

    Attributes
    ----------
    u : ndarray, shape (n+1,)
        Stations, u[0] = u_a, u[-1] = u_b, increasing.
    sd2 : ndarray, shape (n+1,) [1/s^2]
        u-dot^2 at the stations; 0 at both ends.
    sdd : ndarray, shape (n+1,) [1/s^2]
        u-ddot at the stations; 0 at both ends.
    time : float [s]
        Station time: sum of 2 du / (sqrt(sd2_i) + sqrt(sd2_{i+1})) over the interior
        intervals plus 3 du / sqrt(sd2) on each rest interval (the first and the
        last, where the law is u - u_0 = j t^3 / 6; see the module docstring).
    iterations : int
        LPs solved (all levels).
    status : str
        HiGHS model status of the last LP ("optimal").
    history : tuple of float [s]
        Station time after each accepted step of the last level (non-increasing).
    """

    u: np.ndarray
    sd2: np.ndarray
    sdd: np.ndarray
    time: float
    iterations: int
    status: str
    history: tuple[float, ...]


# ---------------------------------------------------------------------------- stations
def _number(v: Any) -> float | None:
    """``v`` as a finite float, or None (a bool, a non-scalar, NaN or inf)."""
    if isinstance(v, bool) or not np.isscalar(v):
        return None
    try:
        x = float(v)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return None
    return x if np.isfinite(x) else None


def _check_options(path: Any, u_a: Any, u_b: Any, stations: Any, tol: Any,
                   max_iter: Any) -> tuple[float, float]:
    for name, v in (("u_a", u_a), ("u_b", u_b)):
        if _number(v) is None:
            raise InvalidInputError(f"{name} must be a finite number in [0, 1]; got {v!r}")
    ua, ub = float(u_a), float(u_b)
    if not (0.0 <= ua < ub <= 1.0):
        raise InvalidInputError(f"span must satisfy 0 <= u_a < u_b <= 1; got u_a = {ua!r}, "
                                f"u_b = {ub!r}")
    t = _number(tol)
    if t is None or not (0 < t < 1):
        raise InvalidInputError(f"tol must be a number in (0, 1); got {tol!r}")
    if isinstance(max_iter, bool) or not isinstance(max_iter, int | np.integer) or max_iter < 1:
        raise InvalidInputError(f"max_iter must be an integer >= 1; got {max_iter!r}")
    if stations is None:
        return ua, ub
    if isinstance(stations, bool):
        raise InvalidInputError(f"stations must be None, an integer >= {MIN_STATIONS} or an "
                                f"increasing array of u values; got {stations!r}")
    if isinstance(stations, int | np.integer):
        if stations < MIN_STATIONS:
            raise InvalidInputError(
                f"stations must be >= {MIN_STATIONS} (two rest intervals and one interior "
                f"interval); got {stations!r}")
        return ua, ub
    if isinstance(stations, str) or np.ndim(stations) != 1:
        raise InvalidInputError(f"stations must be None, an integer >= {MIN_STATIONS} or an "
                                f"increasing 1-D array of u values; got {stations!r}")
    return ua, ub


def _check_station_array(stations: Any, ua: float, ub: float) -> np.ndarray:
    try:
        u = np.asarray(stations, dtype=float)
    except (TypeError, ValueError):
        raise InvalidInputError(f"stations must be numeric; got {stations!r}") from None
    if u.size < MIN_STATIONS:
        raise InvalidInputError(f"stations must hold at least {MIN_STATIONS} values (two rest "
                                f"intervals and one interior interval); got {u.size}")
    bad = np.flatnonzero(~np.isfinite(u))
    if bad.size:
        raise InvalidInputError(f"stations must be finite; entry {int(bad[0])} is "
                                f"{float(u[bad[0]])!r}")
    step = np.flatnonzero(np.diff(u) <= 0)
    if step.size:
        i = int(step[0])
        raise InvalidInputError(f"stations must be strictly increasing; entries {i} and {i + 1} "
                                f"are {float(u[i])!r} and {float(u[i + 1])!r}")
    tol = 1e-12 * max(1.0, abs(ub))
    if abs(u[0] - ua) > tol or abs(u[-1] - ub) > tol:
        raise InvalidInputError(f"stations must start at u_a = {ua!r} and end at u_b = {ub!r}; "
                                f"got {float(u[0])!r} ... {float(u[-1])!r}")
    u = u.copy()
    u[0], u[-1] = ua, ub
    return u


def _knots(path: Any, ua: float, ub: float) -> np.ndarray:
    bp = np.asarray(getattr(path, "breakpoints", np.empty(0)), dtype=float).ravel()
    return np.unique(bp[(bp > ua) & (bp < ub)])


def default_stations(path: Any, ua: float, ub: float) -> int:
    """Stations of the fourth try's fine grid of the span [u_a, u_b]: DEFAULT_STATIONS,
    or STATIONS_PER_CORNER for each corner of a chain (:func:`_corners`) where that is
    more, at most MAX_STATIONS."""
    knots = _knots(path, ua, ub)
    if not knots.size:
        return DEFAULT_STATIONS
    corners = int(np.count_nonzero(_corners(path, np.concatenate([[ua], knots, [ub]]))))
    return int(min(MAX_STATIONS, max(DEFAULT_STATIONS, STATIONS_PER_CORNER * corners)))


def _density_cdf(path: Any, ua: float, ub: float) -> tuple[np.ndarray, np.ndarray]:
    """Samples of [u_a, u_b] and the normalized cumulative station density at them:
    arc length plus ``TURNING_WEIGHT`` of the turning angle (each normalized)."""
    x = np.linspace(ua, ub, _DENSITY_SAMPLES)
    d = path.derivatives(x)
    sig = np.linalg.norm(d[1], axis=1)
    n1 = np.einsum("ij,ij->i", d[1], d[1])
    n2 = np.einsum("ij,ij->i", d[2], d[2])
    dot = np.einsum("ij,ij->i", d[1], d[2])
    turn = np.sqrt(np.maximum(n1 * n2 - dot * dot, 0.0)) / np.maximum(n1, 1e-300)  # dθ/du
    dx = np.diff(x)
    cs = np.concatenate([[0.0], np.cumsum(0.5 * (sig[1:] + sig[:-1]) * dx)])
    ct = np.concatenate([[0.0], np.cumsum(0.5 * (turn[1:] + turn[:-1]) * dx)])
    cdf = cs / cs[-1]
    if ct[-1] > 1e-9:
        cdf = (1 - TURNING_WEIGHT) * cdf + TURNING_WEIGHT * ct / ct[-1]
    return x, cdf


def _place(path: Any, ua: float, ub: float, count: int, rest: tuple[float, float],
           corners: bool = False, ratio: float = GRADING_RATIO) -> np.ndarray:
    """``count`` stations (about; knots are added): rest intervals of the given lengths,
    intervals growing by ``ratio`` away from them up to the spacing of the density, the
    density in between, and every knot."""
    knots = _knots(path, ua, ub)
    x, cdf = _density_cdf(path, ua, ub)
    span = ub - ua
    h0 = min(rest[0], 0.25 * span)
    h1 = min(rest[1], 0.25 * span)
    m = max(count - 1, 3)
    inner = np.interp(np.linspace(0.0, 1.0, m + 1), cdf, x)  # density stations
    spacing = np.diff(inner)

    def graded(h: float, side: int) -> list[float]:
        # distances from the end: h, then steps growing geometrically until they reach
        # the density spacing there
        out = [h]
        while out[-1] < 0.5 * span:
            dist = out[-1]
            pos = ua + dist if side == 0 else ub - dist
            j = int(np.clip(np.searchsorted(inner, pos) - 1, 0, spacing.size - 1))
            step = min((ratio - 1.0) * dist, spacing[j])
            if step >= spacing[j]:
                break
            out.append(dist + step)
        return out

    left = ua + np.array(graded(h0, 0))
    right = ub - np.array(graded(h1, 1))
    lo, hi = left[-1], right[-1]
    mid = inner[(inner > lo) & (inner < hi)]
    u = np.unique(np.concatenate([[ua], left, mid, right, [ub]]))
    u = u[(u >= ua) & (u <= ub)]
    if knots.size:
        local = np.interp(knots, 0.5 * (u[1:] + u[:-1]), np.diff(u))
        keep = np.ones(u.size, dtype=bool)
        j = np.searchsorted(u, knots)
        for kk, jj, loc in zip(knots, j, local, strict=True):
            for c in (jj - 1, jj):
                if 0 < c < u.size - 1 and abs(u[c] - kk) < _KNOT_MERGE * loc:
                    keep[c] = False
        u = np.unique(np.concatenate([u[keep], knots]))
        if corners:
            u = _fill_pieces(path, u, np.concatenate([[ua], knots, [ub]]))
    if u.size < MIN_STATIONS:
        u = np.linspace(ua, ub, MIN_STATIONS)
    return u


def _fill_pieces(path: Any, u: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """``u`` with stations added evenly between consecutive ``edges`` (the span's ends
    and knots, all in ``u``) that have fewer than PIECE_INTERVALS intervals between them,
    where such an interval is a corner (:func:`_corners`) or next to one. (Arcspiral's
    blends between tangent arcs turn by nothing: filling all of its 2,002 pieces made
    16,016 stations and a slower plan.)"""
    k = np.searchsorted(u, edges)  # (exact: every edge is a station)
    short = np.flatnonzero(np.diff(k) < PIECE_INTERVALS)
    if not short.size:
        return u
    corner = _corners(path, edges)
    near = corner | np.concatenate([[False], corner[:-1]]) | np.concatenate([corner[1:], [False]])
    short = short[near[short]]
    if not short.size:
        return u
    extra = [np.linspace(edges[i], edges[i + 1], PIECE_INTERVALS + 1)[1:-1] for i in short]
    return np.unique(np.concatenate([u, *extra]))


def _corners(path: Any, edges: np.ndarray) -> np.ndarray:
    """Per interval between consecutive ``edges``: whether it is a corner, a piece whose
    curvature varies (not a line or an arc) that turns the tangent by more than
    CORNER_ANGLE between its ends (a G64 blend of a corner; a blend between tangent arcs
    turns by nearly nothing)."""
    t0 = path.derivatives(edges[:-1], "right")[1]
    t1 = path.derivatives(edges[1:], "left")[1]
    n0 = np.linalg.norm(t0, axis=1)
    n1 = np.linalg.norm(t1, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        cos = np.einsum("ij,ij->i", t0, t1) / (n0 * n1)
    turn = np.arccos(np.clip(np.nan_to_num(cos, nan=1.0), -1.0, 1.0))
    varying = ~_constant_curvature(path, 0.5 * (edges[:-1] + edges[1:]))
    return varying & (turn > CORNER_ANGLE)


def _constant_curvature(path: Any, u: np.ndarray) -> np.ndarray:
    """Per u, whether the path is a line or an arc (helix) there: the piece of a
    composite or span view that holds u, or the path itself."""
    kinds = (Line, _Circular)
    pieces = getattr(path, "pieces", None)
    if pieces is None or not hasattr(path, "piece_index"):
        return np.full(u.shape, isinstance(path, kinds))
    idx = np.asarray(path.piece_index(u), dtype=int)
    return np.array([isinstance(pieces[i], kinds) for i in idx.tolist()], dtype=bool)


def _rest_estimate(path: Any, limits: Any, ua: float, ub: float) -> tuple[float, float]:
    """Rest interval lengths [u] for the coarse grid, from the limits alone: half of the
    arc length of the pure jerk phase, u-dddot = J / |r'|, that a straight span of the
    same length would have (until A, V or half the length stops it)."""
    dim = path.dim
    J = limits.jerk(dim)
    A = limits.acceleration(dim)
    L = path.arc_length(ua, ub)
    j = float(np.min(J)) if J is not None else None
    out = []
    for u0 in (ua, ub):
        sig = float(np.linalg.norm(path.derivatives(u0, "right" if u0 == ua else "left")[1]))
        if j is None:
            out.append(1e-4 * (ub - ua))  # no jerk bound: b may rise at once
            continue
        t = (L / (2 * j)) ** (1 / 3)
        if A is not None:
            t = min(t, float(np.min(A)) / j)
        if limits.vmax is not None:
            t = min(t, float(np.sqrt(limits.vmax / j)))
        s = j * t**3 / 6
        out.append(float(np.clip(REST_FRACTION * s / max(sig, 1e-300), 1e-6 * (ub - ua),
                                 0.2 * (ub - ua))))
    return out[0], out[1]


def _rest_from_profile(u: np.ndarray, a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    """Rest interval lengths from a solved profile: ``REST_FRACTION`` of the first jerk
    phase, from u_a to the first station where u-dddot = sqrt(a) db/du falls below half
    of its value on the rest interval; likewise backwards from u_b."""
    n = u.size - 1
    du = np.diff(u)
    z = np.sqrt(np.maximum(a[:-1], 0.0)) * np.diff(b) / du  # u-dddot at interval starts
    z_end = -np.sqrt(np.maximum(a[1:], 0.0)) * np.diff(b) / du  # reversed time, at ends
    z0 = b[1] * np.sqrt(max(a[1], 0.0)) / (3 * du[0])
    z1 = -b[-2] * np.sqrt(max(a[-2], 0.0)) / (3 * du[-1])
    i = 1
    while i < n - 1 and z[i] >= 0.5 * z0:
        i += 1
    k = n - 1
    while k > 1 and z_end[k - 1] >= 0.5 * z1:
        k -= 1
    span = u[-1] - u[0]
    h0 = float(np.clip(REST_FRACTION * (u[i] - u[0]), 1e-9 * span, 0.25 * span))
    h1 = float(np.clip(REST_FRACTION * (u[-1] - u[k]), 1e-9 * span, 0.25 * span))
    return h0, h1


# ---------------------------------------------------------------------------- the model
def _rest_cap(path: Any, limits: Any, u0: float, u1: float, A: np.ndarray | None,
              J: np.ndarray | None) -> float:
    """Largest a_1 for which the rest law on [u0, u1] (constant u-dddot from rest, or
    to rest when u1 < u0) keeps the speed caps, acceleration and jerk within the bounds
    all along.

    At tau = theta t_1 the law has u = u0 + theta^3 du, u-dot = theta^2 sqrt(a_1),
    u-ddot = theta a_1 / (1.5 du), u-dddot = a_1^(3/2) / (4.5 du^2), so u-dot^2 is
    theta^4 a_1 (under the cap on u-dot^2 of feed, axis velocity, chord error and the
    piece's feed cap there), each axis's acceleration is a_1 times, its jerk a_1^(3/2)
    times, a function of theta: every point of the interval is a cap on a_1 (theta
    sampled by ``_REST_SAMPLES``). In reversed time (the last interval) u runs
    backwards: odd derivatives of r change sign.
    """
    du = abs(u1 - u0)
    sgn = 1.0 if u1 > u0 else -1.0
    side = "right" if sgn > 0 else "left"
    th = np.linspace(0.0, 1.0, _REST_SAMPLES)
    uu = np.clip(u0 + sgn * th**3 * du, min(u0, u1), max(u0, u1))
    d = path.derivatives(uu, side)
    d1, d2, d3 = sgn * d[1], d[2], sgn * d[3]
    t = th[:, None]
    cap = _INF
    with np.errstate(divide="ignore", invalid="ignore"):
        sd2 = path_sd2_cap(path, limits, uu, d, side)
        cap = min(cap, float(np.min(np.where(th > 0, sd2 / th**4, _INF))))
        if A is not None:
            ca = np.abs(d2 * t**4 + d1 * t / (1.5 * du))
            cap = min(cap, float(np.min(np.where(ca > 0, A / ca, _INF))))
        if J is not None:
            cj = np.abs(d1 / (4.5 * du * du) + d2 * 2.0 * t**3 / du + d3 * t**6)
            cap = min(cap, float(np.min(np.where(cj > 0, (J / cj) ** (2 / 3), _INF))))
    return cap


class _Model:
    """Station rows of one grid: path derivatives evaluated once, the constant part of
    the LP assembled once (CSC pattern fixed), the jerk rows' values per reference."""

    def __init__(self, path: Any, limits: Any, u: np.ndarray, slow: np.ndarray | None = None,
                 dips: bool = False):
        # ``slow`` (shape (n+1,), >= 1): per station, the bounds of its rows as those of
        # a motion slower by that factor (speed caps / slow^2 on a, acceleration
        # / slow^2, jerk / slow^3): the local tightening of :func:`reoptimize_span`;
        # ``dips``: the rows that keep u-dot^2 >= 0 between the stations (below)
        q = np.ones(u.size) if slow is None else np.asarray(slow, dtype=float)
        self.u = u
        n = u.size - 1
        self.n = n
        dim = path.dim
        du = np.diff(u)
        self.du = du
        # interval i uses dr[:, i] at its start and dl[:, i] at its end
        dr = path.derivatives(u[:-1], "right")
        dl = dr[:, 1:].copy()
        dl = np.concatenate([dl, path.derivatives(u[-1:], "left")], axis=1)
        knots = _knots(path, u[0], u[-1])
        kidx = np.flatnonzero(np.isin(u[1:-1], knots))  # interior station index - 1
        if kidx.size:
            dl[:, kidx] = path.derivatives(u[1:-1][kidx], "left")
        self.dr, self.dl = dr, dl
        A = limits.acceleration(dim)
        J = limits.jerk(dim)
        self.A, self.J = A, J
        na = n + 1
        self.na = na
        # ---- column bounds: the speed caps (feed, axis velocity, chord error, the
        # piece's feed cap; each side's derivatives at a knot, the smaller), and the
        # rest law's limits at the span ends
        speed = np.full(na, _INF)
        speed[:-1] = path_sd2_cap(path, limits, u[:-1], dr, "right")
        speed[1:] = np.minimum(speed[1:], path_sd2_cap(path, limits, u[1:], dl, "left"))
        speed = speed / q**2
        self.speed_cap = speed
        cap = speed.copy()
        # (every limit of the rest law is a cap on a_1: tightened by slow^2 alike)
        cap[1] = min(cap[1], _rest_cap(path, limits, u[0], u[1], A, J) / q[1] ** 2)
        cap[-2] = min(cap[-2], _rest_cap(path, limits, u[-1], u[-2], A, J) / q[-2] ** 2)
        cap[0] = cap[-1] = 0.0
        self.cap = cap
        self.col_lower = np.concatenate([np.zeros(na), np.full(na, -_INF)])
        self.col_upper = np.concatenate([cap, np.full(na, _INF)])
        self.col_lower[na] = self.col_upper[na] = 0.0
        self.col_lower[-1] = self.col_upper[-1] = 0.0
        # ---- rows (COO), the jerk rows last
        fac = np.ones(n)
        fac[0] = fac[-1] = 1.5  # rest law: a_1 = 1.5 b_1 du_0
        self.fac = fac
        i = np.arange(n)
        rows = [i, i, i, i]
        where = [i]  # station of each row (row generation adds rows by neighbourhood)
        cols = [i + 1, i, na + i, na + i + 1]
        vals = [np.ones(n), -np.ones(n), -fac * du, -fac * du]
        lo = [np.zeros(n)]
        hi = [np.zeros(n)]
        r0 = n
        if A is not None:
            st_r = np.arange(1, n)  # right side at every interior station
            sides = [(st_r, dr[:, 1:])]
            if kidx.size:
                sides.append((kidx + 1, dl[:, kidx]))  # left side at knots
            for st, d in sides:
                for k in range(dim):
                    ca, cb = d[2, :, k] * q[st] ** 2 / A[k], d[1, :, k] * q[st] ** 2 / A[k]
                    keep = (np.abs(ca) + np.abs(cb)) > 0
                    s, ca, cb = st[keep], ca[keep], cb[keep]
                    rr = r0 + np.arange(s.size)
                    rows += [rr, rr]
                    where.append(s)
                    cols += [s, na + s]
                    vals += [ca, cb]
                    lo.append(-np.ones(s.size))
                    hi.append(np.ones(s.size))
                    r0 += s.size
        # speed caps at the interior intervals' midpoints: a there is
        # (a_i + a_{i+1}) / 2 + du_i (b_i - b_{i+1}) / 4 (a is quadratic in u). Without
        # them b may zigzag freely on a plateau at the cap (the station rows hold
        # there whatever b does), and a bulges above the cap between stations
        mid_u = 0.5 * (u[1:-2] + u[2:-1])
        mid = (path_sd2_cap(path, limits, mid_u) / np.maximum(q[1:-2], q[2:-1]) ** 2
               if n > 2 else np.empty(0))
        self.mid_cap = mid
        iv = 1 + np.flatnonzero(np.isfinite(mid))
        if iv.size:
            # (in units of the largest such cap: coefficients of the equality rows' order)
            ref = float(np.max(mid[iv - 1]))
            c = np.full(iv.size, 1.0 / ref)
            cb = 0.25 * du[iv] * c
            rr = r0 + np.arange(iv.size)
            rows += [rr] * 4
            where.append(iv)
            cols += [iv, iv + 1, na + iv, na + iv + 1]
            vals += [0.5 * c, 0.5 * c, cb, -cb]
            lo.append(np.full(iv.size, -_INF))
            hi.append(mid[iv - 1] / ref)
            r0 += iv.size
        # u-dot^2 >= 0 between the stations of each interior interval: a is quadratic
        # there, with Bernstein coefficients a_i, a_i + b_i du_i (= a_{i+1} - b_{i+1}
        # du_i) and a_{i+1}, so the middle one >= 0 keeps it so (a sufficient condition,
        # linear and homogeneous: a = b = 0 stays feasible). Binding only where b turns
        # from < 0 to > 0 near u-dot = 0: on pcb2gcode's short G64 blends the LP's
        # vertex had u-dot > 0 at every station and dipped to u-dot^2 < 0 between two
        # (the time law's stall, 34 of its 53 failed planning tasks). The planner's
        # fourth try of a span (``dips``), so that every span its first three tries plan
        # is planned as before. Lazy rows
        # (``lazy``): a row enters an LP only once one of its solutions has u-dot^2 <= 0
        # on that interval (:meth:`dips`; a negative middle coefficient alone is no
        # stall), so an LP sequence without such a dip is the one without these rows
        lazy_from = r0
        iv = np.arange(1, n - 1) if dips else np.arange(0)
        self.dip_iv = iv
        if iv.size:
            finite = speed[np.isfinite(speed) & (speed > 0)]
            scale = 1.0 / float(np.max(finite)) if finite.size else 1.0  # (a's scale)
            rr = r0 + np.arange(iv.size)
            rows += [rr, rr]
            where.append(iv)
            cols += [iv, na + iv]
            vals += [np.full(iv.size, scale), scale * du[iv]]
            lo.append(np.zeros(iv.size))
            hi.append(np.full(iv.size, _INF))
            r0 += iv.size
        lazy_to = r0
        self.n_static_rows = r0
        self.n_static_entries = int(sum(v.size for v in vals))
        self.jerk = None
        if J is not None:
            bp_scale = 1.0 / du
            bp_scale[0] /= 3.0  # rest law: db/du at the moving end is b_1 / (3 du)
            bp_scale[-1] /= 3.0
            parts = []
            for end, d in ((0, dr), (1, dl)):
                iv = np.arange(n)
                e = iv + end
                keep = (e >= 1) & (e <= n - 1)
                iv, e = iv[keep], e[keep]
                dd = d[:, keep]
                for k in range(dim):
                    p = dd[3, :, k]
                    q3 = 3.0 * dd[2, :, k]
                    x1 = dd[1, :, k] * bp_scale[iv]
                    qi = -x1 + (q3 if end == 0 else 0.0)
                    qj = x1 + (q3 if end == 1 else 0.0)
                    big = np.maximum(np.maximum(np.abs(p), np.abs(qi)), np.abs(qj))
                    keep_k = big > 0
                    parts.append((iv[keep_k], e[keep_k], p[keep_k], qi[keep_k], qj[keep_k],
                                  J[k] / q[e[keep_k]] ** 3))
            iv, e, p, qi, qj, Jr = (np.concatenate([x[j] for x in parts]) for j in range(6))
            m = iv.size
            self.jerk = (iv, e, p, qi, qj, Jr)
            # per interval end, the axis whose row bounds b' the hardest: its rows are in
            # every LP (without a jerk row an interval's b may zigzag freely, and the LP's
            # vertex then breaks every left-out row there)
            key = 2 * iv + (e - iv)
            weight = np.abs(qj - qi) / Jr
            order = np.lexsort((-weight, key))
            first = np.ones(m, dtype=bool)
            first[1:] = key[order][1:] != key[order][:-1]
            lead = np.zeros(m, dtype=bool)
            lead[order[first]] = True
            for upper in (True, False):
                rr = r0 + np.arange(m)
                rows += [rr, rr, rr]
                where.append(e)
                cols += [e, na + iv, na + iv + 1]
                vals += [np.zeros(m)] * 3
                lo.append(np.full(m, -_INF) if upper else np.full(m, -1.5))
                hi.append(np.full(m, 1.5) if upper else np.full(m, _INF))
                r0 += m
        rows_a = np.concatenate(rows)
        self.row_station = np.concatenate(where)
        self.always = np.zeros(r0, dtype=bool)  # rows in every LP
        self.always[:n] = True  # equality rows
        self.lazy = np.zeros(r0, dtype=bool)  # rows passed only once a solution breaks them
        self.lazy[lazy_from:lazy_to] = True
        self.dip_rows = np.arange(lazy_from, lazy_to)
        if self.jerk is not None:
            self.always[r0 - 2 * m:] = np.concatenate([lead, lead])
        cols_a = np.concatenate(cols)
        self.vals = np.concatenate(vals)
        self.nrow = r0
        self.ncol = 2 * na
        self.row_lower = np.concatenate(lo)
        self.row_upper = np.concatenate(hi)
        self.perm = np.lexsort((rows_a, cols_a))
        self.index = rows_a[self.perm].astype(np.int32)
        self.start = np.searchsorted(cols_a[self.perm], np.arange(self.ncol + 1)).astype(np.int32)

    # -- the jerk rows' tangent at a_ref, normalized by J / sqrt(a_ref):
    #    (x''' a + 3 x'' b + x' b') sqrt(a_ref) / J  +-  a / (2 a_ref)  within  +-1.5
    def values(self, aref: np.ndarray) -> np.ndarray:
        vals = self.vals.copy()
        if self.jerk is not None:
            iv, e, p, qi, qj, J = self.jerk
            ae = aref[e]
            w = np.sqrt(ae) / J
            c = 0.5 / ae
            m = iv.size
            jv = np.concatenate([w * p + c, w * qi, w * qj, w * p - c, w * qi, w * qj])
            vals[vals.size - 6 * m:] = jv
        return vals[self.perm]

    def dips(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Per interval of ``dip_iv``: whether u-dot^2, quadratic in u there (a' = 2 b),
        reaches 0 or less strictly between its stations: b turns from < 0 to > 0 with
        its minimum a_i - b_i^2 du_i / (b_{i+1} - b_i) <= 0 (u-dot = 0 at a station is
        the first LPs' stall, met by their tries)."""
        i = self.dip_iv
        a0, b0, b1 = a[i], b[i], b[i + 1]
        turn = (b0 < 0) & (b1 > 0)
        low = a0 - b0 * b0 * self.du[i] / np.where(turn, b1 - b0, 1.0)
        return turn & (low <= 0)

    # -- objective and its gradient
    def time(self, a: np.ndarray) -> float:
        s = np.sqrt(np.maximum(a, 0.0))
        du = self.du
        with np.errstate(divide="ignore"):
            mid = np.sum(2.0 * du[1:-1] / (s[1:-2] + s[2:-1]))
            return float(mid + 3.0 * du[0] / s[1] + 3.0 * du[-1] / s[-2])

    def times(self, a: np.ndarray) -> np.ndarray:
        """:meth:`time` of each row of ``a``, shape (m, n+1) -> (m,)."""
        s = np.sqrt(np.maximum(a, 0.0))
        du = self.du
        with np.errstate(divide="ignore"):
            mid = (2.0 * du[1:-1]) / (s[:, 1:-2] + s[:, 2:-1])
            return mid.sum(axis=1) + 3.0 * du[0] / s[:, 1] + 3.0 * du[-1] / s[:, -2]

    def grad(self, a: np.ndarray) -> np.ndarray:
        du = self.du
        s = np.sqrt(a[1:-1])
        g = np.zeros_like(a)
        t = -du[1:-1] / (s[:-1] + s[1:]) ** 2
        g[1:-2] += t / s[:-1]
        g[2:-1] += t / s[1:]
        g[1] += -1.5 * du[0] / a[1] ** 1.5
        g[-2] += -1.5 * du[-1] / a[-2] ** 1.5
        return g

    # -- true rows (with sqrt(a), not the tangent): largest ratio to the bound per family
    def ratios(self, a: np.ndarray, b: np.ndarray) -> dict[str, float]:
        out: dict[str, float] = {}
        n = self.n
        a = np.maximum(a, 0.0)
        capped = np.isfinite(self.speed_cap[1:-1])
        if capped.any():  # (speed caps: ratio of u-dot^2 to its cap, as for the feed)
            r = float(np.max(a[1:-1][capped] / self.speed_cap[1:-1][capped]))
            if self.mid_cap.size:
                am = 0.5 * (a[1:-2] + a[2:-1]) + 0.25 * self.du[1:-1] * (b[1:-2] - b[2:-1])
                r = max(r, float(np.max(am / self.mid_cap)))
            out["speed"] = r
        if self.A is not None:
            r = 0.0
            for d, st in ((self.dr, slice(0, n)), (self.dl, slice(1, n + 1))):
                acc = d[2] * a[st, None] + d[1] * b[st, None]
                r = max(r, float(np.max(np.abs(acc) / self.A)))
            out["acceleration"] = r
        if self.J is not None:
            bp = np.diff(b) / self.du
            bp[0] /= 3.0
            bp[-1] /= 3.0
            r = 0.0
            for d, st in ((self.dr, slice(0, n)), (self.dl, slice(1, n + 1))):
                jr = d[3] * a[st, None] + 3 * d[2] * b[st, None] + d[1] * bp[:, None]
                r = max(r, float(np.max(np.abs(jr) * np.sqrt(a[st])[:, None] / self.J)))
            j0 = a[1] ** 1.5 / (4.5 * self.du[0] ** 2)
            j1 = a[-2] ** 1.5 / (4.5 * self.du[-1] ** 2)
            r = max(r, float(np.max(np.abs(self.dr[1, 0]) * j0 / self.J)),
                    float(np.max(np.abs(self.dl[1, -1]) * j1 / self.J)))
            out["jerk"] = r
        return out


class _LP:
    """HiGHS on one model, with row generation and warm starts.

    Only the rows in ``_Model.always`` and those nearly active at the reference are
    passed at first; after each solve every row is checked at the solution and the
    violated ones (with the rows of their neighbouring stations) are added to the live
    model (HiGHS keeps the basis; the new slacks are basic) until none is violated.
    The row set, its order and the basis carry over to the next LP of the model (same
    pattern, new tangent values), so later LPs start from the previous optimum.
    """

    def __init__(self, model: _Model, warm: bool = True):
        self.model = model
        self.h = highspy.Highs()
        self.h.silent()
        self.h.setOptionValue("output_flag", False)
        for key, value in HIGHS_OPTIONS.items():
            self.h.setOptionValue(key, value)
        self.warm = warm
        self.count = 0  # LPs (one per call of solve)
        self.runs = 0  # HiGHS runs (row generation rounds included)
        self.status = ""
        self.rescued = False  # (an LP solved by the interior point retry)
        self.order = np.empty(0, dtype=np.int64)  # global row ids, in HiGHS's row order
        self.basis: Any = None
        cols = np.repeat(np.arange(model.ncol), np.diff(model.start))
        self._entry_col = cols

    def _initial_rows(self, vals: np.ndarray, aref: np.ndarray, bref: np.ndarray | None
                      ) -> np.ndarray:
        mdl = self.model
        if bref is None:
            return np.flatnonzero(~mdl.lazy)
        act = self._activity(vals, np.concatenate([aref, bref]))
        up = np.isfinite(mdl.row_upper)
        lo = np.isfinite(mdl.row_lower)
        with np.errstate(invalid="ignore"):
            near = (up & (act >= mdl.row_upper - (1 - ROW_KEEP) * np.abs(mdl.row_upper))) | (
                lo & (act <= mdl.row_lower + (1 - ROW_KEEP) * np.abs(mdl.row_lower)))
        return np.flatnonzero((mdl.always | near) & ~mdl.lazy)

    def _activity(self, vals: np.ndarray, x: np.ndarray) -> np.ndarray:
        mdl = self.model
        return np.bincount(mdl.index, weights=vals * x[self._entry_col], minlength=mdl.nrow)

    def solve(self, cost_a: np.ndarray, aref: np.ndarray, bref: np.ndarray | None = None,
              box: float = _INF, lower: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """LP at the reference ``aref``; ``box`` keeps every interior a below
        (1 + box) a_ref (a trust region: the LP's vertex cannot jump far, so few left-out
        rows are violated), ``lower`` (where given) above (1 - lower) a_ref. Without
        ``lower`` a = b = 0 stays feasible; with it the reference must be feasible for
        its own tangent rows (an iterate is)."""
        mdl = self.model
        vals = mdl.values(aref)
        col_lower, col_upper = mdl.col_lower, mdl.col_upper
        na = mdl.na
        if np.isfinite(box):
            col_upper = mdl.col_upper.copy()
            col_upper[1:na - 1] = np.minimum(mdl.col_upper[1:na - 1], (1 + box) * aref[1:na - 1])
        if lower is not None:
            col_lower = mdl.col_lower.copy()
            col_lower[1:na - 1] = np.minimum((1 - lower) * aref[1:na - 1], col_upper[1:na - 1])
        if self.order.size == 0:
            self.order = self._initial_rows(vals, aref, bref)
        cost = np.zeros(mdl.ncol)
        cost[:mdl.na] = cost_a
        self.count += 1
        self._pass(cost, vals, col_lower, col_upper)
        while True:
            x = self._run()
            act = self._activity(vals, x)
            inside = np.zeros(mdl.nrow, dtype=bool)
            inside[self.order] = True
            viol = ~inside & ((act > mdl.row_upper + ROW_CHECK_TOL)
                              | (act < mdl.row_lower - ROW_CHECK_TOL))
            # (a lazy row: where the solution stalls on its interval, not by its value)
            viol[mdl.dip_rows] = ~inside[mdl.dip_rows] & mdl.dips(x[:mdl.na], x[mdl.na:])
            if not viol.any():
                return x[:mdl.na].copy(), x[mdl.na:].copy()
            # violations cluster: add every row of the stations near a violated one
            near = np.zeros(mdl.na + 2 * ROW_NEIGHBOURS + 1, dtype=bool)
            hit = mdl.row_station[viol]
            for k in range(2 * ROW_NEIGHBOURS + 1):
                near[hit + k] = True
            new = np.flatnonzero(~inside & (viol | (near[mdl.row_station + ROW_NEIGHBOURS]
                                                    & ~mdl.lazy)))
            self._add(new, vals)

    def _pass(self, cost: np.ndarray, vals: np.ndarray, col_lower: np.ndarray,
              col_upper: np.ndarray) -> None:
        mdl = self.model
        pos = np.full(mdl.nrow, -1, dtype=np.int64)
        pos[self.order] = np.arange(self.order.size)
        rid = pos[mdl.index]
        keep = rid >= 0
        lp = highspy.HighsLp()
        lp.num_col_ = mdl.ncol
        lp.num_row_ = int(self.order.size)
        lp.col_cost_ = cost
        lp.col_lower_ = col_lower
        lp.col_upper_ = col_upper
        lp.row_lower_ = mdl.row_lower[self.order]
        lp.row_upper_ = mdl.row_upper[self.order]
        lp.a_matrix_.format_ = highspy.MatrixFormat.kColwise
        lp.a_matrix_.start_ = np.searchsorted(self._entry_col[keep],
                                              np.arange(mdl.ncol + 1)).astype(np.int32)
        lp.a_matrix_.index_ = rid[keep].astype(np.int32)
        lp.a_matrix_.value_ = vals[keep]
        self.h.passModel(lp)
        if self.warm and self.basis is not None:
            self.h.setBasis(self.basis)

    def _add(self, new: np.ndarray, vals: np.ndarray) -> None:
        """Append the global rows ``new`` to the live model (row-wise)."""
        mdl = self.model
        pos = np.full(mdl.nrow, -1, dtype=np.int64)
        pos[new] = np.arange(new.size)
        rid = pos[mdl.index]
        sel = np.flatnonzero(rid >= 0)
        order = np.lexsort((self._entry_col[sel], rid[sel]))
        sel = sel[order]
        starts = np.searchsorted(rid[sel], np.arange(new.size)).astype(np.int32)
        self.h.addRows(int(new.size), mdl.row_lower[new], mdl.row_upper[new], int(sel.size),
                       starts, self._entry_col[sel].astype(np.int32), vals[sel])
        self.order = np.concatenate([self.order, new])

    def _rerun(self, option: str, value: Any, default: Any) -> Any:
        """HiGHS once more from scratch with ``option`` at ``value`` (then ``default``
        again): its model status."""
        self.h.clearSolver()
        self.h.setOptionValue(option, value)
        try:
            self.h.run()
        finally:
            self.h.setOptionValue(option, default)
        self.runs += 1
        return self.h.getModelStatus()

    def _run(self) -> np.ndarray:
        mdl = self.model
        self.h.run()
        self.runs += 1
        status = self.h.getModelStatus()
        if status != highspy.HighsModelStatus.kOptimal:
            # the dual simplex can stop without a status on a badly scaled LP (a helix
            # with 300 graded stations at a rest interval of 1e-6: 'unknown', from a
            # warm or a cold start alike); the primal simplex from scratch, once
            status = self._rerun("simplex_strategy", RETRY_SIMPLEX_STRATEGY,
                                 DEFAULT_SIMPLEX_STRATEGY)
        if status != highspy.HighsModelStatus.kOptimal:
            status = self._rerun("solver", RETRY_SOLVER, "choose")
            self.rescued = self.rescued or status == highspy.HighsModelStatus.kOptimal
        self.status = self.h.modelStatusToString(status).lower()
        if status != highspy.HighsModelStatus.kOptimal:
            raise InfeasibleError(
                f"grid optimizer: the LP on {mdl.na} stations of [{mdl.u[0]:.12g}, "
                f"{mdl.u[-1]:.12g}] ended with HiGHS status {self.status!r} (expected "
                f"'optimal')", step="lp", u=float(mdl.u[0]))
        if self.warm:
            self.basis = self.h.getBasis()
        return np.asarray(self.h.getSolution().col_value)


def _line_search(model: _Model, a: np.ndarray, d: np.ndarray) -> float:
    """argmin over t in [0, 1] of the (convex) station time at a + t d: rounds of a
    vectorized grid search, each on the two cells around the previous minimum (three
    rounds, more while the minimum sits at t = 0, down to ``_MIN_STEP``)."""
    lo, hi = 0.0, 1.0
    best = 0.0
    for k in range(64):
        t = np.linspace(lo, hi, _LINE_SEARCH_POINTS)
        tt = model.times(a[None, :] + t[:, None] * d[None, :])
        best = float(t[int(np.argmin(tt))])
        step = (hi - lo) / (_LINE_SEARCH_POINTS - 1)
        lo, hi = max(0.0, best - step), min(1.0, best + step)
        if (k >= 2 and best > 0.0) or hi < _MIN_STEP:
            break
    return best


def _iterate(model: _Model, aref: np.ndarray, tol: float, max_iter: int,
             bref: np.ndarray | None = None, relative: bool = False
             ) -> tuple[np.ndarray, np.ndarray, list[float], _LP]:
    """The sequence of LPs and line searches from the linearization point ``aref``
    (``bref``, when given, selects the rows of the first LP)."""
    lp = _LP(model)
    n = model.n
    aref = aref.copy()
    aref[0] = aref[-1] = 0.0
    floor = 1e-12 * max(float(np.max(aref)), 1e-300)
    aref[1:-1] = np.maximum(aref[1:-1], floor)
    # first LP: its solution is feasible for the true rows whatever aref is (the inner
    # set of any positive aref holds only true-feasible points)
    # (a station whose reference lies far above its neighbours' weighs little in the
    # gradient, and the LP's vertex may put u-dot = 0 there: such a station's reference
    # is lowered; where the stall only moves on, with ``relative`` the relative weights
    # -1 / a_ref follow, from the first reference, under which no station is free to stop)
    start = aref.copy()
    for k in range(FIRST_TRIES + (RELATIVE_TRIES if relative else 0)):
        if k < FIRST_TRIES:
            g = model.grad(aref)
        else:
            if k == FIRST_TRIES:
                aref = start.copy()
            g = np.zeros(aref.size)
            g[1:n] = -1.0 / aref[1:n]
        a, b = lp.solve(g / np.max(np.abs(g)), aref, bref,
                        box=TRUST_BOX if bref is not None else _INF)
        if np.all(a[1:n] > 0):
            break
        aref = np.where(a > 0, a, 0.1 * aref)
        aref[0] = aref[-1] = 0.0
    else:
        raise InfeasibleError(
            f"grid optimizer: no profile with u-dot > 0 at every station of "
            f"[{model.u[0]:.12g}, {model.u[-1]:.12g}] was found", step="lp",
            u=float(model.u[0]))
    hist = [model.time(a)]
    box = TRUST_BOX if bref is not None else _INF
    lower = LOWER_BOX
    for _ in range(max_iter - 1):
        g = model.grad(a)
        try:
            a1, b1 = lp.solve(g / np.max(np.abs(g)), a, box=box, lower=lower)
        except InfeasibleError:
            # HiGHS without an optimal status on a later LP (pcb2gcode's chains: 'unknown'
            # after the primal simplex too): the iterate in hand holds the true rows (it
            # is inside its own tangent rows), so the level ends there, not the span
            lp.status = f"stopped after {lp.count - 1} LPs: HiGHS status {lp.status!r}"
            break
        d = a1 - a
        t = _line_search(model, a, d)
        if t == 1.0:
            box *= 2.0
            lower = min(LOWER_BOX_MAX, lower * LOWER_BOX_GROWTH)
        elif t < SHORT_STEP:
            box = max(BOX_FLOOR, box * BOX_SHRINK)
            lower = max(BOX_FLOOR, lower * BOX_SHRINK)
        if t < _MIN_STEP:
            break
        a_new = a + t * d
        if np.any(a_new[1:n] <= 0):  # only at t = 1 with a vertex on a = 0
            break
        T_new = model.time(a_new)
        if T_new >= hist[-1]:
            break
        a, b = a_new, b + t * (b1 - b)
        hist.append(T_new)
        if hist[-2] - hist[-1] < tol * hist[-1]:
            break
    return a, b, hist, lp


def _polish(model: _Model, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Uniform time scaling (a, b -> a / lam^2, b / lam^2) that makes every true row hold
    to round-off: the LP's rows hold to HiGHS's feasibility tolerance only."""
    r = model.ratios(a, b)
    lam = 1.0
    for k, v in r.items():
        lam = max(lam, v ** (1 / 3) if k == "jerk" else v ** 0.5)
    if lam > 1.0:
        lam *= 1.0 + 4e-16 * model.na
        a, b = a / lam**2, b / lam**2
    return a, b


def optimize_span(path: Any, limits: Any, u_a: float = 0.0, u_b: float = 1.0, *,
                  stations: Any = None, tol: float = DEFAULT_TOL,
                  max_iter: int = DEFAULT_MAX_ITER, corners: bool = False,
                  relative: bool = False, dips: bool = False) -> StationProfile:
    """Time-optimal station profile of the span [u_a, u_b], from rest to rest.

    Parameters
    ----------
    path : Path
        Tool path r(u) [mm].
    limits : Limits
        Feed [mm/s], per-axis acceleration [mm/s^2] and jerk [mm/s^3] bounds; any may
        be None (no such row), but jerk or acceleration must be given.
    u_a, u_b : float
        The span, 0 <= u_a < u_b <= 1.
    stations : None, int or array_like, shape (n+1,)
        None: ``DEFAULT_STATIONS`` adaptive stations (with ``dips``:
        :func:`default_stations`); an int: about that many adaptive stations (the
        grading next to the rest intervals and the knots add a few; a uniform grid is
        not offered: near rest it converges as n^(-1/3) at best); an array: these
        stations exactly (strictly increasing, from u_a to u_b, at least
        ``MIN_STATIONS``).
    tol : float
        Relative decrease of the station time below which the iteration stops.
    max_iter : int
        Most LPs per level.
    corners : bool
        Give every corner blend and the pieces beside it at least PIECE_INTERVALS
        station intervals (the second try of :func:`~feedplan.planners.lp.plan_span`
        where the first fails).
    relative : bool
        Where the first LPs of a level stall under the gradient, try RELATIVE_TRIES more
        with the relative weights -1 / a_ref (the planner's third try).
    dips : bool
        Rows that keep u-dot^2 >= 0 between the stations, where an LP's solution dips
        below 0 there (the planner's fourth try; ``_Model``).

    Returns
    -------
    StationProfile

    Notes
    -----
    Knots inside the span are stations, and each interval uses its own side's
    derivatives there; this is right where r, r' and r'' are continuous (a jump of r''
    at speed is an infinite jerk: such joints are the path's ``stops`` and must end a
    span, which this function does not check).

    Raises
    ------
    InvalidInputError
        A bad option (names the option, the value and the rule).
    InfeasibleError
        An LP ended with a status other than optimal (step "lp").
    """
    ua, ub = _check_options(path, u_a, u_b, stations, tol, max_iter)
    dim = path.dim
    if limits.jerk(dim) is None and limits.acceleration(dim) is None:
        raise InvalidInputError("limits: the grid optimizer needs jmax or amax (with only a "
                                "feed bound the rest-to-rest problem has no finite optimum)")
    tol = float(tol)
    total = 0
    rescued = False
    if stations is not None and not isinstance(stations, int | np.integer):
        u = _check_station_array(stations, ua, ub)
        aref = _first_reference(path, limits, ua, ub, u)
        bref = None
    else:
        count = ((default_stations(path, ua, ub) if dips else DEFAULT_STATIONS)
                 if stations is None else int(stations))
        # coarse level: placement of the fine rest intervals and the first reference
        rest = _rest_estimate(path, limits, ua, ub)
        uc = _place(path, ua, ub, min(COARSE_STATIONS, count), rest, corners,
                    COARSE_GRADING_RATIO)
        mc = _Model(path, limits, uc, dips=dips)
        ac, bc, _, lpc = _iterate(mc, _rough(mc), max(tol, COARSE_TOL), max_iter,
                                  relative=relative)
        total += lpc.count
        rescued = lpc.rescued
        if limits.jerk(dim) is not None:
            rest = _rest_from_profile(uc, ac, bc)
        u = _place(path, ua, ub, count, rest, corners)
        aref, bref = np.interp(u, uc, ac), np.interp(u, uc, bc)
    model = _Model(path, limits, u, dips=dips)
    a, b, hist, lp = _iterate(model, aref, tol, max_iter, bref, relative)
    total += lp.count
    a, b = _polish(model, a, b)
    a[0] = a[-1] = b[0] = b[-1] = 0.0
    b = _fit_b(u, a, b)
    return StationProfile(u=u, sd2=a, sdd=b, time=model.time(a), iterations=total,
                          status=_status(lp, rescued), history=tuple(hist))


def _status(lp: _LP, rescued: bool = False) -> str:
    """The profile's status: its last LP's HiGHS status, 'stopped after N LPs: ...'
    where HiGHS ended a later LP without an optimal one, with ' after an interior point
    retry' where one of its LPs (``rescued``: one of another level's) needed it."""
    if lp.rescued or rescued:
        return f"{lp.status} after an interior point retry"
    return lp.status


#: relative residual of the rows a_{i+1} - a_i = (b_i + b_{i+1}) du_i above which b is
#: fitted to a again (``_fit_b``); the time law needs them to 1e-7 of a's scale
_ROW_FIT_RTOL = 1e-9


def _fit_b(u: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``b`` with the smallest change that makes the rows a_{i+1} - a_i = (b_i + b_{i+1})
    du_i hold on the interior intervals (i = 1 .. n-3; the end intervals are laws from
    rest), when they are off by more than ``_ROW_FIT_RTOL`` of a's scale.

    HiGHS holds rows to an absolute feasibility tolerance (1e-9); on a long span u-dot^2
    is small (2.5e-5 for 20 m at 100 mm/s) and that is more than the time law's 1e-7 of
    a's scale. The change d solves d_i + d_{i+1} = r_i: d = p + t q with p from d_1 = 0
    and the alternating null vector q, t minimizing |d| (O(n)). The certificate then
    checks the time law of (a, b) as always."""
    du = np.diff(u)
    r = np.diff(a)[1:-1] / du[1:-1] - (b[1:-2] + b[2:-1])
    scale = float(np.max(np.abs(a))) + 1e-300
    if r.size == 0 or np.max(np.abs(r) * du[1:-1]) <= _ROW_FIT_RTOL * scale:
        return b
    p = np.empty(r.size + 1)
    p[0] = 0.0
    # p_{i+1} = r_i - p_i as alternating sums: p_{k} = sum_j<k (-1)^(k-1-j) r_j
    sign = (-1.0) ** np.arange(r.size)
    p[1:] = sign * np.cumsum(r * sign)
    q = (-1.0) ** np.arange(p.size)
    d = p - (p @ q) / (q @ q) * q
    out = b.copy()
    out[1:-1] += d
    return out


def reoptimize_span(path: Any, limits: Any, profile: StationProfile, slow: Any, *,
                    tol: float = DEFAULT_TOL, max_iter: int = DEFAULT_MAX_ITER,
                    dips: bool = False) -> StationProfile:
    """The station profile again on ``profile``'s stations, each station's rows tightened
    as for a motion ``slow`` times slower there (speed caps and acceleration / slow^2,
    jerk / slow^3), from ``profile`` slowed by ``slow`` as the first reference.

    The station rows hold at the stations only; between them the continuous time law
    may ask for more (the certificate's need per interval), and a uniform time scaling
    of the whole span would pay for a local excess everywhere. Tightening where the
    need is, by that need, moves the excess into the few intervals that cause it.

    Parameters
    ----------
    profile : StationProfile
        A solved profile (its ``u`` are the stations).
    slow : array_like, shape (n+1,)
        Per station, a factor >= 1.
    tol, max_iter, dips
        As for :func:`optimize_span`.
    """
    u = np.asarray(profile.u, dtype=float)
    q = np.asarray(slow, dtype=float)
    if q.shape != u.shape or not np.all(np.isfinite(q)) or np.any(q < 1):
        raise InvalidInputError(f"slow must be finite factors >= 1, one per station (shape "
                                f"{u.shape}); got shape {q.shape}")
    model = _Model(path, limits, u, q, dips=dips)
    aref = np.asarray(profile.sd2, dtype=float) / q**2
    bref = np.asarray(profile.sdd, dtype=float) / q**2
    a, b, hist, lp = _iterate(model, aref, float(tol), max_iter, bref)
    a, b = _polish(model, a, b)
    a[0] = a[-1] = b[0] = b[-1] = 0.0
    b = _fit_b(u, a, b)
    return StationProfile(u=u, sd2=a, sdd=b, time=model.time(a),
                          iterations=profile.iterations + lp.count, status=_status(lp),
                          history=tuple(hist))


def _first_reference(path: Any, limits: Any, ua: float, ub: float, u: np.ndarray) -> np.ndarray:
    return _rough(_Model(path, limits, u))


def _rough(model: _Model) -> np.ndarray:
    """Pointwise caps as a first linearization point: feed, curvature (|x''| a <= A
    with b = 0) and the jerk of the path alone (|x'''| a^1.5 <= J with b = b' = 0),
    limited by a jerk-limited straight motion over the span's length."""
    n = model.n
    d = model.dr
    cap = np.where(np.isfinite(model.cap), model.cap, _INF)[:-1]
    with np.errstate(divide="ignore", invalid="ignore"):
        if model.A is not None:
            cap = np.minimum(cap, np.min(model.A / np.abs(d[2]), axis=1))
        if model.J is not None:
            cap = np.minimum(cap, np.min((model.J / np.abs(d[3])) ** (2 / 3), axis=1))
    sig = np.linalg.norm(d[1], axis=1)
    L = float(np.sum(0.5 * (sig[1:] + sig[:-1]) * model.du[1:])) + sig[0] * model.du[0]
    if model.J is not None:
        j = float(np.min(model.J))
        v = (L * L * j / 4) ** (1 / 3)  # peak speed of the jerk-only S-curve over L
    else:
        v = np.sqrt(float(np.min(model.A)) * L)
    cap = np.minimum(cap, (v / sig) ** 2)
    # shape: rest at both ends, a quarter-sine rise over the first and last quarter
    x = (model.u[:-1] - model.u[0]) / (model.u[-1] - model.u[0])
    shape = np.clip(np.minimum(x, 1 - x) * 4, 0.0, 1.0) ** 1.5
    out = np.zeros(n + 1)
    out[:-1] = cap * np.maximum(shape, 1e-3)
    out[0] = out[-1] = 0.0
    return out
