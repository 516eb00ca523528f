"""Shooting solution of a given bang-bang(-singular) control structure.

The problem is written in the time domain: state y = (u, s, w) with s = du/dt,
w = d2u/dt2, control z = d3u/dt3, so that u' = s, s' = w, w' = z. This ODE is
regular at s = 0 (the u-domain form is not), so rest-to-rest spans integrate
from the exact start state (u_a, 0, 0).

On a segment labelled

* ``+Jk`` / ``-Jk``: z makes the jerk of axis k equal +-J_k,
  z = (+-J_k - x_k''' s^3 - 3 x_k'' s w) / x_k';
* ``+Ak`` / ``-Ak``: z keeps the acceleration of axis k constant (its jerk zero),
  z = (- x_k''' s^3 - 3 x_k'' s w) / x_k'; the value +-A_k itself is imposed by
  the entry condition;
* ``V``: z keeps the feed sigma s constant, z = -(sigma'' s^3 + 3 sigma' s w) / sigma,
  sigma = |r'|; the value V is imposed by the entry condition.

Unknowns: the n segment durations. Equations:

* the end state (u, s, w) = (u_b, 0, 0): 3 equations;
* one group per *natural* switch P -> Q (the incoming constraint becomes active
  by itself, so its time is not free):

  - entering ``V``: feed = V and d(feed)/dt = 0 (2 equations; the feed bound has
    relative degree 2 in z, so it must be reached tangentially);
  - entering ``+-Ak``: a_k = +-A_k (1 equation; relative degree 1);
  - ``Jk -> Jm``, m != k, when both bound z from the same side (side = label sign
    times the sign of x_k' at the switch; with x' > 0 that is the same label sign):
    a crossing of the switching surface ("CASS"): axis m's jerk, evaluated with the
    old control, reaches its bound, i.e. z is continuous (1 equation);
  - a +-Jk segment that passes x_k' = 0 (a :class:`Passage`, VSC1): its control
    law is 0/0 there, and the arc is smooth only if the numerator vanishes too
    (1 equation; the segment is split at the point and integrated away from it);
  - every other switch (a jerk sign change, leaving an A or V arc) is *free*:
    0 equations; its time is fixed by the end conditions.

The structure is well posed when equations == unknowns (e.g. the rest-to-rest
S-curve +J, +A, -J, V, -J, -A, +J: 3 + 1 + 2 + 1 = 7; Example 1's
+Jx, +Jy, -Jx, -Jy, +Jy: 3 + 1 (+Jx->+Jy) + 1 (-Jx->-Jy) = 5). The rule can be
overridden per switch with ``switches``.

The equations are solved by :func:`scipy.optimize.least_squares` on the durations,
each residual evaluation integrating the ODE with DOP853 at rtol 1e-12. The guess
(for example a planner's durations) only selects the solution branch; the solution
satisfies the exact conditions independently of where it came from. Every limit is
then checked on a dense sample of the solution.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy import integrate, optimize

from ..errors import InfeasibleError, InvalidInputError
from ..limits import Limits, axis_name
from ..paths.base import Path
from ._common import Control, PathDerivatives, kinematics, parse_control

#: Relative tolerance of the DOP853 integration of every segment.
ODE_RTOL = 1e-12
#: Scaled residual norm below which the shooting equations count as solved.
RESIDUAL_TOL = 1e-9
#: A limit counts as respected when the sampled peak ratio is <= 1 + this.
LIMIT_SLACK = 1e-7

SWITCH_RULES = ("auto", "free", "crossing")


@dataclass
class ShootingResult:
    """Outcome of :func:`shoot`.

    Attributes
    ----------
    total_time : float [s]
        Sum of the converged durations.
    durations : ndarray, shape (n,) [s]
        Converged duration of each segment.
    controls : list of str
        The control labels, as given.
    switch_times : ndarray, shape (n - 1,) [s]
        Times of the switches, from the span start.
    switch_u : ndarray, shape (n - 1,)
        Curve parameter at the switches.
    states : ndarray, shape (n + 1, 3)
        (u, s, w) at the span start, at every switch and at the end.
    residual : ndarray
        Scaled residuals at the solution (end state, then switch conditions).
    n_equations, n_unknowns : int
        Size of the shooting system (see the module docstring for the rule).
    peak_ratios : dict
        ``{"jerk": {"x": ...}, "acceleration": {...}, "feed": float}``: sampled peak
        |quantity| / limit along the solution (only for the limits given).
    min_s : float [1/s]
        Smallest du/dt sampled strictly inside the span (must be >= 0).
    limits_ok : bool
        Every peak ratio <= 1 + LIMIT_SLACK and du/dt >= 0 inside.
    violations : list of str
        What is violated and where, when ``limits_ok`` is False.
    nfev : int
        Residual evaluations used by the solver.
    passages : list of (int, float, float)
        (segment index, u, du/dt) of every x_k' = 0 passage, converged.
    """

    total_time: float
    durations: np.ndarray
    controls: list[str]
    switch_times: np.ndarray
    switch_u: np.ndarray
    states: np.ndarray
    residual: np.ndarray
    n_equations: int
    n_unknowns: int
    peak_ratios: dict[str, Any] = field(default_factory=dict)
    min_s: float = 0.0
    limits_ok: bool = True
    violations: list[str] = field(default_factory=list)
    nfev: int = 0
    passages: list[tuple[int, float, float]] = field(default_factory=list)

    def __repr__(self) -> str:
        sw = ", ".join(f"{u:.4f}" for u in self.switch_u)
        return (f"ShootingResult(total_time={self.total_time:.12g} s, controls={self.controls}, "
                f"switch u=[{sw}], limits_ok={self.limits_ok})")


class _Problem:
    """The ODE, the control laws and the switch conditions of one structure.

    Unknowns x: the durations of the *expanded* segments (a segment with a VSC1
    passage is split into the halves before and after it), then one du/dt value per
    passage. Between consecutive anchors (the rest start, each passage point, the
    rest end) the state is integrated forward from the left anchor and, when the
    right anchor is a passage, backward from it across the half that ends there;
    the two meet at a junction where the states must agree (3 equations).
    """

    def __init__(self, path: Path, limits: Limits, controls: list[Control],
                 rules: list[str], u_a: float, u_b: float, t_scale: float,
                 passages: list[tuple[int, float]], switch_u: Sequence[float] | None = None):
        self.path = path
        self.d = PathDerivatives(path)
        self.dim = path.dim
        self.J = limits.jerk(self.dim)
        self.A = limits.acceleration(self.dim)
        self.V = limits.vmax
        self.controls = controls
        self.u_a, self.u_b = u_a, u_b
        du = u_b - u_a
        self.scale = np.array([du, du / t_scale, du / t_scale**2])
        self.t_scale = t_scale
        self.atol = 1e-14 * self.scale
        su = [None] * (len(controls) - 1) if switch_u is None else list(switch_u)
        self.conditions = [
            self._conditions(p, q, r, u)
            for p, q, r, u in zip(controls[:-1], controls[1:], rules, su, strict=True)
        ]
        self.passages = sorted(passages)
        pseg = {i: u for i, u in self.passages}
        # expanded entries: (control index, half) with half None, "L" (ends at the
        # passage, integrated backward from it) or "R" (starts at it)
        self.entries: list[tuple[int, str | None]] = []
        bounds = []
        for i in range(len(controls)):
            if i in pseg:
                self.entries += [(i, "L"), (i, "R")]
            else:
                self.entries.append((i, None))
            bounds.append(len(self.entries))
        self.switch_boundary = bounds[:-1]
        self.anchor_bounds = [0] + [b for b, (_, h) in enumerate(self.entries) if h == "R"] + \
            [len(self.entries)]
        self.n_entries = len(self.entries)
        M = len(self.passages)
        self.n_unknowns = len(controls) + 2 * M
        self.n_equations = 3 * (M + 1) + sum(len(c) for c in self.conditions)

    # ---------------------------------------------------------------- dynamics
    def z(self, c: Control, u: float, s: float, w: float) -> float:
        r1, r2, r3 = self.d(u)
        return self._z(c, r1, r2, r3, s, w)

    def _z(self, c: Control, r1, r2, r3, s, w):
        if c.kind == "V":
            sig = np.sqrt(np.sum(r1 * r1, axis=-1))
            sig1 = np.sum(r1 * r2, axis=-1) / sig
            sig2 = (np.sum(r2 * r2, axis=-1) + np.sum(r1 * r3, axis=-1) - sig1**2) / sig
            return -(sig2 * s**3 + 3 * sig1 * s * w) / sig
        k = c.axis
        if c.kind == "J":
            assert self.J is not None  # parse_control checked the bound of each J control
            target = c.sign * self.J[k]
        else:
            target = 0.0
        r1k, r2k, r3k = r1[..., k], r2[..., k], r3[..., k]
        return (target - r3k * s**3 - 3 * r2k * s * w) / r1k

    def _z_at_passage(self, c: Control, u: float, s: float, w: float) -> float:
        """Limit of z where x_k' = 0 on a +-Jk arc (L'Hopital on the 0/0 control law).

        z* = -(x4 s^4 + 6 x3 s^2 w + 3 x2 w^2) / (4 x2 s), x_m the m-th u-derivative
        of axis k; x4 by a central difference of x3 (the Path protocol stops at 3).
        """
        k = c.axis
        _, r2, r3 = self.d(u)
        h = 1e-5
        x4 = (self.d(u + h)[2][k] - self.d(u - h)[2][k]) / (2 * h)
        return -(x4 * s**4 + 6 * r3[k] * s**2 * w + 3 * r2[k] * w**2) / (4 * r2[k] * s)

    def rhs(self, c: Control, anchored: bool = False):
        k = c.axis

        def f(_t, y):
            u, s, w = y
            r1, r2, r3 = self.d(u)
            if anchored and abs(r1[k]) <= 1e-9 * np.linalg.norm(r1):
                z = self._z_at_passage(c, u, s, w)
            else:
                z = self._z(c, r1, r2, r3, s, w)
            return np.array([s, w, z])

        return f

    def integrate(self, c: Control, y0: np.ndarray, dt: float, dense: bool = False,
                  anchored: bool = False):
        """Integrate over local time (0, dt); dt < 0 integrates backward."""
        events = None
        if c.kind != "V" and not anchored:
            # x_k' = 0 on an axis-k arc makes the control law singular (VSC1): stop there
            k = c.axis

            def vsc1(_t, y):
                return self.d(y[0])[0][k]

            vsc1.terminal = True  # type: ignore[attr-defined]  # solve_ivp's event flag
            events = [vsc1] if abs(self.d(y0[0])[0][k]) > 0 else None
        return integrate.solve_ivp(
            self.rhs(c, anchored), (0.0, dt), y0, method="DOP853", rtol=ODE_RTOL,
            atol=self.atol, dense_output=dense, events=events,
        )

    def anchor_state(self, m: int, s_star: float) -> np.ndarray:
        """State at passage m: u* (x_k' = 0), s*, and w* from x_k''' s^3 + 3 x_k'' s w = +-J_k
        on a jerk arc (= 0 on an acceleration arc, where the axis jerk is zero)."""
        i, u = self.passages[m]
        c = self.controls[i]
        _, r2, r3 = self.d(u)
        k = c.axis
        if c.kind == "J":
            assert self.J is not None  # parse_control checked the bound of each J control
            target = c.sign * self.J[k]
        else:
            target = 0.0
        w = (target - r3[k] * s_star**3) / (3 * r2[k] * s_star)
        return np.array([u, s_star, w])

    # ---------------------------------------------------------------- conditions
    def _side(self, c: Control, u: float | None) -> int:
        """+1 when a J control is the upper bound of z (sign * x_k' > 0), -1 the lower."""
        if u is None:
            return c.sign
        return c.sign * (1 if self.d(float(u))[0][c.axis] >= 0 else -1)

    def _conditions(self, p: Control, q: Control, rule: str, u: float | None) -> list[str]:
        if rule == "free":
            return []
        if q.kind == "V":
            return ["feed", "feed_rate"]
        if q.kind == "A":
            return ["acc"]
        if q.kind == "J":
            same = (p.kind == "J" and p.axis != q.axis
                    and self._side(p, u) == self._side(q, u))
            if rule == "crossing" or same:
                return ["jerk"]
        return []

    def switch_residuals(self, i: int, y: np.ndarray) -> list[float]:
        p, q = self.controls[i], self.controls[i + 1]
        if not self.conditions[i]:
            return []
        u, s, w = y
        r1, r2, r3 = self.d(u)
        zp = self._z(p, r1, r2, r3, s, w)
        acc, jerk, feed, feed_rate = kinematics(r1, r2, r3, s, w, zp)
        out = []
        for cond in self.conditions[i]:
            if cond == "feed":
                out.append(feed / self.V - 1.0)
            elif cond == "feed_rate":
                out.append(feed_rate * self.t_scale / self.V)
            elif cond == "acc":
                assert self.A is not None  # the condition of an A control, its bound checked
                out.append(acc[q.axis] / self.A[q.axis] - q.sign)
            elif cond == "jerk":
                assert self.J is not None  # the condition of a J control, its bound checked
                out.append(jerk[q.axis] / self.J[q.axis] - q.sign)
        return out

    def sweep(self, x: np.ndarray, dense: bool = False):
        """Integrate every entry; returns (junction residuals, boundary states, solutions).

        ``solutions[e]`` is (solve_ivp result, direction) of entry e, or None when its
        duration is 0. Returns None when an integration fails.
        """
        d = x[: self.n_entries]
        s_star = x[self.n_entries:]
        n = self.n_entries
        states: list[Any] = [None] * (n + 1)
        sols: list[Any] = [None] * n
        anchors = [np.array([self.u_a, 0.0, 0.0])]
        anchors += [self.anchor_state(m, float(s_star[m])) for m in range(len(self.passages))]
        anchors.append(np.array([self.u_b, 0.0, 0.0]))
        res: list[np.ndarray] = []
        for a in range(len(self.anchor_bounds) - 1):
            bA, bB = self.anchor_bounds[a], self.anchor_bounds[a + 1]
            yA, yB = anchors[a], anchors[a + 1]
            last_is_end = a + 1 == len(self.anchor_bounds) - 1
            stop = bB if last_is_end else bB - 1
            y = yA
            states[bA] = yA
            for e in range(bA, stop):
                c = self.controls[self.entries[e][0]]
                anchored = self.entries[e][1] == "R"
                if d[e] > 0:
                    sol = self.integrate(c, y, float(d[e]), dense, anchored)
                    if sol.status != 0:
                        return None
                    sols[e] = (sol, 1)
                    y = sol.y[:, -1]
                states[e + 1] = y
            if last_is_end:
                res.append((y - yB) / self.scale)
            else:
                e = bB - 1
                c = self.controls[self.entries[e][0]]
                yb = yB
                if d[e] > 0:
                    sol = self.integrate(c, yB, -float(d[e]), dense, anchored=True)
                    if sol.status != 0:
                        return None
                    sols[e] = (sol, -1)
                    yb = sol.y[:, -1]
                res.append((y - yb) / self.scale)
                states[bB] = yB
        return res, states, sols

    def residuals(self, x: np.ndarray) -> np.ndarray:
        out = self.sweep(x)
        if out is None:  # blew up or hit x_k' = 0: a large penalty
            return np.full(self.n_equations, 1e3)
        res, states, _ = out
        sw: list[float] = []
        for i, b in enumerate(self.switch_boundary):
            sw.extend(self.switch_residuals(i, states[b]))
        return np.concatenate([*res, np.asarray(sw, dtype=float)])


def shoot(
    path: Path,
    limits: Limits,
    controls: Sequence[str],
    durations_guess: Sequence[float] | np.ndarray,
    u_a: float = 0.0,
    u_b: float = 1.0,
    *,
    switches: Sequence[str] | None = None,
    passages: Sequence[Passage] | None = None,
    switch_u_guess: Sequence[float] | None = None,
    check_points: int = 400,
    require_convergence: bool = True,
) -> ShootingResult:
    """Solve the rest-to-rest shooting problem of a given control structure.

    Parameters
    ----------
    path : Path
        Tool path r(u) [mm].
    limits : Limits
        Feed [mm/s], per-axis acceleration [mm/s^2] and jerk [mm/s^3] bounds. Every
        limit given is checked along the solution; labels need their bound.
    controls : sequence of str, length n
        Control labels in order, e.g. ``["+Jx", "+Jy", "-Jx", "-Jy", "+Jy"]``
        (``"+Jk"``, ``"-Jk"``, ``"+Ak"``, ``"-Ak"``, ``"V"``). Consecutive labels must
        differ (merge equal neighbours first).
    durations_guess : sequence of float, length n [s]
        Initial guess of the segment durations (e.g. a planner's).
    u_a, u_b : float
        The span: from rest at u_a to rest at u_b, 0 <= u_a < u_b <= 1.
    switches : sequence of {"auto", "free", "crossing"}, length n - 1, optional
        Override of the switch rule (module docstring) per switch: "free" imposes
        nothing; "crossing" imposes that the incoming constraint is active at the
        switch (for a J label: its jerk bound is reached under the old control).
    passages : sequence of Passage, optional
        Points where a +-Jk segment crosses x_k' = 0 (see :class:`Passage`); each adds
        one condition. :func:`feedplan.reference.reference_time` and
        :meth:`CollocationResult.structure` find them for you.
    switch_u_guess : sequence of float, length n - 1, optional
        Approximate u at each switch. Used only to tell, for a jerk-to-jerk switch,
        whether both controls bound z from the same side (side = sign * sign(x_k')):
        only then is the switch a crossing. Without it x_k' > 0 is assumed (so
        ``+Jx -> +Jy`` is a crossing); give it when an axis moves backwards.
    check_points : int
        Samples per segment for the limit check.
    require_convergence : bool
        Raise :class:`InfeasibleError` when the equations are not solved to
        ``RESIDUAL_TOL`` (default). With False the unconverged result is returned.

    Returns
    -------
    ShootingResult
        ``total_time`` and ``durations``; ``limits_ok`` / ``violations`` say whether the
        structure respects every limit (a violated structure is reported, not raised).

    Raises
    ------
    InvalidInputError
        Bad labels, lengths, span, or fewer equations than unknowns.
    InfeasibleError
        The shooting equations could not be solved from this guess.
    """
    if not isinstance(path, Path):
        raise InvalidInputError(f"path must be a feedplan Path; got {type(path).__name__}")
    if not isinstance(limits, Limits):
        raise InvalidInputError(f"limits must be a feedplan Limits; got {type(limits).__name__}")
    limits.for_dim(path.dim)
    labels = list(controls)
    if not labels:
        raise InvalidInputError("controls must hold at least one label; got []")
    parsed = [parse_control(c, path.dim, limits) for c in labels]
    for i in range(len(labels) - 1):
        if labels[i] == labels[i + 1]:
            raise InvalidInputError(
                f"controls[{i}] and controls[{i + 1}] are both {labels[i]!r}; "
                f"consecutive labels must differ (merge the segments)"
            )
    guess = np.asarray(durations_guess, dtype=float)
    if guess.shape != (len(labels),):
        raise InvalidInputError(
            f"durations_guess must have one value per control ({len(labels)}); "
            f"got shape {guess.shape}"
        )
    if not np.all(np.isfinite(guess)) or np.any(guess < 0) or guess.sum() <= 0:
        raise InvalidInputError(
            f"durations_guess must be finite, >= 0 and not all zero; got {guess.tolist()}"
        )
    if not (0.0 <= u_a < u_b <= 1.0):
        raise InvalidInputError(f"span must satisfy 0 <= u_a < u_b <= 1; got [{u_a}, {u_b}]")
    rules = ["auto"] * (len(labels) - 1) if switches is None else list(switches)
    if len(rules) != len(labels) - 1 or any(r not in SWITCH_RULES for r in rules):
        raise InvalidInputError(
            f"switches must hold {len(labels) - 1} values from {SWITCH_RULES}; got {rules!r}"
        )

    passage_list = _check_passages(path, parsed, guess, passages)
    if switch_u_guess is not None:
        switch_u_guess = [float(u) for u in switch_u_guess]
        if len(switch_u_guess) != len(labels) - 1:
            raise InvalidInputError(
                f"switch_u_guess must hold {len(labels) - 1} values (one per switch); "
                f"got {len(switch_u_guess)}"
            )
    prob = _Problem(path, limits, parsed, rules, float(u_a), float(u_b), float(guess.sum()),
                    [(p.segment, p.u) for p in passage_list], switch_u_guess)
    if prob.n_equations < prob.n_unknowns:
        raise InvalidInputError(
            f"structure {labels} gives {prob.n_equations} equations for {prob.n_unknowns} "
            f"unknown durations (3 end conditions + natural switches + passages); "
            f"it is underdetermined"
        )
    # unknowns: expanded durations, then du/dt at each passage
    start: list[float] = []  # x0 and xs as lists
    scales: list[float] = []
    pseg = {p.segment: p for p in passage_list}
    T0 = float(guess.sum())
    for i, d in enumerate(guess):
        if i in pseg:
            t_in = min(max(pseg[i].t, 1e-4 * d), (1 - 1e-4) * d)
            start += [t_in, d - t_in]
            scales += [T0 / len(guess)] * 2
        else:
            start.append(d)
            scales.append(T0 / len(guess))
    start += [p.s for p in passage_list]
    scales += [max(p.s, 1e-12) for p in passage_list]
    x0, xs = np.array(start), np.array(scales)
    x, rnorm, nfev, message = x0, np.inf, 0, ""
    if prob.n_equations == prob.n_unknowns:
        # square system: Powell's hybrid method (Broyden updates, few Jacobians); the
        # unknowns enter as |x| so that the durations and du/dt stay >= 0
        sol = optimize.root(lambda v: prob.residuals(np.abs(v)), x0, method="hybr",
                            options={"xtol": 1e-14, "maxfev": 100 * (len(x0) + 1)})
        x = np.abs(sol.x)
        rnorm = float(np.max(np.abs(prob.residuals(x))))
        nfev, message = int(sol.nfev), str(sol.message)
    if not rnorm <= RESIDUAL_TOL:
        lo = np.concatenate([np.zeros(prob.n_entries), np.full(len(passage_list), 1e-12)])
        sol = optimize.least_squares(
            prob.residuals, x0, bounds=(lo, np.inf), method="trf", x_scale=xs,
            xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=200,
        )
        x = sol.x
        rnorm = float(np.max(np.abs(prob.residuals(x))))
        nfev, message = nfev + int(sol.nfev), str(sol.message)
    res = prob.residuals(x)
    if require_convergence and not rnorm <= RESIDUAL_TOL:
        raise InfeasibleError(
            f"shooting for structure {labels} did not converge: max scaled residual "
            f"{rnorm:.3g} > {RESIDUAL_TOL:g} ({message})",
            step="reference shooting",
        )
    result = _assemble(prob, labels, x, res, check_points)
    result.nfev = nfev
    return result


@dataclass(frozen=True)
class Passage:
    """A crossing of x_k' = 0 inside a +-Jk or +-Ak segment (VSC1), with guesses.

    On a +-Jk arc the control law z = (+-J_k - x_k''' s^3 - 3 x_k'' s w) / x_k' is 0/0
    where x_k' = 0 (on a +-Ak arc the same with 0 for +-J_k: the axis jerk is zero);
    an optimal arc can pass there only if the numerator vanishes too, which is one
    extra condition (and so one more free switch). The shooting splits the segment
    at the passage point and integrates away from it on both sides.

    Attributes
    ----------
    segment : int
        Index of the +-Jk or +-Ak segment in ``controls``.
    u : float
        Guess of the parameter where x_k' = 0 (refined to the root).
    s : float [1/s]
        Guess of du/dt there.
    t : float [s]
        Guess of the time from the segment's start to the passage.
    """

    segment: int
    u: float
    s: float
    t: float


def _root_near(f, u: float, lo: float = 0.0, hi: float = 1.0) -> float | None:
    """The root of f closest to u in [lo, hi], by a sign-change scan and brentq."""
    g = np.linspace(lo, hi, 2049)
    v = np.array([f(x) for x in g])
    idx = np.flatnonzero(np.sign(v[:-1]) * np.sign(v[1:]) <= 0)
    if idx.size == 0:
        return None
    roots = []
    for i in idx:
        if v[i] == 0:
            roots.append(g[i])
        elif v[i + 1] == 0:
            roots.append(g[i + 1])
        else:
            roots.append(optimize.brentq(f, g[i], g[i + 1], xtol=1e-15, rtol=1e-15))
    near = np.array(roots)
    return float(near[np.argmin(np.abs(near - u))])


def _check_passages(path: Path, parsed: list[Control], guess: np.ndarray,
                    passages: Sequence[Passage] | None) -> list[Passage]:
    if not passages:
        return []
    d = PathDerivatives(path)
    out = []
    seen = set()
    for p in passages:
        if not isinstance(p, Passage):
            raise InvalidInputError(f"passages must hold Passage objects; got {p!r}")
        if not (0 <= p.segment < len(parsed)) or parsed[p.segment].kind not in ("J", "A"):
            raise InvalidInputError(
                f"passage segment {p.segment} must index a +-J or +-A segment of controls"
            )
        if p.segment in seen:
            raise InvalidInputError(f"at most one passage per segment; segment {p.segment} twice")
        seen.add(p.segment)
        if not (p.s > 0 and np.isfinite(p.s)):
            raise InvalidInputError(f"passage du/dt guess must be > 0; got {p.s!r}")
        k = parsed[p.segment].axis
        u = _root_near(lambda x, k=k: float(d(x)[0][k]), p.u,
                       max(0.0, p.u - 0.05), min(1.0, p.u + 0.05))
        if u is None:
            raise InvalidInputError(
                f"passage of segment {p.segment}: x_{axis_name(k)}' has no zero within 0.05 of "
                f"u = {p.u}"
            )
        out.append(Passage(p.segment, u, float(p.s), float(p.t)))
    return out


def _assemble(prob: _Problem, labels: list[str], x: np.ndarray, res: np.ndarray,
              check_points: int) -> ShootingResult:
    """Integrate the converged structure densely, record states and check the limits."""
    dim = prob.dim
    sweep = prob.sweep(x, dense=True)
    if sweep is None:
        raise InfeasibleError(
            f"structure {labels} cannot be integrated at the final iterate (max scaled "
            f"residual {float(np.max(np.abs(res))):.3g}): the shooting did not converge",
            step="reference shooting")
    _, bstates, sols = sweep
    d = x[: prob.n_entries]
    names = []
    if prob.J is not None:
        names += [f"jerk {axis_name(k)}" for k in range(dim)]
    if prob.A is not None:
        names += [f"acceleration {axis_name(k)}" for k in range(dim)]
    if prob.V is not None:
        names.append("feed")
    peak = np.zeros(len(names))
    min_s = np.inf
    where: dict[str, tuple[float, float]] = {}
    t0 = 0.0
    T = float(d.sum())
    for e, (ci, half) in enumerate(prob.entries):
        c = prob.controls[ci]
        dt = float(d[e])
        if dt > 0:
            sol, direction = sols[e]
            shift = 0.0 if direction > 0 else -dt

            def state(tau, sol=sol, shift=shift):
                return sol.sol(np.asarray(tau) + shift)

            def ratios(times, c=c, state=state, anchored=half is not None):
                """Rows: |j_k|/J_k, |a_k|/A_k (per axis), feed/V, at local times."""
                uu, ss, ww = state(np.atleast_1d(times))
                r1, r2, r3 = prob.d.many(uu)
                with np.errstate(divide="ignore", invalid="ignore"):
                    z = np.asarray(prob._z(c, r1, r2, r3, ss, ww), dtype=float)
                if anchored:  # 0/0 at the passage point: use the limit there
                    near = np.abs(r1[:, c.axis]) <= 1e-6 * np.linalg.norm(r1, axis=1)
                    for i in np.flatnonzero(near | ~np.isfinite(z)):
                        z[i] = prob._z_at_passage(c, uu[i], ss[i], ww[i])
                acc, jerk, feed, _ = kinematics(r1, r2, r3, ss, ww, z)
                rows = []
                if prob.J is not None:
                    rows.extend(np.abs(jerk.T) / prob.J[:, None])
                if prob.A is not None:
                    rows.extend(np.abs(acc.T) / prob.A[:, None])
                if prob.V is not None:
                    rows.append(feed / prob.V)
                return np.array(rows)

            tt = np.linspace(0.0, dt, check_points)
            s = state(tt)[1]
            rat = ratios(tt)
            for q, name in enumerate(names):
                i = int(np.argmax(rat[q]))
                val = float(rat[q, i])
                ti = tt[i]
                if 0 < i < len(tt) - 1:  # refine the sampled peak on the dense output
                    opt = optimize.minimize_scalar(
                        lambda xx, q=q, ratios=ratios: -float(ratios(xx)[q, 0]),
                        bounds=(tt[i - 1], tt[i + 1]), method="bounded",
                        options={"xatol": 1e-14 * max(dt, 1e-300)},
                    )
                    if -opt.fun > val:
                        val, ti = float(-opt.fun), float(opt.x)
                if val > peak[q]:
                    peak[q] = val
                    where[name] = (t0 + ti, float(state(ti)[0]))
            inner = (t0 + tt > 1e-9 * T) & (t0 + tt < T * (1 - 1e-9))
            if inner.any():
                min_s = min(min_s, float(np.min(s[inner])))
        t0 += dt
    peaks: dict[str, Any] = {}
    violations = []
    for q, name in enumerate(names):
        kind, _, ax = name.partition(" ")
        if ax:
            peaks.setdefault(kind, {})[ax] = float(peak[q])
        else:
            peaks[kind] = float(peak[q])
        if peak[q] > 1 + LIMIT_SLACK:
            t, u = where[name]
            violations.append(
                f"{name} reaches {peak[q]:.9g} x its limit at t = {t:.6g} s, u = {u:.6g}"
            )
    s_tol = -1e-9 * prob.scale[1]
    if min_s < s_tol:
        violations.append(f"du/dt becomes negative ({min_s:.3g} 1/s) inside the span")
    n = len(labels)
    durations = np.zeros(n)
    for e, (ci, _) in enumerate(prob.entries):
        durations[ci] += d[e]
    st = np.array([bstates[0]] + [bstates[b] for b in prob.switch_boundary]
                  + [bstates[prob.n_entries]])
    cum = np.cumsum(durations)
    pas = [(prob.passages[m][0], float(prob.passages[m][1]), float(x[prob.n_entries + m]))
           for m in range(len(prob.passages))]
    return ShootingResult(
        total_time=T,
        durations=durations,
        controls=labels,
        switch_times=cum[:-1].copy(),
        switch_u=st[1:-1, 0].copy(),
        states=st,
        residual=res,
        n_equations=prob.n_equations,
        n_unknowns=prob.n_unknowns,
        peak_ratios=peaks,
        min_s=float(min_s if np.isfinite(min_s) else 0.0),
        limits_ok=not violations,
        violations=violations,
        passages=pas,
    )
