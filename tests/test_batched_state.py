"""The batched evaluation of a plan (feedplan._batched) against each segment's own state.

Plan.state_at_time and Plan.t_at go through a table of the plan's segments: each
segment class's batch form evaluates all its segments' samples at once. The
reference here is the loop they replace, segment by segment; every comparison is bit
for bit (the bytes of the arrays).
"""

from __future__ import annotations

import pickle
from functools import cache

import numpy as np
import pytest

import feedplan
from feedplan import Bezier, BSpline, Limits, Plan, Polynomial
from feedplan._batched.forms import BATCH_FORMS
from feedplan._batched.newton import solve_monotone_grouped
from feedplan._batched.table import runs
from feedplan._roots import solve_monotone
from feedplan.arcs import AxisMotionArc, ConstantSpeedArc, Segment, State
from feedplan.sampling import kinematics_at, sample_times

LIM = Limits(vmax=60.0, amax=500.0, jmax=1e4)
CHAIN = "G21 G90 G64 P0.05\nG1 X10 Y0 F6000\nG1 X10 Y5\nG1 X3 Y9\nG1 X0 Y0\n"
PROGRAM = ("G1 X10 Y0 F6000\nG1 X10 Y5\nG2 X14 Y9 I4 J0\nG1 X0 Y8\n"
           "G3 X-4 Y4 I0 J-4\nG1 X0 Y0\n")


def per_segment_state(plan: Plan, t: np.ndarray) -> list[np.ndarray]:
    """(u, s, w, z) by each segment's own state (the evaluation before the batch)."""
    tt = np.clip(t, 0.0, plan.total_time)
    out = [np.empty_like(tt) for _ in range(4)]
    for i, m in runs(plan._index_t(tt)):
        for o, v in zip(out, plan.segments[i].state(tt[m]), strict=True):
            o[m] = v
    return out


def per_segment_time(plan: Plan, u: np.ndarray) -> np.ndarray:
    out = np.empty_like(u)
    for i, m in runs(plan._index_u(u)):
        out[m] = plan.segments[i].time_at(u[m])
    return out


def assert_same_bits(a, b, what=""):
    a, b = np.asarray(a), np.asarray(b)
    assert a.shape == b.shape, what
    if a.tobytes() != b.tobytes():
        bad = np.flatnonzero(a.view(np.uint64) != b.view(np.uint64))
        raise AssertionError(f"{what}: {bad.size} values differ, first at {bad[:5]}: "
                             f"{a[bad[:3]]} vs {b[bad[:3]]}")


def test_time_grid_with_boundaries(plan: Plan) -> np.ndarray:
    """The default sample grid, every boundary and midpoint, and points just inside."""
    edges = np.array([s.t_start for s in plan.segments] + [plan.total_time])
    near = np.r_[edges[1:] - 1e-9 * plan.total_time, edges[:-1] + 1e-9 * plan.total_time]
    return np.sort(np.r_[sample_times(plan.total_time, 1e-3), edges,
                         0.5 * (edges[:-1] + edges[1:]), np.clip(near, 0, plan.total_time)])


test_time_grid_with_boundaries.__test__ = False  # (a helper, not a test)


@cache
def planned(case: str, method: str) -> Plan:
    paths = {
        "example1": Polynomial([[0, 10], [0, 0, 10]]),
        "bspline": BSpline([[0, 0], [10, 15], [25, -5], [35, 20], [50, 0], [60, 12],
                            [70, 0]], 3),
        "bezier": Bezier([[0, 0], [10, 0], [0, 10], [10, 10]]),
    }
    if case == "chain":  # lines and blends: the corner look-ahead's cubics
        path = feedplan.read_gcode(CHAIN)
    else:
        path = (feedplan.read_gcode(PROGRAM, exact_stop=method == "ca") if case == "program"
                else paths[case])
    return feedplan.plan(path, LIM, method=method, workers=1, progress=False)


CASES = [(c, m) for c in ("example1", "bspline", "bezier", "program")
         for m in ("ca", "cj", "lp", "auto")] + [("chain", "auto")]


@pytest.mark.parametrize(("case", "method"), CASES)
def test_batched_state_equals_each_segments_state(case, method):
    plan = planned(case, method)
    t = test_time_grid_with_boundaries(plan)
    new = plan.state_at_time(t)
    old = per_segment_state(plan, t)
    for name, a, b in zip("uswz", new, old, strict=True):
        assert_same_bits(a, b, f"{case} {method} {name}")
    # and the same in cache-sized blocks of an unsorted order (each segment's samples
    # gathered as its own call gathers them)
    perm = np.random.default_rng(0).permutation(t.size)
    for name, a, b in zip("uswz", plan.state_at_time(t[perm]), old, strict=True):
        assert_same_bits(a, b[perm], f"{case} {method} {name} (permuted)")


@pytest.mark.parametrize(("case", "method"), CASES)
def test_u_at_is_the_u_of_state_at_time(case, method):
    # u_at evaluates u alone (an axis arc's rates and path derivatives skipped);
    # reference: the u of state_at_time and of each segment's own state, bit for bit
    plan = planned(case, method)
    t = test_time_grid_with_boundaries(plan)
    assert_same_bits(plan.u_at(t), plan.state_at_time(t)[0], f"{case} {method}")
    assert_same_bits(plan.u_at(t), per_segment_state(plan, t)[0], f"{case} {method}")
    assert plan.u_at(float(t[3])) == float(plan.state_at_time(t[3:4])[0][0])


@pytest.mark.parametrize(("case", "method"), CASES)
def test_kinematics_at_and_t_at_equal_the_per_segment_forms(case, method):
    plan = planned(case, method)
    t = sample_times(plan.total_time, 1e-3)
    u = per_segment_state(plan, t)[0]
    got = kinematics_at(plan, t)
    assert_same_bits(got[0], u, "u")
    stops = np.array(plan.stops)
    inside = np.linspace(0.0, 1.0, 257)
    for uu in (stops, inside, np.r_[stops, inside]):
        assert_same_bits(plan.t_at(uu), per_segment_time(plan, uu), "t_at")


def test_every_built_in_class_is_batched_in_these_plans():
    """The plans above reach every registered form (a constant-speed arc at the
    Bezier's inflection, the look-ahead's cubics on the chain), so the comparisons
    above cover every class."""
    seen = set()
    for case, method in CASES:
        plan = planned(case, method)
        table = plan._segment_table()
        seen |= {type(f.segments[0]) for f in table.forms}
    assert set(BATCH_FORMS) <= seen


def test_boundary_samples_take_the_later_segments_stored_start():
    plan = planned("bspline", "cj")
    t0 = np.array([s.t_start for s in plan.segments[1:]])
    u, s, w, _ = plan.state_at_time(t0)
    for i, seg in enumerate(plan.segments[1:]):
        assert (u[i], s[i], w[i]) == seg.start.as_tuple()
    u, s, w, _ = plan.state_at_time(np.array([plan.total_time, plan.total_time]))
    assert (u[0], s[0], w[0]) == plan.segments[-1].end.as_tuple()


def constant_speed_plan() -> Plan:
    path = Polynomial([[0, 10], [0, 3, 0, 5]])
    segs, t, u = [], 0.0, 0.0
    for speed, du in ((0.5, 0.25), (1.0, 0.5), (0.5, 0.25)):
        dt = du / speed
        segs.append(ConstantSpeedArc(path, "Jc", t, t + dt, u, u + du, State(u, speed, 0.0),
                                     State(u + du, speed, 0.0), speed=speed, axis=1))
        t, u = t + dt, u + du
    return Plan(segs, "cj", Limits(amax=1e3, jmax=1e5), path)


def test_constant_speed_arcs_batched():
    plan = constant_speed_plan()
    t = test_time_grid_with_boundaries(plan)
    assert plan._segment_table().form_of.tolist() == [0, 0, 0]
    for a, b in zip(plan.state_at_time(t), per_segment_state(plan, t), strict=True):
        assert_same_bits(a, b)


class _Hold(Segment):
    """A user's own segment class (no batch form): u moves linearly."""

    def _state(self, tau):
        rate = (self.u_end - self.u_start) / self.duration
        u = self.u_start + rate * tau
        return u, np.full(u.shape, rate), np.zeros(u.shape), np.zeros(u.shape)

    def _time(self, u):
        return (u - self.u_start) * self.duration / (self.u_end - self.u_start)


class _Doubled(AxisMotionArc):
    """A subclass of a batched class that evaluates differently: not its parent's form."""

    def _state(self, tau):
        u, s, w, z = super()._state(tau)
        return u, 2 * s, w, z


def hand_plan(cls) -> Plan:
    """Axis x at rest, a constant-jerk start, then ``cls`` at constant speed."""
    path = Polynomial([[0, 10], [0, 0, 10]])
    j, t1 = 600.0, 0.1
    x1, v1 = j * t1**3 / 6, j * t1**2 / 2
    start = AxisMotionArc(path, "+Jx", 0.0, t1, 0.0, x1 / 10, State(0.0, 0.0, 0.0),
                          State(x1 / 10, v1 / 10, j * t1 / 10), axis=0, j=j)
    t2 = (10 - x1) / v1
    if cls is _Doubled:
        rest = cls(path, "Vx", t1, t1 + t2, x1 / 10, 1.0, State(x1 / 10, v1 / 10, 0.0),
                   State(1.0, v1 / 10, 0.0), axis=0, x0=x1, v0=v1)
    else:
        rest = cls(path, "hold", t1, t1 + t2, x1 / 10, 1.0, State(x1 / 10, v1 / 10, 0.0),
                   State(1.0, v1 / 10, 0.0))
    return Plan([start, rest], "ca", Limits(amax=(1e4, 1e4)), path)


def test_a_segment_class_without_a_batch_form_still_samples():
    plan = hand_plan(_Hold)
    assert plan._segment_table().form_of.tolist() == [0, -1]
    smp = feedplan.sample(plan, 1e-3)
    tail = smp.t > 0.1
    rate = (1.0 - plan.segments[1].u_start) / plan.segments[1].duration
    np.testing.assert_allclose(smp.u[tail], plan.segments[1].u_start
                               + rate * (smp.t[tail] - 0.1), rtol=1e-12)
    t = test_time_grid_with_boundaries(plan)
    for a, b in zip(plan.state_at_time(t), per_segment_state(plan, t), strict=True):
        assert_same_bits(a, b)


def test_a_subclass_is_evaluated_by_its_own_state():
    plan = hand_plan(_Doubled)
    t = np.linspace(0.2, 0.3, 11)
    s = plan.state_at_time(t)[1]
    assert_same_bits(s, plan.segments[1].state(t)[1])
    assert np.allclose(s, 2 * plan.segments[1].v0 / 10)


def test_a_single_sample_of_a_segment_is_its_own_call():
    """One sample of an arc goes through the arc's one-point forms (which a composite
    rounds differently from its array forms): the table leaves it to the arc."""
    plan = planned("program", "ca")
    seg = plan.segments[3]
    t = np.array([0.5 * (seg.t_start + seg.t_end)])
    assert_same_bits(plan.state_at_time(t)[0], seg.state(t)[0])


def test_pickled_plan_leaves_the_table_out():
    plan = planned("example1", "ca")
    plan.state_at_time(np.linspace(0, plan.total_time, 5))
    assert "_table" in plan.__dict__
    back = pickle.loads(pickle.dumps(plan))
    assert "_table" not in back.__dict__
    t = np.linspace(0, plan.total_time, 50)
    for a, b in zip(back.state_at_time(t), plan.state_at_time(t), strict=True):
        assert_same_bits(a, b)


# ----------------------------------------------------------------- grouped Newton
def _cubic(c: np.ndarray):
    """f = x^3 + c x (array form) and a one-element form that rounds otherwise."""
    def f(x, at):
        return x**3 + c[at] * x

    def f_alone(x, at):
        return np.array([float(x[0]) * float(x[0]) * float(x[0]) + float(c[at]) * float(x[0])])

    def df(x, at):
        return 3 * x**2 + c[at]

    def df_alone(x, at):
        return np.array([3.0 * float(x[0]) ** 2 * (1 + 1e-15) + float(c[at])])

    return f, f_alone, df, df_alone


def test_grouped_newton_equals_each_groups_own_solve():
    """Per group, solve_monotone with functions that take the one-element form on a
    one-element array (as a composite's evaluation does): the grouped solve gives the
    same bits, and the one-element form is reached."""
    rng = np.random.default_rng(7)
    sizes = rng.integers(2, 9, 300)
    group = np.repeat(np.arange(sizes.size), sizes)
    c = rng.uniform(0.1, 2.0, sizes.size)[group]
    lo = rng.uniform(-1.0, 0.0, sizes.size)[group]
    hi = lo + rng.uniform(0.1, 1.0, sizes.size)[group]
    x_true = lo + (hi - lo) * rng.uniform(0, 1, group.size)
    target = x_true**3 + c * x_true
    target[::17] = (lo**3 + c * lo)[::17]  # some at a bracket's end
    f, f_alone, df, df_alone = _cubic(c)
    got = solve_monotone_grouped(f, df, f_alone, df_alone, target, lo, hi, group)
    alone = 0
    for g in range(sizes.size):
        at = np.flatnonzero(group == g)
        j = int(at[0])  # (c is one value per group)

        def fa(x, j=j):
            nonlocal alone
            alone += x.size == 1
            return f_alone(x, j) if x.size == 1 else f(x, np.full(x.size, j))

        def dfa(x, j=j):
            return df_alone(x, j) if x.size == 1 else df(x, np.full(x.size, j))

        assert_same_bits(got[at], solve_monotone(fa, dfa, target[at], lo[at], hi[at]),
                         f"group {g}")
    assert alone > 0
