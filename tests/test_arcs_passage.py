"""Jerk arcs that end on a VSC1 passage (x_k' = 0 with the axis cubic stationary).

There x(u) = x_k(t) has a double root: solved directly, u loses half its digits and
u-dot, u-ddot and u''' (quotients by x_k') lose more. The arc solves the differences
x(u) - x_e = x_k(t) - x_e instead. Reference: the same motion solved with mpmath at
50 digits (independent of the planner's arithmetic)."""

from __future__ import annotations

import mpmath as mp
import numpy as np
import pytest

import feedplan as fp
from feedplan.arcs import AxisMotionArc, State, segment_from_dict

PATH = fp.Polynomial([[0, 10], [0, 100, -400, 300]])  # y' = 0 at u0 = (8 - sqrt 28)/18
U0 = (8 - np.sqrt(28)) / 18
J, TS, S0 = -1e4, 0.05, 1.7


def _y(u):
    return 100 * (3 * u**3 - 4 * u**2 + u)


@pytest.fixture(scope="module")
def passage_arc():
    # y(t) = y(u0) + a_s (t - TS)^2 / 2 + J (t - TS)^3 / 6: stationary at t = TS, u = u0,
    # where u-dot = S0 (a_s = y''(u0) S0^2)
    y_star = float(PATH.evaluate(U0, 0)[1])
    a_s = float(PATH.evaluate(U0, 2)[1]) * S0**2
    x0 = y_star + a_s * TS**2 / 2 - J * TS**3 / 6
    v0 = -a_s * TS + J * TS**2 / 2
    a0 = a_s - J * TS
    u_a = float(mp.findroot(lambda u: _y(u) - x0, 0.09))
    arc = AxisMotionArc(PATH, "-Jy", 0.0, TS, u_a, U0, State(u_a, 0.0, 0.0), State(U0, S0, 0.0),
                        axis=1, x0=x0, v0=v0, a0=a0, j=J)
    return arc, y_star, a_s


def _reference(t, a_s):
    # the intended motion: stationary exactly at the path's y(u0) (in 50 digits)
    mp.mp.dps = 50
    t = mp.mpf(t)
    y_star = _y(mp.mpf(U0))

    def u_of(tt):
        target = y_star + (tt - TS) ** 2 * (mp.mpf(a_s) / 2 + (tt - TS) * mp.mpf(J) / 6)
        return mp.findroot(lambda u: _y(u) - target, mp.mpf(U0) - S0 * (TS - tt))

    return [float(mp.diff(u_of, t, k)) for k in range(4)]


@pytest.mark.parametrize("frac", [1e-2, 1e-3, 1e-4, 1e-5, 1e-6])
def test_state_near_the_passage_keeps_its_digits(passage_arc, frac):
    arc, _, a_s = passage_arc
    t = TS * (1 - frac)
    u_ref, s_ref, w_ref, z_ref = _reference(t, a_s)
    u, s, w, z = arc.state(np.array([t]))
    # the arc's constants x0, v0, a0 are rounded: u is defined to ~eps |y| / |y'(u)|,
    # about 4e-15 at frac = 1e-2 (solved directly, the double root gives 2e-13 at 1e-4)
    assert u[0] == pytest.approx(u_ref, abs=1e-14)
    # s, w and z come from differentiating du sqrt(p(du)) = dt sqrt(q(dt)) (simple
    # zeros), not from the quotients by y' ~ frac, which lose digits as 1/frac, 1/frac^2
    # and 1/frac^3 (z was wrong in its first digit at frac = 1e-5, w at 1e-8)
    assert s[0] == pytest.approx(s_ref, rel=1e-13)
    assert w[0] == pytest.approx(w_ref, rel=1e-11)
    if frac >= 1e-5:  # below, the 50-digit reference's own third derivative degrades
        assert z[0] == pytest.approx(z_ref, rel=1e-8)


def test_rates_at_the_passage_itself_are_its_limits(passage_arc):
    # exactly at the passage the quotients are 0/0; the rates are the limits of the
    # neighbouring values (z is smooth through the passage: same cubic, same piece)
    arc, _, _ = passage_arc
    t = TS * (1 - np.array([0.0, 1e-12, 1e-9, 1e-7]))
    _, s, w, z = arc._state(t)
    assert np.all(np.isfinite(s + w + z))
    assert s[0] == pytest.approx(S0, rel=1e-14)
    # w moves by z dt over these dt (<= 5e-9 s): to first order, and to 1e-12
    np.testing.assert_allclose(w, w[0] + z[0] * (t - TS), rtol=1e-12)
    np.testing.assert_allclose(z, z[-1], rtol=1e-6)


def test_time_at_near_the_passage_inverts_state(passage_arc):
    arc, _, _ = passage_arc
    t = TS * (1 - np.array([1e-2, 1e-4, 1e-6, 1e-8]))
    u = arc.state(t)[0]
    assert arc.time_at(u) == pytest.approx(t, abs=1e-13)


def test_passage_arc_across_knots_is_continuous():
    # found replaying the large profile's B-spline dead ends: a -Jy arc of a 3-axis
    # cubic B-spline runs from u = 0.3817 across the knots 0.5 and 0.75 to a passage of
    # y at 0.7957. Its differences about the passage integrate y' by a Gauss-Legendre
    # rule, exact on one polynomial piece only: beyond the knot 0.75 they were wrong by
    # 8e-6 in u, and u(t) jumped where they took over from the direct solve (0.25 of
    # the arc from the passage, u = 0.692); verify saw accelerations 58 x their bounds.
    # Reference: u-dot from the closed form against the finite differences of u(t)
    path = fp.BSpline([
        [4.044546797021887, 5.0, 12.883551015154747],
        [-15.433482802564967, -11.497340715586802, -1.1463540319327077],
        [-8.184739431461661, -1.4973407155868017, 13.173374532124804],
        [2.6914476600127166, 0.5026692844131984, 3.2591383635197175],
        [15.880760412064712, 11.378856375887576, 22.171558799434795],
        [32.12470840849647, 9.298541038964625, 38.3556933556827],
        [35.136389814021676, -7.198799676622176, 34.984493025363406],
    ], 3)
    arc = segment_from_dict(path, {'type': 'AxisMotionArc',
                             'control': '-Jy',
                             't_start': 1.0304202823928235,
                             't_end': 1.419791148550864,
                             'u_start': 0.38171924304793664,
                             'u_end': 0.7957315038081,
                             'start': [0.38171924304793664, 1.3132229642358455, 9.5714537126827],
                             'end': [0.7957315038081, 0.7639905192345249, -1.1615316998860838],
                             'constants': {'axis': 1,
                                           'x0': -0.456672572683702,
                                           'v0': 24.620380013024075,
                                           'a0': 138.77589181674435,
                                           'j': -1037.6075415066805,
                                           'C1': -70351.33210208098,
                                           'C2': 3.6636800075085296},
                             'axis': 1,
                             'x0': -0.456672572683702,
                             'v0': 24.620380013024075,
                             'a0': 138.77589181674435,
                             'j': -1037.6075415066805})
    assert arc._passages(), "the arc ends on a passage of y"
    t = np.linspace(arc.t_start + 1e-6, arc.t_end - 1e-4, 20001)
    u, s, _, _ = arc.state(t)
    fd = np.diff(u) / np.diff(t)
    mid = 0.5 * (s[:-1] + s[1:])
    assert np.max(np.abs(fd - mid) / mid) < 1e-6
