"""VSC1: the back-off onto a turn of an axis passed with zero axis velocity.

The minimal-jerk arc of the axis reaches x_k' = 0 stationary; the passage arc forced
onto that point, and its admissibility.
"""

from __future__ import annotations

import numpy as np

from ...arcs import AxisMotionArc, Segment, State
from ...errors import BudgetExceededError, InfeasibleError
from .._phase import Control, SpanModel
from .controls import _control_of
from .events import scan
from .numerics import _brentq_settled, _poly_roots
from .runs import Outcome, run
from .tolerances import SETTLED_TOL
from .touch import _Undefined
from .trajectory import LandingSet, _state_on, _truncate


def _vsc1_passage(model: SpanModel, traj: list[Segment], anchor: State, t_anchor: float,
                  out: Outcome, barrier: LandingSet | None, samples: int = 13,
                  after: float = -np.inf):
    """Back-off onto a VSC1 passage: the minimal-jerk arc of the axis k that has its
    next x_k' = 0 at u0 reaches u0 with zero axis velocity (its cubic stationary
    exactly at x_k(u0)), then continues with the same axis jerk on the other side; or
    the run's acceleration arc of that axis does (its parabola stationary there), and
    continues with the same axis acceleration.

    phi(t_P) = dir * (x_k(u0) - x_k(tau_s)) / |x_k(u0) - x_k(P)| on the cubic of that
    arc (tau_s: its first stationary time) is continuous in the back-off time t_P:
    positive when the axis turns before u0, negative when it would overshoot. The
    latest sign change on a sample of the current run is polished with brentq.
    Returns (head, arcs P..u0, control after u0, t_P) or None. A passage counts only
    where its t_P is later than ``after`` (the back-off time of a touch found): the
    sample's cells that end before it are not tried (their trial runs not made).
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
        got = _vsc1_passage_onto(model, traj, t_anchor, out, barrier, samples, u0, k, after)
        if got is not None and (best is None or got[3] > best[3]):
            best = got
    return best


def _vsc1_passage_onto(model: SpanModel, traj: list[Segment], t_anchor: float, out: Outcome,
                       barrier: LandingSet | None, samples: int, u0: float, k: int,
                       after: float = -np.inf):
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
    # a root in a cell that ends by ``after`` cannot be later than the touch found: the
    # sample from the last point before it (the same points, fewer of them tried)
    first = max(int(np.searchsorted(ts, after, side="right")) - 1, 0)
    found = None
    # the axis arc that meets u0 is the last one of its axis in the run, or (when the
    # run grazes a CASS just before u0 and comes back) the first one: phi of each is
    # continuous in t_P; the latest root of either is the back-off point
    for pick in ("last", "first"):
        vals = [np.nan] * first
        for tt in ts[first:]:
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
                t_star = _brentq_settled(lambda t, pick=pick: k_arc(t, pick)[0],
                                         float(ts[i - 1]), float(ts[i]),
                                         4e-16 * max(1.0, ts[i]), SETTLED_TOL)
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
