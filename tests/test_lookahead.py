"""The corner look-ahead on chains of lines and blends (``feedplan.planners.lookahead``).

References that share no code with the construction: a fine numerical double integral
of each ramp's jerk, the classical rest-to-rest S-curve of ``_scurve`` (the same motion
over two collinear lines must be one S-curve), ``feedplan.verify`` (finite differences
of the sampled positions), the grid optimizer's plan of the same chain, and a dense
evaluation of the path's derivatives on the corners.
"""

from __future__ import annotations

import numpy as np
import pytest

import feedplan as fp
from feedplan.arcs import segment_from_dict
from feedplan.errors import InvalidInputError
from feedplan.planners import lookahead as la
from feedplan.planners._cubic_law import CubicArc
from feedplan.planners._scurve import scurve_phases
from feedplan.planners._view import SpanView

LIM = fp.Limits(vmax=100.0, amax=1000.0, jmax=2e4)


def _numeric_ramp_distance(v0: float, v1: float, a: float, j: float, n: int = 20001) -> float:
    """The ramp's distance by integrating its jerk twice on a fine grid of each phase
    (trapezoids: exact for the acceleration, second order for the speed)."""
    phases = la._ramp_phases(v0, v1, a, j)
    t = np.concatenate([[0.0]] + [np.linspace(0.0, p[2], n)[1:] for p in phases])
    t = t + np.concatenate([[0.0]] + [np.full(n - 1, sum(q[2] for q in phases[:k]))
                                      for k in range(len(phases))])
    dt = np.diff(t)
    z = np.concatenate([np.full(n - 1, p[1]) for p in phases])  # per interval
    w = np.concatenate([[0.0], np.cumsum(z * dt)])
    v = v0 + np.concatenate([[0.0], np.cumsum(0.5 * (w[1:] + w[:-1]) * dt)])
    assert v[-1] == pytest.approx(v1, rel=1e-9) and abs(w[-1]) < 1e-9 * a * 10
    return float(np.sum(0.5 * (v[1:] + v[:-1]) * dt))


@pytest.mark.parametrize("v0, v1, a, j", [(0.0, 50.0, 1000.0, 2e4),   # acceleration bound
                                          (20.0, 21.0, 1000.0, 2e4),  # jerk phases only
                                          (80.0, 5.0, 300.0, 5e3),    # falling
                                          (3.0, 40.0, np.inf, 1e4)])  # no acceleration bound
def test_ramp_distance_against_a_numerical_integral(v0, v1, a, j):
    assert la.ramp_distance(v0, v1, a, j) == pytest.approx(
        _numeric_ramp_distance(v0, v1, a, j), rel=1e-6)


@pytest.mark.parametrize("v0, D, a, j", [(0.0, 0.01, 1000.0, 2e4), (0.0, 5.0, 1000.0, 2e4),
                                         (30.0, 0.2, 1000.0, 2e4), (30.0, 40.0, 500.0, 1e4),
                                         (1e-3, 1e-4, np.inf, 2e4)])
def test_reach_ends_exactly_at_the_distance(v0, D, a, j):
    """Both regimes of the closed form (the cubic below the acceleration bound, the
    quadratic above it): the ramp to the speed reached covers D."""
    v1 = la.reach(v0, D, a, j, np.inf)
    assert v1 > v0
    assert la.ramp_distance(v0, v1, a, j) == pytest.approx(D, rel=1e-12)
    assert la.reach(v0, D, a, j, 0.5 * (v0 + v1)) == 0.5 * (v0 + v1)  # the cap holds


def test_two_collinear_lines_are_one_s_curve():
    """No corner: the chain's plan is the classical rest-to-rest S-curve over the whole
    length (closed form of _scurve, time-optimal), to round-off."""
    for length in (0.05, 3.0, 40.0):  # jerk-limited only, acceleration reached, cruise
        path = fp.Composite([fp.Line([0, 0], [0.4 * length, 0.3 * length]),
                             fp.Line([0.4 * length, 0.3 * length], [0.8 * length, 0.6 * length])])
        view = SpanView(path, 0.0, 1.0)
        segs, diag = la.plan_span(view, LIM)
        assert diag["corners"] == 0
        # the per-axis bounds on the line's unit direction (0.8, 0.6)
        ref = sum(p[2] for p in scurve_phases(path.length, LIM.vmax, 1000.0 / 0.8, 2e4 / 0.8))
        assert segs[-1].t_end == pytest.approx(ref, rel=1e-12)


def _corner(p: float = 0.05, feed: int = 3000) -> fp.GcodeProgram:
    return fp.read_gcode(f"G21 G90 G64 P{p}\nG0 X0 Y0\nG1 X10 F{feed}\nG1 Y10\nG1 X3 Y2\nM2\n")


def test_default_method_plans_a_blended_chain_by_look_ahead():
    prog = _corner()
    plan = fp.plan(prog, LIM)
    spans = plan.diagnostics["spans"]
    assert [d["construction"] for d in spans] == ["lookahead"]
    assert spans[0]["corners"] == 2 and spans[0]["lines"] == 3
    assert fp.verify(plan).ok  # (independent: finite differences of the samples)
    other = fp.plan(prog, LIM, lookahead=False)
    assert [d["construction"] for d in other.diagnostics["spans"]] == ["lp"]
    # near the optimizer's plan of the same chain (it slows at each corner's tightest
    # point, the optimizer only where it must)
    assert 0.97 < plan.total_time / other.total_time < 1.05


def test_each_corner_runs_at_its_tightest_point():
    """The constant speed through a corner meets a bound there (within CORNER_MARGIN and
    the zooms' resolution) and exceeds none: a dense evaluation of the path's
    derivatives on the corner, independent of the construction's samples."""
    prog = _corner(0.2)
    view = SpanView(prog, 0.0, 1.0)
    segs, _ = la.plan_span(view, LIM)
    corners = [g for g in segs if g.control == "C"]
    assert len(corners) == 2
    for g in corners:
        x = np.linspace(g.u_start, g.u_end, 20001)
        d = np.concatenate([view.derivatives(x[:-1], "right"),  # (the ends on the corner's
                            view.derivatives(x[-1:], "left")], axis=1)  # side of the joints)
        c = g.start.s
        need = max(np.max(np.abs(d[2]) * c**2 / 1000.0), np.max(np.abs(d[3]) * c**3 / 2e4),
                   np.max(np.linalg.norm(d[1], axis=1) * c / 100.0))
        assert 1 - 3 * la.CORNER_MARGIN < need <= 1.0


def test_chains_of_short_blends_keep_every_limit():
    """A square spiral like a CAM pocket's (sides from 12 mm down to 0.3 mm, 90 degree
    corners blended within 0.05 mm, a slope in z), at three feeds: one chain, planned
    by look-ahead, and verified."""
    for feed in (600, 3000, 6000):
        lines = ["G21 G90 G64 P0.05", "G0 X0 Y0 Z0", f"G1 Z-1 F{feed}"]
        x = y = 0.0
        for k, side in enumerate(np.linspace(12.0, 0.3, 30)):
            dx, dy = [(1, 0), (0, 1), (-1, 0), (0, -1)][k % 4]
            x, y = x + side * dx, y + side * dy
            lines.append(f"G1 X{x:.4f} Y{y:.4f} Z{-1 - 0.01 * k:.4f}")
        plan = fp.plan(fp.read_gcode("\n".join(lines + ["M2"]) + "\n"), LIM)
        chains = [d for d in plan.diagnostics["spans"] if d.get("lines", 0) > 1]
        assert len(chains) == 1 and chains[0]["construction"] == "lookahead"
        assert chains[0]["corners"] == 30  # (the plunge in z, then 30 sides)
        assert fp.verify(plan).ok


def test_a_chain_with_an_arc_is_left_to_the_optimizer():
    prog = fp.read_gcode("G21 G90 G64 P0.05\nG0 X0 Y0\nG1 X10 F3000\nG3 X15 Y5 I0 J5\n"
                         "G1 Y12\nM2\n")
    view = SpanView(prog, 0.0, 1.0)
    assert any(isinstance(p, fp.Arc | fp.Helix) for p in view.pieces)
    assert not la.applies(view, 0.0, 1.0)
    plan = fp.plan(prog, LIM)
    assert "lookahead" not in [d["construction"] for d in plan.diagnostics["spans"]]


def test_bad_lookahead_option_raises():
    with pytest.raises(InvalidInputError, match="lookahead must be True or False; got 'yes'"):
        fp.plan(_corner(), LIM, lookahead="yes")


def test_cubic_segments_time_state_and_round_trip():
    prog = _corner()
    plan = fp.plan(prog, LIM)
    segs = [g for g in plan.segments if isinstance(g, CubicArc)]
    assert len(segs) == len(plan.segments)
    for g in segs[::3]:
        t = np.linspace(g.t_start, g.t_end, 7)
        u, s, w, z = g.state(t)
        np.testing.assert_allclose(g.time_at(u), t, rtol=0, atol=1e-12 + 1e-9 * g.duration)
        back = segment_from_dict(prog, g.to_dict())
        np.testing.assert_array_equal(back.state(t)[0], u)
    # the plan's batched evaluation gives each segment's own states
    t = np.linspace(0.0, plan.total_time, 4001)
    own = np.concatenate([g.state(t[(t >= g.t_start) & (t < g.t_end)])[0] for g in segs])
    np.testing.assert_allclose(plan.u_at(t[:-1]), own, rtol=0, atol=1e-13)
