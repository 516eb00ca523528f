"""Corner blending: C^2 transition curves within a tolerance of each joint.

A joint of a tool path that is not C^2 in the combined parameter of a
:class:`~feedplan.paths.composite.Composite` (a sharp corner, where the tangent
turns, or a curvature jump between tangent pieces) forces the feed to zero there:
at a corner the velocity direction jumps, at a curvature jump the acceleration
jumps, so the jerk is unbounded at any nonzero feed. ``blend_joints`` replaces each
such joint by a transition curve, like LinuxCNC's ``G64 P<tol>``:

* both neighbours are trimmed by the same arc length d, and the gap is closed by a
  **quintic Bezier curve** whose position, first and second derivatives match the
  trimmed neighbours at both ends *in the combined parameter* of the composite
  (which splits u by arc length: piece i has width L_i / L, so its combined
  derivatives are r_i^(k) (L / L_i)^k). With g1 = r'/L_piece and g2 = r''/L_piece^2
  at the trimmed end of a neighbour, the quintic of length L_q needs
  q'(end) = L_q g1 and q''(end) = L_q^2 g2; L_q is found by a fixed-point
  iteration on the quintic's own arc length. The composite is then C^2 at both
  new joints, so the planners need not stop there.
* d starts at min(tol, 0.4 L_left, 0.4 L_right) and shrinks until every point of
  the transition lies within ``tol`` of the original joint point (the whole
  transition stays inside the ball of radius tol around the corner, hence within
  tol of the programmed path).

Why a quintic Bezier: it is the lowest-degree polynomial that can meet the six
conditions (position, first and second derivative at both ends) that C^2 needs;
it is a polynomial, so the planners get exact derivatives up to order 3 (and a
bounded jerk arc through it); its convex-hull property keeps it inside the
corner; and it has a closed form, unlike a clothoid (Fresnel integrals) while a
circular fillet would only be G^1 (its curvature jumps at both ends, which is
exactly what forces the stop). Joints at the ends of a cutting pass (next to a
rapid) are not blended: the tool rests there anyway. Nor are joints where the feed
cap (the F word) changes: :func:`feedplan.programs.plan_program` plans each span
under its smallest cap, so merging two spans of different caps would slow the
faster one down.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ._validate import as_positive_float
from .errors import InvalidInputError
from .paths.base import Path, continuity_order
from .paths.bspline import BSpline
from .paths.polynomial import Bezier
from .paths.primitives import PLANE_AXES, Helix, Line

#: Largest share of a piece's length one blend may trim (two blends never overlap).
MAX_TRIM_FRACTION = 0.4
#: Joints turning by more than this (rad) are not blended: at a reversal (180 degrees)
#: both trimmed ends meet at one point and no transition exists; the tool stops there,
#: as in LinuxCNC.
MAX_BLEND_TURN = math.pi - 1e-3
#: A transition whose tightest radius of curvature is below this share of its
#: tolerance is not made; the joint stays a stop. Such a transition (a sharp corner
#: next to a very short move, where the trim is limited by MAX_TRIM_FRACTION of it)
#: would be crossed at a near-zero feed anyway, and its extreme curvature change is
#: what the planners cannot resolve. LinuxCNC likewise skips a blend slower than
#: stopping.
MIN_RADIUS_FRACTION = 0.05
#: Relative tolerance of the fixed point L_q = length(q(L_q)).
LENGTH_FIXED_POINT_RTOL = 1e-14

_GL_X, _GL_W = np.polynomial.legendre.leggauss(48)
_GL_U = 0.5 * (_GL_X + 1.0)
_GL_W = 0.5 * _GL_W


#: the degree-4 Bernstein basis at the Gauss-Legendre nodes, shape (48, 5)
_GL_B = np.stack([(1 - _GL_U) ** 4, 4 * _GL_U * (1 - _GL_U) ** 3,
                  6 * _GL_U**2 * (1 - _GL_U) ** 2, 4 * _GL_U**3 * (1 - _GL_U), _GL_U**4], axis=1)


def _bezier_length(ctrl: np.ndarray) -> float:
    d = 5.0 * (ctrl[1:] - ctrl[:-1])  # hodograph control points (degree 4)
    vel = _GL_B @ d
    return float(_GL_W @ np.sqrt(np.einsum("ij,ij->i", vel, vel)))


def _min_radius(ctrl: np.ndarray, n: int = 129) -> float:
    """Smallest radius of curvature [mm] of the quintic with control points ``ctrl``."""
    from math import comb

    u = np.linspace(0.0, 1.0, n)[:, None]
    d1 = 5.0 * np.diff(ctrl, axis=0)
    d2 = 4.0 * np.diff(d1, axis=0)
    r1 = sum(comb(4, i) * u**i * (1 - u) ** (4 - i) * d1[i][None, :] for i in range(5))
    r2 = sum(comb(3, i) * u**i * (1 - u) ** (3 - i) * d2[i][None, :] for i in range(4))
    n1 = np.einsum("ij,ij->i", r1, r1)
    cross2 = np.maximum(n1 * np.einsum("ij,ij->i", r2, r2) - np.einsum("ij,ij->i", r1, r2) ** 2,
                        0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        kappa = np.sqrt(cross2) / n1**1.5
    k = float(np.nanmax(kappa)) if np.any(np.isfinite(kappa)) else np.inf
    return np.inf if k == 0 else 1.0 / k


def _bezier_points(ctrl: np.ndarray, n: int = 65) -> np.ndarray:
    u = np.linspace(0.0, 1.0, n)[:, None]
    from math import comb

    pts = sum(comb(5, i) * u**i * (1 - u) ** (5 - i) * ctrl[i][None, :] for i in range(6))
    assert isinstance(pts, np.ndarray)  # six terms: never the 0 of an empty sum
    return pts


def quintic_transition(p0: np.ndarray, g1a: np.ndarray, g2a: np.ndarray, p1: np.ndarray,
                       g1b: np.ndarray, g2b: np.ndarray) -> np.ndarray | None:
    """Control points (6, dim) of the quintic joining two length-normalized end jets.

    Parameters
    ----------
    p0, p1 : ndarray, shape (dim,) [mm]
        Start and end points.
    g1a, g2a, g1b, g2b : ndarray, shape (dim,)
        r'/L and r''/L^2 of the incoming piece at p0 and of the outgoing piece at p1
        (L the piece's length): the derivatives per unit of the combined parameter
        divided by the total length.

    Returns
    -------
    ndarray, shape (6, dim), or None
        Bezier control points with q'(0) = L_q g1a, q''(0) = L_q^2 g2a, q'(1) = L_q g1b,
        q''(1) = L_q^2 g2b, L_q the curve's own length (fixed point); None when no
        such L_q exists (the ends' speeds differ too much from the mean for a quintic).
    """

    def ctrl(L: float) -> np.ndarray:
        d0, a0, d1, a1 = L * g1a, L * L * g2a, L * g1b, L * L * g2b
        return np.array([p0, p0 + d0 / 5, p0 + 2 * d0 / 5 + a0 / 20,
                         p1 - 2 * d1 / 5 + a1 / 20, p1 - d1 / 5, p1])

    chord = float(np.linalg.norm(p1 - p0))
    L = chord
    f_prev = None
    L_prev = None
    for _ in range(100):
        f = _bezier_length(ctrl(L)) - L
        if abs(f) <= LENGTH_FIXED_POINT_RTOL * L:
            return ctrl(L)
        if f_prev is not None and f != f_prev:
            assert L_prev is not None  # set with f_prev
            L_new = L - f * (L - L_prev) / (f - f_prev)  # secant
        else:
            L_new = L + f
        L_prev, f_prev = L, f
        L = L_new
        if not (1e-3 * chord < L < 1e3 * chord):
            break
    return None


def geometric_transition(p0: np.ndarray, g1a: np.ndarray, g2a: np.ndarray, p1: np.ndarray,
                         g1b: np.ndarray, g2b: np.ndarray) -> np.ndarray:
    """The G^2 fallback: the quintic matching unit tangents and curvature vectors.

    Used where :func:`quintic_transition` has no solution (a neighbour whose
    parametric speed departs far from its mean, as NURBS blocks can). The joints of
    the transition are then curvature continuous but not C^2 in the combined
    parameter, so the planners still stop there.
    """

    def unit_jet(g1: np.ndarray, g2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        n1 = float(np.linalg.norm(g1))
        t = g1 / n1
        return t, (g2 - (g2 @ t) * t) / n1**2

    ta, ka = unit_jet(g1a, g2a)
    tb, kb = unit_jet(g1b, g2b)
    L = float(np.linalg.norm(p1 - p0))
    d0, a0, d1, a1 = L * ta, L * L * ka, L * tb, L * L * kb
    return np.array([p0, p0 + d0 / 5, p0 + 2 * d0 / 5 + a0 / 20,
                     p1 - 2 * d1 / 5 + a1 / 20, p1 - d1 / 5, p1])


def _transition(*jets: np.ndarray) -> np.ndarray:
    ctrl = quintic_transition(*jets)
    return geometric_transition(*jets) if ctrl is None else ctrl


# ------------------------------------------------------------------ trimming pieces
def trim(path: Path, v0: float, v1: float) -> Path:
    """The part of ``path`` on [v0, v1] as a path of the same family on [0, 1]."""
    if not 0.0 <= v0 < v1 <= 1.0:
        raise InvalidInputError(f"trim needs 0 <= v0 < v1 <= 1; got {v0!r}, {v1!r}")
    if v0 == 0.0 and v1 == 1.0:
        return path
    if isinstance(path, Line):
        return Line(path.evaluate(v0), path.evaluate(v1))
    if isinstance(path, Helix):
        c = path.center.copy()
        axial = PLANE_AXES[path.plane][2]
        c[axial] += path.pitch * path.turns * v0
        return Helix(c, path.radius, path.pitch, path.turns * (v1 - v0),
                     path.start_angle + 2 * math.pi * path.turns * v0, path.plane)
    if isinstance(path, BSpline):
        return _bspline_part(path, v0, v1)
    raise InvalidInputError(f"blend cannot trim a {type(path).__name__}")


def _insert(P: np.ndarray, t: np.ndarray, p: int, u: float) -> tuple[np.ndarray, np.ndarray]:
    """Boehm knot insertion of u once (homogeneous control points P)."""
    k = int(np.searchsorted(t, u, side="right") - 1)
    k = min(k, len(P) - 1)
    Q = np.empty((len(P) + 1, P.shape[1]))
    Q[: k - p + 1] = P[: k - p + 1]
    Q[k + 1:] = P[k:]
    for i in range(k - p + 1, k + 1):
        den = t[i + p] - t[i]
        a = 0.0 if den == 0 else (u - t[i]) / den
        Q[i] = (1 - a) * P[i - 1] + a * P[i]
    return Q, np.insert(t, k + 1, u)


def _bspline_part(bs: BSpline, v0: float, v1: float) -> BSpline:
    p = bs.degree
    w = np.ones(len(bs.control_points)) if bs.weights is None else bs.weights
    P = np.column_stack([bs.control_points * w[:, None], w])
    t = bs.knots.copy()
    for u in (v0, v1):
        if 0.0 < u < 1.0:
            m = int(np.sum(t == u))
            for _ in range(p - m):
                P, t = _insert(P, t, p, u)
    last_v0 = int(np.nonzero(t == v0)[0][-1])
    a = last_v0 - p + 1
    b = int(np.nonzero(t == v1)[0][0])
    ctrl = P[a - 1: b]
    knots = np.concatenate([[v0] * (p + 1), t[a + p: b], [v1] * (p + 1)])
    ww = ctrl[:, -1]
    return BSpline(ctrl[:, :-1] / ww[:, None], p, knots,
                   None if bs.weights is None else ww)


# ------------------------------------------------------------------ joints
def _jet(path: Path, v: float, side: str, dv: float, length: float) -> tuple[np.ndarray, ...]:
    """Position and length-normalized r', r'' of the piece restricted to a range dv."""
    d = path.derivatives(v, side=side)
    return d[0], d[1] * dv / length, d[2] * dv * dv / length**2


def blend_joints(pieces: list[Path], caps: list[Any], kinds: list[str], lines: list[int],
                 tol: Any) -> tuple[list[Path], list[Any], list[str], list[int]]:
    """Replace every non-C^2 joint between two feed pieces by a quintic transition.

    Parameters
    ----------
    pieces : list of Path
        Consecutive pieces (meeting end to start).
    caps : list of float or None [mm/s]
        Per-piece feed caps; a transition gets the smaller cap of its neighbours.
    kinds : list of str
        Per-piece kind; joints next to a ``"rapid"`` piece are left alone.
    lines : list of int
        Per-piece source line (transitions get 0).
    tol : float [mm] or sequence of (float or None), one per piece
        Every point of a transition lies within ``tol`` of its joint point. A sequence
        gives the tolerance of each joint: entry i for the joint between piece i - 1
        and piece i (entry 0 unused); None leaves that joint alone.

    Returns
    -------
    pieces, caps, kinds, lines
        The new lists, transitions of kind ``"blend"`` inserted.
    """
    n = len(pieces)
    if isinstance(tol, list | tuple | np.ndarray):
        if len(tol) != n:
            raise InvalidInputError(f"blend: {len(tol)} joint tolerances for {n} pieces")
        tols = [None if t is None else as_positive_float("blend tolerance [mm]", t)
                for t in tol]
    else:
        tols = [as_positive_float("blend tolerance [mm]", tol)] * n
    lengths = np.array([p.length for p in pieces])
    total = float(lengths.sum())
    # which joints to blend: feed - feed joints that are not C2 in the combined parameter
    todo = []
    for i in range(1, n):
        if tols[i] is None or kinds[i - 1] == "rapid" or kinds[i] == "rapid":
            continue
        if caps[i - 1] != caps[i]:
            # the feed cap changes here: a planned span takes its smallest cap, so
            # merging the two spans would slow the faster side; keep the stop
            continue
        wl, wr = lengths[i - 1] / total, lengths[i] / total
        left = pieces[i - 1].derivatives(1.0, side="left") / wl ** np.arange(4)[:, None]
        right = pieces[i].derivatives(0.0, side="right") / wr ** np.arange(4)[:, None]
        if continuity_order(left, right, total) < 2:
            cos_turn = float(left[1] @ right[1]) / float(
                np.linalg.norm(left[1]) * np.linalg.norm(right[1]))
            if math.acos(min(1.0, max(-1.0, cos_turn))) > MAX_BLEND_TURN:
                continue  # a reversal: stays a stop
            todo.append(i)
    if not todo:
        return list(pieces), list(caps), list(kinds), list(lines)
    # arc-length trims: d_end[i] at the end of piece i, d_start[i] at its start
    d_end = np.zeros(n)
    d_start = np.zeros(n)
    for i in todo:
        tol_i = tols[i]
        assert tol_i is not None  # todo holds the joints with a tolerance
        d = min(tol_i, MAX_TRIM_FRACTION * lengths[i - 1], MAX_TRIM_FRACTION * lengths[i])
        d_end[i - 1] = d_start[i] = d
    v_lo = np.zeros(n)
    v_hi = np.ones(n)

    def params(i: int) -> None:
        v_lo[i] = 0.0 if d_start[i] == 0 else float(pieces[i].u_at_arc_length(d_start[i]))
        v_hi[i] = 1.0 if d_end[i] == 0 else float(
            pieces[i].u_at_arc_length(lengths[i] - d_end[i]))

    for i in range(n):
        params(i)
    transitions: dict[int, np.ndarray] = {}
    for i in todo:
        tol_i = tols[i]
        assert tol_i is not None  # todo holds the joints with a tolerance
        corner = pieces[i - 1].evaluate(1.0, side="left")
        for _ in range(60):
            a, b = i - 1, i
            la = lengths[a] - d_start[a] - d_end[a]
            lb = lengths[b] - d_start[b] - d_end[b]
            p0, g1a, g2a = _jet(pieces[a], v_hi[a], "left", v_hi[a] - v_lo[a], la)
            p1, g1b, g2b = _jet(pieces[b], v_lo[b], "right", v_hi[b] - v_lo[b], lb)
            ctrl = _transition(p0, g1a, g2a, p1, g1b, g2b)
            dev = float(np.max(np.linalg.norm(_bezier_points(ctrl) - corner, axis=1)))
            if dev <= tol_i:
                if _min_radius(ctrl) < MIN_RADIUS_FRACTION * tol_i:
                    d_end[a] = d_start[b] = 0.0  # too tight: the joint stays a stop
                    params(a)
                    params(b)
                else:
                    transitions[i] = ctrl
                break
            d_end[a] = d_start[b] = 0.7 * d_start[b]
            params(a)
            params(b)
        else:
            raise InvalidInputError(
                f"blend: no transition within {tols[i]!r} mm found for the joint at "
                f"{corner.tolist()} (source line {lines[i]})"
            )
    # a piece's trims may have changed after its other joint was checked (its jets
    # depend on both trims): build the final transitions and check them again
    for _ in range(20):
        final: dict[int, np.ndarray] = {}
        bad = []
        for i in transitions:
            a, b = i - 1, i
            la = lengths[a] - d_start[a] - d_end[a]
            lb = lengths[b] - d_start[b] - d_end[b]
            p0, g1a, g2a = _jet(pieces[a], v_hi[a], "left", v_hi[a] - v_lo[a], la)
            p1, g1b, g2b = _jet(pieces[b], v_lo[b], "right", v_hi[b] - v_lo[b], lb)
            final[i] = _transition(p0, g1a, g2a, p1, g1b, g2b)
            corner = pieces[a].evaluate(1.0, side="left")
            if np.max(np.linalg.norm(_bezier_points(final[i]) - corner, axis=1)) > tols[i]:
                bad.append(i)
        if not bad:
            break
        for i in bad:
            d_end[i - 1] = d_start[i] = 0.7 * d_start[i]
            params(i - 1)
            params(i)
    else:
        raise InvalidInputError(f"blend: transitions within the tolerance could not be built "
                                f"(joints at source lines {sorted(lines[i] for i in bad)[:5]})")
    out_p: list[Path] = []
    out_c: list[Any] = []
    out_k: list[str] = []
    out_l: list[int] = []
    for i in range(n):
        if i in final:
            ca, cb = caps[i - 1], caps[i]
            out_p.append(Bezier(final[i]))
            out_c.append(None if ca is None and cb is None else
                         min(c for c in (ca, cb) if c is not None))
            out_k.append("blend")
            out_l.append(0)
        out_p.append(trim(pieces[i], v_lo[i], v_hi[i]))
        out_c.append(caps[i])
        out_k.append(kinds[i])
        out_l.append(lines[i])
    return out_p, out_c, out_k, out_l
