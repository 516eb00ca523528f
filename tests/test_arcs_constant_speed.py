"""ConstantSpeedArc: u(t) = u0 + s* t on a cubic span, a jerk arc of one axis.

References: closed forms (u linear in t; the axis jerk x_k''' s^3 of a motion with
u-ddot = u-dddot = 0, x_k''' of a cubic Bezier from its control points)."""

from __future__ import annotations

import numpy as np
import pytest

import feedplan as fp
from feedplan.arcs import ConstantSpeedArc, State, segment_from_dict
from feedplan.kinematics import axis_kinematics

PATH = fp.Bezier([[0, 0], [10, 0], [0, 10], [10, 10]])
SPEED = (1e4 / 240.0) ** (1 / 3)  # x''' = 6 (10 - 0 + 30 - 0) = 240


def _arc():
    return ConstantSpeedArc(PATH, "+Jx", 0.1, 0.1 + 0.3 / SPEED, 0.35, 0.65,
                            State(0.35, SPEED, 0.0), State(0.65, SPEED, 0.0),
                            speed=SPEED, axis=0)


def test_state_and_time_are_the_linear_law():
    arc = _arc()
    t = np.linspace(arc.t_start, arc.t_end, 9)
    u, s, w, z = arc.state(t)
    assert u == pytest.approx(0.35 + SPEED * (t - 0.1), abs=1e-15)
    assert np.all(s == SPEED) and np.all(w == 0) and np.all(z == 0)
    assert arc.time_at(u) == pytest.approx(t, abs=1e-15)


def test_the_axis_holds_its_jerk_bound_across_the_inflection():
    # at u = 0.5 both x' and x'' vanish (x' = 30 (1 - 2u)^2): the AxisMotionArc form of
    # the same motion inverts a triple root there; this one holds x's jerk at J exactly
    arc = _arc()
    t = np.linspace(arc.t_start, arc.t_end, 41)
    u, s, w, z = arc.state(t)
    _, _, _, jerk, _ = axis_kinematics(PATH, u, s, w, z)
    assert jerk[:, 0] == pytest.approx(1e4, rel=1e-12)
    assert np.all(np.abs(jerk[:, 1]) <= 0.5 * 1e4 * (1 + 1e-12))  # y''' = -120: half of it


def test_round_trip_through_a_dict():
    arc = _arc()
    back = segment_from_dict(PATH, arc.to_dict())
    assert isinstance(back, ConstantSpeedArc)
    assert (back.speed, back.axis, back.u_start, back.u_end) == (SPEED, 0, 0.35, 0.65)
    assert arc.constants == {"speed": SPEED, "axis": 0}
