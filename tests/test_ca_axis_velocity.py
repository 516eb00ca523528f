"""FP_CA with per-axis velocity bounds (issue 24): closed forms and bounds reached."""

from __future__ import annotations

import numpy as np
import pytest

import feedplan as fp
from feedplan.errors import InvalidInputError
from feedplan.planners.ca import plan_span


def _peak_ratios(plan, bounds, n=400):
    """Largest |x_k' s| / V_k per axis over the segments' closed forms."""
    out = []
    for g in plan.segments:
        tt = np.linspace(g.t_start, g.t_end, n)[1:-1]
        u, s, _, _ = g.state(tt)
        d1 = plan.path.derivatives(u)[1]
        out.append(np.max(np.abs(d1 * s[:, None]) / np.asarray(bounds, dtype=float), axis=0))
    return np.max(out, axis=0)


def test_a_line_is_the_trapezoid_of_the_tightest_axis():
    """Along (0.6, 0.8), 50 mm: V = min(40 / 0.6, 20 / 0.8) = 25 mm/s, the acceleration
    along the line min(800 / 0.6, 800 / 0.8) = 1000 mm/s^2: T = L / V + V / a."""
    line = fp.Line([0, 0], [30, 40])
    plan = fp.plan(line, fp.Limits(vmax=80, amax=800, axis_vmax=(40, 20)), method="ca")
    assert plan.segments[-1].t_end == pytest.approx(50 / 25 + 25 / 1000, rel=1e-12)
    assert [g.control for g in plan.segments] == ["+Ay", "Vy", "-Ay"]
    assert fp.verify(plan).ok
    peak = _peak_ratios(plan, (40, 20))
    assert peak[1] == pytest.approx(1.0, abs=1e-12) and peak[0] < 1


@pytest.mark.parametrize("bounds", [(60.0, 60.0), (80.0, 40.0), (200.0, 50.0)])
def test_a_half_circle_reaches_the_axis_velocity_bounds(bounds):
    arc = fp.Arc([0, 0], 20.0, 0.0, np.pi)
    base = fp.Limits(vmax=150, amax=(800, 500))
    plan = fp.plan(arc, base.replace(axis_vmax=bounds), method="ca")
    free = fp.plan(arc, base, method="ca")
    assert fp.verify(plan).ok
    peak = _peak_ratios(plan, bounds)
    assert peak.max() >= 0.999 and peak.max() <= 1 + 1e-9
    assert plan.segments[-1].t_end >= free.segments[-1].t_end
    assert any(g.control.startswith("V") and g.control != "V" for g in plan.segments)


def test_axis_velocity_segments_hold_the_axis_at_its_bound():
    arc = fp.Arc([0, 0], 20.0, 0.0, np.pi)
    plan = fp.plan(arc, fp.Limits(vmax=150, amax=(800, 500), axis_vmax=(60, 60)), method="ca")
    for g in plan.segments:
        if g.control in ("Vx", "Vy"):
            k = "xy".index(g.control[1])
            u, s, _, _ = g.state(np.linspace(g.t_start, g.t_end, 50))
            vk = plan.path.derivatives(u)[1][:, k] * s
            assert np.allclose(np.abs(vk), 60.0, rtol=1e-9)
            assert g.a0 == 0.0 and g.j == 0.0


def test_a_loose_axis_bound_changes_nothing():
    arc = fp.Arc([0, 0], 20.0, 0.0, np.pi)
    base = fp.Limits(vmax=150, amax=(800, 500))
    plan = fp.plan(arc, base.replace(axis_vmax=1e4), method="ca")
    free = fp.plan(arc, base, method="ca")
    assert plan.segments[-1].t_end == pytest.approx(free.segments[-1].t_end, rel=1e-12)
    assert [g.control for g in plan.segments] == [g.control for g in free.segments]


def test_the_experiment_path_with_axis_velocity():
    path = fp.Polynomial([[0, 10], [0, 0, 10]])
    lim = fp.Limits(vmax=80, amax=800, axis_vmax=(40, 40))
    plan = fp.plan(path, lim, method="ca")
    assert fp.verify(plan).ok
    peak = _peak_ratios(plan, (40, 40))
    assert 0.999 <= peak.max() <= 1 + 1e-9
    assert [g.control for g in plan.segments] == ["+Ax", "Vx", "Vy", "-Ay"]


def test_leaving_the_caps_just_before_the_lowest_cap_changes():
    """Regression: here the slope condition on the y velocity cap turns negative 3e-4 in
    u before the feed cap takes over, between two grid nodes, and the jump at the
    switch hid it (the plan broke the x acceleration by 0.8 %, refused by the final
    check); the short arc between the two contacts must also survive the envelope."""
    path = fp.Bezier([[-20, -20], [-30, 30], [-10, -10], [30, -10]])
    lim = fp.Limits(vmax=50.0, amax=(300.0, 800.0), axis_vmax=(31.146145645075197,
                                                               48.59181556583575))
    plan = fp.plan(path, lim, method="ca")
    assert fp.verify(plan).ok
    assert [g.control for g in plan.segments] == ["+Ay", "Vy", "+Ax", "V", "+Ax", "Vx", "-Ax"]
    assert _peak_ratios(plan, lim.axis_vmax).max() <= 1 + 1e-9


def test_fp_ca_refuses_the_chord_error_bound_and_names_who_honours_it():
    lim = fp.Limits(vmax=80, amax=800, chord_error=1e-3, period=1e-3)
    with pytest.raises(InvalidInputError,
                       match=r"FP_CA does not honour chord_error = 0.001 mm .*"
                             r"method='auto' or 'lp'"):
        plan_span(fp.Arc([0, 0], 5.0, 0.0, np.pi), lim, 0.0, 1.0)


def test_a_plan_with_axis_velocity_segments_survives_a_round_trip(tmp_path):
    arc = fp.Arc([0, 0], 20.0, 0.0, np.pi)
    plan = fp.plan(arc, fp.Limits(vmax=150, amax=(800, 500), axis_vmax=(60, 60)), method="ca")
    f = tmp_path / "plan.json"
    plan.save(f)
    back = fp.load_plan(f)
    t = np.linspace(0, plan.segments[-1].t_end, 97)
    a, b = plan.state_at_time(t), back.state_at_time(t)
    assert all(np.allclose(x, y, rtol=1e-12, atol=1e-12) for x, y in zip(a, b, strict=True))


# ----------------------------------------------------------------- seeded properties
from hypothesis import HealthCheck, assume, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


@st.composite
def _problems(draw):
    """A cubic Bezier in the plane (control points on a 10 mm grid, end points apart),
    per-axis A, V, and axis_vmax a fraction of V per axis."""
    pts = [[draw(st.integers(-3, 3)) * 10.0, draw(st.integers(-3, 3)) * 10.0]
           for _ in range(4)]
    if np.hypot(pts[3][0] - pts[0][0], pts[3][1] - pts[0][1]) < 10:
        pts[3][0] += 40.0
    amax = tuple(draw(st.sampled_from([300.0, 800.0, 2000.0])) for _ in range(2))
    vmax = draw(st.sampled_from([50.0, 100.0, 200.0]))
    frac = tuple(draw(st.floats(0.2, 1.2)) for _ in range(2))
    return pts, fp.Limits(vmax=vmax, amax=amax, axis_vmax=tuple(vmax * f for f in frac))


@settings(max_examples=12, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(_problems())
def test_axis_velocity_plans_verify_respect_the_bound_and_cost_time(prob):
    pts, lim = prob
    try:
        path = fp.Bezier(pts)
    except InvalidInputError:  # a cusp (coincident control points): not a tool path
        assume(False)
    try:
        plan = fp.plan(path, lim, method="ca")
        free = fp.plan(path, lim.replace(axis_vmax=None), method="ca")
    except fp.InfeasibleError as exc:  # a case FP_CA does not resolve is refused, named
        assert exc.args and str(exc)
        return
    assert fp.verify(plan).ok
    assert _peak_ratios(plan, lim.axis_vmax).max() <= 1 + 1e-9
    assert plan.segments[-1].t_end >= free.segments[-1].t_end * (1 - 1e-9)
    tighter = fp.plan(path, lim.replace(axis_vmax=tuple(0.9 * v for v in lim.axis_vmax)),
                      method="ca")
    assert tighter.segments[-1].t_end >= plan.segments[-1].t_end * (1 - 1e-9)
