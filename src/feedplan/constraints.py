"""Bounds as objects: each limit a plan must keep is one class with its ratio.

A :class:`Constraint` turns the kinematics of samples of a plan
(:class:`~feedplan.kinematics.SampleKinematics`) into one ratio per sample, the
quantity over its bound: above 1 the bound is broken. The sampled check
(:func:`feedplan.checks.check_segments`, the driver's final guard) reads nothing
else, so a new bound is one class here, or one in the caller's own code::

    class SlowZone:
        name = "feed in the slow zone"  # feed <= 20 mm/s on u in [0.3, 0.6]
        jerk_only = False

        def ratios(self, path, kin):
            on = (kin.u >= 0.3) & (kin.u <= 0.6)
            return np.where(on, kin.feed / 20.0, 0.0)

:func:`constraints_of` gives the bounds of a :class:`~feedplan.limits.Limits` in the
order the guard checks them. :mod:`feedplan.verify` does not use these objects: it
reads the limits itself, an independent second check.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import ClassVar, Protocol

import numpy as np

from .kinematics import SampleKinematics
from .limits import Limits
from .paths.base import Path
from .speed_caps import (
    chord_feed_cap,
    curvature_from_derivatives,
    has_piece_caps,
    joint_feed_caps,
)


class Constraint(Protocol):
    """A bound on a plan, checked on samples.

    Attributes
    ----------
    name : str
        The quantity, as a refusal names it ("feed", "acceleration", ...).
    jerk_only : bool
        True where the bound applies to jerk-confined methods only (the jerk: an FP_CA
        plan's u-ddot jumps, so its jerk is unbounded by construction).
    """

    @property
    def name(self) -> str: ...

    @property
    def jerk_only(self) -> bool: ...

    def ratios(self, path: Path, kin: SampleKinematics) -> np.ndarray:
        """The quantity over its bound per sample, shape (n,); > 1 breaks the bound,
        NaN where the quantity is undefined (0/0 on a passage): the check passes over
        those samples, and refuses a segment where no sample is finite."""
        ...


@dataclass(frozen=True)
class FeedBound:
    """The tangential feed: |dr/dt| <= ``vmax`` [mm/s]."""

    vmax: float
    name: ClassVar[str] = "feed"
    jerk_only: ClassVar[bool] = False

    def ratios(self, path: Path, kin: SampleKinematics) -> np.ndarray:
        return kin.feed / self.vmax


@dataclass(frozen=True, eq=False)
class _AxisBound:
    """A per-axis bound |q_k| <= bounds[k] on the axis kinematics ``kin.<quantity>``."""

    bounds: np.ndarray  # shape (dim,)
    name: ClassVar[str]
    quantity: ClassVar[str]  # the field of SampleKinematics
    jerk_only: ClassVar[bool] = False

    def axis_ratios(self, kin: SampleKinematics) -> np.ndarray:
        """|q_k| / bounds[k] per sample and axis, shape (n, dim)."""
        return np.abs(getattr(kin, self.quantity)) / self.bounds[None, :]

    def ratios(self, path: Path, kin: SampleKinematics) -> np.ndarray:
        """The worst axis per sample, shape (n,) (NaN where an axis is NaN)."""
        return np.max(self.axis_ratios(kin), axis=1)


class AxisVelocityBound(_AxisBound):
    """The per-axis velocity: |v_k| <= bounds[k] [mm/s]."""

    name = "axis velocity"
    quantity = "velocity"


class AccelerationBound(_AxisBound):
    """The per-axis acceleration: |a_k| <= bounds[k] [mm/s^2] (the paper's VLS2)."""

    name = quantity = "acceleration"


class JerkBound(_AxisBound):
    """The per-axis jerk: |j_k| <= bounds[k] [mm/s^3] (VLS1), jerk-confined methods only."""

    name = quantity = "jerk"
    jerk_only = True


@dataclass(frozen=True)
class ChordErrorBound:
    """The chord error's feed cap at the path's curvature
    (:func:`~feedplan.speed_caps.chord_feed_cap`): feed <= cap(kappa)."""

    chord_error: float  # [mm]
    period: float  # [s]
    name: ClassVar[str] = "chord error feed cap"
    jerk_only: ClassVar[bool] = False

    def ratios(self, path: Path, kin: SampleKinematics) -> np.ndarray:
        d = path.derivatives(kin.u) if kin.derivs is None else kin.derivs
        cap = chord_feed_cap(curvature_from_derivatives(d[1], d[2]), self.chord_error,
                             self.period)
        return kin.feed / cap


@dataclass(frozen=True)
class PieceFeedCapBound:
    """The per-piece feed caps of the path (the F words of a G-code program), the
    smaller of both pieces at a joint (:func:`~feedplan.speed_caps.joint_feed_caps`)."""

    name: ClassVar[str] = "piece feed cap (F)"
    jerk_only: ClassVar[bool] = False

    def ratios(self, path: Path, kin: SampleKinematics) -> np.ndarray:
        return kin.feed / joint_feed_caps(path, kin.u)


def applicable(constraints: Iterable[Constraint], jerk_confined: bool) -> list[Constraint]:
    """The constraints that apply to a method: all of them for a jerk-confined one,
    else those that are not ``jerk_only``."""
    return [c for c in constraints if jerk_confined or not c.jerk_only]


def constraints_of(limits: Limits, path: Path, jerk_confined: bool) -> list[Constraint]:
    """The bounds of ``limits`` (and of the path's per-piece feed caps) that apply to a
    method, in the order the final guard checks them: feed, axis velocity, chord error
    feed cap, piece feed cap, acceleration, jerk."""
    A = limits.acceleration(path.dim)  # (the guard's order of the per-axis counts' errors)
    J = limits.jerk(path.dim) if jerk_confined else None
    V = limits.axis_velocity(path.dim)
    out: list[Constraint] = []
    if limits.vmax is not None:
        out.append(FeedBound(limits.vmax))
    if V is not None:
        out.append(AxisVelocityBound(V))
    if limits.chord_error is not None and limits.period is not None:
        out.append(ChordErrorBound(limits.chord_error, limits.period))
    if has_piece_caps(path):
        out.append(PieceFeedCapBound())
    if A is not None:
        out.append(AccelerationBound(A))
    if J is not None:
        out.append(JerkBound(J))
    return applicable(out, jerk_confined)
