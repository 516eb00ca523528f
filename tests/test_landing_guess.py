"""The landing back-off's first guess: the second-order touch model of
``backoff.tangent_backoff``, checked against the parabolas it models, evaluated densely
(an independent computation: the largest gap between the run and the barrier is 0
at the returned back-off, positive for a later one, negative for an earlier one)."""

from __future__ import annotations

import numpy as np
import pytest

from feedplan.planners.cj.backoff import tangent_backoff


def largest_gap(d: float, dw: float, z_b: float, z: float) -> float:
    """max over x > 0 of the run's speed above the barrier's (both relative to the
    trajectory's line): z (x + d)^2 / 2 - dw x - z_b x^2 / 2, on a dense grid."""
    x = np.linspace(0.0, 20.0 * d, 400_001)
    return float(np.max(z * (x + d) ** 2 / 2 - dw * x - z_b * x ** 2 / 2))


CASES = [(-1.0, 0.0, -1.0), (-1.0, 1.0, -1.0), (-109.46, 5349.2, -5335.3),
         (-2.0, -0.5, -1.0), (-0.3, 3.0, -0.1)]
RNG = np.random.default_rng(7)
CASES += [(-10 ** RNG.uniform(-2, 2), z_b, -10 ** RNG.uniform(-1, 3))
          for z_b in 10 ** RNG.uniform(-1, 3, 12) * RNG.choice([-1, 1], 12)]


@pytest.mark.parametrize("dw, z_b, z", CASES)
def test_the_run_from_the_guess_touches_the_barrier(dw, z_b, z):
    d = tangent_backoff(dw, z_b, z)
    if z_b < z:  # the barrier falls faster than any run: no touch
        assert d is None
        return
    assert d is not None and d > 0
    scale = dw * dw / abs(z)  # the gaps' scale: a run's speed change over the touch
    assert abs(largest_gap(d, dw, z_b, z)) <= 1e-9 * scale
    assert largest_gap(0.98 * d, dw, z_b, z) > 1e-6 * scale  # later: it crosses
    assert largest_gap(1.02 * d, dw, z_b, z) < -1e-6 * scale  # earlier: it stays below


def test_the_line_barrier_is_the_half_of_the_slopes_over_the_jerk():
    # z_b = 0: the run touches the line dw/z after leaving, half of that before the
    # crossing (the tangent of a parabola from its vertex)
    assert tangent_backoff(-3.0, 0.0, -2.0) == pytest.approx(0.75, rel=1e-15)


@pytest.mark.parametrize("dw, z_b, z", [(1.0, 0.0, -1.0), (-1.0, 0.0, 1.0),
                                         (-1.0, float("nan"), -1.0), (0.0, 1.0, -1.0)])
def test_no_guess_without_a_touch_in_the_model(dw, z_b, z):
    assert tangent_backoff(dw, z_b, z) is None
