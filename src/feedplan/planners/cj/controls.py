"""Controls: which one the greedy takes at a state, and the arc it drives.

:func:`decide` takes the extreme admissible u-jerk z; :func:`build_arc` builds the
closed-form arc of a control from a state (ITR1-3, the constant-speed jerk arc) up to
its stall or next stop.
"""

from __future__ import annotations

import numpy as np

from ...arcs import AxisMotionArc, ConstantSpeedArc, Segment, SpeedArc, State
from ...limits import AXIS_NAMES, axis_name
from .._phase import Control, SpanModel
from .numerics import _poly_roots


def _label(model: SpanModel, c: Control) -> str:
    if c.kind == "V":
        return "V"
    kind = "J" if c.kind == "C" else c.kind  # a constant-speed arc is a jerk arc
    assert c.axis is not None  # every control but the feed's holds an axis
    return f"{'+' if c.sign > 0 else '-'}{kind}{axis_name(c.axis)}"


def build_arc(model: SpanModel, c: Control, st: State, t0: float):
    """The arc of control ``c`` from state ``st``; returns (arc, tau_max, reason)."""
    path = model.path
    arc: Segment
    if c.kind == "V":
        assert model.V is not None  # a feed control is chosen only under a feed bound
        u_stop, why = model.next_stop(st.u, None)
        L0 = float(path.arc_length_at(st.u))
        L1 = float(path.arc_length_at(u_stop))
        tau = max((L1 - L0) / model.V, 0.0)
        arc = SpeedArc(path, "V", t0, t0 + tau, st.u, u_stop, st, st, feed=model.V)
        return arc, tau, why
    if c.kind == "C":  # on the constant-speed jerk arc (see CSJ_LABEL): to the next break
        assert c.axis is not None  # a constant-speed arc is a jerk arc of one axis
        speed = float(model.csj_speed(path.evaluate(np.array([st.u]), 3))[0])
        u_stop, why = model.next_stop(st.u, None)
        tau = max((u_stop - st.u) / speed, 0.0)
        arc = ConstantSpeedArc(path, _label(model, c), t0, t0 + tau, st.u, u_stop,
                               State(st.u, speed, 0.0), State(u_stop, speed, 0.0),
                               speed=speed, axis=c.axis)
        return arc, tau, why
    k = c.axis
    assert k is not None  # every control but the feed's holds an axis
    d = path.derivatives(st.u)
    x0, x1, x2 = float(d[0][k]), float(d[1][k]), float(d[2][k])
    v0 = x1 * st.s
    a0 = x2 * st.s**2 + x1 * st.w
    if c.kind == "J":
        j = c.sign * float(model.J[k])
    else:
        assert model.A is not None  # an acceleration control is chosen only under its bound
        j, a0 = 0.0, c.sign * float(model.A[k])
    u_stop, why = model.next_stop(st.u, k)
    x_stop = float(path.evaluate(u_stop, 0, "left")[k])
    direction = 1.0 if x_stop >= x0 else -1.0
    # stall: the axis velocity returns to zero (changes sign)
    taus = []
    for r in _poly_roots([j / 2, a0, v0]):
        if r > 1e-14 * model.t_scale:
            vm = v0 + a0 * r * 0.999 + j * (r * 0.999) ** 2 / 2
            vp = v0 + a0 * r * 1.001 + j * (r * 1.001) ** 2 / 2
            turns = vm * direction > 0 >= vp * direction
            if turns or (abs(v0) == 0 and r > 0 and vp * direction <= 0):
                taus.append((r, "stall"))
    for r in _poly_roots([j / 6, a0 / 2, v0, x0 - x_stop]):
        if r > 1e-14 * model.t_scale:
            taus.append((r, why))
    if not taus:  # the axis cannot move in its direction at all
        tau, why = 0.0, "stall"
    else:
        tau, why = min(taus)
    arc = AxisMotionArc(path, _label(model, c), t0, t0 + tau, st.u, u_stop, st, st,
                        axis=k, x0=x0, v0=v0, a0=a0, j=j)
    return arc, tau, why


def _control_of(arc: Segment) -> Control:
    if isinstance(arc, SpeedArc):
        return Control("V")
    if isinstance(arc, ConstantSpeedArc):
        return Control("C", arc.axis, 1 if arc.control[0] == "+" else -1)
    assert isinstance(arc, AxisMotionArc)  # the planner's arcs are of these three kinds
    kind = arc.control[1]
    return Control(kind, arc.axis, 1 if arc.control[0] == "+" else -1)


def _starts_on_passage(model: SpanModel, arc: Segment) -> bool:
    """Whether ``arc`` starts on a VSC1 passage of its own axis (x_k' = 0), where the
    third derivative of u is 0/0 in closed form."""
    if not isinstance(arc, AxisMotionArc):
        return False
    u = float(arc.u_start)
    # (the one-axis float form of path.evaluate(u, 1)[axis], the same roundings)
    x1 = (model.path._evaluate_axis(u, 1, "right", arc.axis) if 0.0 <= u <= 1.0
          else float(model.path.evaluate(u, 1)[arc.axis]))
    return abs(x1) <= 1e3 * model.eps_slope


def _ignored(label: str | None) -> tuple[str, int | None]:
    """('jerk' | 'accel' | 'feed' | '', axis) of a tracked violation label."""
    if not label:
        return "", None
    for kind, key in (("jerk", "VLS1 ("), ("accel", "VLS2 (")):
        if label.startswith(key):
            letter = label[len(key)]
            return kind, AXIS_NAMES.index(letter) if letter in AXIS_NAMES else None
    if label.startswith("VLS3"):
        return "feed", None
    return "", None


def decide(model: SpanModel, st: State, mode: int, side: str = "right",
           ignore: tuple[str, ...] | None = None) -> Control | str:
    """The greedy control at ``st``: the extreme admissible z; a string if none exists.

    ``ignore``: a tracked violation label whose limit is left out (relaxed runs)."""
    ign = [_ignored(lb) for lb in (ignore or ())]
    skip = next((a for k, a in ign if k == "jerk"), None)
    acc_ig = {a for k, a in ign if k == "accel"}
    feed_ig = any(k == "feed" for k, _ in ign)
    geom = model.geometry(np.array([st.u]), side)  # (once: the interval and the bounds)
    zlo_1, klo_1, zhi_1, khi_1 = model.z_interval(np.array([st.u]), np.array([st.s]),
                                                  np.array([st.w]), side,
                                                  skip_hi=skip if mode < 0 else None,
                                                  skip_lo=skip if mode > 0 else None,
                                                  geometry=geom)
    zlo, klo, zhi, khi = float(zlo_1[0]), int(klo_1[0]), float(zhi_1[0]), int(khi_1[0])
    if not np.isfinite(zhi) and not np.isfinite(zlo):
        return "no axis can control the jerk here"
    ztol = 1e-9 * (abs(zlo) + abs(zhi) + 1.0) if np.isfinite(zlo + zhi) else 1e-9
    upper: list[tuple[float, Control]] = [(zhi, Control("J", khi, 0))]
    lower: list[tuple[float, Control]] = [(zlo, Control("J", klo, 0))]
    x1, x2, x3 = (d[0] for d in geom)
    N = x3 * st.s**3 + 3 * x2 * st.s * st.w
    if model.A is not None:
        a = x2 * st.s**2 + x1 * st.w
        for k in range(model.dim):
            if not model.active[k] or model.A[k] - abs(a[k]) > 1e-9 * model.A[k]:
                continue
            if k in acc_ig:
                continue
            b = 1 if a[k] > 0 else -1
            if abs(x1[k]) <= model.eps_slope:
                if b * N[k] > 0:
                    return f"VLS2 ({axis_name(k)} acceleration)"  # cannot be held where x' = 0
                continue
            zh = -N[k] / x1[k]
            (upper if b * x1[k] > 0 else lower).append((zh, Control("A", k, b)))
    if model.V is not None and not feed_ig:
        sig = float(np.linalg.norm(x1))
        if model.V - sig * st.s <= 1e-9 * model.V:
            fdot = model.feed_rate(st.u, st.s, st.w,
                                   geometry=(x1, x2, x3) if side == "right" else None)
            if fdot > 1e-6 * model.V / model.t_scale:
                return "VLS3 (feed)"  # reached off the speed arc
            upper.append((model.z_speed_arc(st.u), Control("V")))
    zU, cU = min(upper, key=lambda p: p[0])
    zL, cL = max(lower, key=lambda p: p[0])
    if zL > zU + ztol:  # name the limit that would be crossed, as its margin is labelled
        c = cU if mode < 0 else cL
        if c.kind == "V":
            return "VLS3 (feed)"
        assert c.axis is not None  # a jerk or an acceleration bound holds an axis
        if c.kind == "A":
            return f"VLS2 ({axis_name(c.axis)} acceleration)"
        return f"VLS1 ({axis_name(c.axis)} jerk)"
    z, c = (zU, cU) if mode > 0 else (zL, cL)
    if c.kind == "J":
        assert c.axis is not None  # a jerk bound holds an axis
        k = c.axis
        sg = 1 if x1[k] > 0 else -1
        c = Control("J", k, mode * sg)
        if model.csj_arcs and _on_csj(model, st, x3, c, z):
            c = Control("C", k, c.sign)
    return c


def _on_csj(model: SpanModel, st: State, x3: np.ndarray, c: Control, z: float) -> bool:
    """Whether the jerk arc ``c`` chosen at ``st`` (with u-jerk z) is the constant-speed
    jerk arc of its axis: u-dot on s*(u), u-ddot and z zero to round-off, and the axis
    the one of s* holding its bound with the sign of x_k'''."""
    star = float(model.csj_speed(x3[None, :])[0])
    if not np.isfinite(star) or abs(st.s - star) > 1e-9 * star:
        return False
    t2 = model.t_scale**2
    if abs(st.w) > 1e-9 * star / model.t_scale or abs(z) > 1e-7 * star / t2:
        return False
    k = c.axis
    own = float(np.cbrt(model.J[k] / abs(x3[k]))) if x3[k] != 0 else np.inf
    return own <= star * (1 + 1e-12) and (1 if x3[k] > 0 else -1) == c.sign
