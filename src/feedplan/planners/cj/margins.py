"""The normalized margins along an arc, and the labels that name them.

A column for each limit (VLS1-3), control-axis switch (CASS), the backward trajectory
and the constant-speed jerk arcs, >= 0 while admissible; VSC2's margin at a
breakpoint.
"""

from __future__ import annotations

import math

import numpy as np

from ...arcs import AxisMotionArc, Segment, SpeedArc, State
from ...limits import axis_name
from .._phase import Control, SpanModel
from .trajectory import LandingSet, _arc_state_derivs

#: the margin label of a breakpoint state whose jerk interval past the breakpoint is
#: empty (VSC2): x_k''' jumps there, so a state admissible before it may not be after
VSC2_LABEL = "VSC2 (breakpoint)"

#: the curve s = s*(u) = min_k (J_k / |x_k'''(u)|)^(1/3) of the constant-speed jerk
#: arcs: where x_k''' is constant (a cubic span), u(t) = u0 + s* t with u-ddot = 0 is
#: exactly a jerk arc of the axis with the smallest s*, which holds its bound at z = 0.
#: A minimal-jerk back-off run that reaches its largest speed on that curve (tangent to
#: it, u-ddot = 0) can go on along that arc; the optimum rides such arcs (the cubic
#: Bezier S-curve between its turns). Tracked like a limit in the back-off search,
#: never a limit itself.
CSJ_LABEL = "CSJ (constant-speed jerk arc)"

#: the label prefixes of the margins a back-off search may track
_MARGIN_LABELS = ("VLS1", "VLS2", "VLS3", "VSC2", "backward", "CSJ")


def _margins(model: SpanModel, arc: Segment, c: Control, mode: int, tau: np.ndarray,
             barrier: LandingSet | None, side: str = "right", csj: bool = False):
    """Normalized switch and violation margins along ``arc`` at local times ``tau``.

    Returns (switch, viol, labels_switch, labels_viol, states); each margin array has
    shape (n, m) and is >= 0 while the arc is admissible. With ``csj`` the last
    violation column is the margin to the constant-speed jerk arcs (:data:`CSJ_LABEL`),
    which is no limit: it is only ever tracked.
    """
    u, s, w, z, d = _arc_state_derivs(arc, tau)
    # the path's derivatives at u where the arc's state evaluated them (the same call)
    geom = (d[1], d[2], d[3]) if d is not None and side == "right" else None
    j, a, feed, x1, N = model.kinematics(u, s, w, z, side, geometry=geom)
    if side == "right" and len(model.breaks) and arc.u_end > arc.u_start:
        # an arc that ends on a breakpoint is on the span before it up to its end (the
        # state past the breakpoint is judged by the control choice there, VSC2)
        end = u >= arc.u_end
        if end.any() and _on_break(model, arc.u_end):
            jl, al, fl, x1l, Nl = model.kinematics(u[end], s[end], w[end], z[end], "left")
            j[end], a[end], feed[end], x1[end], N[end] = jl, al, fl, x1l, Nl
    J = model.J[None, :]
    sg = np.sign(x1) * (np.abs(x1) > model.eps_slope)
    absj = np.abs(j)
    up = np.where(sg != 0, J - sg * j, J - absj) / J
    lo = np.where(sg != 0, J + sg * j, J - absj) / J
    # on the side that cannot switch (x_k' = 0) both margins are violations
    sw_m, vi_m = (up, lo) if mode > 0 else (lo, up)
    sw_m = np.where(sg != 0, sw_m, np.inf)
    keep = model.active.copy()
    if c.kind in ("J", "C"):
        keep[c.axis] = False
    sw_m = np.where(keep[None, :], sw_m, np.inf)
    vi_m = np.where(keep[None, :], vi_m, np.inf)
    viol = [vi_m]
    vlabels = [f"VLS1 ({axis_name(k)} jerk)" for k in range(model.dim)]
    if model.A is not None:
        am = (model.A[None, :] - np.abs(a)) / model.A[None, :]
        if c.kind == "A":
            am[:, c.axis] = np.inf
        viol.append(am)
        vlabels += [f"VLS2 ({axis_name(k)} acceleration)" for k in range(model.dim)]
    if model.V is not None:
        fm = (model.V - feed) / model.V
        if c.kind == "V":
            fm = np.full_like(fm, np.inf)
        viol.append(fm[:, None])
        vlabels.append("VLS3 (feed)")
    if barrier is not None:
        # inf - inf where a trial arc's u-dot is infinite (overflow) off the barrier's range:
        # NaN, which the scan counts as a crossing (numpy's warning is not the user's)
        with np.errstate(invalid="ignore"):
            bm = (barrier.s_at(u) - s) / model.s_scale
        viol.append(bm[:, None])
        vlabels.append("backward trajectory")
    if csj:
        star = model.csj_speed((geom or model.geometry(u, side))[2])
        with np.errstate(invalid="ignore"):  # no such arc (every x_k''' = 0): no margin
            viol.append(np.where(np.isfinite(star), (star - s) / star, np.inf)[:, None])
        vlabels.append(CSJ_LABEL)
    return sw_m, np.hstack(viol), vlabels, (u, s, w, z)


def _margin_row(model: SpanModel, arc: Segment, c: Control, mode: int, t: float,
                barrier: LandingSet | None, csj: bool = False) -> np.ndarray:
    """Every margin of :func:`_margins` (switch columns, then violation columns) at the
    one local time ``t``: what the root finders on an arc evaluate, a few hundred times
    per plan. A jerk, acceleration or feed arc inside its range is evaluated in floats
    (the same formulas, a tenth of the cost of the array path); its start, its end and
    passage arcs take the array path, which handles them."""
    row = (_axis_arc_row(model, arc, c, mode, t, barrier, csj) if type(arc) is AxisMotionArc
           else _speed_arc_row(model, arc, c, mode, t, barrier, csj))
    if row is not None:
        return row
    sw, vi, _, _ = _margins(model, arc, c, mode, np.array([t]), barrier, csj=csj)
    return np.hstack([sw, vi])[0]


def _axis_arc_row(model, arc, c, mode, t, barrier, csj=False) -> np.ndarray | None:
    """:func:`_margin_row` on an AxisMotionArc strictly inside its range, in floats;
    None where the array path must decide (t = 0, the arc's end, x_k' = 0, passages)."""
    if type(arc) is not AxisMotionArc or not t > 0.0 or arc._passages():
        return None
    k = arc.axis
    x, v, acc = arc.motion_at(t)
    u = float(arc._u_of_x(np.array([x]))[0])
    if not u < arc.u_end:
        return None
    _, x1, x2, x3 = model.path._derivatives_at(u, "right")
    if x1[k] == 0.0:
        return None
    s = v / x1[k]
    if not abs(s) < 1e100:  # s**3 of a float raises OverflowError (arrays give inf)
        return None
    w = (acc - x2[k] * s * s) / x1[k]
    z = (arc.j - x3[k] * s**3 - 3 * x2[k] * s * w) / x1[k]
    return _state_row(model, c, mode, u, s, w, z, x1, x2, x3, barrier, csj)


def _speed_arc_row(model, arc, c, mode, t, barrier, csj=False) -> np.ndarray | None:
    """:func:`_margin_row` on a SpeedArc before its end: its state and the path's
    derivatives there as the array path finds them (``SpeedArc._state_derivs``), the
    margins in floats; None at t = 0 and at the arc's end (a breakpoint there is judged
    on its left side)."""
    if type(arc) is not SpeedArc or not t > 0.0:
        return None
    u1, s1, w1, z1, d = arc._state_derivs(np.array([t]))  # (its one-point form)
    u, s, w, z = float(u1[0]), float(s1[0]), float(w1[0]), float(z1[0])
    if not u < arc.u_end:
        return None
    rows = d[:, 0].tolist()
    if not abs(s) < 1e100:  # s**3 of a float raises OverflowError (arrays give inf)
        return None
    return _state_row(model, c, mode, u, s, w, z, rows[1], rows[2], rows[3], barrier, csj)


def _state_row(model, c, mode, u, s, w, z, x1, x2, x3, barrier, csj=False) -> np.ndarray:
    """The margins of :func:`_margins` at one state (u, s, w, z) with the path's
    derivatives x1, x2, x3 there (lists of floats), in floats; with ``csj`` the margin to
    the constant-speed jerk arcs last (``SpanModel.csj_speed`` in floats: math.cbrt and
    np.cbrt are the same libm function)."""
    dim, inf = model.dim, np.inf
    J, A, eps = model.J_list, model.A_list, model.eps_slope
    sw_m, vi_m, am = [inf] * dim, [inf] * dim, []
    for i in range(dim):
        j = x3[i] * s**3 + 3 * x2[i] * s * w + x1[i] * z
        if model.active_list[i] and not (c.kind in ("J", "C") and i == c.axis):  # as _margins
            sg = (1.0 if x1[i] > 0 else -1.0) if abs(x1[i]) > eps else 0.0
            if sg != 0.0:
                up, lo = (J[i] - sg * j) / J[i], (J[i] + sg * j) / J[i]
                sw_m[i], vi_m[i] = (up, lo) if mode > 0 else (lo, up)
            else:  # x_k' = 0: both sides are violations
                vi_m[i] = (J[i] - abs(j)) / J[i]
        if A is not None:
            a = x2[i] * s**2 + x1[i] * w
            am.append(inf if c.kind == "A" and i == c.axis else (A[i] - abs(a)) / A[i])
    row = sw_m + vi_m + am
    if model.V is not None:
        feed = float(np.sqrt(sum(q * q for q in x1))) * s
        row.append(inf if c.kind == "V" else (model.V - feed) / model.V)
    if barrier is not None:
        row.append((barrier.s_at_one(u) - s) / model.s_scale)
    if csj:
        star = min(((math.cbrt(J[i] / abs(x3[i])) if x3[i] != 0.0 else inf)
                    for i in range(dim) if model.active_list[i]), default=inf)
        row.append((star - s) / star if math.isfinite(star) else inf)
    return np.array(row)


def _on_break(model: SpanModel, u: float) -> bool:
    """Whether u is one of the span's breakpoints (arcs end on them exactly)."""
    return bool(np.any(np.abs(model.breaks - u) <= 1e-12 * (model.u_b - model.u_a)))


def _vsc2_margin(model: SpanModel, st: State) -> float:
    """Normalized width of the admissible u-jerk interval just past a breakpoint:
    (z_hi - z_lo) / min_k (2 J_k / |x_k'|), at most 1, negative where it is empty. It is
    continuous in the state, so the back-off onto VSC2 (the latest P whose minimal-jerk
    run reaches the breakpoint with a non-empty interval past it) is a continuous root."""
    u, s, w = np.array([st.u]), np.array([st.s]), np.array([st.w])
    zlo, _, zhi, _ = model.z_interval(u, s, w, "right")
    x1 = np.abs(model.path.evaluate(u, 1, "right")[0])
    ok = (x1 > model.eps_slope) & model.active
    if not ok.any():
        return 1.0
    scale = float(np.min(2 * model.J[ok] / x1[ok]))
    return float(zhi[0] - zlo[0]) / scale
