"""The corner look-ahead on chains of lines, arcs and blends (``feedplan.planners.lookahead``).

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
from feedplan.planners import auto as auto_module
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


def _circles(feed: int, circles: int = 1) -> fp.GcodeProgram:
    """SketchUcam-like circles: 12 R-word arcs each, end points to 4 decimals (the
    joints a hundredth of a millimetre off tangency: blended under G64 P0.01)."""
    lines = ["G21 G90 G64 P0.01"]
    for c in range(circles):
        r = 3.0 + 0.5 * c
        lines += [f"G0 X{30 + r:.4f} Y30 Z1", f"G1 Z-1 F{feed}"]
        for k in range(1, 13):
            a = 2 * np.pi * k / 12
            lines.append(f"G3 X{30 + r * np.cos(a):.4f} Y{30 + r * np.sin(a):.4f} R{r:.4f}")
        lines.append("G0 Z1")
    return fp.read_gcode("\n".join(lines + ["M2"]) + "\n")


@pytest.mark.parametrize("text", [
    "G21 G90 G64 P0.05\nG0 X0 Y0\nG1 X10 F3000\nG3 X15 Y5 I0 J5\nG1 Y12\nM2\n",
    # a helix about z between two lines
    "G21 G90 G64 P0.05\nG0 X0 Y0 Z0\nG1 X10 F1200\nG3 X10 Y8 Z-2 I0 J4\nG1 X0\nM2\n"])
def test_arc_ramp_bounds_hold_on_every_motion_they_allow(text):
    """The bounds of ``arc_bounds`` against the axis motion itself: on a grid of points
    of each arc or helix and of every (x-dot, x-ddot, x-dddot) with 0 <= x-dot <= v,
    |x-ddot| <= a, |x-dddot| = j, the per-axis acceleration r2 x-dot^2 + r1 x-ddot and
    jerk r3 x-dot^3 + 3 r2 x-dot x-ddot + r1 x-dddot (r1, r2, r3: the path's own
    derivatives in the view's parameter) keep every bound (axes with different bounds),
    and come within 5 % of the tightest one somewhere (the bounds are not loose)."""
    lim = fp.Limits(vmax=100.0, amax=(1000.0, 800.0, 300.0), jmax=(2e4, 1.5e4, 5e3))
    view = SpanView(fp.read_gcode(text), 0.0, 1.0)
    arcs = [i for i, p in enumerate(view.pieces) if isinstance(p, fp.Arc | fp.Helix)]
    assert arcs
    v, a, j, *_ = la.arc_bounds(view, lim, arcs)
    A, J = np.array(lim.amax), np.array(lim.jmax)
    e = view._x_edges
    for m, i in enumerate(arcs):
        x = np.linspace(e[i], e[i + 1], 64)[1:-1]
        d = view.derivatives(x)
        grid = np.meshgrid(np.linspace(0.0, v[m], 9), np.linspace(-a[m], a[m], 9),
                           np.array([-j[m], j[m]]), indexing="ij")
        s1, s2, s3 = (g.ravel()[None, :, None] for g in grid)
        r1, r2, r3 = (d[k][:, None, :] for k in (1, 2, 3))
        acc = r2 * s1**2 + r1 * s2
        jerk = r3 * s1**3 + 3 * r2 * s1 * s2 + r1 * s3
        ra = np.max(np.abs(acc).reshape(-1, 3) / A, axis=0)
        rj = np.max(np.abs(jerk).reshape(-1, 3) / J, axis=0)
        assert np.all(ra <= 1 + 1e-12) and np.all(rj <= 1 + 1e-12)
        assert max(ra.max(), rj.max()) > 0.95


def test_sketchucam_like_circles_plan_by_look_ahead_without_a_stop_inside():
    """Each circle (plunge, its blend, 12 arcs and 11 blends) is one span, planned by the
    look-ahead (the arcs are ramp pieces), faster than the optimizer's plan of the same
    span (its time, not shared code, is the reference) and verified."""
    prog = _circles(600, 2)
    plan = fp.plan(prog, LIM, workers=1, progress=False)
    chains = [d for d in plan.diagnostics["spans"] if d.get("arcs", 0) > 0]
    assert len(chains) == 2
    for d in chains:
        assert d["construction"] == "lookahead" and d["arcs"] == 12 and d["lines"] == 1
        assert 0.0 <= d["arc_gap"] <= auto_module.LOOKAHEAD_ARC_GAP
    assert fp.verify(plan).ok
    other = fp.plan(prog, LIM, workers=1, progress=False, lookahead=False)
    starts = [d["u_start"] for d in chains]
    assert [d["construction"] for d in other.diagnostics["spans"]
            if d["u_start"] in starts] == ["lp", "lp"]
    assert plan.total_time < other.total_time


def test_fast_arcs_run_the_optimizer_too():
    """At 3000 mm/min the arcs' bounds cost the look-ahead much (its top speed is near
    what a 3 mm circle allows): the optimizer runs as well and the faster plan is kept,
    with both times in the diagnostics."""
    plan = fp.plan(_circles(3000), LIM, workers=1, progress=False)
    (d,) = [d for d in plan.diagnostics["spans"] if d.get("time_lookahead") is not None]
    gap = d["arc_gap"] if d["construction"] == "lookahead" else d["lookahead_arc_gap"]
    assert gap > auto_module.LOOKAHEAD_ARC_GAP
    assert d["time_lp"] is not None and d["time_lookahead"] is not None
    t = d["time_lookahead"] if d["construction"] == "lookahead" else d["time_lp"]
    assert t == min(d["time_lp"], d["time_lookahead"])
    assert fp.verify(plan).ok


def test_a_chain_of_lines_has_no_arc_gap():
    _, diag = la.plan_span(SpanView(_corner(), 0.0, 1.0), LIM)
    assert diag["arcs"] == 0 and diag["arc_gap"] == 0.0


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
