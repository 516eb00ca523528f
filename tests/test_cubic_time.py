"""The closed-form time at a position on an axis cubic (``feedplan._cubic_time``).

References: the times that generated the positions (exact up to the rounding of the
positions themselves), and the bracketed safeguarded Newton iteration
``feedplan._roots.solve_monotone`` (an independent method, tested against brentq in
test_roots.py). Arcs: jerk arcs from rest, into rest, into a stall (v = 0 with a != 0),
with a^2 >> 2 j v, and acceleration arcs."""

from __future__ import annotations

import numpy as np
import pytest

import feedplan as fp
from feedplan._cubic_time import axis_displacement, axis_velocity, time_at_position
from feedplan._roots import solve_monotone


def _first_stop(v0: float, a0: float, j: float) -> float:
    """The first positive time at which v0 + a0 t + j t^2 / 2 vanishes (inf: none)."""
    if j != 0:
        r = np.roots([j / 2, a0, v0])
        r = np.real(r[np.abs(np.imag(r)) <= 1e-12 * np.maximum(1.0, np.abs(r))])
    else:
        r = np.array([-v0 / a0]) if a0 != 0 else np.empty(0)
    r = r[r > 1e-12]
    return float(r.min()) if r.size else np.inf


def _arcs(seed: int, n: int):
    """Random monotone arcs (x0, v0, a0, j, duration) of the kinds the planner builds."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        kind = len(out) % 5
        j = float(10.0 ** rng.uniform(2, 6) * rng.choice([-1, 1]))
        v0 = float(rng.normal() * 10.0 ** rng.uniform(-2, 2.5))
        a0 = float(rng.normal() * 10.0 ** rng.uniform(-1, 3.5))
        if kind == 0:  # from rest
            v0 = a0 = 0.0
        if kind == 4:  # acceleration arc
            j, a0 = 0.0, float(np.sign(rng.normal()) * 10.0 ** rng.uniform(1, 3.5))
        stop = _first_stop(v0, a0, j)
        duration = float(rng.uniform(1e-3, 0.3))
        if kind in (1, 2):  # into a stall: the arc ends where v = 0
            if not np.isfinite(stop):
                continue
            duration = stop
        elif np.isfinite(stop):
            duration = min(duration, stop * float(rng.uniform(0.3, 0.99)))
        x0 = float(rng.normal() * 10.0 ** rng.uniform(-1, 2.5))
        out.append((kind, x0, v0, a0, j, duration))
    return out


def _cubic(x0, v0, a0, j):
    return (lambda t: x0 + t * (v0 + t * (a0 / 2 + t * j / 6)),
            lambda t: v0 + t * (a0 + t * j / 2))


@pytest.mark.parametrize("seed", range(4))
def test_closed_form_times_are_as_accurate_as_the_bracketed_iteration(seed):
    """Where the closed form reports its result ok, it is within the iteration's error
    of the generating times, or within the problem's own conditioning (a position
    rounded by eps |x| moves the time by that over |v|); it reports ok everywhere
    except near a stall end, and on 99.5 % of all points."""
    n_ok = n_all = 0
    for kind, x0, v0, a0, j, duration in _arcs(seed, 400):
        pos, vel = _cubic(x0, v0, a0, j)
        t_true = np.r_[0.0, np.sort(np.random.default_rng(seed).uniform(0, duration, 60)),
                       duration * (1 - np.logspace(-3, -12, 10)), duration]
        x = pos(t_true)
        tau, ok = time_at_position(x0, v0, a0, j, duration, x)
        newton = solve_monotone(pos, vel, x, 0.0, duration)
        cond = 1e-14 * (abs(x0) + np.abs(x)) / np.maximum(np.abs(vel(t_true)), 1e-300) + 1e-15
        err = np.abs(tau - t_true)
        allowed = np.maximum(np.abs(newton - t_true), np.minimum(cond, duration))
        assert np.all(err[ok] <= allowed[ok]), (kind, x0, v0, a0, j, duration)
        assert np.all((tau >= 0) & (tau <= duration))
        # every point is resolved in closed form away from a stall end (a double root,
        # whose neighbourhood is ill-conditioned where a^2 >> 2 j v), and on the other
        # arcs up to 1e-12 of their duration from the end
        interior = t_true <= duration * (0.9 if kind in (1, 2) else 1 - 1e-12)
        assert ok[interior].all(), (kind, x0, v0, a0, j, duration)
        n_ok += int(ok.sum())
        n_all += ok.size
    assert n_ok >= 0.995 * n_all


@pytest.mark.parametrize("end", ["from rest", "into rest"])
def test_at_rest_the_cube_root_law(end):
    """A jerk arc from rest has x - x0 = j t^3 / 6, so t = cbrt(6 (x - x0) / j) (the
    first piece of every plan); one into rest (the backward pass's, v = a = 0 at its
    end, a triple root) has t = T - cbrt(6 (x_end - x) / j). Reference: numpy's cbrt of
    the same numbers."""
    j, duration, x_end = -2.5e4, 0.02, 3.0
    t_true = np.linspace(0.0, duration, 101)
    if end == "from rest":
        x0, v0, a0 = 3.0, 0.0, 0.0
        x = x0 + j * t_true**3 / 6
        ref = np.cbrt(6 * (x - x0) / j)
    else:
        v0, a0 = j * duration**2 / 2, -j * duration
        x0 = x_end - j * duration**3 / 6
        x = x_end + j * (t_true - duration) ** 3 / 6
        ref = duration - np.cbrt(6 * (x_end - x) / j)
    tau, ok = time_at_position(x0, v0, a0, j, duration, x)
    assert ok.all()
    # the problem's conditioning: a rounding of the positions by eps |x| moves the time
    # by that over |v|, and at the triple root by cbrt(6 eps |x| / |j|) (5e-7 s here)
    dx = 4 * np.finfo(float).eps * (abs(x0) + np.abs(x))
    v = np.abs(v0 + t_true * (a0 + t_true * j / 2))
    cond = np.minimum(dx / np.maximum(v, 1e-300), np.cbrt(6 * dx / abs(j)))
    assert np.all(np.abs(tau - ref) <= 1e-15 * duration + 1e-17 + cond)


def test_stall_end_is_resolved_or_reported():
    """An arc that ends where the axis velocity vanishes with a != 0: the position is a
    double root there. Each point is either within the double root's conditioning of
    the generating time (sqrt(eps x / |a|)) or reported for the iteration."""
    j, v0, a0 = -45999.35505384617, 0.06674089057531686, -0.12998069511635532
    x0 = -26.08057755364292
    duration = _first_stop(v0, a0, j)
    pos, _ = _cubic(x0, v0, a0, j)
    t_true = duration * (1 - np.r_[np.logspace(-1, -12, 12), 0.0])
    tau, ok = time_at_position(x0, v0, a0, j, duration, pos(t_true))
    a_end = abs(a0 + j * duration)
    bound = np.sqrt(8 * np.finfo(float).eps * abs(x0) / a_end) + 1e-15
    assert np.all(np.abs(tau - t_true)[ok] <= bound)
    assert ok[:-1].all()  # only the stall point itself may be left to the iteration


def test_the_arc_and_the_closed_form_evaluate_one_cubic():
    """AxisMotionArc.position / .velocity (written out for the scalar solves) and the
    closed form's axis_displacement / axis_velocity are the same expressions: equal bit
    for bit at floats and at arrays."""
    from feedplan.arcs import AxisMotionArc, State

    rng = np.random.default_rng(7)
    path = fp.Polynomial([[0.0, 1.0]])
    for _ in range(200):
        x0, v0, a0 = (float(q) for q in rng.normal(size=3) * [50.0, 30.0, 800.0])
        j = float(rng.choice([-1.0, 1.0]) * 10.0 ** rng.uniform(2, 6))
        arc = AxisMotionArc(path, "+Jx", 0.0, 0.1, 0.0, 1.0, State(0, 0, 0), State(1, 0, 0),
                            axis=0, x0=x0, v0=v0, a0=a0, j=j)
        t = rng.uniform(0.0, 0.1, 17)
        assert np.array_equal(arc.position(t), x0 + axis_displacement(v0, a0, j, t))
        assert np.array_equal(arc.velocity(t), axis_velocity(v0, a0, j, t))
        assert arc.position(float(t[0])) == x0 + axis_displacement(v0, a0, j, float(t[0]))
        assert arc.velocity(float(t[0])) == axis_velocity(v0, a0, j, float(t[0]))
