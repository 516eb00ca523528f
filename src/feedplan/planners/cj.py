"""FP_CJ: the greedy jerk-confined feedrate planner (paper section 3.3).

The planner works in the (u, s, w) phase space of one stop-to-stop span, with the
parametric jerk z as control. Every piece of trajectory is a closed-form arc:

* jerk arc (ITR1): axis k holds j_k = +-J_k, its position is a cubic in time;
* acceleration arc (ITR2): axis k holds a_k = +-A_k, its position is a quadratic;
* speed arc (ITR3): the feed holds V, arc length is linear in time.

A *run* follows the greedy rule from a state: in mode ``+`` it takes the largest
admissible z (J+, or the z that holds an active acceleration / feed bound), in mode
``-`` the smallest. Events are found on the closed forms (sign change on a grid of
the arc's own time, then ``brentq``): a control-axis switch (CASS), reaching VLS1,
an acceleration or feed bound (VLS2, VLS3), a breakpoint (VSC2), the control axis
reaching x_k' = 0 (VSC1), a stall, or the end of the span.

Algorithm (steps of the paper, with the numerical methods it leaves open made
concrete):

1. Backward pass: the greedy ``+`` construction on the reversed span, mapped back
   to forward time. The quick depth keeps its first maximal-jerk run (up to the
   first limit it crosses); the thorough depth (run when the quick one cannot
   resolve the span) the whole pass with its own back-offs, each maximal-jerk run of
   it a landing target (:class:`LandingSet`); the landing depth (run when the quick
   one fell back on bisection somewhere, see :func:`plan_span`) the whole pass with
   quick back-offs. The first run bounds the forward pass: s <= s_b(u).
2. Forward pass. Whenever a ``+`` run would cross a limit (VLS1, VSC1/2, VLS3 off
   ITR3, an infeasible VLS2, or s_b), it backs off (step 2.3): P is the latest point
   of the trajectory whose minimal-jerk (``-``) run touches a limit, a VSC1 passage
   or a landing target: a continuous function of P (the run's margin minimum, the
   passage's stationary-point gap) brought to zero by brentq after bracketing, with
   bisection on viability as the fallback. The ``-`` run from P reaches Q (VSC1,
   VSC2, VSC3, the feed ITR3 or a backward trajectory). From Q the ``+``
   construction resumes (step 3); when Q is on a backward trajectory, the J- arc
   P-Q is the connection of step 5 and the plan follows that trajectory to the end.
   Axis switches at CASS crossings happen inside runs, so connections that cross a
   CASS change axis at each crossing.
3. The assembled plan is checked against every limit on a dense grid of the
   closed forms; a violation raises ``InfeasibleError`` rather than returning.
"""

from __future__ import annotations

import bisect
from contextvars import ContextVar
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy import optimize

from .._roots import solve_scalar
from ..arcs import AxisMotionArc, ConstantSpeedArc, Segment, SpeedArc, State
from ..errors import BudgetExceededError, InfeasibleError, InvalidInputError
from ..limits import AXIS_NAMES, Limits, axis_name
from ..paths.base import Path
from ._constant_feed import constant_feed_limits
from ._phase import Control, SpanModel
from ._reverse import ReversedPath, unreverse
from ._scurve import scurve_phases, straight_span

#: grid points per arc for event detection
GRID = 49
#: normalized margin below which a limit counts as crossed
CROSS_TOL = 1e-11
#: normalized margin below which a limit counts as touched (the back-off point Q)
TOUCH_TOL = 1e-6
#: a local minimum of a tracked margin above this is not a candidate touch
TRACK_SKIP = 0.05
#: normalized margin at the start of a run below which the run starts on that limit
DEPART_TOL = 1e-9
#: maximum number of events in one run and back-offs in one pass
MAX_EVENTS = 400
MAX_BACKOFFS = 200

#: the remaining ``budget`` of the current plan_span, in construction steps (events of a
#: run, back-offs and bisection steps): a count, not a clock, so that which plan a budget
#: lets through is the same on every machine and under any load (a CPU-time budget let
#: one curve through on one run and not on the next, and round-off of how the curve is
#: written changed the plan by way of its evaluation cost). None: no budget.
_STEPS_LEFT: ContextVar[list[int] | None] = ContextVar("feedplan_cj_steps_left", default=None)


def _check_budget(u: float) -> None:
    """Count one construction step against plan_span's budget; raise BudgetExceededError
    when it is spent (called at every event of a run, every back-off and every bisection
    step)."""
    left = _STEPS_LEFT.get()
    if left is None:
        return
    left[0] -= 1
    if left[0] < 0:
        raise BudgetExceededError(f"FP_CJ: step budget spent near u = {u:.6g}",
                                  step="budget", u=u)


@dataclass
class Outcome:
    """How a run ended: 'end', 'stall' or 'violation' (with the margin that crossed)."""

    kind: str
    state: State
    t: float
    reason: str = ""
    value: float = float("nan")


@dataclass
class Trajectory:
    """A chain of arcs in forward time on one path, with s(u) lookup."""

    arcs: list[Segment] = field(default_factory=list)

    def s_at(self, u: np.ndarray) -> np.ndarray:
        """s on the trajectory at u; +inf below the part it covers (no limit there)."""
        u = np.atleast_1d(u)
        starts = np.array([a.u_start for a in self.arcs])
        idx = np.clip(np.searchsorted(starts, u, side="right") - 1, 0, len(self.arcs) - 1)
        out = np.full(u.shape, np.inf)
        for i in np.unique(idx):
            m = (idx == i) & (u >= starts[0])
            arc = self.arcs[i]
            uu = np.clip(u[m], arc.u_start, arc.u_end)
            out[m] = _s_at_u(arc, uu)
        return out

    def s_at_one(self, u: float) -> float:
        """:meth:`s_at` at one u, in floats on jerk and acceleration arcs."""
        arcs = self.arcs
        if not u >= arcs[0].u_start:
            return np.inf
        i = min(max(bisect.bisect_right([a.u_start for a in arcs], u) - 1, 0), len(arcs) - 1)
        arc = arcs[i]
        return _s_at_u_one(arc, min(max(u, arc.u_start), arc.u_end))

    def arc_at(self, u: float) -> Segment | None:
        return next((a for a in self.arcs if a.u_start <= u <= a.u_end), None)


@dataclass
class Branch:
    """One backward trajectory in forward time: ``arcs`` lead to rest at the span end;
    the first ``n_run`` of them are the maximal-jerk run, up to the limit it crossed."""

    arcs: list[Segment]
    n_run: int

    def __post_init__(self) -> None:
        self.run = Trajectory(self.arcs[:self.n_run])
        self.lo, self.hi = self.arcs[0].u_start, self.arcs[self.n_run - 1].u_end


@dataclass
class LandingSet:
    """The backward trajectories a forward connection may land on (step 5).

    Each branch is a complete trajectory in forward time from some state to rest at
    the span end: the backward pass up to one of its maximal-jerk runs, with that run
    kept up to the limit it crossed (every point of it reaches rest at the end). The
    barrier of the forward pass is the upper envelope of the runs (the minimal-jerk
    back-off arcs between them bound nothing: a forward trajectory may pass above
    them with a lower u-ddot); +inf where no run covers u.
    """

    branches: list[Branch] = field(default_factory=list)

    def s_at(self, u: np.ndarray) -> np.ndarray:
        u = np.atleast_1d(u)
        out = np.full(u.shape, -np.inf)
        for b in self.branches:
            m = (u >= b.lo) & (u <= b.hi)
            if m.any():
                out[m] = np.maximum(out[m], b.run.s_at(u[m]))
        return np.where(out == -np.inf, np.inf, out)

    def s_at_one(self, u: float) -> float:
        """:meth:`s_at` at one u (the root solves' case)."""
        out = -np.inf
        for b in self.branches:
            if b.lo <= u <= b.hi:
                v = b.run.s_at_one(u)
                if v != v:  # NaN wins, as in np.maximum
                    return v
                out = max(out, v)
        return np.inf if out == -np.inf else out

    def branch_at(self, u: float, s: float) -> Branch | None:
        """The branch whose run at u is closest to ``s`` (the one a landing touched)."""
        best, gap = None, np.inf
        for b in self.branches:
            if b.lo <= u <= b.hi:
                d = abs(float(b.run.s_at(np.array([u]))[0]) - s)
                if d < gap:
                    best, gap = b, d
        return best


def _s_at_u(arc: Segment, u: np.ndarray) -> np.ndarray:
    """s on ``arc`` at parameter values u: one monotone solve (time), no second inversion."""
    if isinstance(arc, SpeedArc):
        return arc.feed / arc.path.speed(u)
    if isinstance(arc, ConstantSpeedArc):
        return np.full(np.shape(u), arc.speed)
    assert isinstance(arc, AxisMotionArc)  # the planner's arcs are of these three kinds
    tau = arc.time_at(u) - arc.t_start
    _, v, _ = arc.axis_motion(tau)
    x1 = arc.path.evaluate(u, 1)[:, arc.axis]
    out = np.where(u <= arc.u_start, arc.start.s, np.where(u >= arc.u_end, arc.end.s, 0.0))
    inside = (u > arc.u_start) & (u < arc.u_end)
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.where(inside, v / x1, out)
    return out


def _s_at_u_one(arc: Segment, u: float) -> float:
    """:func:`_s_at_u` at one u: in floats strictly inside a jerk or acceleration arc
    (the same operations: the time on the arc's cubic by the safeguarded Newton
    iteration of ``solve_monotone``), the array path elsewhere."""
    if (type(arc) is AxisMotionArc and arc.u_start < u < arc.u_end and arc.duration > 0
            and not arc._passages()):
        k = arc.axis
        x = arc.path._evaluate_axis(u, 0, "right", k)
        tau = solve_scalar(arc.position, arc.velocity, x, 0.0, arc.duration)
        tau = (arc.t_start + min(max(tau, 0.0), arc.duration)) - arc.t_start  # as time_at
        x1 = arc.path._evaluate_axis(u, 1, "right", k)
        if x1 != 0.0:
            return arc.velocity(tau) / x1
    return float(_s_at_u(arc, np.array([u]))[0])


# ====================================================================== arcs
def _label(model: SpanModel, c: Control) -> str:
    if c.kind == "V":
        return "V"
    kind = "J" if c.kind == "C" else c.kind  # a constant-speed arc is a jerk arc
    assert c.axis is not None  # every control but the feed's holds an axis
    return f"{'+' if c.sign > 0 else '-'}{kind}{axis_name(c.axis)}"


def _poly_roots(coeffs: list[float]) -> np.ndarray:
    """The real roots of the polynomial ``coeffs`` (highest power first): np.roots's
    companion-matrix eigenvalues, the same matrix built in floats (np.roots's own checks
    cost twice its eigenvalue solve on these 2 x 2 and 3 x 3 matrices), zero roots for
    trailing zeros, complex roots dropped unless their imaginary part is round-off."""
    first = next((i for i, c in enumerate(coeffs) if abs(c) > 0), None)
    if first is None:
        return np.empty(0)
    last = max(i for i, c in enumerate(coeffs) if c != 0)  # NaN counts, as in np.roots
    p = [float(c) for c in coeffs[first:last + 1]]
    n = len(p) - 1
    roots: list = []
    if n > 0:
        companion = np.zeros((n, n))
        companion[0] = [-c / p[0] for c in p[1:]]
        for i in range(1, n):
            companion[i, i - 1] = 1.0
        roots = np.linalg.eigvals(companion).tolist()
    roots += [0.0] * (len(coeffs) - 1 - last)
    return np.array([r if type(r) is float else r.real for r in roots
                     if type(r) is float or abs(r.imag) <= 1e-9 * max(1.0, abs(r))])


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


def _arc_state(arc: Segment, tau: np.ndarray):
    tau = np.atleast_1d(np.asarray(tau, dtype=float))
    u, s, w, z = arc._state(tau)
    if isinstance(arc, AxisMotionArc):
        m = tau == 0
        if m.any():
            u = np.where(m, arc.start.u, u)
            s = np.where(m, arc.start.s, s)
            w = np.where(m, arc.start.w, w)
    return u, s, w, z


def cut(arc: Segment, tau_lo: float, tau_hi: float) -> Segment:
    """The part of ``arc`` between local times tau_lo and tau_hi, with exact states."""
    lo = _arc_state(arc, np.array([tau_lo]))
    hi = _arc_state(arc, np.array([tau_hi]))
    st_lo = arc.start if tau_lo == 0 else State(float(lo[0][0]), float(lo[1][0]), float(lo[2][0]))
    st_hi = State(float(hi[0][0]), float(hi[1][0]), float(hi[2][0]))
    t0 = arc.t_start + tau_lo
    t1 = arc.t_start + tau_hi
    if isinstance(arc, AxisMotionArc):
        x, v, a = arc.axis_motion(np.array([tau_lo]))
        return AxisMotionArc(arc.path, arc.control, t0, t1, st_lo.u, st_hi.u, st_lo, st_hi,
                             axis=arc.axis, x0=float(x[0]), v0=float(v[0]), a0=float(a[0]),
                             j=arc.j)
    if isinstance(arc, ConstantSpeedArc):
        return ConstantSpeedArc(arc.path, arc.control, t0, t1, st_lo.u, st_hi.u, st_lo,
                                st_hi, speed=arc.speed, axis=arc.axis)
    assert isinstance(arc, SpeedArc)  # the planner's arcs are of these three kinds
    return SpeedArc(arc.path, arc.control, t0, t1, st_lo.u, st_hi.u, st_lo, st_hi,
                    feed=arc.feed)


def _brentq(f, a: float, b: float, xtol: float) -> float:
    """brentq to rtol 1e-15 that returns its last bracketed estimate where it runs out
    of iterations instead of raising: the functions bracketed here (a run's margin as a
    function of its start) are round-off noisy at that tolerance, and Brent's steps can
    stall on the noise (scipy raised RuntimeError once in the first 131 problems of the
    large property profile). What the estimate is used for is checked afterwards (the touch's
    acceptance, the final check), so an unconverged last digit cannot pass a violation."""
    root, _ = optimize.brentq(f, a, b, xtol=xtol, rtol=1e-15, maxiter=200,
                              full_output=True, disp=False)
    return float(root)


def _margin_row(model: SpanModel, arc: Segment, c: Control, mode: int, t: float,
                barrier: LandingSet | None, csj: bool = False) -> np.ndarray:
    """Every margin of :func:`_margins` (switch columns, then violation columns) at the
    one local time ``t``: what the root finders on an arc evaluate, a few hundred times
    per plan. A jerk or acceleration arc inside its range is evaluated in floats (the
    same formulas, a tenth of the cost of the array path); its start, its end and
    passage arcs take the array path, which handles them."""
    row = None if csj else _axis_arc_row(model, arc, c, mode, t, barrier)
    if row is not None:
        return row
    sw, vi, _, _ = _margins(model, arc, c, mode, np.array([t]), barrier, csj=csj)
    return np.hstack([sw, vi])[0]


def _axis_arc_row(model, arc, c, mode, t, barrier) -> np.ndarray | None:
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
    return np.array(row)


def _minimize(f, lo: float, hi: float, xatol: float):
    """scipy's bounded minimize_scalar on [lo, hi]. The margins minimized here are +inf
    where their limit does not apply (an axis at x_k' = 0, no backward run over u);
    the method's parabolic step is then inf - inf and it takes a golden-section step
    instead, as it should; numpy's warning about that NaN is not for the user."""
    with np.errstate(invalid="ignore", over="ignore"):
        return optimize.minimize_scalar(f, bounds=(lo, hi), method="bounded",
                                        options={"xatol": xatol})


# ====================================================================== margins
def _margins(model: SpanModel, arc: Segment, c: Control, mode: int, tau: np.ndarray,
             barrier: LandingSet | None, side: str = "right", csj: bool = False):
    """Normalized switch and violation margins along ``arc`` at local times ``tau``.

    Returns (switch, viol, labels_switch, labels_viol, states); each margin array has
    shape (n, m) and is >= 0 while the arc is admissible. With ``csj`` the last
    violation column is the margin to the constant-speed jerk arcs (:data:`CSJ_LABEL`),
    which is no limit: it is only ever tracked.
    """
    u, s, w, z = _arc_state(arc, tau)
    j, a, feed, x1, N = model.kinematics(u, s, w, z, side)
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
        bm = (barrier.s_at(u) - s) / model.s_scale
        viol.append(bm[:, None])
        vlabels.append("backward trajectory")
    if csj:
        star = model.csj_speed(model.geometry(u, side)[2])
        with np.errstate(invalid="ignore"):  # no such arc (every x_k''' = 0): no margin
            viol.append(np.where(np.isfinite(star), (star - s) / star, np.inf)[:, None])
        vlabels.append(CSJ_LABEL)
    return sw_m, np.hstack(viol), vlabels, (u, s, w, z)


@dataclass
class Event:
    kind: str  # 'switch', 'accel', 'feed', 'violation', 'barrier', 'tracked', or the horizon reason
    tau: float
    axis: int | None = None
    reason: str = ""
    value: float = float("nan")


def scan(model: SpanModel, arc: Segment, tau_max: float, why: str, c: Control, mode: int,
         barrier: LandingSet | None, track: tuple[str, ...] | None = None,
         follow: bool = False, departing: bool = False) -> Event:
    """First event on ``arc`` in (0, tau_max]; sign change on a grid, then brentq.

    With ``track`` (a violation-margin label) that margin is *not* an event: the
    scan reports its first local minimum before any other event as event 'tracked'
    with the minimum's (possibly negative) value, so that the back-off can solve
    "the minimum touches zero" as a continuous root-finding problem.
    """
    if tau_max <= 0:
        return Event(why, 0.0)
    # denser where the arc covers much of the span: a narrow feature of the path
    # (a curvature spike) must not fall between grid points
    frac = abs(arc.u_end - arc.u_start) / max(model.u_b - model.u_a, 1e-300)
    n = int(np.clip(800 * frac, GRID, 801))
    tau = np.linspace(0.0, tau_max, n)
    if why in ("crit", "stall"):
        tau[-1] = tau_max * (1 - 1e-9)
    if _starts_on_passage(model, arc):  # z is 0/0 there: start the grid just inside
        tau[0] = tau_max * 1e-4
    csj = track is not None and CSJ_LABEL in track
    sw, vi, vlabels, _ = _margins(model, arc, c, mode, tau, barrier, csj=csj)
    allm = np.nan_to_num(np.hstack([sw, vi]), nan=-1.0)
    tcs = [sw.shape[1] + vlabels.index(lb) for lb in (track or ()) if lb in vlabels]
    m_tr = None
    if tcs:
        m_tr = allm[:, tcs].min(axis=1)
        allm[:, tcs] = np.inf

    def f_tr(t):
        row = _margin_row(model, arc, c, mode, t, barrier, csj).tolist()
        return min(_nan_to_num(row[col]) for col in tcs) + CROSS_TOL / 2

    def f(t, col):
        m = _margin_row(model, arc, c, mode, t, barrier, csj)[col]
        return -1.0 if np.isnan(m) else m + CROSS_TOL / 2

    bad = allm < -CROSS_TOL
    # at tau = 0 only a clear violation counts (a switch margin is ~0 right after a switch)
    bad[0] = False
    bad[0, sw.shape[1]:] = allm[0, sw.shape[1]:] < -1e-8
    # candidate cells: a sign change, or a near-zero local minimum between grid points
    # (cell end index, column, left bound, None) for a sign change; (-1, column, left
    # bound, the minimum's time) for a near-zero minimum between grid points
    cands: list[tuple[int, int, float, float | None]] = []
    rows = np.nonzero(bad.any(axis=1))[0]
    last = rows[0] if len(rows) else len(tau) - 1
    if len(rows):
        cands += [(last, int(col), tau[last - 1], None) for col in np.nonzero(bad[last])[0]]
    if bad[0].any():
        col = int(np.argmax(bad[0]))
        return _event_of(model, vlabels, sw.shape[1], col, 0.0)
    inner = allm[1:last]
    if not len(rows):
        # a minimum right at the end of the arc (the next arc starts past it)
        for end_col in np.nonzero((allm[-1] < allm[-2]) & (allm[-1] < 0.05))[0]:
            res = _minimize(lambda t, col=end_col: f(t, col), tau[-2], tau[-1],
                            1e-15 * tau_max)
            if res.fun < 0:
                cands.append((-1, int(end_col), tau[-2], float(res.x)))
    if len(inner) >= 1:
        left, mid = allm[0:last - 1], inner
        right = allm[2:last + 1]
        # strict on one side: a margin flat at a value (two axes tied on a straight
        # line) is no minimum to polish
        near = ((mid <= left) & (mid <= right) & ((mid < left) | (mid < right)) & (mid < 0.05)
                & np.isfinite(mid))
        # a margin still falling into the cell of the first crossing may dip below 0 there
        if len(rows) and last >= 2:
            into = (allm[last - 1] < allm[last - 2]) & (allm[last - 1] < 0.05) & ~bad[last]
            near[-1] |= into
        for r, col in zip(*np.nonzero(near), strict=True):
            k = r + 1
            res = _minimize(lambda t, col=col: f(t, col), tau[k - 1], tau[k + 1],
                            1e-15 * tau_max)
            if res.fun < 0:
                cands.append((-1, int(col), tau[k - 1], float(res.x)))
    low = float(np.min(m_tr)) if m_tr is not None else float("nan")
    if not cands:
        if follow:
            return Event(why, tau_max, value=low)
        return (_tracked(m_tr, tau, len(tau) - 1, f_tr, departing)
                or Event(why, tau_max, value=low))
    best: tuple[float, int] | None = None
    for cand in cands:
        col, a, t_min = cand[1], cand[2], cand[3]
        b = tau[cand[0]] if t_min is None else t_min
        fa = f(a, col)
        if fa <= 0:
            root = a
        elif not f(b, col) <= 0:  # the grid's sign change is not reproduced (overflow)
            root = b
        else:
            root = _brentq(lambda t, col=col: f(t, col), a, b, xtol=1e-15 * max(1.0, b))
        if best is None or root < best[0]:
            best = (root, col)
    assert best is not None  # cands is not empty
    root, col = best
    k_end = int(np.searchsorted(tau, root))
    tracked = None if follow else _tracked(m_tr, tau, k_end, f_tr, departing)
    if tracked is not None and tracked.tau < root:
        return tracked
    ev = _event_of(model, vlabels, sw.shape[1], col, root)
    ev.value = low
    return ev


_FLOAT_MAX = float(np.finfo(float).max)


def _nan_to_num(v: float) -> float:
    """np.nan_to_num(v, nan=-1.0) of one float: NaN -> -1, +-inf -> +-the largest float."""
    if v != v:
        return -1.0
    if v == np.inf:
        return _FLOAT_MAX
    if v == -np.inf:
        return -_FLOAT_MAX
    return v


def _tracked(m: np.ndarray | None, tau: np.ndarray, k_end: int, f,
             departing: bool = False) -> Event | None:
    """First local minimum of the tracked margin on grid points before ``k_end``.

    Minima well clear of the limit (normalized margin above TRACK_SKIP) are passed
    over: the run goes on to the one that can become a touch. With ``departing``, a
    minimum at the start that is on the limit (the run leaves it there) is passed over
    as well."""
    if m is None:
        return None
    k_end = min(k_end, len(tau) - 1)
    on_limit = departing and abs(m[0]) <= DEPART_TOL
    if k_end >= 1 and m[0] < m[1] and m[0] <= TRACK_SKIP and not on_limit:
        return Event("tracked", 0.0, value=float(m[0]))
    if k_end < 2:
        return None
    mid = m[1:k_end]
    hits = np.flatnonzero((mid <= m[:k_end - 1]) & (mid < m[2:k_end + 1]) & (mid <= TRACK_SKIP))
    if hits.size == 0:
        return None
    k = int(hits[0]) + 1
    res = _minimize(f, tau[k - 1], tau[k + 1], 1e-15 * max(tau[-1], 1e-300))
    val, x = (res.fun - CROSS_TOL / 2, float(res.x))
    if val > m[k]:
        val, x = m[k], tau[k]
    return Event("tracked", x, value=float(val))


def _event_of(model: SpanModel, vlabels: list[str], nsw: int, col: int, root: float) -> Event:
    if col < nsw:
        return Event("switch", root, axis=int(col), reason=f"CASS to {axis_name(int(col))}")
    vcol = col - nsw
    label = vlabels[vcol]
    if label.startswith("VLS2"):
        return Event("accel", root, axis=vcol - model.dim, reason=label)
    if label.startswith("VLS3"):
        return Event("feed", root, reason=label)
    if label == "backward trajectory":
        return Event("barrier", root, reason=label)
    return Event("violation", root, axis=vcol, reason=label)


# ====================================================================== control choice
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
    zlo_1, klo_1, zhi_1, khi_1 = model.z_interval(np.array([st.u]), np.array([st.s]),
                                                  np.array([st.w]), side,
                                                  skip_hi=skip if mode < 0 else None,
                                                  skip_lo=skip if mode > 0 else None)
    zlo, klo, zhi, khi = float(zlo_1[0]), int(klo_1[0]), float(zhi_1[0]), int(khi_1[0])
    if not np.isfinite(zhi) and not np.isfinite(zlo):
        return "no axis can control the jerk here"
    ztol = 1e-9 * (abs(zlo) + abs(zhi) + 1.0) if np.isfinite(zlo + zhi) else 1e-9
    upper: list[tuple[float, Control]] = [(zhi, Control("J", khi, 0))]
    lower: list[tuple[float, Control]] = [(zlo, Control("J", klo, 0))]
    x1, x2, x3 = (d[0] for d in model.geometry(np.array([st.u]), side))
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
            fdot = model.feed_rate(st.u, st.s, st.w)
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


# ====================================================================== runs
def run(model: SpanModel, st: State, t0: float, mode: int, barrier: LandingSet | None,
        track: tuple[str, ...] | None = None, first: Control | None = None,
        relax_control: bool = True, follow: bool = False):
    """Follow the greedy rule of ``mode`` from ``st`` until the span ends, it stalls or
    a limit would be crossed. Returns (arcs, Outcome).

    With ``track``, that violation margin is not an event; the run ends ('tracked') at
    its first local minimum, reporting the minimum's value (see :func:`scan`)."""
    arcs: list[Segment] = []
    ign = track if relax_control else None
    c = first if first is not None else decide(model, st, mode, ignore=ign)
    t = t0
    low = np.inf  # running minimum of the tracked margin (grid values)
    for _ in range(MAX_EVENTS):
        _check_budget(st.u)
        if isinstance(c, str):
            return arcs, Outcome("violation", st, t, c, value=low)
        if mode < 0 and st.s <= 1e-15 * model.s_scale and st.w <= 0:
            return arcs, Outcome("stall", st, t, value=low)
        arc, tau_max, why = build_arc(model, c, st, t)
        ev = scan(model, arc, tau_max, why, c, mode, barrier, track, follow,
                  departing=not arcs)  # still at the run's start point
        if ev.kind != "tracked" and np.isfinite(ev.value):
            low = min(low, ev.value)
        if ev.tau > 0:
            piece = cut(arc, 0.0, ev.tau)
            arcs.append(piece)
            st, t = piece.end, piece.t_end
            if not (np.isfinite(st.s) and np.isfinite(st.w)) or st.s > 1e6 * model.s_scale:
                # an arc that reaches x_k' = 0 with a non-zero axis velocity ends at
                # infinite u-dot: a jerk bound is crossed there (no continuation)
                axis = arc.axis if isinstance(arc, AxisMotionArc) else 0
                return arcs[:-1], Outcome("violation", piece.start, piece.t_start,
                                          f"VLS1 ({axis_name(axis)} jerk)")
        if ev.kind == "end":
            return arcs, Outcome("end", st, t, value=low)
        if ev.kind == "tracked":
            return arcs, Outcome("tracked", st, t, value=ev.value)
        if ev.kind == "stall":
            if st.s > 1e-6 * model.s_scale and isinstance(arc, AxisMotionArc):
                # the axis turned exactly where x_k' = 0: a VSC1 passage, not a rest;
                # only the passage search continues through it (as a jerk crossing here)
                return arcs, Outcome("violation", st, t, f"VLS1 ({axis_name(arc.axis)} jerk)")
            return arcs, Outcome("stall", st, t, value=low)
        if ev.kind in ("violation", "barrier", "crit"):
            return arcs, Outcome("violation", st, t, ev.reason or ev.kind)
        if ev.kind == "switch":
            x1 = float(model.path.evaluate(st.u, 1)[ev.axis])
            c = Control("J", ev.axis, mode * (1 if x1 > 0 else -1))
            continue
        if ev.kind == "break" and track and VSC2_LABEL in track:
            # VSC2 tracked: the run's margin at the breakpoint is the width of the jerk
            # interval past it (x_k''' jumps there); one well clear is passed over
            m = _vsc2_margin(model, st)
            if m <= TRACK_SKIP:
                return arcs, Outcome("tracked", st, t, value=m)
        c = decide(model, st, mode, ignore=ign)  # accel / feed bound reached, or a breakpoint
        if isinstance(c, str):
            if ev.kind == "break":
                return arcs, Outcome("violation", st, t, VSC2_LABEL)
            return arcs, Outcome("violation", st, t, ev.reason or c)
    raise InfeasibleError(f"FP_CJ: more than {MAX_EVENTS} events in one run near u = {st.u:.6g}",
                          step="run", u=st.u)


#: the margin label of a breakpoint state whose jerk interval past the breakpoint is
#: empty (VSC2): x_k''' jumps there, so a state admissible before it may not be after
VSC2_LABEL = "VSC2 (breakpoint)"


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


def _state_on(traj: list[Segment], t: float) -> tuple[int, float, State]:
    i = int(np.clip(np.searchsorted([a.t_start for a in traj], t, side="right") - 1, 0,
                    len(traj) - 1))
    arc = traj[i]
    tau = min(max(t - arc.t_start, 0.0), arc.duration)
    if tau == 0:
        return i, tau, arc.start
    u, s, w, _ = _arc_state(arc, np.array([tau]))
    return i, tau, State(float(u[0]), float(s[0]), float(w[0]))


def _truncate(traj: list[Segment], t: float) -> tuple[list[Segment], State]:
    i, tau, st = _state_on(traj, t)
    head = traj[:i]
    if tau > 0:
        head.append(cut(traj[i], 0.0, tau))
    return head, st


def _viable(model, traj, t, barrier, track=None) -> bool:
    _, _, st = _state_on(traj, t)
    _, out = run(model, st, t, -1, barrier, track)
    return out.kind != "violation"


def _touch_point(model: SpanModel, arcs: list[Segment], barrier: LandingSet | None,
                 label: str, t_cross: float):
    """Where the critical back-off run touches the limit ``label``.

    The late neighbour of the critical run crosses that limit at time ``t_cross``; the
    critical run touches it nearby. Returns (normalized margin, arc index, local time).
    """
    total = arcs[-1].t_end - arcs[0].t_start
    window = 0.25 * total
    best = (np.inf, 0, 0.0)
    span = model.u_b - model.u_a
    for i, arc in enumerate(arcs):
        # VSC1 of the control axis: the critical arc reaches x_k' = 0 with zero axis
        # velocity (its cubic is stationary there); the early neighbour ends just short
        if isinstance(arc, AxisMotionArc) and arc.t_end <= t_cross + window:
            for u0 in model.crit[arc.axis]:
                if abs(u0 - arc.u_end) <= 1e-3 * span:
                    return (0.0, i, arc.duration)
        if arc.duration <= 0 or arc.t_start > t_cross + window:
            continue
        c = _control_of(arc)
        tau = np.linspace(0.0, arc.duration, GRID)
        _, vi, labels, _ = _margins(model, arc, c, -1, tau, barrier)
        if label in labels:
            col = labels.index(label)
        else:  # a crossing found by the control choice: take the closest violation margin
            col = int(np.argmin(np.min(vi, axis=0)))
        m = vi[:, col]
        inwin = arc.t_start + tau <= t_cross + window
        m = np.where(inwin, m, np.inf)
        k = int(np.argmin(m))
        lo, hi = tau[max(k - 1, 0)], tau[min(k + 1, GRID - 1)]

        def f(x, col=col, arc=arc, c=c):
            return float(_margins(model, arc, c, -1, np.array([x]), barrier)[1][0, col])

        val, x = m[k], tau[k]
        if hi > lo:
            res = _minimize(f, lo, hi, 1e-14 * max(1.0, hi))
            if res.fun < val:
                val, x = res.fun, float(res.x)
        # VSC1: a non-control axis passes x_k' = 0 inside the arc, where its jerk
        # margin can jump; the touch is exactly there
        for kk in range(model.dim):
            for u0 in model.crit[kk]:
                if arc.u_start < u0 < arc.u_end and arc.t_start + tau[-1] >= 0:
                    t0 = float(arc.time_at(u0)[0]) - arc.t_start
                    for tt in (t0, min(t0 * (1 + 1e-12) + 1e-15, arc.duration)):
                        if arc.t_start + tt <= t_cross + window and f(tt) < val:
                            val, x = f(tt), tt
        if val < best[0]:
            best = (val, i, float(x))
    return best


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
    return abs(float(model.path.evaluate(arc.u_start, 1)[arc.axis])) <= 1e3 * model.eps_slope


def _start_time(model: SpanModel, arc: Segment) -> float:
    """A bracketing time at the start of ``arc``; just inside it when it starts on a
    VSC1 passage of its own axis."""
    if _starts_on_passage(model, arc):
        return arc.t_start + 1e-4 * arc.duration
    return arc.t_start


def _end_time(head: list[Segment]) -> float:
    return head[-1].t_end if head else 0.0


def _vsc1_passage(model: SpanModel, traj: list[Segment], anchor: State, t_anchor: float,
                  out: Outcome, barrier: LandingSet | None, samples: int = 13):
    """Back-off onto a VSC1 passage: the minimal-jerk arc of the axis k that has its
    next x_k' = 0 at u0 reaches u0 with zero axis velocity (its cubic stationary
    exactly at x_k(u0)), then continues with the same axis jerk on the other side; or
    the run's acceleration arc of that axis does (its parabola stationary there), and
    continues with the same axis acceleration.

    phi(t_P) = dir * (x_k(u0) - x_k(tau_s)) / |x_k(u0) - x_k(P)| on the cubic of that
    arc (tau_s: its first stationary time) is continuous in the back-off time t_P:
    positive when the axis turns before u0, negative when it would overshoot. The
    latest sign change on a sample of the current run is polished with brentq.
    Returns (head, arcs P..u0, control after u0, t_P) or None.
    """
    ahead = sorted((float(u0), k) for k in range(model.dim) for u0 in model.crit[k]
                   if u0 > anchor.u + 1e-9)
    if not ahead:
        return None
    # the next x_k' = 0 after the anchor, and the next one past the crossing (the run
    # may have passed the first on a speed arc, where a turn of another axis is no VSC1)
    targets = [ahead[0]]
    beyond = [a for a in ahead if a[0] > out.state.u]
    if beyond and beyond[0] != ahead[0]:
        targets.append(beyond[0])
    best = None
    for u0, k in targets:
        got = _vsc1_passage_onto(model, traj, t_anchor, out, barrier, samples, u0, k)
        if got is not None and (best is None or got[3] > best[3]):
            best = got
    return best


def _vsc1_passage_onto(model: SpanModel, traj: list[Segment], t_anchor: float, out: Outcome,
                       barrier: LandingSet | None, samples: int, u0: float, k: int):
    """:func:`_vsc1_passage` onto the zero u0 of x_k'."""
    x_star = float(model.path.evaluate(u0, 0)[k])

    runs: dict[float, list[Segment]] = {}  # the minimal-jerk run from each time tried

    def k_arc(t: float, pick: str):
        if t not in runs:
            _, _, st = _state_on(traj, t)
            runs[t] = run(model, st, t, -1, barrier)[0]
        arcs = runs[t]
        # a jerk arc of the axis, or its acceleration arc (on VLS2: a parabola in time
        # that must be stationary at x_k(u0) just the same)
        idx = [i for i, a in enumerate(arcs)
               if isinstance(a, AxisMotionArc) and a.axis == k and a.u_start < u0
               and (a.j != 0 or a.control[1] == "A")]
        if not idx:
            raise _Undefined("no minimal-jerk arc of the axis reaches the VSC1")
        best = idx[-1] if pick == "last" else idx[0]
        a = arcs[best]
        assert isinstance(a, AxisMotionArc)  # idx holds axis arcs only
        roots = [r for r in _poly_roots([a.j / 2, a.a0, a.v0]) if r > 0]
        if not roots:
            raise _Undefined("the axis never turns")
        tau_s = min(roots)
        x_s = float(a.axis_motion(np.array([tau_s]))[0][0])
        direction = 1.0 if x_star >= a.x0 else -1.0
        scale = abs(x_star - a.x0) + 1e-300
        return direction * (x_star - x_s) / scale, arcs[:best], a, tau_s

    t_end = out.t
    ts = np.linspace(t_anchor, t_end, samples)
    found = None
    # the axis arc that meets u0 is the last one of its axis in the run, or (when the
    # run grazes a CASS just before u0 and comes back) the first one: phi of each is
    # continuous in t_P; the latest root of either is the back-off point
    for pick in ("last", "first"):
        vals = []
        for tt in ts:
            try:
                vals.append(k_arc(float(tt), pick)[0])
            except BudgetExceededError:
                raise
            except (_Undefined, InfeasibleError):  # a trial run that chatters: no value
                vals.append(np.nan)
        for i in range(len(ts) - 1, 0, -1):
            if found is not None and ts[i] <= found[0]:
                break
            if not vals[i - 1] > 0 > vals[i]:
                continue
            try:
                t_star = _brentq(lambda t, pick=pick: k_arc(t, pick)[0], float(ts[i - 1]),
                                 float(ts[i]), xtol=4e-16 * max(1.0, ts[i]))
                got = k_arc(t_star, pick)
            except BudgetExceededError:
                raise
            except (_Undefined, ValueError, InfeasibleError):
                continue
            forced = _forced_passage_arc(model, got[2], got[3], u0) if abs(got[0]) <= 1e-8 else None
            if forced is not None and _passage_admissible(model, forced, barrier):
                found = (t_star, got, forced)
                break
    if found is None:
        return None
    t_star, (_, pre, a, _), forced = found
    head, _ = _truncate(traj, t_star)
    if a.j == 0:  # an acceleration arc goes on with the same axis acceleration
        return head, pre + [forced], Control("A", k, 1 if a.a0 > 0 else -1), t_star
    return head, pre + [forced], Control("J", k, 1 if a.j > 0 else -1), t_star


def _forced_passage_arc(model: SpanModel, a: AxisMotionArc, tau_s: float,
                        u0: float) -> AxisMotionArc | None:
    """The arc ``a`` of axis k continued to its stationary point tau_s, where it meets
    the VSC1 passage u0 (zero slope of x_k there): s^2 = a_k / x_k'' and w follows
    from the axis jerk, j_k = x_k''' s^3 + 3 x_k'' s w."""
    k = a.axis
    d = model.path.derivatives(u0, "left")  # the arc arrives from below u0 (a knot may be there)
    x2, x3 = float(d[2][k]), float(d[3][k])
    acc = a.a0 + a.j * tau_s
    if acc * x2 <= 0:
        return None
    s_q = np.sqrt(acc / x2)
    w_q = (a.j - x3 * s_q**3) / (3 * x2 * s_q)
    q = State(u0, float(s_q), float(w_q))
    return AxisMotionArc(model.path, a.control, a.t_start, a.t_start + tau_s, a.u_start, u0,
                         a.start, q, axis=k, x0=a.x0, v0=a.v0, a0=a.a0, j=a.j)


def _passage_admissible(model: SpanModel, a: AxisMotionArc, barrier: LandingSet | None) -> bool:
    """The forced arc up to the passage must be admissible for every limit: no event
    (a CASS the minimal-jerk rule would switch at, a crossed limit) before its end."""
    c = _control_of(a)
    end = a.duration * (1 - 1e-4)  # the closed form is 0/0 exactly at the passage
    ev = scan(model, a, end, "passage", c, -1, barrier)
    return ev.kind == "passage" and ev.tau >= end


_MARGIN_LABELS = ("VLS1", "VLS2", "VLS3", "VSC2", "backward", "CSJ")

#: the curve s = s*(u) = min_k (J_k / |x_k'''(u)|)^(1/3) of the constant-speed jerk
#: arcs: where x_k''' is constant (a cubic span), u(t) = u0 + s* t with u-ddot = 0 is
#: exactly a jerk arc of the axis with the smallest s*, which holds its bound at z = 0.
#: A minimal-jerk back-off run that reaches its largest speed on that curve (tangent to
#: it, u-ddot = 0) can go on along that arc; the optimum rides such arcs (the cubic
#: Bezier S-curve between its turns). Tracked like a limit in the back-off search,
#: never a limit itself.
CSJ_LABEL = "CSJ (constant-speed jerk arc)"


def _touch_backoff(model, traj, out, barrier, t_anchor: float | None = None,
                   thorough: bool = False, min_q: float = -np.inf,
                   first: tuple[str, ...] | None = None):
    """Step 2.3 as a continuous root: the latest P whose minimal-jerk run just touches
    a limit. phi(t_P) = the first local minimum near the limit of the tracked margins
    along the run from P, relaxed on them (negative when the run crosses one); P solves
    phi = 0 by brentq after bracketing on a sample of the trajectory (its arc starts
    and points of the current run from ``t_anchor``). A run that crosses a limit not
    yet tracked makes phi undefined there; that limit is tracked in the next round.
    Returns (head, arcs P..Q, touched label) or None; the caller then falls back to
    bisection on viability. A touch whose Q is not past ``min_q`` (the point the last
    back-off reached: no progress) counts as none found, so the thorough search runs."""
    # a quick search on the arc starts first; a thorough one (a sample of the current
    # run, and the edge of phi's domain) only when that finds nothing
    for deep in ((False, True) if thorough else (False,)):
        labels = first or (out.reason,)
        for _ in range(4):  # the binding limit may be another one than the first crossed
            if not all(lb.startswith(_MARGIN_LABELS) for lb in labels):
                break
            found, seen = _touch_root(model, traj, out, barrier, labels,
                                      t_anchor if deep else None)
            if found is not None and found[1][-1].end.u > min_q:
                return found
            new = tuple(lb for lb in dict.fromkeys(seen)
                        if lb.startswith(_MARGIN_LABELS) and lb not in labels)
            if not new:
                break
            labels = labels + new
    return None


def _touch_root(model: SpanModel, traj: list[Segment], out: Outcome,
                barrier: LandingSet | None, labels: tuple[str, ...], t_anchor: float | None
                ) -> tuple[Any, list[str]]:
    """(touch or None, labels of the limits that made phi undefined)."""
    memo: dict[float, tuple] = {}
    seen: list[str] = []

    def phi(t: float) -> float:
        if t not in memo:  # the sample and the bracket's polish share their ends
            _, _, st = _state_on(traj, t)
            memo[t] = run(model, st, t, -1, barrier, labels)
        o = memo[t][1]
        if o.kind == "tracked":
            return o.value
        if o.kind in ("stall", "end"):
            # no local minimum near the limit: the run crossed it (negative), or stays
            # clear of it; its lowest margin then keeps phi's slope for the root finder
            # where it is well clear (a lowest margin near 0 at the run's start is where
            # the run leaves that limit: 1 as before)
            v = float(o.value)
            return v if v < 0 or TRACK_SKIP < v < 1.0 else 1.0
        raise _Undefined(o.reason)

    def value(t: float) -> float:
        try:
            return phi(t)
        except _Undefined as exc:
            seen.append(exc.args[0] if exc.args else "")
            return float("nan")
        except BudgetExceededError:
            raise
        except InfeasibleError:  # a run that chatters between controls: no value here
            return float("nan")

    t_end = out.t
    cands = {_start_time(model, a) for a in traj if a.t_start < t_end}
    if t_anchor is not None and t_anchor < t_end:
        cands |= set(np.linspace(t_anchor, t_end, 13)[1:-1].tolist())
    cands |= _before_passages(model, traj, t_end)
    for a in traj:  # a constant-speed jerk arc is left anywhere along it (see CSJ_LABEL)
        if isinstance(a, ConstantSpeedArc) and a.t_start < t_end:
            cands |= set(np.linspace(a.t_start, min(a.t_end, t_end), 13)[1:-1].tolist())
    later_t, later_v = t_end, value(t_end)
    for t in sorted(cands, reverse=True):
        v = value(t)
        if v > 0 and not later_v > 0:
            lo, hi = t, later_t
            if np.isnan(later_v):
                if t_anchor is None:  # the quick search
                    later_t, later_v = t, v
                    continue
                # phi stops being defined inside the cell: its last defined point may
                # already be a crossing
                hi = _domain_edge(lambda x: not np.isnan(value(x)), lo, hi, 40)
                if not value(hi) <= 0:
                    later_t, later_v = t, v
                    continue
            try:
                got = _polish_touch(model, traj, barrier, labels, phi, memo, lo, hi)
            except _Undefined as exc:
                seen.append(exc.args[0] if exc.args else "")
                got = None
            except ValueError:
                got = None
            if got is not None:
                return got, seen
        later_t, later_v = t, v
    return None, seen


def _before_passages(model: SpanModel, traj: list[Segment], t_end: float) -> set[float]:
    """Back-off candidates just before the start P* of each VSC1 passage arc of ``traj``,
    geometrically closer to P*: t = P* - d 10^-k, k = 1 .. 14, d the time to the arc
    start before it.

    P* is a separatrix of the minimal-jerk runs: from later points the run crosses the
    jerk limit of the turning axis before its turn, from earlier ones that of another
    axis; only from a window just before P* (its width shrinks exponentially with the
    run's length) do the runs switch to the other axis at a CASS right before the turn
    and pass it under that axis's jerk bound. A touch of a later limit by such a run is
    invisible to an evenly spaced sample."""
    span = model.u_b - model.u_a
    out: set[float] = set()
    starts = [a.t_start for a in traj]
    for i, a in enumerate(traj):
        if not isinstance(a, AxisMotionArc) or a.t_start >= t_end:
            continue
        if not any(abs(a.u_end - u0) <= 1e-9 * span for u0 in model.crit[a.axis]):
            continue
        prev = max((s for s in starts[:i] if s < a.t_start), default=None)
        if prev is None:
            continue
        d = a.t_start - prev
        out |= {a.t_start - d * 10.0**-k for k in range(1, 15) if a.t_start - d * 10.0**-k > prev}
    return out


def _landing_backoff(model: SpanModel, traj: list[Segment], t_anchor: float, out: Outcome,
                     targets: LandingSet):
    """Step 5 onto a branch of the backward pass: the latest P on the current run whose
    minimal-jerk run lands tangentially on a branch. phi(t_P) = the first local minimum
    of the margin to the branches along the run (other limits stay limits); its latest
    sign change on a sample of the run is polished with brentq. Returns (head, arcs
    P..Q, 'backward trajectory') or None."""
    labels = ("backward trajectory",)
    memo: dict[float, tuple] = {}

    def phi(t: float) -> float:
        # the whole minimal-jerk run from P (the branches are no limit for it), and
        # the lowest margin to the branches along it, located to round-off
        _, _, st = _state_on(traj, t)
        arcs, o = run(model, st, t, -1, targets, labels, follow=True)
        # the last local minimum of the margin to the branches along the run: the
        # landing is the run's last contact with them (it may pass above a branch
        # earlier: the branches bound nothing)
        pts: list[tuple[int, float]] = []  # (arc index, local time) of a dense sample of the run
        for i, a in enumerate(arcs):
            if a.duration <= 0:
                continue
            n = int(np.clip(400 * abs(a.u_end - a.u_start) / (model.u_b - model.u_a), 17, 401))
            for x in np.linspace(0.0, a.duration, n)[(1 if pts else 0):]:
                pts.append((i, float(x)))
        if not pts:
            raise _Undefined("empty run")
        uu = np.empty(len(pts))
        ss = np.empty(len(pts))
        for i in {p[0] for p in pts}:
            sel = [k for k, p in enumerate(pts) if p[0] == i]
            u_i, s_i, _, _ = _arc_state(arcs[i], np.array([pts[k][1] for k in sel]))
            uu[sel], ss[sel] = u_i, s_i
        m = (targets.s_at(uu) - ss) / model.s_scale
        fin = np.isfinite(m)
        mins = [k for k in range(1, len(m) - 1)
                if fin[k] and m[k] <= m[k - 1] and m[k] < m[k + 1]]
        if not mins:
            raise _Undefined("no branch is reached")
        k = mins[-1]
        i, x = pts[k]
        val = float(m[k])
        a = arcs[i]

        def f(x, a=a):
            u1, s1, _, _ = _arc_state(a, np.array([x]))
            return float((targets.s_at(u1) - s1)[0]) / model.s_scale

        lo_x = pts[k - 1][1] if pts[k - 1][0] == i else 0.0
        hi_x = pts[k + 1][1] if pts[k + 1][0] == i else a.duration
        if hi_x > lo_x:
            res = _minimize(f, lo_x, hi_x, 1e-15 * max(1.0, a.duration))
            if res.fun < val:
                val, x = float(res.fun), float(res.x)
        if o.kind == "violation" and i == len(arcs) - 1 and x >= arcs[i].duration * (1 - 1e-9):
            raise _Undefined(o.reason)  # still approaching a branch when a limit is crossed
        q_arcs = arcs[:i] + ([cut(arcs[i], 0.0, x)] if x > 0 else [])
        memo[t] = (q_arcs, Outcome("tracked", q_arcs[-1].end if q_arcs else st,
                                   q_arcs[-1].t_end if q_arcs else t, value=val))
        return val

    def value(t: float) -> float:
        """phi, NaN where it is not defined (the domain need not be an interval)."""
        try:
            return phi(t)
        except _Undefined:
            return float("nan")

    def defined(t: float) -> bool:
        return not np.isnan(value(t))

    ts = np.linspace(t_anchor, out.t, 25)
    vals = [value(float(tt)) for tt in ts]
    for i in range(len(ts) - 1, 0, -1):
        lo, hi = float(ts[i - 1]), float(ts[i])
        if not vals[i - 1] > 0 and not np.isnan(vals[i]):
            continue
        if np.isnan(vals[i]) and not np.isnan(vals[i - 1]):
            # phi stops being defined inside the cell: its last defined point may
            # already be a crossing
            hi = _domain_edge(defined, lo, hi, 60)
            if not value(lo) > 0 >= value(hi):
                # the sign change may sit in the narrow defined end of the cell
                sub = np.linspace(lo, hi, 17)
                sv = [value(float(x)) for x in sub]
                cells = [c for c in range(16) if sv[c] > 0 >= sv[c + 1]]
                if not cells:
                    continue
                lo, hi = float(sub[cells[-1]]), float(sub[cells[-1] + 1])
        elif np.isnan(vals[i]) or not vals[i] <= 0:
            continue
        try:
            got = _polish_touch(model, traj, targets, labels, phi, memo, lo, hi)
        except (_Undefined, ValueError):
            continue
        if got is not None:
            return got
    return None


def _domain_edge(defined, lo: float, hi: float, iterations: int) -> float:
    """The last point of [lo, hi] where ``defined`` holds, by bisection (it holds at lo,
    not at hi)."""
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        if mid <= lo or mid >= hi:
            break
        if defined(mid):
            lo = mid
        else:
            hi = mid
    return lo


def _polish_touch(model, traj, barrier, labels, phi, memo, lo: float, hi: float):
    """brentq on phi in the bracket [lo, hi], then the checks of :func:`_accept_touch`."""
    t_star = _brentq(phi, lo, hi, xtol=4e-16 * max(1.0, hi))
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


class _Undefined(Exception):
    """phi is not defined at this back-off point (another limit is crossed first)."""


def _bisect_backoff(model, traj, out, barrier, track):
    """(t_lo, t_hi): the latest viable time on ``traj`` before the crossing, bracketed."""
    t_hi = out.t
    starts = sorted({a.t_start for a in traj if a.t_start < t_hi}, reverse=True)
    t_lo = None
    for cand in starts:
        if _viable(model, traj, cand, barrier, track):
            t_lo = cand
            break
        t_hi = cand
    if t_lo is None:
        raise InfeasibleError(
            f"FP_CJ: no viable back-off point before u = {out.state.u:.6g} ({out.reason})",
            step="back-off", u=out.state.u)
    for _ in range(200):
        _check_budget(out.state.u)
        if t_hi - t_lo <= 4e-16 * max(1.0, t_hi):
            break
        mid = 0.5 * (t_lo + t_hi)
        if mid <= t_lo or mid >= t_hi:
            break
        if _viable(model, traj, mid, barrier, track):
            t_lo = mid
        else:
            t_hi = mid
    return t_lo, t_hi


def greedy_pass(model: SpanModel, barrier: LandingSet | None = None, partial: bool = False,
                landing: LandingSet | None = None, thorough: bool = False,
                fallbacks: list[float] | None = None):
    """Steps 1-3 of FP_CJ from (u_a, 0, 0); with a barrier, step 5 as well.

    Returns (arcs, how) where how is 'end' (the span end was reached) or 'landed' (the
    plan continues on the barrier from the end of the arcs). With ``partial`` (the
    backward pass), it returns (branches, how) instead: every maximal-jerk run with the
    trajectory before it, each up to the limit it crossed (see :class:`LandingSet`);
    a case the construction cannot resolve ends the pass there (how = 'partial').
    ``fallbacks``, when given, receives the u of every back-off that found no touch,
    landing or passage and took the latest viable point instead (bisection).
    """
    if not partial:
        return _greedy_pass(model, barrier, None, landing, thorough, fallbacks)
    branches: list[tuple[list[Segment], int]] = []
    try:
        _, how = _greedy_pass(model, barrier, branches, landing, thorough, fallbacks)
        return branches, how
    except BudgetExceededError:
        raise
    except InfeasibleError:
        return branches, "partial"


def _greedy_pass(model: SpanModel, barrier: LandingSet | None,
                 branches: list[tuple[list[Segment], int]] | None,
                 landing: LandingSet | None = None, thorough: bool = False,
                 fallbacks: list[float] | None = None):
    traj: list[Segment] = []
    st, t = State(model.u_a, 0.0, 0.0), 0.0
    last_q = -np.inf
    first_c: Control | None = None
    retry = None  # the last back-off onto a touch: (trajectory, crossing, run start, progress)
    for _ in range(MAX_BACKOFFS):
        _check_budget(st.u)
        arcs, out = run(model, st, t, +1, barrier, first=first_c)
        free = first_c is None  # the run took the greedy control itself (not a passage's)
        first_c = None
        traj += arcs
        if branches is not None and arcs:
            branches.append((list(traj), len(arcs)))
        if out.kind == "end":
            return traj, "end"
        if out.kind == "stall" and retry is not None and model.csj_arcs:
            # the touch led into a dead end: on a cubic span the back-off may instead
            # reach the constant-speed jerk arc and go on along it (see CSJ_LABEL)
            csj = _csj_backoff(model, *retry, None, -np.inf)
            retry = None
            if csj is not None:
                traj = csj[0] + csj[1]
                st, t = traj[-1].end, traj[-1].t_end
                last_q = st.u
                continue
        if out.kind == "stall":
            raise InfeasibleError(
                f"FP_CJ cannot resolve this case: after the back-off to u = {st.u:.6g} even the "
                f"maximal jerk stalls at u = {out.state.u:.6g} (the back-off ended in a dead end; "
                f"the greedy construction as built does not find the admissible continuation)",
                step="forward run", u=out.state.u)
        if not traj:
            raise InfeasibleError(
                f"FP_CJ: no admissible motion from rest at u = {st.u:.6g} ({out.reason})",
                step="start", u=st.u)
        # ---- step 2.3: back off to the latest point P whose minimal-jerk run touches the
        # limit (continuous root); bisection on viability where that is not defined
        progress = last_q + 1e-12 * (model.u_b - model.u_a)
        touch = _touch_backoff(model, traj, out, barrier, t, thorough, progress)
        if landing is not None and (touch is None or (thorough and len(landing.branches) > 1)):
            # step 5 onto a later branch of the backward pass: the latest P whose
            # minimal-jerk run lands on one of them (they bound nothing themselves).
            # The thorough depth also compares it with a touch found; the landing depth
            # searches only where no touch was found (where the quick depth fell back),
            # as both do onto the single first run (its landings are mostly found as
            # touches of the barrier)
            land = _landing_backoff(model, traj, t, out, landing)
            if land is not None and land[2] == "backward trajectory" and (
                    touch is None or _end_time(land[0]) > _end_time(touch[0])):
                touch = land
        passage = _vsc1_passage(model, traj, st, t, out, barrier, 41 if thorough else 13)
        if passage is not None and (touch is None or passage[3] > _end_time(touch[0])):
            head, q_arcs, first_c, _ = passage
            traj = head + q_arcs
            st, t = traj[-1].end, traj[-1].t_end
            last_q = st.u
            continue
        first_c = None
        retry = (traj, out, barrier, t, progress) if touch is not None else None
        if touch is not None:
            head, q_arcs, touched = touch
            traj = head + q_arcs
            if touched == "backward trajectory":
                return traj, "landed"
            st, t = traj[-1].end, traj[-1].t_end
            last_q = st.u
            continue
        t_lo, t_hi = _bisect_backoff(model, traj, out, barrier, None)
        head, P = _truncate(traj, t_lo)
        if fallbacks is not None:
            fallbacks.append(P.u)
        minus, out_m = run(model, P, t_lo, -1, barrier)
        csj = _csj_backoff(model, traj, out, barrier, t, progress, minus, t_lo)
        if csj is not None:
            traj = csj[0] + csj[1]
            st, t = traj[-1].end, traj[-1].t_end
            last_q = st.u
            continue
        _, Phi = _truncate(traj, t_hi)
        _, out_hi = run(model, Phi, t_hi, -1, barrier)
        if out_m.kind == "violation":
            raise InfeasibleError(
                f"FP_CJ: back-off from u = {P.u:.6g} is not viable ({out_m.reason})",
                                  step="back-off", u=P.u)
        label = out_hi.reason
        val, i, tau = (_touch_point(model, minus, barrier, label, out_hi.t) if minus
                       else (np.inf, 0, 0.0))
        if branches is not None and out_m.kind == "stall" and val > TOUCH_TOL:
            # the backward pass ends here: the minimal-jerk run from P comes to rest
            # inside the span without touching the limit, so it bounds nothing (the run
            # up to the crossing does). A run that touches it first goes on from there,
            # as in the forward pass (a minimal-jerk run always ends in a stall)
            return head, "partial"
        near_end = out_m.state.u >= model.u_b - 1e-7 * (model.u_b - model.u_a)
        if out_m.kind == "end" or (near_end and val > TOUCH_TOL):
            return head + minus, "end"
        if val > TOUCH_TOL:
            raise InfeasibleError(
                f"FP_CJ: the minimal-jerk back-off from u = {P.u:.6g} stalls at u = "
                f"{out_m.state.u:.6g} without touching a limit (closest: {label}, "
                f"margin {val:.2e})",
                step="back-off", u=P.u)
        q_arcs = minus[:i] + ([cut(minus[i], 0.0, tau)] if tau > 0 else [])
        traj = head + q_arcs
        if not q_arcs:
            raise InfeasibleError(f"FP_CJ: back-off made no progress at u = {P.u:.6g}",
                                  step="back-off", u=P.u)
        end = traj[-1].end
        if label == "backward trajectory" and _on_barrier(barrier, end):
            return traj, "landed"
        if (free and abs(end.u - st.u) <= 1e-12 * (model.u_b - model.u_a)
                and abs(traj[-1].t_end - t) <= 1e-12 * max(1.0, t)):
            # back at the state just left, whose run already took the greedy control (a
            # passage's continuation gets one more run from it, with that control)
            raise InfeasibleError(f"FP_CJ: back-off made no progress at u = {end.u:.6g} (its "
                                  f"touch is the point just left)", step="back-off", u=end.u)
        st, t = end, traj[-1].t_end
        last_q = st.u
    raise InfeasibleError(f"FP_CJ: more than {MAX_BACKOFFS} back-offs", step="forward pass")


def _csj_backoff(model: SpanModel, traj, out: Outcome, barrier, t_anchor: float,
                 progress: float, minus: list[Segment] | None, t_lo: float):
    """A P later than ``t_lo`` whose minimal-jerk run reaches the constant-speed jerk
    arc tangentially (see CSJ_LABEL), from where the maximal-jerk run goes on along it;
    or None. Searched only on cubic spans, on a sample of the current run: where no
    touch of a limit is found (t_lo the latest viable point, and only when the run from
    it, ``minus``, comes near that arc: u-dot above 0.8 s* somewhere), and where the
    touch found led into a dead end (``minus`` None)."""
    if not model.csj_arcs or (minus is not None and not minus):
        return None
    if minus is not None:
        ends = [a.end for a in minus]
        x3 = model.path.evaluate(np.array([q.u for q in ends]), 3)
        if not np.max(np.array([q.s for q in ends]) / model.csj_speed(x3)) >= 0.8:
            return None
    got = _touch_backoff(model, traj, out, barrier, t_anchor, True, progress,
                         first=(CSJ_LABEL,))
    if got is None or got[2] != CSJ_LABEL or _end_time(got[0]) <= t_lo:
        return None
    if got[0] and isinstance(got[0][-1], ConstantSpeedArc):
        return None  # a P on that arc itself would only come back to it
    return got


def _on_barrier(barrier: LandingSet | None, st: State) -> bool:
    """Whether a run of the backward pass covers ``st.u`` (then the touch of a back-off
    whose closest limit is the barrier is the landing: on a symmetric path both passes
    reach the same VSC1 passage); the touch may also be a VSC1 passage off every run."""
    return barrier is not None and barrier.branch_at(st.u, st.s) is not None


def _land(traj: list[Segment], backward: list[Segment]) -> list[Segment]:
    """Continue ``traj`` on the backward trajectory from the landing point onward."""
    q = traj[-1].end
    starts = np.array([a.u_start for a in backward])
    i = int(np.clip(np.searchsorted(starts, q.u, side="right") - 1, 0, len(backward) - 1))
    arc = backward[i]
    tau = float(arc.time_at(q.u)[0]) - arc.t_start
    first = cut(arc, tau, arc.duration)
    dt = traj[-1].t_end - first.t_start
    tail = [first.shifted(dt)] + [a.shifted(dt) for a in backward[i + 1:]]
    return traj + tail


#: values of the ``search`` option of :func:`plan_span`
SEARCHES = ("full", "quick")


def plan_span(path: Path, limits: Limits, u_a: float, u_b: float, search: str = "full",
              budget: float | None = None, **options: Any):
    """FP_CJ on the span [u_a, u_b]: segments (times from 0) and diagnostics.

    The construction runs in up to three depths. The quick one takes the backward
    trajectory as the maximal-jerk run from rest up to the first limit it meets, and
    searches back-off points on the arc starts. When its forward pass had to fall back
    on the latest viable back-off point somewhere (no touch found: the greedy
    construction may have passed a landing it does not see), the span is planned again
    against the whole backward pass, each of its maximal-jerk runs a landing target,
    and the faster of the two plans is kept (both are checked). When the quick depth
    cannot resolve the span, the thorough one runs: the backward pass with its own
    thorough back-offs, back-off searches on a sample of each run including the edge
    of the search function's domain, and denser VSC1 passage searches.

    ``search="quick"`` skips the second try (faster planning, a plan possibly slower
    to run); the thorough depth still runs where the quick one fails.

    Speed caps besides vmax: on a straight span ``axis_vmax`` becomes the constant
    feed bound min_k V_k / |t_k| (t the unit tangent; the chord error is 0 on a line);
    per-piece feed caps that are equal along the span fold into vmax. A curved span
    with ``axis_vmax``, ``chord_error`` or feed caps that vary along it raises
    InvalidInputError naming the bound (:func:`._constant_feed.constant_feed_limits`).

    ``budget`` (default None: none) bounds the construction's steps (events of a run,
    back-offs and bisection steps; one step costs about 1-5 ms of CPU on the benchmark
    suite): past it, the next step raises
    :class:`~feedplan.errors.BudgetExceededError` (an InfeasibleError, step
    ``"budget"``), also out of the depths that would otherwise try again (only the
    landing depth's second try, when the budget runs out in it, leaves the quick plan
    standing). Without a budget the construction is the same operation for operation.
    """
    if options:  # as FP_CA: a misspelt option must not be ignored silently
        raise InvalidInputError(f"FP_CJ: unknown option(s) {sorted(options)}; known: "
                                f"['budget', 'search']")
    if search not in SEARCHES:
        raise InvalidInputError(f"FP_CJ option search must be one of {SEARCHES}; got "
                                f"{search!r}")
    if budget is not None and (isinstance(budget, bool) or not isinstance(budget, int | np.integer)
                               or budget <= 0):
        raise InvalidInputError(f"FP_CJ option budget must be a positive whole number of "
                                f"construction steps or None; got {budget!r}")
    # the speed caps as one constant feed bound (a straight span, or equal per-piece
    # caps); refused where they are not (a curved span with axis_vmax or chord_error)
    limits = constant_feed_limits(path, limits, u_a, u_b)
    if budget is None:
        return _plan_span_depths(path, limits, u_a, u_b, search)
    token = _STEPS_LEFT.set([int(budget)])
    try:
        return _plan_span_depths(path, limits, u_a, u_b, search)
    finally:
        _STEPS_LEFT.reset(token)


def _plan_span_depths(path: Path, limits: Limits, u_a: float, u_b: float, search: str):
    """The depths of :func:`plan_span` (quick, then landing or thorough)."""
    line = straight_span(path, u_a, u_b)
    if line is not None:
        return _line_span(path, limits, u_a, u_b, line)
    fallbacks: list[float] = []
    try:
        quick = _plan_span(path, limits, u_a, u_b, "quick", fallbacks)
    except BudgetExceededError:
        raise
    except InfeasibleError as exc:
        try:
            return _plan_span(path, limits, u_a, u_b, "thorough")
        except BudgetExceededError:
            raise
        except InfeasibleError as deep:
            # the thorough verdict stands; the quick one is named by its step and u
            # only (its text is often the same as the thorough one's)
            if (deep.step, deep.u) == (exc.step, exc.u):
                raise deep from exc
            where = f"{exc.step}{'' if exc.u is None else f' at u = {exc.u:.6g}'}"
            raise InfeasibleError(f"{deep} (the quick search failed first: {where})",
                                  step=deep.step, u=deep.u) from exc
    if not fallbacks or search == "quick":
        return quick
    try:
        landed = _plan_span(path, limits, u_a, u_b, "landing")
    except InfeasibleError:  # (also out of budget: the quick plan is checked and stands)
        return quick  # the quick plan stands; the landing depth is only a second try
    faster = landed[0][-1].t_end < quick[0][-1].t_end * (1 - 1e-12)
    return landed if faster else quick


def _line_span(path: Path, limits: Limits, u_a: float, u_b: float, r1: np.ndarray):
    """A straight span: the seven-phase S-curve in closed form (:mod:`._scurve`), built
    from the same arcs as the greedy construction (which finds the same profile)."""
    model = SpanModel(path, limits, u_a, u_b)
    ratio = np.abs(r1)

    def binding(bound: np.ndarray) -> tuple[int, float]:
        """The axis whose bound allows the least of u's derivative, and that least."""
        per_u = np.full(ratio.shape, np.inf)
        np.divide(bound, ratio, out=per_u, where=ratio > 0)
        k = int(np.argmin(per_u))
        return k, float(per_u[k])

    k_j, j = binding(model.J)
    k_a, a = binding(model.A) if model.A is not None else (k_j, np.inf)
    v = np.inf if model.V is None else float(model.V / np.linalg.norm(r1))
    segs: list[Segment] = []
    st, t = State(u_a, 0.0, 0.0), 0.0
    phases = scurve_phases(u_b - u_a, v, a, j)
    for i, (sign, kind, dur) in enumerate(phases):
        if kind == "V":
            c = Control("V")
        else:
            k = k_j if kind == "J" else k_a
            c = Control(kind, k, sign * (1 if r1[k] > 0 else -1))
        arc, tau_max, why = build_arc(model, c, st, t)
        # the phase durations are exact; the arc's own end must agree with them, except
        # on the last phase: it ends at rest on the span end, a multiple root of the
        # axis cubic that a polynomial root finder splits (found to ~1e-4 only; the
        # final guard verifies the end state instead)
        if i < len(phases) - 1 and dur > tau_max * (1 + 1e-9):
            raise InfeasibleError(
                f"FP_CJ: the S-curve phase {c} of a straight span ends at {why} after "
                f"{tau_max:.9g} s, before its {dur:.9g} s", step="straight span", u=st.u)
        piece = cut(arc, 0.0, dur)
        segs.append(piece)
        st, t = piece.end, piece.t_end
    # (the phases are exact closed forms: the final guard that every caller runs on a
    # span plan, auto's and the driver's, checks this plan's continuity, rest at both
    # ends and limits; FP_CJ's own check of it too cost as much again on a program of
    # many lines)
    half = int(np.ceil(len(segs) / 2))
    return segs, {"forward": segs[:half], "backward": segs[half:]}


def _plan_span(path: Path, limits: Limits, u_a: float, u_b: float, depth: str,
               fallbacks: list[float] | None = None):
    """One depth ('quick', 'landing' or 'thorough', see :func:`plan_span`)."""
    model = SpanModel(path, limits, u_a, u_b)
    rev_model = SpanModel(ReversedPath(path, u_a, u_b), limits, u_a, u_b)
    thorough = depth == "thorough"
    # Step 4, backward trajectory: the greedy construction from (u_b, 0, 0) in reversed
    # time. Every maximal-jerk run of it, up to the limit it crossed, is a branch of
    # the landing set: each of its points can be continued admissibly to rest at u_b.
    # The quick depth keeps only the first run; the others the pass with its own
    # back-offs, as far as it resolves. Step 5 is the forward pass landing on them.
    if depth != "quick":
        rev_branches, _ = greedy_pass(rev_model, None, partial=True, thorough=thorough)
    else:
        first, _ = run(rev_model, State(u_a, 0.0, 0.0), 0.0, +1, None)
        rev_branches = [(first, len(first))] if first else []
    if not rev_branches:
        raise InfeasibleError("FP_CJ: no admissible motion into rest at the span end",
                              step="backward pass", u=u_b)
    every = LandingSet([Branch(unreverse(b, path, u_a, u_b), n) for b, n in rev_branches])
    # only the first run, from rest, bounds the forward trajectory (a state above it
    # cannot come to rest at u_b); the later ones are landing targets
    barrier = LandingSet(every.branches[:1])
    forward, how = greedy_pass(model, barrier, thorough=thorough,
                               landing=every if thorough or len(every.branches) > 1 else None,
                               fallbacks=fallbacks)
    if how != "landed":
        raise InfeasibleError("FP_CJ: the forward trajectory never met the backward one",
                              step="connection", u=u_b)
    q = forward[-1].end
    branch = every.branch_at(q.u, q.s)
    if branch is None:
        raise InfeasibleError(f"FP_CJ: the connection at u = {q.u:.6g} is on no backward "
                              f"trajectory", step="connection", u=q.u)
    segs = _merge(_land(forward, branch.arcs))
    _final_check(model, segs)
    diagnostics = {"forward": forward, "backward": branch.arcs}
    return segs, diagnostics


#: relative excess over a limit, or jump of s or w between segments, that the final
#: check of a span refuses (the closed forms themselves are exact to round-off)
FINAL_RTOL = 1e-7


#: u(t) may move against the integral of its u-dot by this much of a segment's u-range
U_JUMP_RTOL = 1e-6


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


def _merge(segs: list[Segment]) -> list[Segment]:
    """Drop zero-length pieces (consecutive arcs of one control stay separate)."""
    return [s for s in segs if s.duration > 0]
