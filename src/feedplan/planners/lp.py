"""The grid optimizer as a planner: a station profile, its continuous time law, certified.

The optimizer (:mod:`._lp_core`, ``optimize_span``) returns u-dot^2 and u-ddot at
stations of the span, with its rows holding at the stations only. This module turns
that into a plan that holds everywhere: the closed-form time law of the station data
(:mod:`._timelaw`: a linear ODE in u-ddot on each interior interval, quintics from and
into rest at the ends), checked densely against every limit and slowed uniformly in
time by the factor the check asks for (:func:`._timelaw.certify`). Where that factor
exceeds 1 + ``TIGHTEN_WORTH``, the rows of the intervals that ask for it are tightened
by their need and the profile is solved again on the same stations (up to
``TIGHTEN_ROUNDS`` times, each kept only when the certified plan is faster): a local
excess, e.g. on a short G64 blend, then costs its own intervals' time instead of
slowing the whole span.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..arcs import Segment
from ..errors import InfeasibleError, InvalidInputError
from ..limits import Limits
from ..paths.base import Path
from ._lp_core import optimize_span, reoptimize_span
from ._timelaw import certify
from ._view import pieces_in

#: options passed on to the optimizer, each with its rule (checked here, once)
OPTIONS = ("stations", "tol", "max_iter")
#: the intervals a tightening round tightens: those whose need exceeds 1 + this (their
#: rows by their need; the profile is then solved again, :func:`._lp_core.reoptimize_span`)
TIGHTEN_TOL = 2e-4
#: most such rounds (each one more LP sequence on the same stations and a certificate)
TIGHTEN_ROUNDS = 3
#: a round only where the certificate's scaling exceeds 1 + this: the scaling is what a
#: round can win back at most (the span's time is the unscaled time law's times it). On
#: the suite's single curves the first certificate scales by 1 + 2e-5 ... 8e-4; where a
#: round ran there (1 + 3e-4 ... 8e-4: the 7-point B-spline, both lissajous curves) it
#: won 0.01-0.06 % of the time for 55-62 % more of the optimizer's CPU. On chains the
#: gain of later rounds was small too (rounds 2-3 on every span shortened Cereal's
#: machining by 0.15 % for 12 % more planning CPU, a pcb2gcode excerpt's by 0.04 % for
#: 34 % more), but a span under varying feed caps kept 1.0023 after the first (each
#: block 0.2 % under its F) and 1.0003 after the second
TIGHTEN_WORTH = 1e-3
#: the optimizer's tries of a span, in order, each where the one before failed; the
#: fourth with the rows that keep u-dot^2 >= 0 between the stations (``dips``: on
#: pcb2gcode's short G64 blends the LP's profile dipped below 0 between two stations in
#: every other try; last, so that every span the first three plan is planned as before)
TRIES: tuple[dict[str, bool], ...] = ({}, {"corners": True}, {"relative": True},
                                      {"dips": True})


def check_options(options: dict[str, Any], who: str = "LP") -> dict[str, Any]:
    """The optimizer's options, validated: ``stations`` (None, a number of stations
    >= 4, or an increasing 1-D array of at least 4 stations), ``tol`` (a number in
    (0, 1)), ``max_iter`` (an integer >= 1). Unknown names or bad values raise
    InvalidInputError naming the option and the value (the optimizer checks them again,
    with the span)."""
    unknown = set(options) - set(OPTIONS)
    if unknown:
        raise InvalidInputError(f"{who}: unknown option(s) {sorted(unknown)}; known: "
                                f"{sorted(OPTIONS)}")
    out: dict[str, Any] = {}
    if options.get("stations") is not None:
        st = options["stations"]
        if isinstance(st, bool):
            raise InvalidInputError(f"{who} option stations must be an integer >= 4 or an "
                                    f"increasing array of at least 4 stations; got {st!r}")
        if isinstance(st, int | np.integer):
            if st < 4:
                raise InvalidInputError(f"{who} option stations must be an integer >= 4 "
                                        f"or an increasing array of at least 4 stations; "
                                        f"got {st!r}")
            out["stations"] = int(st)
        else:
            try:
                arr = np.asarray(st, dtype=float)
            except (TypeError, ValueError):
                arr = np.zeros(0)
            if arr.ndim != 1 or arr.size < 4 or not np.all(np.isfinite(arr)) or np.any(
                    np.diff(arr) <= 0):
                raise InvalidInputError(f"{who} option stations must be an integer >= 4 "
                                        f"or an increasing 1-D array of at least 4 finite "
                                        f"stations; got {st!r}")
            out["stations"] = arr
    if options.get("tol") is not None:
        tol = options["tol"]
        if isinstance(tol, bool) or not isinstance(tol, int | float) or not 0 < tol < 1:
            raise InvalidInputError(f"{who} option tol must be a number in (0, 1); got "
                                    f"{tol!r}")
        out["tol"] = float(tol)
    if options.get("max_iter") is not None:
        it = options["max_iter"]
        if isinstance(it, bool) or not isinstance(it, int | np.integer) or it < 1:
            raise InvalidInputError(f"{who} option max_iter must be an integer >= 1; got "
                                    f"{it!r}")
        out["max_iter"] = int(it)
    return out


def plan_span(path: Path, limits: Limits, u_a: float, u_b: float,
              **options: Any) -> tuple[list[Segment], dict[str, Any]]:
    """The grid optimizer's plan of the span [u_a, u_b], rest to rest, certified.

    Parameters
    ----------
    path : Path
    limits : Limits
    u_a, u_b : float
        The span, 0 <= u_a < u_b <= 1.
    stations : int or ndarray, optional
        The optimizer's stations: how many (adaptively placed), or the stations
        themselves (from u_a to u_b). Default: the optimizer's.
    tol : float, optional
        The optimizer's convergence tolerance.
    max_iter : int, optional
        The optimizer's iteration limit.

    Returns
    -------
    segments : list of Segment
        A RestArc, StationArc segments (many intervals each), a RestArc; times from 0.
    diagnostics : dict
        ``stations`` (how many), ``iterations``, ``status``, ``time_optimizer`` [s]
        (the optimizer's own figure of the time), ``time_unscaled`` [s] (the time law's
        before certification), ``lambda`` (the certificate's time scaling, >= 1),
        ``end_intervals`` (how many station intervals each end quintic covers),
        ``end_m`` (their durations, as T u-dot / du at the far station),
        ``tightened`` (rounds of local tightening solved) and ``corner_stations``
        (True where the first try failed and the second filled in stations at the
        corner blends), ``relative_weights`` (True where both failed and the third
        planned with the first LPs' relative weights) and ``dip_rows`` (True where all
        three failed and the fourth planned with the rows that keep u-dot^2 >= 0 between
        the stations).

    Raises
    ------
    InvalidInputError
        Bad options (the message names the option and its value).
    InfeasibleError
        The station profile stalls inside or cannot be certified.
    """
    opts = check_options(options)
    # where a try fails: once more with stations filled in at the corner blends (G64
    # chains of short blends between lines, where the density leaves a blend without
    # stations); where that fails too, the first LPs' relative weights on the density's
    # stations; then the rows against u-dot^2 < 0 between stations. The last try's
    # failure is the span's. A try whose iteration HiGHS stopped (a later LP without an
    # optimal status: its profile is valid, not converged) is kept on one curve only
    # where no later try converges, the fastest of them. On a chain of pieces such a try,
    # one that needed HiGHS's interior point retry, and a failed tightening round fail
    # instead, and the driver splits the chain at a joint as it always did: of
    # pcb2gcode's ten chains planned whole so, the halves were faster on eight (by up to
    # 10 %; each half has its own stations), the program 254.603 s against 256.935 s
    best: tuple[dict[str, bool], Any, list[Segment], dict[str, Any]] | None = None
    chain = pieces_in(path, u_a, u_b) > 1
    for k, how in enumerate(TRIES):
        try:
            profile = optimize_span(path, limits, u_a, u_b, **how, **opts)
            stopped = str(profile.status).startswith("stopped")
            if chain:
                _refuse_rescued(profile, u_a)
            segs, info = certify(path, limits, profile)
        except InfeasibleError:
            if k == len(TRIES) - 1 and best is None:
                raise
            continue
        if not stopped:
            best = (how, profile, segs, info)
            break
        if best is None or info["time"] < best[3]["time"]:
            best = (how, profile, segs, info)
    assert best is not None  # (the last try raised otherwise)
    how, profile, segs, info = best
    corners, relative = how.get("corners", False), how.get("relative", False)
    dips = how.get("dips", False)
    rounds = 0
    slow = np.ones(profile.u.size)
    while rounds < TIGHTEN_ROUNDS and info["lambda"] > 1 + TIGHTEN_WORTH:
        need = np.asarray(info["interval_need"])
        hot = np.flatnonzero(need > 1 + TIGHTEN_TOL)
        hot = hot[(hot > 0) & (hot < need.size - 1)]  # (the rest ends: the end quintics)
        if not hot.size:
            break
        q = np.ones(profile.u.size)
        for side in (0, 1):  # both stations of a hot interval
            np.maximum.at(q, hot + side, need[hot])
        slow = slow * q
        try:
            tight = reoptimize_span(path, limits, profile, slow, dips=dips,
                                    **{k: v for k, v in opts.items() if k != "stations"})
            if chain:
                _refuse_rescued(tight, u_a)
            segs_t, info_t = certify(path, limits, tight)
        except InfeasibleError:  # (on one curve the certified plan in hand stays)
            if chain:
                raise
            break
        rounds += 1
        if info_t["time"] >= info["time"]:
            break
        profile, segs, info = tight, segs_t, info_t
    diag = {"stations": int(np.size(profile.u)), "iterations": int(profile.iterations),
            "status": str(profile.status), "time_optimizer": float(profile.time),
            "time_unscaled": float(info["time_unscaled"]), "lambda": float(info["lambda"]),
            "end_intervals": tuple(e.k for e in info["ends"]),
            "end_m": tuple(e.m for e in info["ends"]), "tightened": rounds,
            "corner_stations": corners, "relative_weights": relative, "dip_rows": dips}
    return segs, diag


def _refuse_rescued(profile: Any, u_a: float) -> None:
    """Raise InfeasibleError where HiGHS needed rescuing on ``profile`` (a later LP
    stopped without an optimal status, or the interior point retry): on a chain, whose
    halves plan faster (see :func:`plan_span`)."""
    status = str(profile.status)
    if status.startswith("stopped") or status.endswith("interior point retry"):
        raise InfeasibleError(f"grid optimizer: {status}", step="lp", u=u_a)
