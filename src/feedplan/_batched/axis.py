"""Batch form of the axis-motion arcs: the axis cubic in time for every sample, then
u from x_k(u) = x by one grouped Newton solve over all the samples.

Each sample has its own control axis k and bracket [min(u_start, u_end), max(...)]
from its segment; the path is evaluated at the samples' u one control axis at a time
(its one-axis form, the array form's column bit for bit). Arcs whose ends lie on a VSC1
passage (:meth:`~feedplan.arcs.AxisMotionArc._passages`) and acceleration arcs through
their axis's zero of x_k' (``u_zero``) are left to their own ``state``.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from ..arcs import AxisMotionArc, Segment, axis_rates
from .forms import BatchForm, register_batch_form, stacked
from .newton import solve_monotone_grouped


@register_batch_form(AxisMotionArc)
class AxisMotionForm(BatchForm):
    """:class:`~feedplan.arcs.AxisMotionArc` (and :class:`~feedplan.planners.ca.
    AccelerationArc` without ``u_zero``, which evaluates as its base class; its module
    registers this form for it)."""

    def __init__(self, segments: list[Segment]) -> None:
        super().__init__(segments)
        # the cubic's constants, as the arcs' own motion_at reads them
        self.cubic = SimpleNamespace(**{name: stacked(segments, name)
                                        for name in ("x0", "v0", "a0", "j")})
        self.axis = stacked(segments, "axis", np.intp)
        u0, u1 = stacked(segments, "u_start"), stacked(segments, "u_end")
        self.u_end = u1
        self.lo, self.hi = np.minimum(u0, u1), np.maximum(u0, u1)
        # -1: not known yet (a passage test costs a few path evaluations per arc, done
        # for the arcs that are evaluated, once)
        self._plain = np.full(len(segments), -1, dtype=np.int8)

    def covers(self, rows: np.ndarray) -> np.ndarray:
        unknown = rows[self._plain[rows] < 0]
        for r in unknown.tolist():
            seg = self.segments[r]
            plain = getattr(seg, "u_zero", None) is None and not seg._passages()  # type: ignore[attr-defined]
            self._plain[r] = 1 if plain else 0
        return self._plain[rows] == 1

    def state(self, rows: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, ...]:
        path, axis = self.path, self.axis[rows]
        cubic = SimpleNamespace(**{k: v[rows] for k, v in vars(self.cubic).items()})
        u = self._solve(rows, tau, cubic)
        # (the arcs' own expressions, on the rows' constants: motion_at)
        v = AxisMotionArc.velocity(cubic, tau)  # type: ignore[arg-type]
        a = cubic.a0 + tau * cubic.j
        d = path.derivatives(u)
        # at u_end the segment's own piece is the one to the left (as _state: one call
        # per arc with such samples, which may be one sample: the one-point form)
        end = np.flatnonzero(u >= self.u_end[rows])
        if end.size:
            cuts = np.flatnonzero(np.diff(rows[end])) + 1
            for grp in np.split(end, cuts):
                d[:, grp] = path.derivatives(u[grp], "left")
        n = np.arange(u.size)
        s, w, z = axis_rates(v, a, cubic.j, d[1][n, axis], d[2][n, axis], d[3][n, axis])
        return u, s, w, z

    def u(self, rows: np.ndarray, tau: np.ndarray) -> np.ndarray:
        cubic = SimpleNamespace(**{k: v[rows] for k, v in vars(self.cubic).items()})
        return self._solve(rows, tau, cubic)

    def _solve(self, rows: np.ndarray, tau: np.ndarray, cubic: SimpleNamespace) -> np.ndarray:
        """u of the rows at local times tau: x_k(u) = the axis cubic's position."""
        path, axis = self.path, self.axis[rows]
        x = AxisMotionArc.position(cubic, tau)  # type: ignore[arg-type]

        # each sample's own axis only: the column of the array form, bit for bit (the
        # paths' one-axis forms promise it)
        lo, hi = self.lo[rows], self.hi[rows]
        f, df = path._axis_forms(axis, lo, hi)

        def alone_form(order: int):
            def f(uu: np.ndarray, at: int) -> np.ndarray:
                return np.atleast_1d(path._evaluate_axes(uu, order, "right", int(axis[at])))
            return f

        return solve_monotone_grouped(f, df, alone_form(0), alone_form(1), x, lo, hi, rows)
