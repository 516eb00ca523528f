"""Path families: derivatives against independent references, geometry, bad input."""

from __future__ import annotations

import re

import mpmath
import numpy as np
import pytest
import scipy.integrate
import scipy.interpolate
import scipy.optimize
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

import feedplan as fp
from feedplan import (
    Arc,
    Bezier,
    BSpline,
    Composite,
    ExpressionPath,
    Helix,
    InvalidInputError,
    Line,
    Polynomial,
)

RNG = np.random.default_rng(20261214)
U100 = np.sort(RNG.random(100))
us = sp.Symbol("u")


def rel_err(a, b):
    """Per-point error of the vectors a (n, dim) against b, relative to |b| (floor 1e-12)."""
    a, b = np.atleast_2d(a), np.atleast_2d(b)
    return np.linalg.norm(a - b, axis=1) / np.maximum(np.linalg.norm(b, axis=1), 1e-12)


def sympy_reference(exprs, u_values, order):
    """d^order r / du^order from sympy expressions, evaluated with mpmath at 30 digits."""
    funcs = [sp.lambdify(us, sp.diff(e, us, order), modules="mpmath") for e in exprs]
    with mpmath.workdps(30):
        return np.array([[float(f(mpmath.mpf(float(u)))) for f in funcs] for u in u_values])


def complex_step(path, u, order, side="right", h=1e-30):
    """d/du of the path's order-``order`` derivative by the complex step Im f(u + ih) / h."""
    return np.imag(path._evaluate(np.asarray(u, dtype=float) + 1j * h, order, side)) / h


# ---------------------------------------------------------------------- ExpressionPath
EXPRESSIONS = [
    ["10*u", "10*u**2"],
    ["3*cos(2*u) + u", "sin(pi*u)*exp(u)", "sqrt(1 + u**2) + atan(u)"],
    ["2*cosh(u) - log(1 + u)", "tanh(u) + asinh(u)/E + 0.5*u**3", "acos(u/2) - 4*u"],
]


@pytest.mark.parametrize("texts", EXPRESSIONS)
@pytest.mark.parametrize("order", [0, 1, 2, 3])
def test_expression_derivatives_match_sympy(texts, order):
    # reference: sympy's own parser (sympify) and symbolic diff, evaluated by mpmath
    path = ExpressionPath(texts)
    ref = sympy_reference([sp.sympify(t, locals={"u": us}) for t in texts], U100, order)
    assert np.max(rel_err(path.evaluate(U100, order), ref)) < 1e-9


def test_expression_scalar_and_array_shapes():
    path = ExpressionPath(["10*u", "10*u**2", "5"])
    assert path.evaluate(0.5).shape == (3,)
    assert path.evaluate([0.1, 0.5]).shape == (2, 3)
    assert path.derivatives(U100).shape == (4, 100, 3)
    np.testing.assert_array_equal(path.evaluate(0.5, 1), [10.0, 10.0, 0.0])


@pytest.mark.parametrize(
    "text, pattern",
    [
        ("__import__('os').system('true')", r"function .*__import__.* is not allowed"),
        ("__import__('os')", r"function '__import__' .* is not allowed"),
        ("u.real", r"construct 'u.real' .* is not allowed"),
        ("foo(u)", r"function 'foo' .* is not allowed; allowed names: u, pi, E, sqrt"),
        ("x + u", r"name 'x' .* is not allowed"),
        ("u^2", r"write \*\* for powers"),
        ("[u, u]", r"construct .* is not allowed"),
        ("lambda: 0", r"construct .* is not allowed"),
        ("u +", r"cannot parse"),
        ("1j*u", r"not a real number"),
        ("10**10**10", r"exceeds 1000"),
        ("((2**1000)**1000)**1000", r"exact numeric power .* would have about 1001000 bits"),
        ("sqrt(-1)*u", r"is not real \(it simplifies to I\*u\)"),
        ("log(-1) + u", r"is not real"),
        ("sin(10**400)*u", r"cannot be evaluated in floating point"),
        ("asin(2) + u", r"axis 0 .*position is not finite at u = 0"),
    ],
)
def test_expression_rejects_unsafe_or_unknown_text(text, pattern):
    with pytest.raises(InvalidInputError, match=pattern):
        ExpressionPath([text, "u"])


def test_expression_rejects_non_finite_derivative():
    # sqrt(u) has an infinite derivative at u = 0
    with pytest.raises(InvalidInputError, match=r"axis 0 .*order 1 is not finite at u = 0"):
        ExpressionPath(["sqrt(u)", "u"])


# ---------------------------------------------------------------------- Polynomial, Bezier
def test_polynomial_derivatives_match_sympy_exactly():
    coeffs = [RNG.normal(size=6).tolist(), RNG.normal(size=4).tolist(), [1.0, 2.0]]
    path = Polynomial(coeffs)
    # reference: exact rational sympy polynomials
    exprs = [sum(sp.Rational(c) * us**i for i, c in enumerate(row)) for row in coeffs]
    for order in range(4):
        ref = sympy_reference(exprs, U100, order)
        assert np.max(rel_err(path.evaluate(U100, order), ref)) < 1e-9


def test_bezier_derivatives_match_sympy_bernstein():
    pts = RNG.normal(size=(6, 3)) * 10
    path = Bezier(pts)
    n = len(pts) - 1
    # reference: the Bernstein form with exact rationals, differentiated symbolically
    exprs = [sum(sp.binomial(n, i) * us**i * (1 - us) ** (n - i) * sp.Rational(pts[i, k])
                 for i in range(n + 1)) for k in range(3)]
    for order in range(4):
        ref = sympy_reference(exprs, U100, order)
        assert np.max(rel_err(path.evaluate(U100, order), ref)) < 1e-9


# ---------------------------------------------------------------------- BSpline, NURBS
def _random_spline(rng, n=9, dim=3, degree=3):
    pts = np.cumsum(rng.normal(size=(n, dim)), axis=0) * 5 + np.arange(n)[:, None] * 3
    inner = np.sort(rng.random(n - degree - 1))
    knots = np.concatenate([np.zeros(degree + 1), inner, np.ones(degree + 1)])
    return pts, knots


@pytest.mark.parametrize("degree", [2, 3, 5])
def test_bspline_derivatives_match_scipy_and_complex_step(degree):
    pts, knots = _random_spline(RNG, n=10, degree=degree)
    path = BSpline(pts, degree, knots)
    ref = scipy.interpolate.BSpline(knots, pts, degree)
    for order in range(4):
        # reference 1: scipy's de Boor evaluation (independent of our piecewise form)
        assert np.max(rel_err(path.evaluate(U100, order), ref(U100, nu=order))) < 1e-9
    for order in range(3):
        # reference 2: complex-step derivative of the order below
        assert np.max(rel_err(path.evaluate(U100, order + 1), complex_step(path, U100, order))) \
            < 1e-9


@pytest.mark.parametrize("degree", [2, 3])
def test_bspline_one_sided_derivatives_at_breakpoints(degree):
    pts, knots = _random_spline(RNG, n=8, degree=degree)
    path = BSpline(pts, degree, knots)
    b = path.breakpoints
    assert np.allclose(b, np.unique(knots[degree + 1:-degree - 1]))
    ref = scipy.interpolate.BSpline(knots, pts, degree)
    # position is continuous: both sides match scipy at the knot
    for side in ("left", "right"):
        assert np.max(rel_err(path.evaluate(b, 0, side), ref(b))) < 1e-12
    # scipy evaluates right-continuously: the right side matches scipy at the knot
    for order in range(4):
        assert np.max(rel_err(path.evaluate(b, order, "right"), ref(b, nu=order))) < 1e-9
    # left side: one-sided complex step on the left piece; scipy just left of the knot
    for order in range(3):
        left = path.evaluate(b, order + 1, "left")
        assert np.max(rel_err(left, complex_step(path, b, order, "left"))) < 1e-9
    left3 = path.evaluate(b, degree, "left")  # the top derivative is constant per piece
    assert np.max(rel_err(left3, ref(b - 1e-9, nu=degree))) < 1e-9
    # the top derivative really jumps at a simple knot
    assert np.all(rel_err(path.evaluate(b, degree, "left"), ref(b, nu=degree)) > 1e-6)


def test_nurbs_derivatives_match_homogeneous_ratio_and_complex_step():
    pts, knots = _random_spline(RNG, n=9, dim=2, degree=3)
    w = RNG.uniform(0.3, 3.0, size=len(pts))
    path = BSpline(pts, 3, knots, weights=w)
    # reference for position: scipy B-splines of (w P, w) and their ratio
    num = scipy.interpolate.BSpline(knots, pts * w[:, None], 3)(U100)
    den = scipy.interpolate.BSpline(knots, w, 3)(U100)
    assert np.max(rel_err(path.evaluate(U100, 0), num / den[:, None])) < 1e-12
    pts_all = np.concatenate([U100, path.breakpoints])
    for side in ("right", "left"):
        for order in range(3):
            got = path.evaluate(pts_all, order + 1, side)
            assert np.max(rel_err(got, complex_step(path, pts_all, order, side))) < 1e-9


def test_nurbs_quarter_circle_radius_and_curvature():
    r = 5.0
    path = BSpline([[r, 0], [r, r], [0, r]], degree=2, knots=[0, 0, 0, 1, 1, 1],
                   weights=[1, np.sqrt(2) / 2, 1])
    u = np.linspace(0, 1, 1001)
    assert np.max(np.abs(np.linalg.norm(path.evaluate(u), axis=1) - r)) <= 1e-12
    assert np.max(np.abs(path.curvature(u) - 1 / r)) <= 1e-9
    assert path.length == pytest.approx(np.pi * r / 2, rel=1e-12)


def test_bspline_default_knots_are_clamped_uniform():
    pts = [[0, 0], [1, 2], [3, 3], [4, 1], [6, 0], [7, 2]]
    path = BSpline(pts)
    np.testing.assert_array_equal(path.knots, [0, 0, 0, 0, 1 / 3, 2 / 3, 1, 1, 1, 1])
    np.testing.assert_allclose(path.breakpoints, [1 / 3, 2 / 3])
    np.testing.assert_allclose(path.evaluate([0.0, 1.0]), [pts[0], pts[-1]], atol=1e-14)
    assert path.stops == ()  # cubic with simple knots is C2


def test_bspline_knots_are_normalized_and_double_knot_is_a_stop():
    pts = [[0, 0], [1, 2], [3, 3], [4, 1], [6, 0], [7, 2]]
    path = BSpline(pts, 3, knots=[2, 2, 2, 2, 4, 4, 6, 6, 6, 6])
    np.testing.assert_array_equal(path.breakpoints, [0.5])
    assert path.stops == (0.5,)  # a double cubic knot is only C1


# ---------------------------------------------------------------------- primitives
def test_line_arc_derivatives_closed_form():
    line = Line([1, 2, 3], [4, 6, 3])
    np.testing.assert_allclose(line.evaluate(U100), [1, 2, 3] + U100[:, None] * [3, 4, 0])
    np.testing.assert_array_equal(line.evaluate(0.3, 1), [3, 4, 0])
    np.testing.assert_array_equal(line.evaluate(0.3, 2), [0, 0, 0])
    assert line.length == 5.0 and line.dim == 3
    arc = Arc([1, -2], 3.0, 0.5, -1.0)  # clockwise
    th = 0.5 - 1.5 * U100
    np.testing.assert_allclose(arc.evaluate(U100), np.column_stack(
        [1 + 3 * np.cos(th), -2 + 3 * np.sin(th)]), rtol=1e-14)
    for order in range(3):  # reference: complex step of the closed form
        assert np.max(rel_err(arc.evaluate(U100, order + 1), complex_step(arc, U100, order))) \
            < 1e-9
    assert arc.length == pytest.approx(4.5, rel=1e-15)
    np.testing.assert_allclose(arc.curvature(U100), 1 / 3, rtol=1e-12)
    # counter-clockwise when end_angle > start_angle: positive z of r' x r''
    ccw = Arc([0, 0], 1.0, 0.0, 1.0)
    d1, d2 = ccw.evaluate(0.5, 1), ccw.evaluate(0.5, 2)
    assert d1[0] * d2[1] - d1[1] * d2[0] > 0


@pytest.mark.parametrize("plane, axes", [("xy", (0, 1, 2)), ("zx", (2, 0, 1)), ("yz", (1, 2, 0))])
def test_helix_pitch_radius_and_third_derivative(plane, axes):
    c = np.array([1.0, -2.0, 0.5])
    R, pitch, turns, a0 = 4.0, 2.5, 2.25, 0.3
    h = Helix(c, R, pitch, turns, start_angle=a0, plane=plane)
    i, j, k = axes
    p = h.evaluate(U100)
    # radius: distance from the axis
    np.testing.assert_allclose(np.hypot(p[:, i] - c[i], p[:, j] - c[j]), R, rtol=1e-14)
    # pitch: one full turn (du = 1 / turns) advances the linear axis by pitch
    u0 = np.linspace(0, 1 - 1 / turns, 7)
    adv = h.evaluate(u0 + 1 / turns)[:, k] - h.evaluate(u0)[:, k]
    np.testing.assert_allclose(adv, pitch, rtol=1e-13)
    np.testing.assert_allclose(h.evaluate(u0 + 1 / turns)[:, [i, j]], h.evaluate(u0)[:, [i, j]],
                               atol=1e-12)
    # third derivative in closed form: R w^3 (sin th, -cos th), w = 2 pi turns
    w = 2 * np.pi * turns
    th = a0 + w * U100
    d3 = h.evaluate(U100, 3)
    np.testing.assert_allclose(d3[:, i], R * w**3 * np.sin(th), rtol=1e-12, atol=1e-10)
    np.testing.assert_allclose(d3[:, j], -R * w**3 * np.cos(th), rtol=1e-12, atol=1e-10)
    np.testing.assert_array_equal(d3[:, k], 0.0)
    for order in range(3):  # every order against the complex step of the one below
        assert np.max(rel_err(h.evaluate(U100, order + 1), complex_step(h, U100, order))) < 1e-9
    assert h.length == pytest.approx(turns * np.hypot(2 * np.pi * R, pitch), rel=1e-14)


def test_helix_zero_pitch_and_clockwise():
    h = Helix([0, 0, 7], 2.0, 0.0, -0.25)
    np.testing.assert_allclose(h.evaluate(1.0), [0, -2, 7], atol=1e-15)
    np.testing.assert_array_equal(h.evaluate(U100)[:, 2], 7.0)


# ---------------------------------------------------------------------- arc length
PARABOLA = 5 * np.sqrt(5) + 2.5 * np.arcsinh(2)  # closed form of the length of (10u, 10u^2)


@pytest.mark.parametrize("make", [
    lambda: ExpressionPath(["10*u", "10*u**2"]),
    lambda: Polynomial([[0, 10], [0, 0, 10]]),
    lambda: Bezier([[0, 0], [5, 0], [10, 10]]),
    lambda: BSpline([[0, 0], [5, 0], [10, 10]], degree=2),
])
def test_parabola_arc_length_closed_form(make):
    path = make()
    assert abs(path.arc_length(0, 1) - PARABOLA) <= 1e-10 * PARABOLA
    assert abs(path.length - PARABOLA) <= 1e-10 * PARABOLA
    # partial length: closed form of the integral of 10 sqrt(1 + 4u^2)
    def L(u):
        return 5 * u * np.sqrt(1 + 4 * u**2) + 2.5 * np.arcsinh(2 * u)

    assert abs(path.arc_length(0.2, 0.7) - (L(0.7) - L(0.2))) <= 1e-10 * PARABOLA
    np.testing.assert_allclose(path.arc_length_at(U100), L(U100), rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(path.u_at_arc_length(L(U100)), U100, rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("make", [
    lambda: BSpline([[0, 0], [5, 1], [9, -4], [14, 6], [20, 0]], 3,
                    weights=[1.0, 2.0, 0.5, 1.5, 1.0]),
    lambda: Bezier([[0, 0], [10, 0], [0, 10], [10, 10]]),
    lambda: ExpressionPath(["20*cos(2*(-pi/4+pi/2*u))*cos(-pi/4+pi/2*u)",
                            "20*cos(2*(-pi/4+pi/2*u))*sin(-pi/4+pi/2*u)"]),
])
def test_u_at_arc_length_at_one_point_is_the_root_to_round_off(make, monkeypatch):
    # reference: brentq on arc_length_at (no table, no Newton start); the inverse from
    # the cell's Hermite start needs one evaluation of L per point, at most two
    path = make()
    calls = []
    real = path._arc_length_and_speed
    monkeypatch.setattr(path, "_arc_length_and_speed", lambda u: calls.append(1) or real(u))
    s_all = np.random.default_rng(3).random(60) * path.length
    for s in s_all:
        before = len(calls)
        u = float(path.u_at_arc_length(s))
        assert len(calls) - before <= 2
        ref = scipy.optimize.brentq(lambda x, s=s: float(path.arc_length_at(x)) - s, 0.0, 1.0,
                                    xtol=1e-16, rtol=8.9e-16)
        assert abs(u - ref) <= 1e-14
    # (1.3-1.55 per point on these three at 128 cells per piece, 1.0 on a NURBS of ten
    # knot spans; the linear start took about 3)
    assert len(calls) <= 1.75 * s_all.size


def test_arc_length_across_breakpoints():
    pts, knots = _random_spline(RNG, n=8, dim=2, degree=3)
    path = BSpline(pts, 3, knots)
    # reference: scipy's adaptive quadrature on each knot span of scipy's own derivative
    # (a fixed 60-point Gauss-Legendre rule is not enough where |r'| nearly vanishes:
    # some random splines then differ from the adaptive value by up to 3e-5 relative)
    ref = scipy.interpolate.BSpline(knots, pts, 3).derivative()
    total = 0.0
    edges = np.unique(knots)
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        total += scipy.integrate.quad(lambda t: float(np.linalg.norm(ref(t))), a, b,
                                      limit=500, epsabs=1e-13, epsrel=1e-13)[0]
    assert abs(path.length - total) <= 1e-10 * total


# ---------------------------------------------------------------------- bad input
@pytest.mark.parametrize("make, pattern", [
    (lambda: Polynomial([[0, np.nan], [0, 1]]), r"axis 0 must be finite; entry 1 is nan"),
    (lambda: Bezier([[0, 0], [1, np.inf]]), r"control_points must be finite; entry \(1, 1\)"),
    (lambda: BSpline([[0, 0], [1, 1], [2, np.nan], [3, 0]]),
     r"control_points must be finite; entry \(2, 1\) is nan"),
    (lambda: BSpline([[0, 0], [1, 1], [2, 0], [3, 0]], weights=[1, np.nan, 1, 1]),
     r"weights must be finite; entry 1 is nan"),
    (lambda: BSpline([[0, 0], [1, 1], [2, 0], [3, 0]], knots=[0, 0, 0, 0, np.inf, 1, 1, 1]),
     r"knots must be finite"),
    (lambda: Line([0, np.nan], [1, 1]), r"Line p0 must be finite; entry 1 is nan"),
    (lambda: Arc([0, 0], np.inf, 0, 1), r"Arc radius \[mm\] must be finite"),
    (lambda: Helix([0, 0, 0], 1, np.nan, 1), r"Helix pitch \[mm/turn\] must be finite"),
])
def test_non_finite_coefficients_rejected(make, pattern):
    with pytest.raises(InvalidInputError, match=pattern):
        make()


def test_short_control_polygon_rejected():
    with pytest.raises(InvalidInputError,
                       match=r"control polygon has 3 points but degree 3 needs at least "
                             r"degree \+ 1 = 4"):
        BSpline([[0, 0], [1, 1], [2, 0]], degree=3)
    with pytest.raises(InvalidInputError, match=r"at least 2 points"):
        Bezier([[0, 0]])


def test_decreasing_knots_rejected():
    with pytest.raises(InvalidInputError,
                       match=r"knots must be non-decreasing; knot 5 = 0\.2 < knot 4 = 0\.6"):
        BSpline(np.arange(10.0).reshape(5, 2), 3, knots=[0, 0, 0, 0, 0.6, 0.2, 1, 1, 1])


def test_non_positive_weights_rejected():
    pts = [[0, 0], [1, 1], [2, 0], [3, 1]]
    with pytest.raises(InvalidInputError, match=r"weights must be > 0; weight 2 is -1\.0"):
        BSpline(pts, weights=[1, 1, -1, 1])
    with pytest.raises(InvalidInputError, match=r"weights must be > 0; weight 0 is 0\.0"):
        BSpline(pts, weights=[0, 1, 1, 1])


@pytest.mark.parametrize("make, pattern", [
    (lambda: Line([1, 2], [1, 2]), r"Line: zero-length curve"),
    (lambda: Arc([0, 0], 1, 0.7, 0.7), r"Arc: zero-length curve"),
    (lambda: Helix([0, 0, 0], 1, 1, 0), r"Helix: zero-length curve"),
    (lambda: Polynomial([[1], [2]]), r"Polynomial: zero-length curve"),
    (lambda: Bezier([[1, 1], [1, 1], [1, 1]]), r"Bezier: zero-length curve"),
    (lambda: BSpline([[1, 1]] * 5), r"BSpline: zero-length curve"),
    (lambda: ExpressionPath(["1", "2*pi"]), r"ExpressionPath: zero-length curve"),
    (lambda: BSpline([[0, 0], [1, 1], [2, 0], [3, 0]], knots=[0, 0, 0, 1, 1, 1, 1, 2]),
     r"domain .* is empty"),
])
def test_zero_length_rejected(make, pattern):
    with pytest.raises(InvalidInputError, match=pattern):
        make()


def _cusp_u(excinfo):
    m = re.search(r"cusp at u = ([0-9.eE+-]+)", str(excinfo.value))
    assert m, str(excinfo.value)
    return float(m.group(1))


@pytest.mark.parametrize("make, u_cusp", [
    # (u - 0.3)^2, (u - 0.3)^3: the classic semicubical cusp, interior
    (lambda: Polynomial([[0.09, -0.6, 1], [-0.027, 0.27, -0.9, 1]]), 0.3),
    (lambda: ExpressionPath(["(u - 0.61)**3", "(u - 0.61)**2 + u**0"]), 0.61),
    # the control polygon goes out and comes back: r' = 0 at the middle (symmetry)
    (lambda: BSpline([[0, 0], [1, 0], [2, 0], [1, 0], [0, 0]]), 0.5),
    # repeated first control point: r'(0) = 0
    (lambda: Bezier([[0, 0], [0, 0], [1, 1]]), 0.0),
    (lambda: BSpline([[0, 0], [1, 1], [2, 0], [2, 0]], degree=3), 1.0),
])
def test_cusps_rejected_with_location(make, u_cusp):
    with pytest.raises(InvalidInputError, match=r"cusp at u = ") as excinfo:
        make()
    assert abs(_cusp_u(excinfo) - u_cusp) < 1e-6


def test_cusp_between_coarse_grid_points():
    # the cusp sits at an irrational u that no grid point hits; it is still found
    c = float(1 / np.sqrt(7))
    with pytest.raises(InvalidInputError, match=r"cusp at u = ") as excinfo:
        ExpressionPath([f"(u - {c!r})**2", f"(u - {c!r})**3"])
    assert abs(_cusp_u(excinfo) - c) < 1e-6


def test_cusp_found_despite_a_slow_stretch_elsewhere():
    # phi(u) = u^5 + 1e-4 u makes |r'| tiny (but nonzero) on [0, 0.2]: dozens of grid
    # samples there are smaller than the samples next to the sharp cusp at phi = 0.9
    u_star = scipy.optimize.brentq(lambda u: u**5 + 1e-4 * u - 0.9, 0, 1)  # reference root
    with pytest.raises(InvalidInputError, match=r"cusp at u = ") as excinfo:
        ExpressionPath(["((u**5 + 1e-4*u) - 0.9)**2", "((u**5 + 1e-4*u) - 0.9)**3"])
    assert abs(_cusp_u(excinfo) - u_star) < 1e-6
    # the slow stretch alone is regular (speed 1e-4 of a 1 mm curve, not zero)
    ExpressionPath(["(u**5 + 1e-4*u)", "0.5*(u**5 + 1e-4*u)**2"])


def test_evaluate_rejects_bad_arguments():
    path = Line([0, 0], [1, 0])
    with pytest.raises(InvalidInputError, match=r"order must be 0, 1, 2 or 3; got 4"):
        path.evaluate(0.5, 4)
    with pytest.raises(InvalidInputError, match=r"u must lie in \[0, 1\]"):
        path.evaluate(1.5)
    with pytest.raises(InvalidInputError, match=r"side must be 'right' or 'left'"):
        path.derivatives(0.5, side="up")


def test_unclamped_bspline_maps_its_domain_onto_unit_interval():
    pts = RNG.normal(size=(7, 2)) * 5 + np.arange(7)[:, None] * [4, 0]
    t = np.arange(11.0)  # uniform, unclamped: domain [t_3, t_7] = [3, 7]
    path = BSpline(pts, 3, t)
    ref = scipy.interpolate.BSpline(t, pts, 3)  # reference: scipy at x = 3 + 4u
    for order in range(4):  # chain rule: d/du = 4 d/dx
        assert np.max(rel_err(path.evaluate(U100, order), ref(3 + 4 * U100, nu=order) * 4**order)) \
            < 1e-9
    np.testing.assert_allclose(path.breakpoints, [0.25, 0.5, 0.75])


def test_linear_bspline_corners_are_stops():
    path = BSpline([[0, 0], [1, 0], [1, 1], [2, 1]], degree=1)
    assert path.stops == pytest.approx((1 / 3, 2 / 3), rel=1e-15)
    np.testing.assert_allclose(path.evaluate(1 / 3, 1, "left"), [3, 0])
    np.testing.assert_allclose(path.evaluate(1 / 3, 1, "right"), [0, 3])


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), degree=st.integers(1, 5), rational=st.booleans())
def test_property_random_splines_are_consistent(seed, degree, rational):
    # invariants on seeded random (NURBS) splines: complex-step consistency of every
    # order at random u and at the knots from both sides, and arc length inverse
    rng = np.random.default_rng(seed)
    n = degree + 1 + int(rng.integers(0, 6))
    pts = np.cumsum(rng.normal(size=(n, 2)) + [2.0, 0.0], axis=0)
    knots = np.concatenate([np.zeros(degree + 1), np.sort(rng.random(n - degree - 1)),
                            np.ones(degree + 1)])
    w = rng.uniform(0.5, 2.0, size=n) if rational else None
    try:
        path = BSpline(pts, degree, knots, weights=w)
    except InvalidInputError as exc:  # a random polygon may fold back into a cusp
        assert "cusp" in str(exc)
        return
    u = np.concatenate([rng.random(20), path.breakpoints])
    for side in ("right", "left"):
        for order in range(3):
            assert np.max(rel_err(path.evaluate(u, order + 1, side),
                                  complex_step(path, u, order, side))) < 1e-9
    s = path.arc_length_at(np.sort(u))
    assert np.all(np.diff(s) >= 0)
    np.testing.assert_allclose(path.u_at_arc_length(s), np.sort(u), rtol=1e-9, atol=1e-11)


def test_regression_long_nurbs_arc_length_terminates_and_is_accurate():
    # a 2000-point NURBS with coordinates ~1e3 mm evaluates |r'| with ~1e-12 relative
    # round-off; the adaptive quadrature used to split forever chasing 1e-13
    rng = np.random.default_rng(0)
    pts = np.cumsum(rng.normal(size=(2000, 3)) + [1, 0, 0], axis=0)
    path = BSpline(pts, weights=rng.uniform(0.5, 2, 2000))
    # reference: 40-point Gauss-Legendre on 16 equal parts of every knot span
    x, wt = np.polynomial.legendre.leggauss(40)
    e = path.smooth_edges
    ee = np.concatenate([np.linspace(a, b, 17)[:-1] for a, b in zip(e[:-1], e[1:], strict=True)]
                        + [[1.0]])
    a, b = ee[:-1], ee[1:]
    nodes = (0.5 * (a + b))[:, None] + 0.5 * (b - a)[:, None] * x
    ref = np.sum(0.5 * (b - a) * (path.speed(nodes.ravel()).reshape(nodes.shape) @ wt))
    assert abs(path.length - ref) <= 1e-10 * ref


def _fast_paths():
    rng = np.random.default_rng(7)
    pts, knots = _random_spline(rng, n=9, degree=3)
    from feedplan.planners._reverse import ReversedPath
    from feedplan.planners._view import SpanView

    poly = Polynomial([[0, 10, 0.5], [0, 100, -400, 300], [1, -2, 3, -4, 5]])
    bs = BSpline(pts, 3, knots)
    nurbs = BSpline(pts, 3, knots, weights=rng.uniform(0.5, 2.0, len(pts)))
    # a program's span of one piece, as FP_CJ plans it (pieces 1 and 2 of the chain)
    start = nurbs.evaluate(1.0)
    turn = start + [0.0, 4.0, 0.0]
    chain = Composite([nurbs, Line(start, turn), Helix(turn - [5.0, 0.0, 0.0], 5.0, 1.0, 0.3)])
    arc = Arc([1.0, -2.0], 5.0, 0.3, 2.0)
    e = chain._edges
    return [poly, bs, BSpline(pts, 2), ReversedPath(poly, 0.2, 0.9), ReversedPath(bs, 0.0, 1.0),
            nurbs, Bezier(rng.normal(size=(6, 3)) * 10),
            Bezier([[0, 0], [10, 0], [0, 10], [10, 10]]),
            SpanView(chain, 0.25 * e[1], 0.75 * e[1]), SpanView(chain, e[2], e[3]), arc,
            # several pieces: the batch tables and the one-point form by its piece alone
            SpanView(chain, 0.5 * e[1], 0.5 * (e[2] + e[3])),
            # lines and circular pieces have one-axis forms of their own
            Helix([1.0, 2.0, 3.0], 4.0, -2.5, 1.7, 0.4), Line([0.0, 1.0, 2.0], [3.0, -2.0, 5.5]),
            # expressions: the one-point forms run the array code on numpy scalars, where
            # numpy's power takes no shortcut for x**2, x**-1, x**0.5 (written out)
            ExpressionPath(["20*cos(2*(-pi/4+pi/2*u))*cos(-pi/4+pi/2*u)",
                            "20*cos(2*(-pi/4+pi/2*u))*sin(-pi/4+pi/2*u)"]),
            ExpressionPath(["(u+0.5)**0.5*3 + 1/(u+1) + tan(u)**2.0 + u**1.0",
                            "sqrt(1+u**2)*exp(u) - 1/(1+cos(u))**2",
                            "log(2+u)**(-1.0)*u**3 + (1+u)**1.5 + (2*u+1)**2"])]


@pytest.mark.parametrize("index", range(16))
def test_fast_evaluation_forms_equal_the_array_form_bit_for_bit(index):
    # reference: the array evaluation (_evaluate of all axes, one order at a time); the
    # planner's one-axis, one-point and all-orders forms must round exactly as it does,
    # or its greedy search (sensitive to the last digits) would plan differently
    path = _fast_paths()[index]
    u = np.concatenate([np.sort(RNG.random(40)), path.breakpoints, [0.0, 1.0]])
    u = u[(u >= getattr(path, "u_a", 0.0)) & (u <= getattr(path, "u_b", 1.0))]
    for side in ("left", "right"):
        full = np.stack([path._evaluate(u, k, side) for k in range(4)])
        assert np.array_equal(path._derivatives(u, side), full)
        for i, x in enumerate(u.tolist()):
            one = np.stack([path._evaluate(np.array([x]), k, side)[0] for k in range(4)])
            assert np.array_equal(np.array(path._derivatives_at(x, side)), one)
            assert np.array_equal(path._derivatives(np.array([x]), side)[:, 0], one)
            assert np.array_equal(one, full[:, i])
            for order in range(4):
                for k in range(path.dim):
                    assert path._evaluate_axis(x, order, side, k) == one[order, k]
        for order in range(4):
            for k in range(path.dim):
                assert np.array_equal(path._evaluate_axes(u, order, side, k), full[order][:, k])


def test_expression_one_point_forms_round_as_the_array_form():
    # the one-point forms run the lambdified code on a numpy scalar; numpy's array power
    # takes shortcuts (x**2 as x*x, x**-1 as 1/x, x**0.5 as sqrt) its scalar power does
    # not, so 1 point in a few hundred would differ in its last bit were the printer not
    # to write those powers out: many points, every order and axis
    path = _fast_paths()[15]
    u = np.random.default_rng(11).random(4000)
    full = np.stack([path._evaluate(u, k, "right") for k in range(4)])
    one_point = np.array([path._derivatives_at(x, "right") for x in u.tolist()])
    assert np.array_equal(one_point, full.transpose(1, 0, 2))
    for order in range(4):
        for k in range(path.dim):
            axis = np.array([path._evaluate_axis(x, order, "right", k) for x in u.tolist()])
            assert np.array_equal(axis, full[order][:, k])


# --- one curve, three representations: the same evaluations bit for bit ------------
_EXAMPLE1 = [[0, 10], [0, 0, 10]]
_EXAMPLE2 = [[0, 10], [0, 100, -400, 300]]


@pytest.mark.parametrize("coeffs, twins", [
    (_EXAMPLE1, [lambda: fp.ExpressionPath(["10*u", "10*u**2"]),
                 lambda: fp.Bezier([[0, 0], [5, 0], [10, 10]])]),
    (_EXAMPLE2, [lambda: fp.ExpressionPath(["10*u", "100*(3*u**3 - 4*u**2 + u)"]),
                 lambda: fp.ExpressionPath(["10*u", "300*u**3 - 400*u**2 + 100*u"])]),
])
def test_a_polynomial_curve_evaluates_as_its_polynomial_in_any_form(coeffs, twins):
    """Every evaluation entry point the planners use returns the Polynomial's floats
    exactly (np.array_equal, not a tolerance): the representation cannot decide a plan."""
    ref = fp.Polynomial(coeffs)
    u = np.linspace(0.0, 1.0, 2001)
    for make in twins:
        twin = make()
        assert np.array_equal(twin.derivatives(u), ref.derivatives(u))
        for order in range(4):
            assert np.array_equal(twin.evaluate(u, order), ref.evaluate(u, order))
        for x in (0.0, 0.0500123, 0.5, 0.95801, 1.0):
            assert twin._derivatives_at(x, "right") == ref._derivatives_at(x, "right")
            for k in range(ref.dim):
                assert twin._evaluate_axis(x, 2, "right", k) == ref._evaluate_axis(
                    x, 2, "right", k)
                assert np.array_equal(twin._evaluate_axes(u, 3, "right", k),
                                      ref._evaluate_axes(u, 3, "right", k))


def test_a_polynomial_curve_plans_the_same_in_any_form():
    lim = fp.Limits(vmax=80, amax=800, jmax=1e4)
    # the quick depth: the full one finds the same plan here at four times the cost
    ref = fp.plan(fp.Polynomial(_EXAMPLE1), lim, method="cj", search="quick")
    for twin in (fp.ExpressionPath(["10*u", "10*u**2"]), fp.Bezier([[0, 0], [5, 0], [10, 10]])):
        other = fp.plan(twin, lim, method="cj", search="quick")
        assert other.total_time == ref.total_time
        assert [s.control for s in other.segments] == [s.control for s in ref.segments]


def test_bernstein_to_power_is_exact_for_exact_nets():
    """Against the binomial expansion by hand: (1-u)^3 P0 + 3u(1-u)^2 P1 + ... ."""
    from feedplan.paths.polynomial import bernstein_to_power

    c = bernstein_to_power(np.array([[0.0], [1.0], [3.0], [2.0]]))
    # 3u(1-u)^2 + 9u^2(1-u) + 2u^3 = 3u + 3u^2 - 4u^3
    assert c.tolist() == [[0.0, 3.0, 3.0, -4.0]]


def test_a_non_polynomial_expression_keeps_its_own_evaluation():
    p = fp.ExpressionPath(["30*cos(pi*u)", "10*sin(pi*u)"])
    assert p._power is None
    u = np.linspace(0, 1, 11)
    assert np.allclose(p.evaluate(u, 1)[:, 0], -30 * np.pi * np.sin(np.pi * u), atol=1e-12)
