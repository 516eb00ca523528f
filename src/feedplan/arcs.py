"""Closed-form integral trajectories (segments of a plan).

Every segment stores its boundary states and evaluates in closed form, plus at most
a scalar monotone root solve per sample:

* :class:`AxisMotionArc`: one axis k moves with a polynomial law in time,
  x_k(t) = x0 + v0 t + a0 t^2/2 + j t^3/6. With j = +-J_k it is a jerk arc (ITR1);
  with j = 0 and a0 = +-A_k an acceleration arc (ITR2). u(t) = x_k^-1(x_k(t)).
* :class:`SpeedArc`: the feed is held at V; arc length is linear in time (ITR3).

States are (u, s, w, z): s = du/dt [1/s], w = d2u/dt2 [1/s^2], z = d3u/dt3 [1/s^3].
Times are absolute [s]; each segment covers [t_start, t_end] and [u_start, u_end].
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import Any, ClassVar

import numpy as np

from ._cubic_time import time_at_position
from ._roots import solve_monotone, solve_scalar
from .errors import InvalidInputError
from .paths.base import Path

#: Gauss-Legendre rule on [0, 1] (exact for degree 15) for differences near a passage
_GL_NODES, _GL_WEIGHTS = np.polynomial.legendre.leggauss(8)
_GL_NODES = (_GL_NODES + 1) / 2
_GL_WEIGHTS = _GL_WEIGHTS / 2


@dataclass(frozen=True)
class State:
    """Phase-space state: u, s = du/dt [1/s], w = d2u/dt2 [1/s^2]."""

    u: float
    s: float
    w: float

    def as_tuple(self) -> tuple[float, float, float]:
        return (self.u, self.s, self.w)


def stored_at_boundaries(tt: np.ndarray, u: np.ndarray, s: np.ndarray, w: np.ndarray,
                         boundaries: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """u, s, w with the stored boundary states where ``tt`` is a boundary time (avoids
    0/0 where s = 0). ``boundaries``: (time, u, s, w) of the start, then of the end
    (floats, or arrays of tt's shape); at a time equal to both, the end's."""
    for tb, bu, bs, bw in boundaries:
        m = tt == tb
        if m.any():
            u = np.where(m, bu, u)
            s = np.where(m, bs, s)
            w = np.where(m, bw, w)
    return u, s, w


@dataclass(eq=False)
class Segment:
    """Base of every plan segment: ranges, control label, boundary states.

    Subclasses implement ``_state(tau)`` (local time tau = t - t_start) and
    ``_time(u)`` (local time at u), both vectorized.
    """

    path: Path = field(repr=False)
    control: str
    t_start: float
    t_end: float
    u_start: float
    u_end: float
    start: State
    end: State

    kind: ClassVar[str] = "segment"

    @property
    def duration(self) -> float:
        return self.t_end - self.t_start

    @property
    def constants(self) -> dict[str, Any]:
        return {}

    def state(self, t: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(u, s, w, z) at absolute times ``t`` in [t_start, t_end] (vectorized)."""
        tt = np.clip(np.atleast_1d(np.asarray(t, dtype=float)), self.t_start, self.t_end)
        u, s, w, z = self._state(tt - self.t_start)
        u, s, w = stored_at_boundaries(tt, u, s, w, ((self.t_start, *self.start.as_tuple()),
                                                     (self.t_end, *self.end.as_tuple())))
        return u, s, w, z

    def time_at(self, u: Any) -> np.ndarray:
        """Absolute time at parameter values ``u`` in [u_start, u_end] (vectorized)."""
        uu = np.clip(np.atleast_1d(np.asarray(u, dtype=float)), self.u_start, self.u_end)
        tau = self._time(uu)
        tau = np.where(uu <= self.u_start, 0.0, np.where(uu >= self.u_end, self.duration, tau))
        return self.t_start + np.clip(tau, 0.0, self.duration)

    def _state(self, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        raise NotImplementedError

    def _state_derivs(self, tau: np.ndarray) -> tuple[Any, ...]:
        """:meth:`_state` and ``path.derivatives(u)`` at its u (side "right", shape
        (4, n, dim)) where the closed form evaluates exactly that on its way, else None:
        the planner's margins need both, and would evaluate the path twice."""
        return (*self._state(tau), None)

    def _time(self, u: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def moved(self, offset: np.ndarray) -> Segment:
        """The same time law on a path moved by ``offset`` [mm] (a congruent one: the
        same derivatives, see ``Path.congruence_key``): a copy, whose closed forms in
        axis positions are moved with it (this class holds none)."""
        return replace(self)

    def shifted(self, dt: float) -> Segment:
        """The same segment with its time range moved by ``dt``."""
        import copy

        seg = copy.copy(self)
        seg.t_start += dt
        seg.t_end += dt
        return seg

    def to_dict(self) -> dict[str, Any]:
        return {
            "type": type(self).__name__,
            "control": self.control,
            "t_start": self.t_start,
            "t_end": self.t_end,
            "u_start": self.u_start,
            "u_end": self.u_end,
            "start": list(self.start.as_tuple()),
            "end": list(self.end.as_tuple()),
            "constants": self.constants,
        }

    def __repr__(self) -> str:
        return (
            f"{self.control:>4s}  u [{self.u_start:.6f}, {self.u_end:.6f}]  "
            f"t [{self.t_start:.6f}, {self.t_end:.6f}] s"
        )


@dataclass(eq=False, repr=False)
class AxisMotionArc(Segment):
    """Axis ``axis`` follows x(tau) = x0 + v0 tau + a0 tau^2/2 + j tau^3/6 [mm, s].

    Jerk arc (ITR1) when j = +-J_k; acceleration arc (ITR2) when j = 0, a0 = +-A_k.
    The control axis is monotone in u over the segment (x_k' has one sign inside).
    Invariants of a jerk arc (the paper's eqs. 21 and 24 carry a +- that is a branch
    choice; these have zero time derivative where d(xddot)/dt = j): C1 = 2 j xdot - xddot^2,
    C2 = x + (xddot^3 - 3 j xdot xddot) / (3 j^2).
    """

    axis: int = 0
    x0: float = 0.0
    v0: float = 0.0
    a0: float = 0.0
    j: float = 0.0

    kind: ClassVar[str] = "axis"

    def moved(self, offset: np.ndarray) -> Segment:
        return replace(self, x0=self.x0 + float(offset[self.axis]))

    @property
    def constants(self) -> dict[str, Any]:
        c: dict[str, Any] = {"axis": self.axis, "x0": self.x0, "v0": self.v0, "a0": self.a0,
                             "j": self.j}
        if self.j != 0:
            c["C1"] = 2 * self.j * self.v0 - self.a0**2
            c["C2"] = self.x0 + (self.a0**3 - 3 * self.j * self.v0 * self.a0) / (3 * self.j**2)
        else:
            c["C0"] = self.v0**2 - 2 * self.a0 * self.x0  # (x' s)^2 = 2 A x + C0
        return c

    def position(self, t):
        """Axis position at local time t (a float or an array): the axis cubic.

        (The expressions of ``_cubic_time.axis_displacement`` and ``axis_velocity``,
        written out: the scalar root solves call these a few thousand times per plan,
        and a call through them costs 2 % of Example 1's instructions; the tests hold
        them equal bit for bit.)"""
        return self.x0 + t * (self.v0 + t * (self.a0 / 2 + t * self.j / 6))

    def velocity(self, t):
        """Axis velocity at local time t (a float or an array)."""
        return self.v0 + t * (self.a0 + t * self.j / 2)

    def motion_at(self, t):
        """Axis position, velocity and acceleration at local time t: floats at a float,
        arrays at an array."""
        return self.position(t), self.velocity(t), self.a0 + t * self.j

    def axis_motion(self, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Axis position, velocity and acceleration at local times tau."""
        if isinstance(tau, np.ndarray) and tau.shape == (1,):  # root solves: in floats
            x, v, a = self.motion_at(float(tau[0]))
            return np.array([x]), np.array([v]), np.array([a])
        return self.motion_at(tau)

    def _passages(self) -> list[tuple[float, float, float, float, float]]:
        """Ends of the arc on a VSC1 passage: (u_e, tau_e, v_e, a_e, u at the other end),
        with the axis velocity and acceleration there (the cubic about tau_e).

        There x_k' = 0 and the axis cubic is stationary, so x(u) = x_k(tau) is a
        double root: solving it for u (or tau) directly loses half the digits, and
        s, w, z (quotients by x_k') lose more. Near such an end the solves use the
        differences x(u) - x_e and x_k(tau) - x_e instead (see :meth:`_near_passage`).
        """
        cached = self.__dict__.get("_passage_cache")
        if cached is not None:
            return cached
        out: list[tuple[float, float, float, float, float]] = []
        du = self.u_end - self.u_start
        if du != 0 and self.duration > 0:
            k = self.axis
            ends = ((self.u_start, 0.0, self.u_end, "right"),
                    (self.u_end, self.duration, self.u_start, "left"))
            xs = self.path.evaluate(np.array([self.u_start, self.u_end]), 0)[:, k]
            slope = abs(xs[1] - xs[0]) / abs(du)
            for u_e, tau_e, u_other, side in ends:
                x1 = float(self.path.evaluate(u_e, 1, side)[k])
                x_s, v_e, a_e = (float(q[0]) for q in self.axis_motion(np.array([tau_e])))
                if abs(x1) > 1e-7 * slope or abs(v_e) > 1e-7 * slope * abs(du) / self.duration:
                    continue
                x_e = float(self.path.evaluate(u_e, 0, side)[k])
                # the cubic must be stationary at x_e itself, to round-off (an arc that
                # turns short of the passage has a simple root there and needs no care)
                if abs(x_s - x_e) <= 1e-11 * max(abs(x_e), abs(xs[1] - xs[0])):
                    out.append((u_e, tau_e, v_e, a_e, u_other))
        self.__dict__["_passage_cache"] = out
        return out

    def _same_piece(self, u: np.ndarray, u_e: float) -> np.ndarray:
        """Where no breakpoint of the path lies strictly between u and u_e: the
        differences about a passage integrate x_k' by a Gauss-Legendre rule, exact on one
        polynomial piece only (an arc may cross knots on its way to a passage; past one,
        the direct solve is well conditioned, the passage being that far away)."""
        bp = np.asarray(self.path.breakpoints, dtype=float)
        if not bp.size:
            return np.ones(u.shape, dtype=bool)
        lo, hi = np.minimum(u, u_e), np.maximum(u, u_e)
        return ~np.any((bp[None, :] > lo[:, None]) & (bp[None, :] < hi[:, None]), axis=1)

    def _x_minus(self, u_e: float, du: np.ndarray) -> np.ndarray:
        """x_k(u_e + du) - x_k(u_e) without cancellation: Gauss-Legendre on x_k'."""
        return du * self._gl(1, np.ones_like(_GL_NODES), u_e, du)

    def _tau_minus(self, v_e: float, a_e: float, dtau: np.ndarray) -> np.ndarray:
        """x_k(tau_e + dtau) - x_k(tau_e), re-expanded about tau_e (exact cubic), from the
        axis velocity v_e and acceleration a_e at tau_e."""
        return dtau * (v_e + dtau * (a_e / 2 + dtau * self.j / 6))

    def _near_passage(self, u: np.ndarray, tau: np.ndarray, want: str) -> np.ndarray:
        """Refine u (want='u', from tau) or tau (want='tau', from u) near a passage end."""
        out = (u if want == "u" else tau).copy()
        span = abs(self.u_end - self.u_start)
        # the arc meets the passage: its stationary value is x_e (the stored constants
        # reproduce it to round-off, which at a double root would decide whether the
        # axis turns an ulp early; the passage is the motion the arc stands for), so
        # both differences are taken from the passage itself
        lo_u, hi_u = min(self.u_start, self.u_end), max(self.u_start, self.u_end)
        for u_e, tau_e, v_e, a_e, u_other in self._passages():
            near = (np.abs(u - u_e) <= 0.25 * span) & self._same_piece(u, u_e)
            if not near.any():
                continue
            if want == "u":
                target = self._tau_minus(v_e, a_e, tau[near] - tau_e)
                d_other = u_other - u_e
                lo = np.full(target.shape, min(0.0, d_other))
                hi = np.full(target.shape, max(0.0, d_other))

                def x_minus(d: np.ndarray, u_e: float = u_e) -> np.ndarray:
                    return self._x_minus(u_e, d)

                def x_slope(d: np.ndarray, u_e: float = u_e) -> np.ndarray:
                    return self.path._evaluate(
                        np.clip(u_e + d, lo_u, hi_u), 1, "right")[:, self.axis]

                du = solve_monotone(x_minus, x_slope, np.atleast_1d(target), lo, hi,
                                    xtol=1e-17)
                out[near] = u_e + du
            else:
                target = self._x_minus(u_e, u[near] - u_e)
                t_other = (0.0 if tau_e > 0 else self.duration) - tau_e  # to the other end
                lo = np.full(target.shape, min(0.0, t_other))
                hi = np.full(target.shape, max(0.0, t_other))

                def tau_minus(d: np.ndarray, v_e: float = v_e, a_e: float = a_e
                              ) -> np.ndarray:
                    return self._tau_minus(v_e, a_e, d)

                def tau_slope(d: np.ndarray, tau_e: float = tau_e) -> np.ndarray:
                    return self.axis_motion(tau_e + d)[1]

                dt = solve_monotone(tau_minus, tau_slope, np.atleast_1d(target), lo, hi,
                                    xtol=1e-17)
                out[near] = tau_e + dt
        return out

    def _u_of_x(self, x: np.ndarray) -> np.ndarray:
        """u on the arc where the control axis is at ``x``: x_k(u) = x solved by the
        safeguarded Newton iteration on [u_start, u_end], with the axis positions at the
        bracket's ends computed once per arc; the last few points of an array still
        open finish the iteration in floats (the path's one-point forms, the same
        roundings: near a turn of the axis they converge slowly, and an array step for
        them costs ten float steps)."""
        k = self.axis
        lo, hi, f_lo, f_hi = self._inverse_bracket
        ev1 = self.path._evaluate_axis
        g = (lambda u: ev1(u, 0, "right", k), lambda u: ev1(u, 1, "right", k))
        if x.size == 1:  # the root solves' case, in floats (the same iteration)
            return np.array([solve_scalar(*g, float(x.ravel()[0]), lo, hi,
                                          g_ends=(f_lo, f_hi))])
        ev = self.path._evaluate_axes  # inputs are already clipped to the segment's u-range
        return solve_monotone(
            lambda u: ev(u, 0, "right", k),
            lambda u: ev(u, 1, "right", k),
            x, lo, hi, f_ends=(f_lo, f_hi), scalar=g,
        )

    @cached_property
    def _inverse_bracket(self) -> tuple[float, float, float, float]:
        """(lo, hi, x_k(lo), x_k(hi)) of :meth:`_u_of_x`'s bracket, computed once per arc."""
        lo, hi = min(self.u_start, self.u_end), max(self.u_start, self.u_end)
        ev1 = self.path._evaluate_axis
        return lo, hi, ev1(lo, 0, "right", self.axis), ev1(hi, 0, "right", self.axis)

    def _state(self, tau: np.ndarray):
        return self._axis_state(tau)[:4]

    def _state_derivs(self, tau: np.ndarray):
        if type(self)._state is not AxisMotionArc._state:  # a subclass's own closed form
            return super()._state_derivs(tau)
        return self._axis_state(tau)

    def _axis_state(self, tau: np.ndarray):
        """(u, s, w, z, path.derivatives(u) or None): see :meth:`Segment._state_derivs`."""
        k = self.axis
        x, v, a = self.axis_motion(tau)
        u = self._u_of_x(x)
        if self._passages():
            u = self._near_passage(u, tau, "u")
        # at u_end the segment's own piece is the one to the left (a joint may follow,
        # where side="right" gives the next piece's derivatives, e.g. x_k' = 0)
        if u.shape == (1,):  # the planner's one-point states: the paths' one-point form
            side = "left" if u[0] >= self.u_end else "right"
            d = np.array(self.path._derivatives_at(min(max(float(u[0]), 0.0), 1.0),
                                                   side))[:, None, :]
            right = None  # (lists of floats: not the array form's values to reuse)
        else:
            d = right = self.path.derivatives(u)
            end = u >= self.u_end
            if end.any():
                d = right.copy()
                d[:, end] = self.path.derivatives(u[end], "left")
        s, w, z = axis_rates(v, a, self.j, d[1][:, k], d[2][:, k], d[3][:, k])
        if self._passages():
            self._rates_near_passage(u, tau, s, w, z)
        return u, s, w, z, right

    def _gl(self, order: int, weight: np.ndarray, u_e: float, du: np.ndarray) -> np.ndarray:
        """int_0^1 weight(sigma) x_k^(order)(u_e + sigma du) d sigma (Gauss-Legendre)."""
        lo, hi = min(self.u_start, self.u_end), max(self.u_start, self.u_end)
        nodes = np.clip((u_e + np.outer(du, _GL_NODES)).ravel(), lo, hi)
        # (all axes, then the column: the matrix product below rounds differently on a
        # strided view, numpy's own loop, than on a contiguous array, BLAS; the plans'
        # last digits follow it)
        vals = self.path._evaluate(nodes, order, "right")[:, self.axis]
        return vals.reshape(du.size, _GL_NODES.size) @ (_GL_WEIGHTS * weight)

    def _rates_near_passage(self, u: np.ndarray, tau: np.ndarray, s: np.ndarray,
                            w: np.ndarray, z: np.ndarray) -> None:
        """s, w and z near a passage end without the quotients by x_k' (in place).

        With du = u - u_e and dt = tau - tau_e the motion is x(u) - x_e = x_k(tau) - x_e,
        that is du^2 p(du) = dt^2 q(dt) with p(du) = int_0^1 (1 - sigma) x_k''(u_e +
        sigma du) d sigma and q(dt) = a_e / 2 + j dt / 6. Taking square roots, phi(du) =
        du sqrt(p) equals h(dt) = dt sqrt(q), both with simple zeros, and the time
        derivatives of u follow from differentiating phi(u(t)) = h(t) three times
        (the derivatives of p are integrals of x_k''' by parts: the path has no fourth
        derivative). s and w keep their digits up to the passage and z loses them as
        1/du, where the quotients lose them as 1/du, 1/du^2 and 1/du^3. Used for |du|
        up to 5 % of the arc."""
        span = abs(self.u_end - self.u_start)
        sig = _GL_NODES
        slope = None
        for u_e, tau_e, v_e, a_e, u_other in self._passages():
            near = (np.abs(u - u_e) <= 0.05 * span) & self._same_piece(u, u_e)
            if not near.any():
                continue
            if slope is None:
                xs = self.path.evaluate(np.array([self.u_start, self.u_end]), 0)[:, self.axis]
                slope = abs(xs[1] - xs[0]) / span
            v_scale = a_e * a_e / abs(self.j) if self.j != 0 else abs(v_e) / 1e-300
            x1e = float(self.path.evaluate(u_e, 1, "left" if tau_e > 0 else "right")[self.axis])
            if abs(v_e) > 1e-12 * v_scale or abs(x1e) > 1e-10 * slope:
                # only a passage itself: a trial arc of a passage search may reach x_k' = 0
                # with an axis velocity (its u-dot grows without bound there) or turn just
                # short of it (a stall, u-dot = 0), and the quotients say so
                continue
            du, dt = u[near] - u_e, tau[near] - tau_e
            sg = 1.0 if a_e > 0 else -1.0  # p and q share the sign of a_e = x_k'' s_e^2
            p = sg * self._gl(2, 1 - sig, u_e, du)
            q = sg * (a_e / 2 + self.j * dt / 6)
            ok = (p > 0) & (q > 0)  # elsewhere not the double-root shape: the quotients
            idx = np.flatnonzero(near)[ok]
            if not idx.size:
                continue
            du, dt, p, q = du[ok], dt[ok], p[ok], q[ok]
            p1 = sg * self._gl(3, sig * (1 - sig), u_e, du)
            # p'' and p''' cancel as 1/du and 1/du^2: taken no closer than 1e-7 of the arc
            floor = 1e-7 * span
            dc = np.where(np.abs(du) < floor, np.copysign(floor, u_other - u_e), du)
            x3c = self.path._evaluate_axes(u_e + dc, 3, "right", self.axis)
            p2 = -sg * self._gl(3, 2 * sig - 3 * sig**2, u_e, dc) / dc
            p3 = sg * (x3c + self._gl(3, 6 * sig - 12 * sig**2, u_e, dc)) / dc**2
            q1 = sg * self.j / 6
            rho = np.sqrt(p)
            r1 = p1 / (2 * rho)
            r2 = p2 / (2 * rho) - p1**2 / (4 * rho**3)
            r3 = p3 / (2 * rho) - 3 * p1 * p2 / (4 * rho**3) + 3 * p1**3 / (8 * rho**5)
            phi1, phi2, phi3 = rho + du * r1, 2 * r1 + du * r2, 3 * r2 + du * r3
            rq = np.sqrt(q)
            g1, g2, g3 = q1 / (2 * rq), -q1**2 / (4 * rq**3), 3 * q1**3 / (8 * rq**5)
            h1, h2, h3 = rq + dt * g1, 2 * g1 + dt * g2, 3 * g2 + dt * g3
            sn = h1 / phi1
            wn = (h2 - phi2 * sn**2) / phi1
            s[idx] = sn
            w[idx] = wn
            z[idx] = (h3 - 3 * phi2 * sn * wn - phi3 * sn**3) / phi1

    def _time(self, u: np.ndarray) -> np.ndarray:
        x = self.path.evaluate(u, 0)[:, self.axis]
        if u.size == 1:  # the root solves' case, in floats (the same iteration)
            tau = np.array([solve_scalar(self.position, self.velocity, float(x[0]), 0.0,
                                         self.duration)])
        else:  # the closed form; what it leaves (round-off at a stall) by the iteration
            tau, ok = time_at_position(self.x0, self.v0, self.a0, self.j, self.duration, x)
            if not ok.all():
                tau[~ok] = solve_monotone(self.position, self.velocity, x[~ok], 0.0,
                                          self.duration)
        if self._passages():
            tau = self._near_passage(u, tau, "tau")
        return tau

    def to_dict(self) -> dict[str, Any]:
        d = super().to_dict()
        d.update(axis=self.axis, x0=self.x0, v0=self.v0, a0=self.a0, j=self.j)
        return d


@dataclass(eq=False, repr=False)
class SpeedArc(Segment):
    """The feed is held at ``feed`` [mm/s]: L(u) = L(u_start) + feed * tau (ITR3)."""

    feed: float = 0.0

    kind: ClassVar[str] = "speed"

    @property
    def constants(self) -> dict[str, Any]:
        return {"feed": self.feed}

    def _l0(self) -> float:
        """The arc length at u_start, computed once per segment (a pure function of the
        path and u_start, which a segment never changes)."""
        cached = self.__dict__.get("_l0_cache")
        if cached is None:
            cached = self.__dict__["_l0_cache"] = float(self.path.arc_length_at(self.u_start))
        return cached

    def _state(self, tau: np.ndarray):
        return self._state_derivs(tau)[:4]

    def _u_at(self, tau: np.ndarray) -> np.ndarray:
        """u at local times ``tau`` (an array)."""
        return np.clip(self.path.u_at_arc_length(self._l0() + self.feed * tau),
                       self.u_start, self.u_end)

    def _state_derivs(self, tau: np.ndarray):
        u = self._u_at(tau)
        if u.shape == (1,) and 0.0 <= u[0] <= 1.0:
            # the planner's one-point states: the paths' one-point form (equal to the
            # array form bit for bit), in the array form's shape
            d = np.array(self.path._derivatives_at(float(u[0]), "right")).reshape(
                4, 1, self.path.dim)
        else:
            d = self.path.derivatives(u)  # (speed_arc_state's own evaluation)
        return (u, *speed_arc_rates(d, self.feed, self.feed**2), d)

    def _time(self, u: np.ndarray) -> np.ndarray:
        return (self.path.arc_length_at(u) - self._l0()) / self.feed

    def to_dict(self) -> dict[str, Any]:
        d = super().to_dict()
        d.update(feed=self.feed)
        return d


@dataclass(eq=False, repr=False)
class ConstantSpeedArc(Segment):
    """u(t) = u_start + speed tau, u-ddot = 0: a jerk arc of axis ``axis`` where its
    x_k''' is constant (a cubic span) and speed = (J_k / |x_k'''|)^(1/3), so that the
    axis jerk x_k''' speed^3 is its bound at z = 0 while every other axis stays within
    its own (speed is the smallest such value). The same motion as an AxisMotionArc of
    that axis, in the form that keeps its digits: where x_k' and x_k'' vanish together
    (a cubic Bezier's inflection of x), x(u) = x_k(t) has a triple root and inverting
    the axis cubic loses two thirds of them."""

    speed: float = 0.0
    axis: int = 0

    kind: ClassVar[str] = "constant-speed"

    @property
    def constants(self) -> dict[str, Any]:
        return {"speed": self.speed, "axis": self.axis}

    def _state(self, tau: np.ndarray):
        u = np.clip(self.u_start + self.speed * tau, self.u_start, self.u_end)
        zero = np.zeros(u.shape)
        return u, np.full(u.shape, self.speed), zero, zero.copy()

    def _time(self, u: np.ndarray) -> np.ndarray:
        return (u - self.u_start) / self.speed

    def to_dict(self) -> dict[str, Any]:
        d = super().to_dict()
        d.update(speed=self.speed, axis=self.axis)
        return d


def axis_rates(v: Any, a: Any, j: Any, x1: np.ndarray, x2: np.ndarray, x3: np.ndarray):
    """(s, w, z) where the control axis moves with velocity v [mm/s], acceleration a
    [mm/s^2] and jerk j [mm/s^3], from its derivatives x1, x2, x3 along u (the
    quotients of :meth:`AxisMotionArc._state`; floats or arrays of one shape)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        s = v / x1
        w = (a - x2 * s * s) / x1
        z = (j - x3 * s**3 - 3 * x2 * s * w) / x1
    return s, w, z


def speed_arc_state(path: Path, feed: float, u: np.ndarray):
    """(s, w, z) on the speed arc sigma(u) s = feed, at parameter values u."""
    return speed_arc_rates(path.derivatives(u), feed, feed**2)


def speed_arc_rates(d: np.ndarray, feed: Any, feed2: Any):
    """(s, w, z) on the speed arc sigma(u) s = feed from the path's derivatives ``d``
    (shape (4, n, dim)), the feed [mm/s] and its square ``feed2`` (given: a float's
    ``**`` and an array's round differently)."""
    r1, r2, r3 = d[1], d[2], d[3]
    sig = np.linalg.norm(r1, axis=1)
    sig1 = np.einsum("ij,ij->i", r1, r2) / sig
    sig2 = (np.einsum("ij,ij->i", r2, r2) + np.einsum("ij,ij->i", r1, r3) - sig1**2) / sig
    s = feed / sig
    w = -feed2 * sig1 / sig**3
    dw = -feed2 * (sig2 / sig**3 - 3 * sig1**2 / sig**4)
    return s, w, s * dw


SEGMENT_TYPES: dict[str, type[Segment]] = {
    "AxisMotionArc": AxisMotionArc,
    "SpeedArc": SpeedArc,
    "ConstantSpeedArc": ConstantSpeedArc,
}


def register_segment_type(cls: type[Segment]) -> type[Segment]:
    """Class decorator: make a Segment subclass loadable by :func:`segment_from_dict`."""
    SEGMENT_TYPES[cls.__name__] = cls
    return cls


def segment_from_dict(path: Path, data: dict[str, Any]) -> Segment:
    """Rebuild a segment (on ``path``) from :meth:`Segment.to_dict` output."""
    try:
        cls = SEGMENT_TYPES[data["type"]]
    except KeyError:
        raise InvalidInputError(f"unknown segment type {data.get('type')!r}") from None
    kw = {k: v for k, v in data.items() if k not in ("type", "constants")}
    kw["start"] = State(*data["start"])
    kw["end"] = State(*data["end"])
    return cls(path=path, **kw)
