"""The default method: per span, the faster verified plan of FP_CJ and the grid optimizer.

FP_CJ's greedy construction is exact where it resolves, but it gives up on some ordinary
curves and can take long; the grid optimizer (:mod:`.lp`) always returns a certified
plan, close to the optimum. Per span this method runs FP_CJ under a budget of construction
steps (``cj_budget``) and the optimizer, checks both with the final guard, and keeps the
faster; the span's diagnostics say which (``construction``), both times and why
FP_CJ gave up (``cj_error``).

On a straight span FP_CJ writes the classical seven-phase S-curve in closed form, the
time-optimal profile; the optimizer is not run there (``time_lp`` None). Nor is it
where FP_CJ's quick depth resolved the span without falling back on a back-off point
(the greedy construction of the paper, exact; ``compare=True`` runs the optimizer
there too). Measured by ``benchmarks/bench_compare_policy.py`` (110 problems of the
property suite and the curved spans of butterfly, leto and the helical thread milling,
all with ``compare=True``): on the 136 spans FP_CJ resolved without a fallback the
optimizer was never faster (its time 1.00005-1.0125 of FP_CJ's); on 2 of the 7 where
FP_CJ had fallen back it was, by up to 19 %.

FP_CJ is the paper's construction on one parametric curve. On a span that is a chain
of several pieces of a composite (a G64 chain of lines, arcs and blends, where the axis
jerk jumps at every joint) it is not tried by default (``cj_max_pieces``): measured on
such spans of the CAM programs in ``../shared/gcode/cam`` (3 to 53 pieces), it resolved
none of thirteen even without a step budget (1,100-4,300 steps each), and under its
budget each cost 1-3 s before the optimizer planned it. Nor is it tried where the
optimizer fails on a chain: on pcb2gcode's program it had been, on 52 chains of 23-249
pieces, and resolved none (85 s of the program's 394 s of planning); the driver splits
such a chain at a joint instead and plans its parts.

On a chain of lines, arcs and helices whose corners are quintic blends, with a line,
an arc or a helix at both ends (pcb2gcode's traces, most G64 chains of CAM programs,
SketchUcam's circles of R-word arcs), the corner look-ahead (:mod:`.lookahead`:
S-curves on the lines and arcs, a constant speed through each corner) plans first, in
closed form; where its plan passes the final guard neither FP_CJ nor the optimizer runs
(``lookahead=False``: the optimizer plans such chains too). On pcb2gcode's chains it
took 1/20 of the optimizer's CPU, and its plans were between 7 % faster and 4 % slower
than the optimizer's (``benchmarks/REPORT.md``). On an arc its ramps keep bounds that
hold for any speed up to the arc's top one; where that costs the plan more than
``LOOKAHEAD_ARC_GAP`` (its ``arc_gap``: fast arcs of small radius), the optimizer runs
as well and the faster plan is kept (``time_lookahead`` and ``time_lp`` both given).

Speed caps besides vmax (per-axis velocity, chord error, per-piece feed caps): FP_CJ
takes them only where they are one constant feed bound (a straight span, or equal
feed caps along it; :mod:`._constant_feed`). Elsewhere the span goes to the optimizer
alone, which honours them all, and ``cj_error`` says why FP_CJ was not run; should the
optimizer fail on a span whose only such cap is a varying feed cap, FP_CJ plans it
under the span's slowest F.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..arcs import Segment
from ..errors import InfeasibleError, InvalidInputError
from ..limits import Limits
from ..paths.base import Path
from ..paths.composite import Composite
from . import lookahead as chain_lookahead
from . import lp
from ._constant_feed import constant_feed_limits
from ._scurve import straight_span
from ._view import SpanView, pieces_in
from .cj import plan_span as cj_plan_span
from .driver import _guard

#: FP_CJ's default budget per span, in construction steps (events, back-offs and
#: bisection steps; see :func:`.cj.plan_span`). A count, so the default plan is the same
#: on every machine. FP_CJ's quick depth takes 109 steps on Example 1 (V = 80, A = 800,
#: J = 1e4), 171 on Example 2 (V = 100), 113 on the helix, 193 on the ellipse arc, 166
#: on the rose petal, 117 and 166 on the two lissajous curves, all exact (the
#: symmetric ones mirrored at their middle, :mod:`.cj.mirror`); the suite's other
#: curves take 488-2,807 steps (1-7 s of CPU) and go to the optimizer under this
#: budget (measured by benchmarks/cj_steps.py). On 200 problems of the property suite
#: (``problems(with_jerk=True)``, derandomized, FP_CJ without a budget) it resolved
#: 120 spans within 240 steps, 122 within 320 (the two more with fallbacks, where the
#: optimizer runs anyway) and 156 in all; 78 of the 200 spent the whole budget before
#: going to the optimizer, so each step of the budget is paid there.
DEFAULT_CJ_BUDGET = 240

#: FP_CJ's search depth in this method: "quick", without the landing depth's second try
#: where the quick depth fell back on a back-off point (see :func:`.cj.plan_span`), since
#: the optimizer runs there anyway. Measured on 120 problems of the property suite
#: (``problems(with_jerk=True)``, derandomized): "full" gave no plan faster than "quick"
#: on any of them; on Example 1 the second try spent the rest of the budget (the quick
#: depth takes 109 steps) and did not resolve.
DEFAULT_SEARCH = "quick"

#: the most pieces of a composite a span may have for FP_CJ to be tried on it first
#: (see the module's docstring); None: every span
DEFAULT_CJ_MAX_PIECES = 1

#: the look-ahead's plan of a chain with arcs or helices is kept without running the
#: optimizer where its ``arc_gap`` (:func:`.lookahead.plan_span`: the time its arcs'
#: conservative bounds cost) is at most this; above, the optimizer runs too and the
#: faster plan is kept
LOOKAHEAD_ARC_GAP = 2e-3

#: options of this method besides the optimizer's (:data:`.lp.OPTIONS`)
OPTIONS = ("cj_budget", "cj_max_pieces", "search", "lookahead", "compare")


def plan_span(path: Path, limits: Limits, u_a: float, u_b: float,
              **options: Any) -> tuple[list[Segment], dict[str, Any]]:
    """The faster verified plan of FP_CJ and the grid optimizer on [u_a, u_b].

    Parameters
    ----------
    path : Path
    limits : Limits
    u_a, u_b : float
    cj_budget : int or None, optional
        FP_CJ's budget for the span in construction steps (default
        ``DEFAULT_CJ_BUDGET``; None: no budget, FP_CJ runs to its end).
    cj_max_pieces : int or None, optional
        FP_CJ is tried only on spans of at most this many pieces of a composite
        (default ``DEFAULT_CJ_MAX_PIECES``; None: on every span).
    search : {"full", "quick"}, optional
        FP_CJ's search depth (see :func:`.cj.plan_span`; default ``DEFAULT_SEARCH``).
    compare : bool, optional
        False (default): the optimizer is not run where FP_CJ's greedy construction
        resolved the span without a fallback (module docstring); True: it runs beside
        FP_CJ on every curved span, and the faster plan is kept.
    lookahead : bool, optional
        True (default): a chain of lines, arcs and corners (:func:`.lookahead.applies`)
        is planned by the corner look-ahead where its plan passes the final guard (and
        the optimizer's too where its ``arc_gap`` exceeds ``LOOKAHEAD_ARC_GAP``: the
        faster is kept); False: by FP_CJ and the optimizer as every other span.
    stations, tol, max_iter : optional
        The optimizer's options (see :func:`.lp.plan_span`).

    Returns
    -------
    segments : list of Segment
    diagnostics : dict
        ``construction`` (``"cj"``, ``"lp"`` or ``"lookahead"``), ``guarded`` (True: the chosen plan
        passed the final guard under ``limits``), ``time_cj`` [s] (None where FP_CJ gave
        up), ``time_lp`` [s] (None where the optimizer was not run or failed),
        ``cj_error`` and ``lp_error`` (the reason, or None), ``lp_lambda`` (the
        optimizer's certificate scaling, where it ran), ``time_lookahead`` and
        ``lookahead_arc_gap`` (where the look-ahead's plan of a chain with arcs was
        compared with the optimizer's), and the chosen planner's own diagnostics.

    Raises
    ------
    InvalidInputError
        Unknown options or bad values (named).
    InfeasibleError
        Both constructions failed (the message gives both reasons).
    """
    unknown = set(options) - set(OPTIONS) - set(lp.OPTIONS)
    if unknown:
        raise InvalidInputError(f"auto: unknown option(s) {sorted(unknown)}; known: "
                                f"{sorted(OPTIONS + lp.OPTIONS)}")
    budget = options.get("cj_budget", DEFAULT_CJ_BUDGET)
    if budget is not None and (isinstance(budget, bool) or not isinstance(budget, int | np.integer)
                               or budget <= 0):
        raise InvalidInputError(f"auto option cj_budget must be a positive whole number of "
                                f"FP_CJ construction steps or None; got {budget!r}")
    max_pieces = options.get("cj_max_pieces", DEFAULT_CJ_MAX_PIECES)
    if max_pieces is not None and (isinstance(max_pieces, bool)
                                   or not isinstance(max_pieces, int | np.integer)
                                   or max_pieces <= 0):
        raise InvalidInputError(f"auto option cj_max_pieces must be a positive whole number "
                                f"of pieces or None; got {max_pieces!r}")
    if limits.jmax is None:
        raise InvalidInputError("auto (FP_CJ and the grid optimizer, jerk-confined) needs "
                                "jmax (per-axis jerk bound); got jmax=None (method='ca' "
                                "plans without it)")
    use_lookahead, compare = options.get("lookahead", True), options.get("compare", False)
    for name, flag in (("lookahead", use_lookahead), ("compare", compare)):
        if not isinstance(flag, bool | np.bool_):
            raise InvalidInputError(f"auto option {name} must be True or False; got "
                                    f"{flag!r}")
    cj_opts: dict[str, Any] = {"budget": budget, "search": options.get("search", DEFAULT_SEARCH)}
    lp_opts = lp.check_options({k: v for k, v in options.items() if k in lp.OPTIONS},
                               "auto")

    cj_res, cj_error, cj_refused = None, None, False
    pieces = pieces_in(path, u_a, u_b)
    chain = max_pieces is not None and pieces > max_pieces
    la_error, la_res = None, None
    if use_lookahead and chain_lookahead.applies(path, u_a, u_b):
        try:
            la_res = chain_lookahead.plan_span(path, limits, u_a, u_b)
            _guard(path, limits, la_res[0], "auto", u_a, u_b)
        except InfeasibleError as exc:
            la_res, la_error = None, _reason(exc)
        else:
            if la_res[1]["arc_gap"] <= LOOKAHEAD_ARC_GAP:
                diag = dict(la_res[1])
                diag.update(construction="lookahead", guarded=True, time_cj=None,
                            time_lp=None, cj_error="not run: the chain's look-ahead plan",
                            lp_error="not run: the chain's look-ahead plan", lp_lambda=None)
                return la_res[0], diag
    try:
        cj_limits = constant_feed_limits(path, limits, u_a, u_b)
    except InvalidInputError as exc:  # a speed cap FP_CJ does not take on this span
        cj_error, cj_refused = f"speed caps: {exc}", True
    else:
        if chain:
            cj_error = (f"pieces: not tried, a chain of {pieces} pieces (cj_max_pieces="
                        f"{max_pieces})")
        else:
            cj_res, cj_error = _run_cj(path, limits, cj_limits, u_a, u_b, cj_opts)
    lp_res, lp_error = None, None
    straight = cj_res is not None and _straight(path, u_a, u_b)
    exact = (cj_res is not None and not compare and cj_res[1].get("depth") == "quick"
             and cj_res[1].get("fallbacks") == 0)
    if exact:
        lp_error = "not run: FP_CJ's greedy construction resolved the span without a fallback"
    if not (straight or exact):
        try:
            lp_res = lp.plan_span(path, limits, u_a, u_b, **lp_opts)
            _guard(path, limits, lp_res[0], "lp", u_a, u_b)
        except InfeasibleError as exc:
            lp_res, lp_error = None, _reason(exc)
    if lp_res is None and cj_refused and not limits.has_speed_caps:
        # only the feed caps vary: FP_CJ under the slowest of them is a valid plan
        slow = constant_feed_limits(path, limits, u_a, u_b, slowest_feed=True)
        cj_res, why = _run_cj(path, limits, slow, u_a, u_b, cj_opts)
        assert cj_error is not None  # a refusal of FP_CJ sets its reason
        cj_error += (f"; under the slowest F it failed too: {why}" if why else
                     "; planned under the span's slowest F (the optimizer failed)")
    t_cj = None if cj_res is None else float(cj_res[0][-1].t_end - cj_res[0][0].t_start)
    t_lp = None if lp_res is None else float(lp_res[0][-1].t_end - lp_res[0][0].t_start)
    t_la = None if la_res is None else float(la_res[0][-1].t_end - la_res[0][0].t_start)
    if la_res is not None and t_la is not None:  # a look-ahead plan whose arcs' bounds
        if t_lp is None or t_la <= t_lp:  # cost it more than LOOKAHEAD_ARC_GAP
            diag = dict(la_res[1])
            diag.update(construction="lookahead", guarded=True, time_cj=None, time_lp=t_lp,
                        time_lookahead=t_la, cj_error=cj_error, lp_error=lp_error,
                        lp_lambda=None if lp_res is None else lp_res[1].get("lambda"))
            return la_res[0], diag
    if cj_res is None and lp_res is None:
        raise InfeasibleError(f"auto: neither construction planned the span [{u_a:.6g}, "
                              f"{u_b:.6g}]: FP_CJ: {cj_error}; LP: {lp_error}"
                              + ("" if la_error is None else f"; look-ahead: {la_error}"),
                              step="auto", u=u_a)
    # FP_CJ's plan is exact: it wins a tie
    take_cj = cj_res is not None and (t_lp is None or (t_cj is not None and t_cj <= t_lp))
    chosen = cj_res if take_cj else lp_res
    assert chosen is not None  # (one of them is, by the test above)
    segs, own = chosen
    diag = dict(own)
    diag.update(construction="cj" if take_cj else "lp", guarded=True, time_cj=t_cj,
                time_lp=t_lp, time_lookahead=t_la,
                lookahead_arc_gap=None if la_res is None else la_res[1]["arc_gap"],
                cj_error=cj_error, lp_error=lp_error, lookahead_error=la_error,
                lp_lambda=None if lp_res is None else lp_res[1].get("lambda"))
    if cj_res is not None:  # (also where the optimizer's plan was kept)
        diag.update(depth=cj_res[1].get("depth"), fallbacks=cj_res[1].get("fallbacks"))
    return segs, diag


def _run_cj(path: Path, limits: Limits, cj_limits: Limits, u_a: float, u_b: float,
            cj_opts: dict[str, Any]) -> tuple[Any, str | None]:
    """FP_CJ under ``cj_limits``, guarded against the full ``limits``: (result, None) or
    (None, the reason it failed)."""
    try:
        res = cj_plan_span(path, cj_limits, u_a, u_b, **cj_opts)
        _guard(path, limits, res[0], "cj", u_a, u_b)
    except InfeasibleError as exc:
        return None, _reason(exc)
    return res, None


def _reason(exc: InfeasibleError) -> str:
    """'step: message' of an InfeasibleError (step 'budget' where FP_CJ ran out of time)."""
    return f"{exc.step}: {exc}" if exc.step else str(exc)


def _straight(path: Path, u_a: float, u_b: float) -> bool:
    """Whether FP_CJ planned [u_a, u_b] as a straight span (the S-curve in closed form):
    a Line, or one Line piece of a composite (the driver plans a composite's span on
    its span view)."""
    if isinstance(path, Composite) and (u_a, u_b) != (0.0, 1.0):
        return straight_span(SpanView(path, u_a, u_b), 0.0, 1.0) is not None
    return straight_span(path, u_a, u_b) is not None
