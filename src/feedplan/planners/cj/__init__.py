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
   On a span that is its own mirror image (:mod:`.mirror`) the forward pass stops
   where it passes the middle with u-ddot = 0, and the plan is the trajectory up to
   there and its mirror image.
3. The assembled plan is checked against every limit on a dense grid of the
   closed forms; a violation raises ``InfeasibleError`` rather than returning.

The construction's rooms, from the bottom up (each imports only those above it):

* :mod:`.tolerances` and :mod:`.budget`: the named tolerances and counts; the step
  budget of one :func:`plan_span`.
* :mod:`.numerics`: polynomial roots, bracketed roots, bounded minima.
* :mod:`.trajectory`: arcs cut at local times, chains of them, s(u) lookups and the
  landing set of the backward trajectories.
* :mod:`.controls`: the greedy control at a state (:func:`decide`) and the arc it
  drives (:func:`build_arc`).
* :mod:`.margins` and :mod:`.events`: the normalized margins along an arc and the
  first event on it (:func:`scan`).
* :mod:`.runs`: a run of one greedy mode until an event ends it (:func:`run`).
* :mod:`.touch`, :mod:`.backoff`, :mod:`.passage`, :mod:`.landing`: step 2.3's
  back-off (a touch located and checked, the searches for it, VSC1 passages) and
  step 5's connection.
* :mod:`.mirror`: a span that is its own mirror image, planned as the forward pass
  to its middle and its mirror image.
* :mod:`.greedy`: the pass (:func:`greedy_pass`).
* :mod:`.line` and :mod:`.check`: the closed-form S-curve of a straight span; the
  final check of a span plan.
* here: :func:`plan_span`, its depths and one depth's steps 4, forward pass, 5 and
  final check (``_plan_span``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ...arcs import State
from ...errors import BudgetExceededError, InfeasibleError, InvalidInputError
from ...limits import Limits
from ...paths.base import Path
from .._constant_feed import constant_feed_limits
from .._phase import SpanModel
from .._reverse import ReversedPath, unreverse
from .._scurve import straight_span
from .budget import _STEPS_LEFT
from .check import _final_check
from .controls import build_arc, decide
from .events import Event, scan
from .greedy import greedy_pass
from .landing import _land
from .line import _line_span
from .margins import CSJ_LABEL, VSC2_LABEL
from .mirror import mirror_image, span_mirror
from .numerics import _poly_roots
from .runs import Outcome, run
from .trajectory import Branch, LandingSet, Trajectory, _merge, cut

__all__ = ["plan_span", "SEARCHES", "build_arc", "decide", "Event", "scan", "Outcome", "run",
           "greedy_pass", "Trajectory", "Branch", "LandingSet", "cut", "CSJ_LABEL",
           "VSC2_LABEL", "_final_check", "_poly_roots"]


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

    The diagnostics hold the ``forward`` and ``backward`` trajectories, the ``depth``
    whose plan is returned (``"straight"``, ``"quick"``, ``"landing"`` or
    ``"thorough"``) and ``fallbacks``: how many times the quick depth's forward pass fell
    back on the latest viable back-off point (0: the greedy construction resolved
    without one; None after the thorough depth) and ``mirrored`` (True where the span is
    its own mirror image and the plan is the forward pass to its middle and the mirror
    image of that half, :mod:`.mirror`).

    ``budget`` (default None: none) bounds the construction's steps (events of a run,
    back-offs and bisection steps; one step costs about 1-5 ms of CPU on the benchmark
    suite): past it, the next step raises
    :class:`~feedplan.errors.BudgetExceededError` (an InfeasibleError, step
    ``"budget"``), also out of the depths that would otherwise try again (only the
    landing depth's second try, when the budget runs out in it, leaves the quick plan
    standing; it is not started where less of the budget is left than the quick depth
    took). Without a budget the construction is the same operation for operation.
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
        segs, diag = _line_span(path, limits, u_a, u_b, line)
        return segs, {**diag, "depth": "straight", "fallbacks": 0, "mirrored": False}
    fallbacks: list[float] = []
    left = _STEPS_LEFT.get()  # (None: no budget)
    before = left[0] if left is not None else 0
    try:
        quick = _plan_span(path, limits, u_a, u_b, "quick", fallbacks)
    except BudgetExceededError:
        raise
    except InfeasibleError as exc:
        try:
            segs, diag = _plan_span(path, limits, u_a, u_b, "thorough")
            return segs, {**diag, "depth": "thorough", "fallbacks": None}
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
    quick[1].update(depth="quick", fallbacks=len(fallbacks))
    if not fallbacks or search == "quick":
        return quick
    if left is not None and left[0] < before - left[0]:
        # the landing depth plans the span again, its backward pass in full: it takes
        # about as many steps as the quick depth did (141 where the quick one took 157
        # and 159, the two of ten tries under the default budget that resolved, on 110
        # problems of the property suite); with fewer left, it is not started
        return quick
    try:
        landed = _plan_span(path, limits, u_a, u_b, "landing")
    except InfeasibleError:  # (also out of budget: the quick plan is checked and stands)
        return quick  # the quick plan stands; the landing depth is only a second try
    landed[1].update(depth="landing", fallbacks=len(fallbacks))
    faster = landed[0][-1].t_end < quick[0][-1].t_end * (1 - 1e-12)
    return landed if faster else quick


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
    mirror = span_mirror(model)
    forward, how = greedy_pass(model, barrier, thorough=thorough,
                               landing=every if thorough or len(every.branches) > 1 else None,
                               fallbacks=fallbacks, mirror=mirror)
    if how == "mirrored":
        assert mirror is not None  # (the pass mirrors only where the span has one)
        second = mirror_image(model, mirror, forward)
        segs = _merge(forward + second)
        _final_check(model, segs)
        return segs, {"forward": forward, "backward": _merge(second), "mirrored": True}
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
    diagnostics = {"forward": forward, "backward": branch.arcs, "mirrored": False}
    return segs, diagnostics
