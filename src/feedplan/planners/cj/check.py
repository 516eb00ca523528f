"""The final check of a span plan: refused, never returned, where it breaks a limit.

Continuity of u-dot and u-ddot, rest at the end, no jump of u inside a segment, every
limit on a dense grid of the closed forms.
"""

from __future__ import annotations

import numpy as np

from ...arcs import Segment
from ...errors import InfeasibleError
from .._phase import SpanModel
from .tolerances import FINAL_RTOL, U_JUMP_RTOL


def _u_increment_error(tau, u, s, w) -> np.ndarray:
    """|u(t_i+1) - u(t_i) - the corrected trapezoid of u-dot| per cell (error h^5 u^(5)/720)."""
    h = np.diff(tau)
    with np.errstate(invalid="ignore"):
        return np.abs(np.diff(u) - (0.5 * (s[1:] + s[:-1]) * h + h * h / 12 * (w[:-1] - w[1:])))


def _u_jump(g: Segment, tau, u, s, w) -> float | None:
    """Where u(t) jumps inside segment ``g`` (None: nowhere), on its check grid.

    Each state on the grid may be consistent and within every limit, yet two closed
    forms of one arc can disagree where one takes over from the other (a jump of u by
    8e-6 once passed every other check, and the sampled axes jumped). A cell whose u
    increment differs from the integral of u-dot is looked at on 16 sub-cells: a jump
    stays in one of them, a quadrature error shrinks 16^5-fold."""
    tol = U_JUMP_RTOL * abs(g.u_end - g.u_start) + 1e-13
    for i in np.nonzero(_u_increment_error(tau, u, s, w) > tol)[0][:8].tolist():
        sub = np.linspace(tau[i], tau[i + 1], 17)
        with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
            us, ss, ws, _ = g.state(sub)
        if np.any(_u_increment_error(sub, us, ss, ws) > tol):  # (NaN: not a jump)
            return float(u[i])
    return None


def _final_check(model: SpanModel, segs: list[Segment]) -> None:
    """Refuse a span plan that breaks a limit or is not C1 in u-dot (never return it)."""
    if not segs:
        raise InfeasibleError("FP_CJ: empty plan", step="final check", u=model.u_a)
    s_ref = max(max(abs(g.start.s), abs(g.end.s)) for g in segs) + 1e-300
    w_ref = max(max(abs(g.start.w), abs(g.end.w)) for g in segs) + 1e-300
    for a, b in zip(segs[:-1], segs[1:], strict=True):
        if (abs(b.start.s - a.end.s) > FINAL_RTOL * s_ref * 10
                or abs(b.start.w - a.end.w) > 1e-5 * w_ref):
            raise InfeasibleError(
                f"FP_CJ: the plan jumps in u-dot or u-ddot at u = {b.u_start:.6g} "
                f"({a.end.s:.9g} -> {b.start.s:.9g}, {a.end.w:.9g} -> {b.start.w:.9g})",
                step="final check", u=b.u_start)
    end = segs[-1].end
    if abs(end.s) > 1e-6 * s_ref or abs(end.w) > 1e-4 * w_ref:
        raise InfeasibleError(f"FP_CJ: the plan does not end at rest (s = {end.s:.3g}, "
                              f"w = {end.w:.3g})", step="final check", u=end.u)
    for g in segs:
        if g.duration <= 0:
            continue
        # interior points only: the boundary states were checked above, and a segment
        # that starts on a VSC1 passage is 0/0 exactly there
        frac = abs(g.u_end - g.u_start) / max(model.u_b - model.u_a, 1e-300)
        n = int(np.clip(4000 * frac, 33, 4001))
        tau = g.t_start + g.duration * np.linspace(1e-4, 1 - 1e-4, n)
        u, sdot, w, z = g.state(tau)
        jump = _u_jump(g, tau, u, sdot, w)
        if jump is not None:
            raise InfeasibleError(
                f"FP_CJ: u(t) jumps inside {g.control} near u = {jump:.6g} (its closed-form "
                f"states disagree with their own u-dot); refusing the plan",
                step="final check", u=jump)
        with np.errstate(invalid="ignore", divide="ignore"):
            j, acc, feed, _, _ = model.kinematics(u, sdot, w, z)
        ratios = [np.abs(j) / model.J[None, :]]
        if model.A is not None:
            ratios.append(np.abs(acc) / model.A[None, :])
        if model.V is not None:
            ratios.append(feed[:, None] / model.V)
        worst = max(float(np.nanmax(r)) for r in ratios)
        if not np.isfinite(worst) or worst > 1 + FINAL_RTOL:
            raise InfeasibleError(
                f"FP_CJ: the assembled plan exceeds a limit by {worst - 1:.2e} (relative) "
                f"on {g.control} at u in [{g.u_start:.6g}, {g.u_end:.6g}]; refusing it",
                step="final check", u=g.u_start)
