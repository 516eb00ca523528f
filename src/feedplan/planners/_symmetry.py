"""Spans that are mirror images or reversals of one another share one plan.

Every bound of a plan is per axis and blind to the axis's sign (|x_k''| <= A_k,
|x_k'''| <= J_k, the feed and the per-axis velocity), and a plan starts and ends at
rest. So where a span's path is q(x) = S p(phi(x)) + c, with S a diagonal of signs (a
mirror in some axes), c an offset and phi(x) = x or 1 - x (the same curve run the other
way), a plan of p is one of q: the same time law with its axis positions mirrored, and
for phi(x) = 1 - x run backwards in time (x -> 1 - x, t -> T - t, as the backward pass
does, :mod:`._reverse`). CAM programs have such spans wherever a part is symmetric
or a pass is cut in both directions; the driver's congruence by translation
(``driver._congruent_firsts``) does not see them.

:func:`signature` samples a span's derivatives between its breakpoints; :func:`match`
finds the symmetry that maps one signature onto another within a relative tolerance;
:func:`apply` carries a plan over. The driver checks the carried plan with the final
guard on the span's own path, as it does for a translation, and plans the span itself
where the guard refuses it.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ..arcs import AxisMotionArc, ConstantSpeedArc, Segment, SpeedArc
from ..limits import axis_name
from ._reverse import unreverse
from ._view import SpanView

#: Gauss-Legendre nodes on [0, 1] sampled in every cell between breakpoints (symmetric
#: about 1/2, so that a reversal maps the samples onto one another)
_NODES = 0.5 * (1.0 + np.polynomial.legendre.leggauss(5)[0])
#: a reversal maps derivatives of order k by (-1)^k (orders 1, 2, 3)
_REVERSED = np.array([-1.0, 1.0, -1.0])[:, None, None]


@dataclass(frozen=True)
class Signature:
    """A span's shape as :func:`match` compares it."""

    key: tuple[Any, ...]  # spans with different keys are never congruent
    breakpoints: np.ndarray  # in x
    derivs: np.ndarray  # orders 1..3 at the samples, shape (3, m, dim)
    scale: float  # the largest |derivative| sampled, of any order (all in mm)
    feed_caps: tuple[float | None, ...]  # the pieces', in order


@dataclass(frozen=True)
class Symmetry:
    """q(x) = signs * p(phi(x)) + offset, phi(x) = 1 - x where ``reverse``."""

    signs: tuple[float, ...]
    reverse: bool
    offset: np.ndarray

    def describe(self) -> dict[str, Any]:
        """For the span's diagnostics: the mirrored axes and whether it is reversed."""
        return {"mirrored_axes": [k for k, s in enumerate(self.signs) if s < 0],
                "reversed": self.reverse}


def signature(view: SpanView, limits_key: str) -> Signature:
    """The derivatives of ``view`` (orders 1-3) at :data:`_NODES` of every cell between
    its breakpoints, keyed by the limits, the dimension, the cell count, the length and
    the spread of the first derivative over the axes."""
    bp = np.asarray(view.breakpoints, dtype=float)
    cuts = np.concatenate([[0.0], bp, [1.0]])
    x = (cuts[:-1, None] + np.diff(cuts)[:, None] * _NODES[None, :]).ravel()
    d = np.asarray(view.derivatives(x))[1:]
    # (the sum of |x_k'| over the samples, per axis, is blind to mirrors and reversals
    # and tells most other spans of one length apart, such as lines in other directions)
    spread = tuple(f"{v:.6e}" for v in np.abs(d[0]).sum(axis=0))
    key = (limits_key, view.dim, bp.size, f"{view.length:.8e}", spread)
    return Signature(key, bp, d, float(np.abs(d).max()), tuple(view.feed_cap))


def match(q: Signature, p: Signature, rtol: float) -> tuple[tuple[float, ...], bool] | None:
    """(signs, reverse) with q = signs * p o phi to ``rtol`` of the largest derivative
    sampled, or None. (The derivatives with respect to x are all lengths: an order
    that is zero but for round-off in both, as the third of a quadratic, matches.)
    Axes where both are zero to that tolerance keep their sign."""
    tol = rtol * max(q.scale, p.scale)
    if q.key != p.key or abs(q.scale - p.scale) > tol:
        return None
    for reverse in (False, True):
        bp = 1.0 - p.breakpoints[::-1] if reverse else p.breakpoints
        caps = p.feed_caps[::-1] if reverse else p.feed_caps
        if caps != q.feed_caps or np.any(np.abs(bp - q.breakpoints) > rtol):
            continue
        d = p.derivs[:, ::-1, :] * _REVERSED if reverse else p.derivs
        signs = []
        for k in range(q.derivs.shape[2]):
            a, b = q.derivs[:, :, k], d[:, :, k]
            if np.all(np.abs(a - b) <= tol):
                signs.append(1.0)
            elif np.all(np.abs(a + b) <= tol):
                signs.append(-1.0)
            else:
                break
        else:
            return tuple(signs), reverse
    return None


def symmetry_between(q: SpanView, p: SpanView, signs: tuple[float, ...],
                     reverse: bool) -> Symmetry:
    """The :class:`Symmetry` with ``signs`` and ``reverse`` that maps ``p`` onto ``q``
    (its offset from their start points)."""
    start = np.asarray(p.evaluate(1.0 if reverse else 0.0), dtype=float)
    offset = np.asarray(q.evaluate(0.0), dtype=float) - np.asarray(signs) * start
    return Symmetry(signs, reverse, offset)


def apply(sym: Symmetry, segments: list[Segment], path: Any) -> list[Segment] | None:
    """The plan ``segments`` of p carried onto q = ``path`` by ``sym``; None where a
    segment has no mirrored or reversed form here (the span is then planned itself)."""
    if sym.reverse:
        if any(type(g) not in (AxisMotionArc, SpeedArc, ConstantSpeedArc) for g in segments):
            return None
        segments = unreverse(segments, path, 0.0, 1.0)
    out = []
    for g in segments:
        axis = getattr(g, "axis", None)
        if axis is None:
            out.append(carry_segment(g, path))
        else:
            out.append(carry_segment(g, path, None, sym.signs[axis], float(sym.offset[axis])))
    return out


def carry_segment(g: Segment, path: Any, axis: int | None = None, sign: float = 1.0,
                  offset: float = 0.0) -> Segment:
    """A copy of segment ``g`` on ``path``; the axis it holds (an AxisMotionArc's or a
    ConstantSpeedArc's) becomes ``axis`` (None: the same one) at ``sign`` times its
    position plus ``offset``: the closed form mirrored, the label's axis renamed and its
    sign flipped where ``sign`` < 0."""
    if isinstance(g, AxisMotionArc | ConstantSpeedArc):
        held, to = g.axis, g.axis if axis is None else axis
        if isinstance(g, AxisMotionArc):
            g = replace(g, axis=to, x0=sign * g.x0 + offset, v0=sign * g.v0,
                        a0=sign * g.a0, j=sign * g.j)
        else:
            g = replace(g, axis=to)
        if g.control[:1] in ("+", "-"):
            if sign < 0:
                g.control = ("-" if g.control[0] == "+" else "+") + g.control[1:]
            if to != held:
                g.control = g.control[:2] + axis_name(to)
    else:
        g = replace(g)
    g.path = path
    return g
