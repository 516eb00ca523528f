"""Independent references for FP_CJ total times.

Two solvers that share no code with the planners (they use only ``Path`` derivatives
and ``Limits``):

* :func:`shoot` — given a control structure (labels such as ``"+Jx"``, ``"-Ay"``,
  ``"V"``) and a guess of its durations, solve the exact rest-to-rest switching
  conditions by shooting with a DOP853 integration of the time-domain ODE
  (u, s, w)' = (s, w, z). Accurate to ~1e-12 in time. Says whether the structure
  respects every limit.
* :func:`collocation_optimum` — a structure-agnostic minimum time by direct
  transcription (CasADi + IPOPT, N = 100, 200, 400, Richardson-extrapolated). It
  checks that a structure is globally optimal, and its ``structure()`` gives a
  guess for :func:`shoot`. Needs the optional ``casadi`` package.

Typical use in a test of a planner::

    from feedplan.reference import reference_time
    plan = feedplan.plan(path, limits)
    assert plan.total_time == pytest.approx(reference_time(plan), rel=1e-4)

(the plan's u ranges tell which jerk arcs cross x_k' = 0: those become
:class:`Passage` points, one extra condition each). Cost: ~1 s for Example 1 and
the straight-line S-curves, minutes for Example 2 (VSC1 passages; every residual
is a full DOP853 integration at rtol 1e-12), so keep such cases behind
``FEEDPLAN_LARGE=1``.

Without any planner::

    from feedplan.reference import collocation_optimum, shoot
    opt = collocation_optimum(path, limits)          # T* to ~1e-5
    controls, guess = opt.structure()                # e.g. ['+Jx', '+Jy', ...]
    exact = shoot(path, limits, controls, guess)     # T to ~1e-12, limits_ok
    # or, with passages and switch positions read off the collocation:
    exact = shoot(path, limits, **opt.shooting_guess())

What the shooting does not do: it solves the switching conditions of the structure
it is given; it does not prove that structure optimal (that is the collocation's
job), and it reports, not repairs, a structure that breaks a limit
(``limits_ok`` / ``violations``). Paths with breakpoints are integrated across them
without stopping (DOP853 then loses some accuracy at the jump of the third
derivative).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import InvalidInputError
from ..limits import AXIS_NAMES
from .collocation import CollocationResult, collocation_optimum, richardson
from .shooting import Passage, ShootingResult, shoot

__all__ = [
    "CollocationResult",
    "Passage",
    "ShootingResult",
    "collocation_optimum",
    "reference_time",
    "richardson",
    "shoot",
    "structure_of",
]


def structure_of(segments: Any) -> tuple[list[str], np.ndarray]:
    """Control labels and durations of a list of segments, equal neighbours merged.

    Parameters
    ----------
    segments : sequence of objects with ``.control`` (str) and ``.duration`` [s]
        For example ``plan.segments``. Segments of zero duration are skipped.

    Returns
    -------
    controls : list of str
    durations : ndarray, shape (len(controls),) [s]
    """
    labels: list[str] = []
    durs: list[float] = []
    for seg in segments:
        d = float(seg.duration)
        if d <= 0:
            continue
        if labels and labels[-1] == seg.control:
            durs[-1] += d
        else:
            labels.append(seg.control)
            durs.append(d)
    return labels, np.array(durs)


def reference_time(plan: Any, *, details: bool = False, **shoot_options: Any):
    """Shooting total time of a finished plan's own control structure.

    The plan's segments are split at its stops (``plan.stops``); per span, consecutive
    segments with the same control label are merged and their durations are the
    initial guess of :func:`shoot`; the u at the merged switches tells crossings from
    bang switches, and a merged +-Jk or +-Ak group whose u range contains a zero of x_k'
    becomes a :class:`Passage` (guessed from ``plan.t_at`` / ``plan.u_dot``). Only the
    labels and the guesses come from the plan: the returned time satisfies the exact
    switching conditions independently.

    Parameters
    ----------
    plan : feedplan.Plan
        Needs ``segments`` (``.control``, ``.duration``, ``.u_start``, ``.u_end``),
        ``path``, ``limits`` and ``stops``.
    details : bool
        Also return the :class:`ShootingResult` of every span.
    **shoot_options
        Passed to :func:`shoot` (e.g. ``switches``).

    Returns
    -------
    float [s]
        Sum of the spans' shooting times; with ``details`` a tuple
        ``(total, [ShootingResult, ...])``.

    Raises
    ------
    InvalidInputError
        The plan has no segment in a span.
    InfeasibleError
        A span's shooting did not converge (or meets a singular point).
    """
    edges = sorted(float(u) for u in plan.stops)
    if not edges or edges[0] > 0.0:
        edges = [0.0, *edges]
    if edges[-1] < 1.0:
        edges = [*edges, 1.0]
    tol = 1e-9
    results = []
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        if b <= a:
            continue
        segs = [s for s in plan.segments
                if s.u_start >= a - tol and s.u_end <= b + tol and s.u_end > s.u_start - tol]
        labels, durs = structure_of(segs)
        if not labels:
            raise InvalidInputError(f"plan has no segment of positive duration in span [{a}, {b}]")
        ranges = _label_ranges(segs)
        opts = dict(shoot_options)
        opts.setdefault("switch_u_guess", [hi for _, hi in ranges[:-1]])
        if "passages" not in opts:
            opts["passages"] = _passages(plan, labels, durs, ranges)
        results.append(shoot(plan.path, plan.limits, labels, durs, a, b, **opts))
    total = float(sum(r.total_time for r in results))
    return (total, results) if details else total


def _label_ranges(segments: Any) -> list[tuple[float, float]]:
    """(u_start, u_end) of each merged group of :func:`structure_of`."""
    out: list[list[float]] = []
    last = None
    for seg in segments:
        if float(seg.duration) <= 0:
            continue
        if out and last == seg.control:
            out[-1][1] = float(seg.u_end)
        else:
            out.append([float(seg.u_start), float(seg.u_end)])
            last = seg.control
    return [(lo, hi) for lo, hi in out]


def _passages(plan: Any, labels: list[str], durs: np.ndarray,
              ranges: list[tuple[float, float]]) -> list[Passage]:
    """Points where a merged +-Jk or +-Ak group crosses x_k' = 0, with guesses from the
    plan."""
    out = []
    for i, (lab, (lo, hi)) in enumerate(zip(labels, ranges, strict=True)):
        if lab[1:2] not in ("J", "A") or hi - lo <= 1e-9:
            continue
        k = AXIS_NAMES.index(lab[2]) if not lab[2:].startswith("q") else int(lab[3:])
        # the ends count too (a passage may sit just inside one); an end on x_k' = 0
        # itself (to round-off) is no crossing inside the group
        g = np.linspace(lo, hi, 257)
        v = plan.path.evaluate(g, 1)[:, k]
        v = np.where(np.abs(v) <= 1e-12 * np.max(np.abs(v)), 0.0, v)
        # sign changes between consecutive nonzero samples: a sample on x_k' = 0 itself
        # (a group symmetric about the passage has one in its middle) is the passage
        nz = np.flatnonzero(v != 0.0)
        for j, m in zip(nz[:-1], nz[1:], strict=True):
            if np.sign(v[j]) * np.sign(v[m]) >= 0:
                continue
            if m > j + 1:
                ur = float(0.5 * (g[j + 1] + g[m - 1]))
            else:
                ur = float(g[j] - v[j] * (g[m] - g[j]) / (v[m] - v[j]))
            if not lo + 1e-6 * (hi - lo) < ur < hi - 1e-6 * (hi - lo):
                continue  # the group starts or ends on the passage: not inside it
            t_in = float(plan.t_at(ur)) - float(plan.t_at(lo))
            out.append(Passage(i, ur, float(plan.u_dot(ur)), min(max(t_in, 0.0), durs[i])))
            break  # at most one passage per merged group
    return out
