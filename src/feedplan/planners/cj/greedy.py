"""The greedy pass: steps 1-3 of FP_CJ, with a barrier step 5 as well.

Maximal-jerk runs from rest; each crossing is met by a back-off (a touch, a landing, a
VSC1 passage or bisection) from which the construction resumes.
"""

from __future__ import annotations

import numpy as np

from ...arcs import Segment, State
from ...errors import BudgetExceededError, InfeasibleError
from .._phase import Control, SpanModel
from .backoff import _bisect_backoff, _csj_backoff, _touch_backoff, _touch_point
from .budget import _check_budget
from .landing import _landing_backoff, _on_barrier
from .mirror import SpanMirror, mirror_half
from .passage import _vsc1_passage
from .runs import run
from .tolerances import MAX_BACKOFFS, TOUCH_TOL
from .trajectory import LandingSet, _end_time, _truncate, cut


def greedy_pass(model: SpanModel, barrier: LandingSet | None = None, partial: bool = False,
                landing: LandingSet | None = None, thorough: bool = False,
                fallbacks: list[float] | None = None, mirror: SpanMirror | None = None):
    """Steps 1-3 of FP_CJ from (u_a, 0, 0); with a barrier, step 5 as well.

    Returns (arcs, how) where how is 'end' (the span end was reached) or 'landed' (the
    plan continues on the barrier from the end of the arcs). With ``partial`` (the
    backward pass), it returns (branches, how) instead: every maximal-jerk run with the
    trajectory before it, each up to the limit it crossed (see :class:`LandingSet`);
    a case the construction cannot resolve ends the pass there (how = 'partial').
    ``fallbacks``, when given, receives the u of every back-off that found no touch,
    landing or passage and took the latest viable point instead (bisection).
    With ``mirror`` (a span that is its own mirror image, :mod:`.mirror`), it returns
    (arcs up to the middle, 'mirrored') as soon as the trajectory passes the middle
    with u-ddot = 0 there (:func:`.mirror.mirror_half`).
    """
    if not partial:
        return _greedy_pass(model, barrier, None, landing, thorough, fallbacks, mirror)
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
                 fallbacks: list[float] | None = None, mirror: SpanMirror | None = None):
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
        half = None if mirror is None else mirror_half(model, traj, mirror)
        if half is not None:
            return half, "mirrored"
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
        t_touch = -np.inf if touch is None else _end_time(touch[0])
        passage = _vsc1_passage(model, traj, st, t, out, barrier, 41 if thorough else 13,
                                t_touch)
        if passage is not None and passage[3] > t_touch:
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
