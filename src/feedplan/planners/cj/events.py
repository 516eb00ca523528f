"""Events on an arc: the first margin to cross, or a tracked margin's minimum.

A sign change on a grid of the arc's own time, then ``brentq`` on the closed form
(:func:`scan`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...arcs import Segment
from ...limits import axis_name
from .._phase import Control, SpanModel
from .controls import _starts_on_passage
from .margins import CSJ_LABEL, _margin_row, _margins
from .numerics import _brentq, _minimize, _nan_to_num
from .tolerances import CROSS_TOL, DEPART_TOL, GRID, TRACK_SKIP
from .trajectory import LandingSet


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

    memo: dict[float, np.ndarray] = {}

    def margin_row(t):
        # each row once: brentq evaluates its bracket's ends again, which the scan has
        # just evaluated, and the columns of one cell share their rows (t = 0 is left
        # out: -0.0 would find 0.0's row)
        if t == 0:
            return _margin_row(model, arc, c, mode, t, barrier, csj)
        row = memo.get(t)
        if row is None:
            row = memo[t] = _margin_row(model, arc, c, mode, t, barrier, csj)
        return row

    def f_tr(t):
        row = margin_row(t).tolist()
        return min(_nan_to_num(row[col]) for col in tcs) + CROSS_TOL / 2

    def f(t, col):
        m = margin_row(t)[col]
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
