"""Composite chains: reparametrization, joint continuity detection, stops."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.interpolate

from feedplan import Arc, Bezier, BSpline, Composite, Helix, InvalidInputError, Line

RNG = np.random.default_rng(7)
U100 = np.sort(RNG.random(100))

# a cubic B-spline whose control polygon is mirror-symmetric about x = 0, so its two
# spans (knot 0.5) are mirror images of each other with equal lengths
MIRROR_PTS = np.array([[-3.0, 0.0], [-2.0, 2.0], [0.0, 1.0], [2.0, 2.0], [3.0, 0.0]])


def span_beziers(pts, knots, degree=3):
    """Exact cubic Bezier pieces of each knot span, from scipy's B-spline (Hermite data)."""
    ref = scipy.interpolate.BSpline(knots, pts, degree)
    d = ref.derivative()
    edges = np.unique(knots)
    pieces = []
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        h = b - a
        ra, rb = ref(a), ref(b)  # position is continuous at the knots
        # r'(b-) of this span: scipy is right-continuous, so expand the span from a
        da, db = d(a), _left_derivative(ref, a, b)
        pieces.append(Bezier([ra, ra + h * da / 3, rb - h * db / 3, rb]))
    return pieces, ref


def _left_derivative(ref, a, b):
    """r'(b-) of the span [a, b]: Taylor expansion of the span polynomial from a."""
    h = b - a
    return sum(ref(a, nu=k + 1) * h**k / np.prod(np.arange(1, k + 1)) for k in range(3))


def complex_step(path, u, order, h=1e-30):
    return np.imag(path._evaluate(np.asarray(u, dtype=float) + 1j * h, order, "right")) / h


def rel_err(a, b):
    return np.linalg.norm(a - b, axis=1) / np.maximum(np.linalg.norm(b, axis=1), 1e-12)


def test_c0_corner_is_a_stop():
    c = Composite([Line([0, 0], [2, 0]), Line([2, 0], [2, 3])])
    (j,) = c.joints
    assert j.continuity == 0 and j.geometric == 0
    assert j.tangent_gap == pytest.approx(np.pi / 2, rel=1e-14)
    assert j.position_gap == 0.0
    assert j.u == pytest.approx(0.4, rel=1e-15)  # split proportional to length: 2 of 5 mm
    assert c.stops == (j.u,)


def test_c1_line_then_tangent_arc_is_g1_not_c2_and_a_stop():
    R = 1.5
    c = Composite([Line([0, 0], [2, 0]), Arc([2, R], R, -np.pi / 2, 0.0)])
    (j,) = c.joints
    assert j.continuity == 1 and j.geometric == 1
    assert j.tangent_gap < 1e-12
    assert j.curvature_gap == pytest.approx(1 / R, rel=1e-12)  # 0 on the line, 1/R on the arc
    assert c.stops == (j.u,)
    # constant-speed pieces split by length: the combined speed is the total length
    np.testing.assert_allclose(c.speed(U100), c.length, rtol=1e-13)


def test_c2_two_spans_of_one_cubic_bspline_is_not_a_stop():
    knots = [0, 0, 0, 0, 0.5, 1, 1, 1, 1]
    pieces, ref = span_beziers(MIRROR_PTS, np.array(knots, dtype=float))
    c = Composite(pieces)
    (j,) = c.joints
    assert j.continuity == 2  # r''' of a cubic spline jumps at a simple knot
    assert j.geometric == 2
    assert j.tangent_gap < 1e-12 and j.curvature_gap < 1e-9
    assert c.stops == ()
    assert j.u == pytest.approx(0.5, abs=1e-13)  # equal span lengths by symmetry
    # the chain is the original spline: compare every order with scipy's de Boor
    spline = BSpline(MIRROR_PTS, 3, knots)
    assert spline.stops == ()
    u = np.concatenate([U100, [0.5]])
    for order in range(4):
        assert np.max(rel_err(c.evaluate(u, order), ref(u, nu=order))) < 1e-9
    # every joint becomes a stop on request
    c_stop = Composite(pieces, stop_at_joints=True)
    assert c_stop.stops == (j.u,) and c_stop.joints[0].stop


def test_unequal_spans_are_g2_but_not_c1_in_the_combined_parameter():
    knots = np.array([0, 0, 0, 0, 0.3, 1, 1, 1, 1], dtype=float)
    pieces, _ = span_beziers(MIRROR_PTS, knots)
    c = Composite(pieces)
    (j,) = c.joints
    assert j.geometric == 2  # the curve itself is C2 (curvature is parameter-free)
    assert j.continuity == 0  # but |dr/du| jumps: split by length, not by the knot
    assert c.stops == (j.u,)


def test_collinear_lines_with_equal_speed_are_smooth():
    c = Composite([Line([0, 0, 0], [1, 1, 0]), Line([1, 1, 0], [3, 3, 0])])
    assert c.joints[0].continuity == 3 and c.joints[0].geometric == 2
    assert c.stops == ()


def test_chain_rule_derivatives_against_complex_step():
    c = Composite([
        Bezier([[0, 0, 0], [1, 2, 0], [3, 2, 1], [4, 0, 1]]),
        Line([4, 0, 1], [6, -1, 1]),
        Helix([6, 1, 1], 2.0, 0.5, 0.75, start_angle=-np.pi / 2),
    ])
    for order in range(3):  # reference: complex step of the order below
        assert np.max(rel_err(c.evaluate(U100, order + 1), complex_step(c, U100, order))) < 1e-9
    # and explicitly: piece i at local v, scaled by 1 / width^k
    i = c.piece_index(U100)
    for k in range(4):
        for p in range(c.n_pieces):
            m = i == p
            lo, hi = c.piece_ranges[p]
            v = (U100[m] - lo) / (hi - lo)
            np.testing.assert_allclose(c.evaluate(U100[m], k),
                                       c.pieces[p].evaluate(v, k) / (hi - lo) ** k, rtol=1e-12,
                                       atol=1e-12)
    np.testing.assert_array_equal(c.derivatives(U100), np.stack([c.evaluate(U100, k)
                                                                 for k in range(4)]))


def test_sides_at_joints_and_piece_ranges():
    a, b = Line([0, 0], [1, 0]), Arc([1, 1], 1.0, -np.pi / 2, np.pi / 2)
    c = Composite([a, b])
    u1 = c.piece_ranges[0, 1]
    np.testing.assert_array_equal(c.piece_ranges[:, 0], [0.0, u1])
    assert c.piece_ranges[1, 1] == 1.0
    assert c.piece_index(u1, "left") == 0 and c.piece_index(u1, "right") == 1
    assert c.piece_index(0.0) == 0 and c.piece_index(1.0) == 1
    np.testing.assert_allclose(c.evaluate(u1, 2, "left"), [0, 0])
    np.testing.assert_allclose(c.evaluate(u1, 2, "right"),
                               b.evaluate(0.0, 2) / (1 - u1) ** 2, rtol=1e-14)
    assert u1 == pytest.approx(1 / (1 + np.pi), rel=1e-14)


def test_breakpoints_include_joints_and_mapped_piece_breakpoints():
    spline = BSpline([[0, 0], [1, 1], [2, 0], [3, 1], [4, 0]], 3, [0, 0, 0, 0, .5, 1, 1, 1, 1])
    c = Composite([Line([-2, 0], [0, 0]), spline])
    w0 = c.piece_ranges[0, 1]
    np.testing.assert_allclose(c.breakpoints, [w0, w0 + (1 - w0) * 0.5], rtol=1e-15)


def test_piece_stops_are_mapped_into_the_chain():
    spline = BSpline([[0, 0], [1, 2], [3, 3], [4, 1], [6, 0], [7, 2]], 3,
                     [0, 0, 0, 0, .5, .5, 1, 1, 1, 1])
    assert spline.stops == (0.5,)
    c = Composite([Line([-1, -2], [0, 0]), spline])  # arrives along the spline's tangent
    lo = c.piece_ranges[1, 0]
    assert c.joints[0].tangent_gap < 1e-12
    assert len(c.stops) == 2  # the joint (curvature jumps) and the spline's double knot
    assert c.stops[0] == c.joints[0].u
    assert c.stops[1] == pytest.approx(lo + (1 - lo) * 0.5, rel=1e-15)


def test_length_and_arc_length_inverse():
    c = Composite([Line([0, 0], [3, 4]), Arc([3, 6], 2.0, -np.pi / 2, np.pi / 2),
                   Bezier([[3, 8], [1, 8], [0, 9]])])
    ref = 5.0 + 2 * np.pi + c.pieces[2].length
    assert c.length == pytest.approx(ref, rel=1e-14)
    assert c.arc_length(0, 1) == pytest.approx(ref, rel=1e-12)
    s = c.arc_length_at(U100)
    assert np.all(np.diff(s) > 0)
    np.testing.assert_allclose(c.u_at_arc_length(s), U100, rtol=1e-10, atol=1e-12)
    # arc length on the first piece is exact: 5 mm over [0, u1]
    u1 = c.piece_ranges[0, 1]
    assert c.arc_length_at(u1 / 2) == pytest.approx(2.5, rel=1e-14)


def test_feed_cap_defaults_and_validation():
    pieces = [Line([0, 0], [1, 0]), Line([1, 0], [1, 1])]
    assert Composite(pieces).feed_cap == [None, None]
    assert Composite(pieces, feed_cap=[None, 25]).feed_cap == [None, 25.0]
    with pytest.raises(InvalidInputError, match=r"feed_cap must have one entry per piece \(2\)"):
        Composite(pieces, feed_cap=[10.0])
    with pytest.raises(InvalidInputError, match=r"feed_cap\[1\] must be > 0 mm/s or None"):
        Composite(pieces, feed_cap=[10.0, -1.0])
    with pytest.raises(InvalidInputError, match=r"feed_cap\[0\] must be > 0 mm/s or None; got 'F'"):
        Composite(pieces, feed_cap=["F", 1.0])


def test_position_gap_is_an_error():
    with pytest.raises(InvalidInputError,
                       match=r"joint 1 .*position gap 1e-08 mm exceeds 1e-09 mm"):
        Composite([Line([0, 0], [1, 0]), Line([1, 1e-8], [2, 0])])
    # a gap below the tolerance is accepted and reported
    c = Composite([Line([0, 0], [1, 0]), Line([1, 5e-10], [2, 0])])
    assert c.joints[0].position_gap == pytest.approx(5e-10, rel=1e-6)


@pytest.mark.parametrize("pieces, pattern", [
    ([], r"non-empty list of paths"),
    ([Line([0, 0], [1, 0]), "line"], r"piece 1 must be a Path; got str"),
    ([Line([0, 0], [1, 0]), Line([1, 0, 0], [2, 0, 0])],
     r"piece 1 has dim 3 but piece 0 has dim 2"),
])
def test_bad_pieces_rejected(pieces, pattern):
    with pytest.raises(InvalidInputError, match=pattern):
        Composite(pieces)


def test_batched_lines_and_arcs_match_piecewise_evaluation():
    # many Line/Arc pieces take the batched code path; reference: each piece's own
    # evaluation at its local parameter, scaled by the chain rule
    pieces, p, ang = [], np.zeros(2), 0.0
    for i in range(40):
        if i % 2 == 0:
            q = p + (1.0 + 0.1 * i) * np.array([np.cos(ang), np.sin(ang)])
            pieces.append(Line(p, q))
            p = q
        else:
            R, turn = 2.0 + 0.05 * i, (-1) ** (i // 2) * 0.4  # alternate ccw and cw
            c = p + np.sign(turn) * R * np.array([-np.sin(ang), np.cos(ang)])
            a0 = ang - np.sign(turn) * np.pi / 2
            pieces.append(Arc(c, R, a0, a0 + turn))
            ang += turn
            p = pieces[-1].evaluate(1.0)
    c = Composite(pieces)
    assert all(j.geometric >= 1 for j in c.joints)  # built tangent-continuous
    u = np.sort(RNG.random(1000))
    d = c.derivatives(u)
    idx = c.piece_index(u)
    for k in range(4):
        ref = np.empty_like(d[k])
        for i in np.unique(idx):
            m = idx == i
            lo, hi = c.piece_ranges[i]
            ref[m] = c.pieces[i].evaluate((u[m] - lo) / (hi - lo), k) / (hi - lo) ** k
        np.testing.assert_allclose(d[k], ref, rtol=1e-12, atol=1e-9 * np.abs(ref).max())
    # one point at a time takes the single-point path: same numbers
    for k in range(4):
        np.testing.assert_allclose(np.array([c.evaluate(float(x), k) for x in u[:50]]), d[k, :50],
                                   rtol=1e-13, atol=1e-12 * np.abs(d[k]).max())


def test_single_piece_composite_is_the_piece():
    b = Bezier([[0, 0], [1, 2], [3, 2], [4, 0]])
    c = Composite([b])
    assert c.joints == [] and c.stops == () and c.n_pieces == 1
    np.testing.assert_array_equal(c.derivatives(U100), b.derivatives(U100))
    assert c.length == b.length


@pytest.mark.skipif(not __import__("os").environ.get("FEEDPLAN_LARGE"),
                    reason="large randomized chains: set FEEDPLAN_LARGE=1")
@pytest.mark.slow
def test_large_random_chains_match_piecewise_evaluation():
    rng = np.random.default_rng(99)
    for trial in range(20):
        pieces, p, ang = [], np.zeros(3), 0.0
        for _ in range(int(rng.integers(50, 400))):
            kind = rng.integers(0, 3)
            if kind == 0:
                q = p + rng.uniform(0.1, 3) * np.array([np.cos(ang), np.sin(ang), rng.normal()])
                pieces.append(Line(p, q))
            elif kind == 1:
                turns = rng.uniform(-0.5, 0.5) or 0.1
                R = rng.uniform(0.5, 3)
                a0 = rng.uniform(-np.pi, np.pi)
                c = p - R * np.array([np.cos(a0), np.sin(a0), 0.0])
                pieces.append(Helix(c, R, rng.normal(), turns, start_angle=a0))
            else:
                pts = p + np.cumsum(rng.normal(size=(4, 3)), axis=0)
                pieces.append(Bezier(np.vstack([p, pts[1:]])))
            p = pieces[-1].evaluate(1.0)
        c = Composite(pieces)
        u = rng.random(5000)
        d = c.derivatives(u)
        idx = c.piece_index(u)
        for i in np.unique(idx):
            m = idx == i
            lo, hi = c.piece_ranges[i]
            ref = c.pieces[i].derivatives((u[m] - lo) / (hi - lo))
            ref = ref / ((hi - lo) ** np.arange(4))[:, None, None]
            np.testing.assert_allclose(d[:, m], ref, rtol=1e-11, atol=1e-9 * np.abs(ref).max())
        s = c.arc_length_at(np.sort(u))
        assert np.all(np.diff(s) >= 0), trial
        np.testing.assert_allclose(c.u_at_arc_length(s), np.sort(u), rtol=1e-9, atol=1e-11)


def test_one_axis_form_on_one_piece_equals_the_array_form():
    # a segment's time-law solve evaluates one axis at points of one piece; the
    # composite's one-axis form there (the batch's arithmetic on that axis alone) must
    # give the array form's values exactly, on lines, arcs and helices, both sides
    helix = Helix([10.0, 5.0, 0.0], 5.0, 8.0, 0.25, -np.pi / 2)  # a quarter turn, rising 2
    start, end = helix.evaluate(0.0), helix.evaluate(1.0)
    pieces = [Line(start - [10.0, 0.0, 0.0], start), helix, Line(end, end + [0.0, 10.0, 0.0])]
    comp = Composite(pieces)
    e = np.asarray(comp._edges)
    rng = np.random.default_rng(4)
    for i in range(comp.n_pieces):
        u = np.sort(rng.uniform(e[i], e[i + 1], 30))
        for side in ("left", "right"):
            for order in range(4):
                full = comp._evaluate(u, order, side)
                for k in range(comp.dim):
                    assert np.array_equal(comp._evaluate_axes(u, order, side, k), full[:, k])


# ----------------------------------------------------------------- grouped evaluation
def every_kind_chain() -> Composite:
    """A 3-axis chain with every family the batch groups: lines (one with a falling
    axis, so lin * v = -0.0 at its start), helices and planar arcs in all three planes,
    Bezier pieces of degrees 3 and 5 (power form, zero-padded to one width), a degree-7
    Bezier and a B-spline (the other family: each piece's own forms)."""
    pieces: list = []
    p = np.array([0.0, 0.0, 0.0])

    def add(piece):
        nonlocal p
        pieces.append(piece)
        p = piece.evaluate(1.0)

    add(Line(p, p + [3.0, -2.0, -1.0]))
    for plane, pitch in (("xy", 0.7), ("zx", 0.0), ("yz", -0.4), ("xy", 0.0)):
        R, a0 = 1.5, 0.3
        first, second, lin = {"xy": (0, 1, 2), "zx": (2, 0, 1), "yz": (1, 2, 0)}[plane]
        c = p.copy()
        c[first] -= R * np.cos(a0)
        c[second] -= R * np.sin(a0)
        add(Helix(c, R, pitch, -0.3 if plane == "yz" else 0.35, a0, plane))
        add(Line(p, p + [-1.0, 0.5, 2.0]))
    add(Bezier(p + np.array([[0, 0, 0], [1, 2, 0], [2, 2, 1], [3, 0, 1.0]])))
    add(Bezier(p + np.array([[0, 0, 0], [1, 1, 0], [2, 1, 1], [3, 3, 1], [4, 2, 0],
                             [5, 2, 2.0]])))
    add(Line(p, p + [0.0, 0.0, -3.0]))
    add(Bezier(p + np.cumsum(np.r_[[[0.0, 0, 0]], RNG.normal(size=(7, 3))], axis=0)))
    add(BSpline(p + np.array([[0, 0, 0], [1, 2, 0], [2, -1, 1], [4, 1, 0], [5, 0, 1.0]]),
                3))
    add(Line(p, p + [2.0, 2.0, 2.0]))
    return Composite(pieces)


def points_at_edges_and_inside(c: Composite) -> np.ndarray:
    e = np.asarray(c._edges)
    inside = RNG.uniform(e[:-1, None], e[1:, None], (e.size - 1, 40)).ravel()
    return np.sort(np.r_[e, np.nextafter(e[1:], 0.0), np.nextafter(e[:-1], 1.0), inside])


def assert_bits(a, b, what=""):
    a, b = np.asarray(a), np.asarray(b)
    assert a.shape == b.shape, what
    bad = np.flatnonzero(a.reshape(-1).view(np.uint64) != b.reshape(-1).view(np.uint64))
    assert bad.size == 0, f"{what}: {bad.size} values differ, first {a.reshape(-1)[bad[:3]]}"


def test_chain_has_every_family():
    kinds = every_kind_chain()._batch.kind
    assert set(kinds.tolist()) == {0, 1, 2, 3}


@pytest.mark.parametrize("piece_first", [False, True])
@pytest.mark.parametrize("orders", [(0, 1, 2, 3), (0,), (1,), (2,), (3,), (1, 3)])
def test_grouped_evaluation_equals_every_row_form(orders, piece_first):
    # reference: PieceBatch.evaluate_all_rows, the closed form on every row and the
    # other families over it (the evaluation before the grouping), bit for bit, at
    # every edge from both sides, next to the edges and inside, in sorted and in
    # shuffled order, and on points of one family only
    c = every_kind_chain()
    u = points_at_edges_and_inside(c)
    for side in ("left", "right"):
        idx = c.piece_index(u, side)
        v, w = c._on_pieces(u, idx)
        scale = {k: w ** -k for k in set(orders) | {1}}
        for sel in (np.arange(u.size), RNG.permutation(u.size),
                    np.flatnonzero(c._batch.kind[idx] == 2)):
            sc = {k: f[sel] for k, f in scale.items()}
            got = c._batch.evaluate(idx[sel], v[sel], side, orders, sc, float, piece_first)
            ref = c._batch.evaluate_all_rows(idx[sel], v[sel], side, orders, sc, float,
                                             piece_first)
            assert_bits(got, ref, f"{side} {orders}")


def test_grouped_piece_first_values_are_each_pieces_own():
    # reference: each piece's own _evaluate at its parameter times the factor (what
    # piece_first promises), equal values (a line's rotation terms are zeros of either
    # sign there, as in the every-row form); the families batched together here
    c = every_kind_chain()
    u = points_at_edges_and_inside(c)
    idx = c.piece_index(u)
    v, w = c._on_pieces(u, idx)
    scale = {k: w ** -k for k in range(4)}
    got = c._batch.evaluate(idx, v, "right", (0, 1, 2, 3), scale, float, piece_first=True)
    for i in range(c.n_pieces):
        m = np.flatnonzero(idx == i)
        if m.size < 2 or c._batch.kind[i] == 0:
            continue
        for k in range(4):
            ref = c.pieces[i]._evaluate(v[m], k, "right") * scale[k][m, None]
            assert np.array_equal(got[k, m], ref), f"piece {i} order {k}"


def test_one_axis_forms_on_several_pieces_equal_the_array_form():
    # reference: the column of Composite._evaluate (every axis at once); the batch's
    # one-axis form on points of many pieces, for one axis and for an axis per point
    c = every_kind_chain()
    u = points_at_edges_and_inside(c)
    generic = c._batch.kind[c.piece_index(u)] == 0
    ug = u[~generic]
    axes = RNG.integers(0, c.dim, ug.size)
    for order in range(4):
        full = c._evaluate(ug, order, "right")
        for k in range(c.dim):
            assert_bits(c._evaluate_axes(ug, order, "right", k), full[:, k], f"{order} {k}")
        assert_bits(c._evaluate_axes_each(ug, order, "right", axes),
                    full[np.arange(ug.size), axes], f"each {order}")
        # with points on the other family: their pieces' own forms, as before
        fall = c._evaluate(u, order, "right")
        ax_all = RNG.integers(0, c.dim, u.size)
        assert_bits(c._evaluate_axes_each(u, order, "right", ax_all),
                    fall[np.arange(u.size), ax_all], f"each with others {order}")
    idx = c.piece_index(ug)
    assert c._batch.evaluate_axis(c.piece_index(u), *c._on_pieces(u, c.piece_index(u))[:1],
                                  0, np.ones(u.size), 0) is None
    assert c._batch.evaluate_axis(idx, c._on_pieces(ug, idx)[0], 0, np.ones(ug.size),
                                  0) is not None


@pytest.mark.parametrize("families", ["all", "batched"])
def test_axis_forms_of_brackets_equal_the_array_form(families):
    # the grouped root solve's forms: brackets inside one piece (the piece and its
    # constants found once, where no piece is of the other family) and across a joint;
    # reference the column of _evaluate at the points
    c = every_kind_chain()
    if families == "batched":  # lines, arcs and Bezier pieces in power form only
        c = Composite(c.pieces[:-3])
        assert 0 not in c._batch.kind
    e = np.asarray(c._edges)
    lo = np.repeat(np.r_[e[:-1] + 0.1 * np.diff(e), e[3] - 0.01 * (e[3] - e[2])], 3)
    hi = np.repeat(np.r_[e[1:] - 0.1 * np.diff(e), e[3] + 0.01 * (e[4] - e[3])], 3)
    axes = RNG.integers(0, c.dim, lo.size)
    at = np.arange(lo.size)
    x = lo + (hi - lo) * RNG.random(lo.size)
    calls = 0
    evaluate_fixed, fixed_axes = c._batch.evaluate_fixed, c._batch.fixed_axes
    made = []  # the constants the forms gather (once, when they are made)

    def gathered(*args):
        made.append(fixed_axes(*args))
        return made[-1]

    def counted(fx, *args):  # (evaluate_axis uses the same evaluation on its own)
        nonlocal calls
        calls += fx is made[-1]
        return evaluate_fixed(fx, *args)

    c._batch.fixed_axes = gathered
    forms = c._axis_forms(axes, lo, hi)
    c._batch.fixed_axes = fixed_axes
    c._batch.evaluate_fixed = counted
    piece = c.piece_index(lo)
    fixed = c._batch.fixed_axes(piece, axes, {0: np.ones(lo.size), 1: np.ones(lo.size)})
    assert (fixed is None) == (families == "all")
    for order in (0, 1):
        full = c._evaluate(x, order, "right")
        assert_bits(forms[order](x, at), full[at, axes], f"order {order}")
        assert_bits(forms[order](lo, at), c._evaluate(lo, order, "right")[at, axes])
        some = at[:-3:2]  # a subset of the points, as a solve's open ones (no joint)
        assert_bits(forms[order](x[some], some), full[some, axes[some]], f"subset {order}")
    # the subsets inside pieces went through the constants gathered once
    assert (calls > 0) == (families == "batched")


def test_piece_index_equals_searchsorted():
    # reference: np.searchsorted on the edges, clipped to the pieces; the lookup table
    # path (many points), the short path and the one-point bisection, at the edges,
    # next to them, inside, and outside [0, 1]
    c = every_kind_chain()
    e = np.asarray(c._edges)
    u = np.r_[points_at_edges_and_inside(c), RNG.random(5000)]
    for side in ("left", "right"):
        ref = np.clip(np.searchsorted(e, u, side=side) - 1, 0, c.n_pieces - 1)
        assert np.array_equal(c.piece_index(u, side), ref)
        perm = RNG.permutation(u.size)
        assert np.array_equal(c.piece_index(u[perm], side), ref[perm])
        assert [int(c.piece_index(np.array([x]), side)[0]) for x in u[::37]] == \
            ref[::37].tolist()
        out = np.r_[u, -0.5, 1.5, np.nan]
        ref_out = np.clip(np.searchsorted(e, out, side=side) - 1, 0, c.n_pieces - 1)
        assert np.array_equal(c.piece_index(out, side), ref_out)


def test_pickled_composite_rebuilds_its_tables():
    import pickle

    c = every_kind_chain()
    state = c.__getstate__()
    assert "_batch" not in state and "_lut" not in state
    back = pickle.loads(pickle.dumps(c))
    u = points_at_edges_and_inside(c)
    assert_bits(back.derivatives(u), c.derivatives(u))
