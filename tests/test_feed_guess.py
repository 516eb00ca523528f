"""The feed touch's first guess (``backoff._feed_guess``): the second-order touch model
of ``backoff.tangent_backoff`` with the feed limit as the barrier and the trajectory's
own u-jerk taken out. Checked against the parabolas it models, evaluated densely (an
independent computation), against its closed form from rest, and against the touch
the back-off search then finds on a helix."""

from __future__ import annotations

import math

import numpy as np
import pytest

import feedplan as fp
import feedplan.planners.cj.backoff as backoff
from feedplan.planners.cj import plan_span
from feedplan.planners.cj.backoff import tangent_backoff


def largest_gap(d: float, w: float, dw: float, z_b: float, z_t: float, z: float) -> float:
    """max over x in [-d, 20 d] of the run's speed above the barrier's, all three as
    themselves (not relative to the trajectory): the trajectory w x + z_t x^2 / 2 about
    the crossing at x = 0, the barrier (w + dw) x + z_b x^2 / 2, the run of jerk z from
    the trajectory's state at x = -d."""
    x = np.linspace(-d, 20.0 * d, 400_001)
    s0, w0 = -w * d + z_t * d * d / 2, w - z_t * d  # the trajectory's state at -d
    run = s0 + w0 * (x + d) + z * (x + d) ** 2 / 2
    barrier = (w + dw) * x + z_b * x ** 2 / 2
    return float(np.max(run - barrier))


RNG = np.random.default_rng(11)
CASES = [(2.0, -2.0, 0.0, 1.0, -1.0), (5.0, -5.0, 0.3, 0.0, -2.0)]
CASES += [(w, -w * RNG.uniform(0.2, 1.5), RNG.uniform(-1, 1), RNG.uniform(-1, 1),
           -10 ** RNG.uniform(0.3, 1.0)) for w in 10 ** RNG.uniform(-1, 1, 8)]


@pytest.mark.parametrize("w, dw, z_b, z_t, z", CASES)
def test_the_run_from_the_guess_touches_a_barrier_above_a_curved_trajectory(w, dw, z_b,
                                                                          z_t, z):
    d = tangent_backoff(dw, z_b - z_t, z - z_t)
    assert d is not None and d > 0
    scale = dw * dw / abs(z - z_t)
    assert abs(largest_gap(d, w, dw, z_b, z_t, z)) <= 1e-8 * scale
    assert largest_gap(0.98 * d, w, dw, z_b, z_t, z) > 1e-6 * scale  # later: crosses
    assert largest_gap(1.02 * d, w, dw, z_b, z_t, z) < -1e-6 * scale  # earlier: below


def test_from_rest_by_one_jerk_arc_onto_a_constant_feed_limit():
    # u-dot = J t^2 / 2 reaches the limit at t_c with u-ddot J t_c; the run of jerk -J
    # from P = t_c / sqrt(2) peaks on it exactly (closed form of the S-curve's corner)
    jerk, t_c = 3.0, 0.7
    d = tangent_backoff(-jerk * t_c, -jerk, -2.0 * jerk)
    assert d == pytest.approx(t_c * (1.0 - 1.0 / math.sqrt(2.0)), rel=1e-14)


def test_the_guess_is_near_the_touch_found_on_a_helix(monkeypatch):
    # a slow helix quarter turn (the feed binds after the first jerk arc): the guess
    # lies within 1e-3 of the touch's back-off time that the polish then finds
    guesses: list[float] = []
    real = backoff._feed_guess

    def spy(*args):
        g = real(*args)
        guesses.append(g)
        return g

    monkeypatch.setattr(backoff, "_feed_guess", spy)
    path = fp.Helix([0.0, 0.0, 0.0], 3.0, 0.45, 0.25)
    segs, diag = plan_span(path, fp.Limits(vmax=4.2, amax=1000.0, jmax=2e4), 0.0, 1.0)
    assert guesses and guesses[0] is not None
    first = diag["forward"]
    p = first[0].t_end  # the touch's back-off point: the end of the first jerk arc
    assert [a.control for a in first[:3]] == ["+Jy", "-Jy", "V"]
    assert abs(guesses[0] - p) <= 1e-3 * p


@pytest.mark.parametrize("path", [fp.Polynomial([[0, 2, 60], [0, 0, 5]]),
                                  fp.BSpline([[0, 0, 0], [10, 5, 2], [20, -5, 4], [30, 5, 6]], 3),
                                  fp.Helix([0.0, 0.0, 0.0], 3.0, 0.45, 0.25)])
def test_the_feed_limit_rates_are_its_derivatives(path):
    # reference: central differences of vmax / |r'(u)| (step 1e-4: error ~1e-8 here)
    vmax, h = 30.0, 1e-4

    def s_v(u):
        return vmax / np.linalg.norm(path.evaluate(np.array([u]), 1)[0])

    for u in (0.2, 0.45, 0.8):
        g1, g2 = backoff.feed_limit_rates(vmax, *path._derivatives_at(u, "right")[1:])
        d1 = (s_v(u + h) - s_v(u - h)) / (2 * h)
        d2 = (s_v(u + h) - 2 * s_v(u) + s_v(u - h)) / h ** 2
        scale = s_v(u)
        assert abs(g1 - d1) <= 1e-6 * scale and abs(g2 - d2) <= 1e-4 * scale
