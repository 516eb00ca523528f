"""A back-off's touch: located, checked, and its last arc ended where it touches.

The touching run must be admissible up to Q for every other limit; its last arc ends
tangent on a backward trajectory, or at top speed on a constant-speed jerk arc.
"""

from __future__ import annotations

import numpy as np

from ...arcs import AxisMotionArc, Segment
from .._phase import SpanModel
from .controls import _control_of, build_arc
from .margins import CSJ_LABEL, VSC2_LABEL, _margins, _on_break
from .numerics import _brentq, _quadratic_root_settled
from .runs import Outcome, run
from .tolerances import SETTLED_TOL, TOUCH_TOL
from .trajectory import Branch, _arc_state, _truncate, cut

#: phi's value where the run from a back-off point stays clear of the limit (no local
#: minimum near it): it bounds the touch's bracket but has no slope to follow
PHI_CLEAR = 1.0


class _Undefined(Exception):
    """phi is not defined at this back-off point (another limit is crossed first)."""


def _polish_touch(model, traj, barrier, labels, phi, memo, lo: float, hi: float):
    """The root of phi in the bracket [lo, hi] (:func:`._quadratic_root_settled`), then
    the checks of :func:`_accept_touch`."""
    t_star = _quadratic_root_settled(phi, lo, hi, 4e-16 * max(1.0, hi), SETTLED_TOL,
                                     PHI_CLEAR)
    if t_star not in memo:
        phi(t_star)
    return _accept_touch(model, traj, barrier, labels, t_star, *memo[t_star])


def _accept_touch(model, traj, barrier, labels, t_star, arcs, o):
    """The touch found at back-off time t_star, checked: (head, arcs P..Q, label) or None."""
    if o.kind != "tracked" or abs(o.value) > TOUCH_TOL or not arcs:
        return None
    head, P = _truncate(traj, t_star)
    # the touching run must be admissible for every other limit up to Q, and the
    # complete minimal-jerk run from P must not cross any limit before reaching Q
    # the run with the true control logic (holds of the tracked bounds included) must
    # reach the same touch without crossing another limit first
    t_q, t_p = arcs[-1].t_end, t_star
    if labels == ("backward trajectory",):
        # a landing: the branches bound nothing (the run may pass above one that ends
        # or starts on its way), only the limits themselves must hold up to Q
        _, full = run(model, P, t_star, -1, None, follow=True)
        if full.kind == "violation" and full.t < t_q - 1e-9 * (t_q - t_p):
            raise _Undefined(full.reason)
        full = Outcome("tracked", arcs[-1].end, t_q, value=o.value)
    else:
        _, full = run(model, P, t_star, -1, barrier, labels, relax_control=False)
    if full.kind == "violation":
        raise _Undefined(full.reason)  # another limit binds first: track it as well
    if full.kind == "tracked" and (abs(full.value) > TOUCH_TOL
                                   or abs(full.t - t_q) > 1e-3 * (t_q - t_p)):
        return None
    last = arcs[-1]
    if VSC2_LABEL in labels and _on_break(model, last.end.u):
        return head, arcs, VSC2_LABEL  # the run reached the breakpoint on VSC2
    _, vi, vlabels, _ = _margins(model, last, _control_of(last), -1, np.array([last.duration]),
                                 barrier, csj=CSJ_LABEL in labels)
    touched = min((lb for lb in labels if lb in vlabels), key=lambda lb: vi[0, vlabels.index(lb)])
    if touched == "backward trajectory":
        # a landing must be tangent: the trajectories share u-ddot there as well (a
        # minimum of several tracked margins can be a kink, not a touch)
        q = arcs[-1].end
        branch = barrier.branch_at(q.u, q.s)
        seg = branch.run.arc_at(q.u) if branch is not None else None
        if seg is None:
            return None
        w_b = float(seg.state(seg.time_at(q.u))[2][0])
        if abs(w_b - q.w) > 1e-6 * (abs(w_b) + model.s_scale**2):
            return None
        arcs = arcs[:-1] + [_tangent_landing(model, arcs[-1], branch)]
    if touched == CSJ_LABEL:
        arcs = arcs[:-1] + [_at_top_speed(arcs[-1])]
    return head, arcs, touched


def _tangent_landing(model: SpanModel, arc: Segment, branch: Branch) -> Segment:
    """``arc`` (the last of a run that lands on ``branch``) cut where its u-dot slope
    ds/du = w/s equals the branch's: the landing is the minimum of the margin to the
    branch, whose place is known only to the square root of round-off (u-ddot there
    differed from the branch's by up to 2e-6 of its scale), while the slope difference
    has a simple zero there. The arc is rebuilt from its start (the same closed form)
    so that the zero may lie a little past the located minimum."""
    if not isinstance(arc, AxisMotionArc) or arc.duration <= 0:
        return arc
    full, tau_max, _ = build_arc(model, _control_of(arc), arc.start, arc.t_start)
    same = all(abs(p - q) <= 1e-12 * (abs(q) + 1e-300) for p, q in
               ((full.v0, arc.v0), (full.a0, arc.a0), (full.j, arc.j)))
    if not (isinstance(full, AxisMotionArc) and same and full.x0 == arc.x0):
        return arc  # an arc not of build_arc's making (a passage arc): left as it is

    def slope_gap(x: float) -> float:
        u, s, w, _ = (float(q[0]) for q in _arc_state(full, np.array([x])))
        seg = branch.run.arc_at(u)
        if seg is None:
            return float("nan")
        _, s_b, w_b, _ = (float(q[0]) for q in seg.state(seg.time_at(u)))
        return w / s - w_b / s_b

    d = 1e-4 * arc.duration
    lo, hi = arc.duration - d, min(arc.duration + d, tau_max)
    g_lo, g_hi = slope_gap(lo), slope_gap(hi)
    if not (np.isfinite(g_lo) and np.isfinite(g_hi)) or g_lo * g_hi > 0 or hi <= lo:
        return arc
    return cut(full, 0.0, _brentq(slope_gap, lo, hi, xtol=1e-16 * max(1.0, hi)))


def _at_top_speed(arc: Segment) -> Segment:
    """``arc`` cut where its u-ddot is zero, if that is just before its end: a touch of
    the constant-speed jerk arcs is located as a minimum of the margin to them, whose
    place is known only to the square root of round-off (u-ddot there ~1e-7 of its
    scale), and the arc that goes on from the touch must start on the curve itself."""
    w_end = arc.end.w
    if not w_end < 0 or arc.duration <= 0:
        return arc
    w_of = lambda x: float(_arc_state(arc, np.array([x]))[2][0])  # noqa: E731
    lo = arc.duration * (1 - 1e-5)
    if not w_of(lo) > 0:
        return arc
    return cut(arc, 0.0, _brentq(w_of, lo, arc.duration, xtol=1e-16 * max(1.0, arc.duration)))
