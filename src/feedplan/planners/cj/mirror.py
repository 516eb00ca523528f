"""Spans that are their own mirror image: the forward pass to the middle, then its mirror.

Where the span run backwards is the span itself mirrored, r(u_a + u_b - u) =
S P r(u) + c with S a diagonal of signs and P a permutation of axes whose bounds are
equal (an arc or helix whose middle lies on an axis or, with x and y swapped, on a
diagonal from its centre, such as a helix's quarter turn from an axis; an ellipse's
half, a lissajous curve, a symmetric B-spline), every bound holds for a time law
exactly when it holds for its mirror image u~(t) = u_a + u_b - u(T - t) (the bounds
are per axis and blind to the axis's sign). So where the forward pass reaches the
middle u_m with u-ddot = 0, the trajectory up to there followed by its mirror image is
a plan: u and u-dot are continuous at u_m by construction, u-ddot changes sign there
(so it must be 0), and the third derivative is equal on both sides. Its second half
is the first one's closed forms mirrored (no second half of the forward pass, no
landing search), and the whole is checked as every plan is
(:func:`.check._final_check`).

The time-optimal plan of such a span is its own mirror image, so nothing is lost: on
the benchmark suite's symmetric curves where the greedy construction resolves
(the helix, the rose petal, both lissajous curves) its plans were already symmetric to
1e-14 s, with u-ddot = 0 at u_m (on the feed or on an acceleration arc); on the
ellipse arc, where the quick depth's second half fell back on bisection (1.3992 s), the
mirrored plan is the optimum (1.2889 s, T* 1.288923 s).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...arcs import AxisMotionArc, ConstantSpeedArc, Segment, SpeedArc
from .._phase import SpanModel
from .._reverse import ReversedPath, unreverse
from .._symmetry import carry_segment
from .trajectory import _arc_state, _truncate

#: Gauss-Legendre nodes on [0, 1] sampled in every cell between breakpoints (symmetric
#: about 1/2, so that the reversal maps the samples onto one another)
_NODES = 0.5 * (1.0 + np.polynomial.legendre.leggauss(8)[0])
#: a span is its own mirror image where every derivative (orders 1-3) sampled matches
#: its mirror to this share of the largest of that order (round-off of the path's
#: evaluation at u and at u_a + u_b - u is ~1e-15 of it)
MIRROR_RTOL = 1e-10
#: |u-ddot| at the middle, as a share of s_scale^2 / (u_b - u_a), at or below which
#: the forward pass is mirrored there (on the feed or an acceleration arc it is 0 by
#: symmetry, to round-off: ~1e-16; elsewhere it is not small)
MIDDLE_W_RTOL = 1e-10


@dataclass(frozen=True)
class SpanMirror:
    """r_k(u_a + u_b - u) = signs[k] r_{perm[k]}(u) + offset[k] on the span."""

    perm: tuple[int, ...]
    signs: tuple[float, ...]
    offset: tuple[float, ...]
    u_mid: float


def span_mirror(model: SpanModel) -> SpanMirror | None:
    """The span's mirror symmetry under reversal, or None where it has none."""
    path, u_a, u_b = model.path, model.u_a, model.u_b
    bp = model.breaks
    if np.any(np.abs((u_a + u_b - bp[::-1]) - bp) > MIRROR_RTOL * (u_b - u_a)):
        return None
    cuts = np.concatenate([[u_a], bp, [u_b]])
    u = (cuts[:-1, None] + np.diff(cuts)[:, None] * _NODES[None, :]).ravel()
    d = np.asarray(path.derivatives(u))[1:]  # orders 1..3, shape (3, m, dim)
    # the reversed path's derivatives at u: (-1)^order those at u_a + u_b - u, which
    # are the samples in reverse order
    rev = d[:, ::-1, :] * np.array([-1.0, 1.0, -1.0])[:, None, None]
    tol = MIRROR_RTOL * np.abs(d).max(axis=(1, 2))[:, None]
    J, A = model.J, model.A
    perm: list[int] = []
    signs: list[float] = []
    for k in range(model.dim):
        for m in range(model.dim):
            if J[m] != J[k] or (A is not None and A[m] != A[k]) or m in perm:
                continue
            sign = next((s for s in (1.0, -1.0)
                         if np.all(np.abs(rev[:, :, k] - s * d[:, :, m]) <= tol)), None)
            if sign is not None:
                perm.append(m)
                signs.append(sign)
                break
        else:
            return None
    r_a = np.asarray(path.evaluate(np.array([u_a, u_b])), dtype=float)
    offset = tuple(float(r_a[1, k] - signs[k] * r_a[0, perm[k]]) for k in range(model.dim))
    return SpanMirror(tuple(perm), tuple(signs), offset, 0.5 * (u_a + u_b))


def mirror_half(model: SpanModel, traj: list[Segment], mirror: SpanMirror
                ) -> list[Segment] | None:
    """``traj`` up to the middle where it passes the middle with u-ddot = 0 there
    (:data:`MIDDLE_W_RTOL`) and is made of arcs that have a mirror image; else None."""
    if not traj or traj[-1].end.u < mirror.u_mid:
        return None
    if not all(type(g) in (AxisMotionArc, SpeedArc, ConstantSpeedArc) for g in traj):
        return None
    arc = next(g for g in traj if g.u_end >= mirror.u_mid)
    tau = float(arc.time_at(np.array([mirror.u_mid]))[0]) - arc.t_start
    tau = min(max(tau, 0.0), arc.duration)
    w = float(_arc_state(arc, np.array([tau]))[2][0])
    if abs(w) > MIDDLE_W_RTOL * model.s_scale**2 / (model.u_b - model.u_a):
        return None
    half, _ = _truncate(traj, arc.t_start + tau)
    return half


def mirror_image(model: SpanModel, mirror: SpanMirror, half: list[Segment]) -> list[Segment]:
    """The mirror image of ``half`` (from rest at u_a to the middle): the plan's second
    half, from the middle to rest at u_b. Its closed forms are the half's, carried onto
    the reversed path by the symmetry and mapped back to forward time."""
    rev = ReversedPath(model.path, model.u_a, model.u_b)
    inverse = {m: k for k, m in enumerate(mirror.perm)}
    on_rev = [_carried(g, rev, mirror, inverse) for g in half]
    t_m = half[-1].t_end
    return [g.shifted(t_m) for g in unreverse(on_rev, model.path, model.u_a, model.u_b)]


def _carried(g: Segment, rev: ReversedPath, mirror: SpanMirror,
             inverse: dict[int, int]) -> Segment:
    """Segment ``g`` of the path as the same time law on the reversed path: axis m of
    the path is axis k = inverse[m] of the reversed one, times signs[k], plus offset[k]."""
    if isinstance(g, SpeedArc):
        return carry_segment(g, rev)
    assert isinstance(g, AxisMotionArc | ConstantSpeedArc)  # (mirror_half checked)
    k = inverse[g.axis]
    return carry_segment(g, rev, k, mirror.signs[k], mirror.offset[k])
