"""The bracketed monotone root solver (``feedplan._roots``) against scipy's brentq.

Reference: ``scipy.optimize.brentq`` on each target separately (an independent
bracketing method), to the same tolerance."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import optimize

from feedplan._roots import solve_monotone, solve_scalar

# monotone on [0, 1]: (f, f'), increasing and decreasing, steep and flat stretches
FUNCTIONS = {
    "square": (lambda u: 10 * u**2, lambda u: 20 * u),
    "cubic with a flat point": (lambda u: (u - 0.4) ** 3, lambda u: 3 * (u - 0.4) ** 2),
    "decreasing": (lambda u: -np.sinh(3 * u) - u, lambda u: -3 * np.cosh(3 * u) - 1),
    "nearly linear": (lambda u: 5 * u + 1e-3 * np.sin(7 * u), lambda u: 5 + 7e-3 * np.cos(7 * u)),
}


def _reference(f, target):
    if target == f(0.0):
        return 0.0
    if target == f(1.0):
        return 1.0
    return optimize.brentq(lambda u: f(u) - target, 0.0, 1.0, xtol=1e-15, rtol=8.9e-16)


@pytest.mark.parametrize("name", FUNCTIONS)
@pytest.mark.parametrize("n", [1, 10, 64, 550])
def test_many_targets_in_one_bracket_match_brentq(name, n):
    f, df = FUNCTIONS[name]
    lo_v, hi_v = sorted((f(0.0), f(1.0)))
    target = np.linspace(lo_v, hi_v, n) if n > 1 else np.array([0.3 * lo_v + 0.7 * hi_v])
    got = solve_monotone(f, df, target, np.zeros(n), np.ones(n))
    ref = np.array([_reference(f, t) for t in target])
    assert np.max(np.abs(got - ref)) <= 1e-13
    assert np.all((got >= 0) & (got <= 1))


def test_targets_beyond_the_values_end_on_the_bracket():
    f, df = FUNCTIONS["square"]
    target = np.r_[np.linspace(0.0, 10.0, 70), [-1.0, 11.0]]
    got = solve_monotone(f, df, target, np.zeros(72), np.ones(72))
    assert got[-2] == 0.0 and got[-1] == 1.0
    assert np.max(np.abs(got[:70] - np.sqrt(target[:70] / 10))) <= 1e-14


def test_unsorted_targets_and_separate_brackets():
    f, df = FUNCTIONS["decreasing"]
    rng = np.random.default_rng(0)
    u = rng.uniform(0.0, 1.0, 100)
    lo = np.clip(u - rng.uniform(0, 0.5, 100), 0, 1)
    hi = np.clip(u + rng.uniform(0, 0.5, 100), 0, 1)
    got = solve_monotone(f, df, f(u), lo, hi)
    assert np.max(np.abs(got - u)) <= 1e-13


def test_scalar_solver_matches_the_array_solver():
    f, df = FUNCTIONS["cubic with a flat point"]
    for t in np.linspace(f(0.0), f(1.0), 9):
        one = solve_monotone(f, df, np.array([t]), np.zeros(1), np.ones(1))[0]
        assert solve_scalar(f, df, float(t), 0.0, 1.0) == one
        assert abs(one - _reference(f, t)) <= 1e-13


def test_wide_brackets_and_elements_that_converge_at_different_steps():
    """Brackets beyond [-1, 1] (the tolerance scales with |x|), targets whose Newton
    runs take from 1 to 30 steps (a triple root at the top end), against brentq."""
    def f(x):
        return -((40.0 - x) ** 3)

    def df(x):
        return 3 * (40.0 - x) ** 2

    x_true = np.r_[np.linspace(0.0, 39.0, 40), 40.0 - np.logspace(-1, -4, 8)]
    target = f(x_true)
    got = solve_monotone(f, df, target, np.zeros(x_true.size), np.full(x_true.size, 40.0))
    ref = np.array([optimize.brentq(lambda x, t=t: f(x) - t, 0.0, 40.0, xtol=1e-14,
                                    rtol=8.9e-16) for t in target])
    assert np.max(np.abs(got - ref) / np.maximum(1.0, ref)) <= 1e-12


@pytest.mark.parametrize("maxiter", [1, 2, 3, 100])
def test_array_solver_is_the_scalar_iteration_element_by_element(maxiter):
    """Elements leave the array iteration as they converge; each ends where the scalar
    iteration with the same ``maxiter`` ends (out of iterations: its last iterate)."""
    f, df = FUNCTIONS["cubic with a flat point"]
    target = np.r_[np.linspace(f(0.0), f(1.0), 25), f(0.4) + 1e-12]
    got = solve_monotone(f, df, target, np.zeros(26), np.ones(26), maxiter=maxiter)
    one = [solve_scalar(f, df, float(t), 0.0, 1.0, maxiter=maxiter) for t in target]
    assert got.tolist() == one


@pytest.mark.parametrize("maxiter", [1, 3, 5, 8, 100])
def test_known_end_values_and_the_float_finish_change_no_bit(maxiter):
    """``f_ends`` (f at a common bracket's ends, known to the caller) and ``scalar``
    (the last few open elements finish in floats) are the same iteration: every
    root equal to the last bit to the plain array solve, also out of iterations, on
    targets that converge from 1 to 30 steps (near a flat point and a triple root)."""
    cases = dict(FUNCTIONS, triple=(lambda x: -((1.0 - x) ** 3), lambda x: 3 * (1.0 - x) ** 2))
    for name, (f, df) in cases.items():
        target = np.r_[np.linspace(f(0.0), f(1.0), 25), f(0.4) + 1e-12, f(0.4) - 3e-13,
                       f(1.0 - 1e-4)]
        plain = solve_monotone(f, df, target, 0.0, 1.0, maxiter=maxiter)
        quick = solve_monotone(f, df, target, 0.0, 1.0, maxiter=maxiter,
                               f_ends=(f(0.0), f(1.0)), scalar=(f, df))
        assert quick.tolist() == plain.tolist(), name


def test_planner_polynomial_roots_are_numpys():
    """The planner's real roots of its stall and stop polynomials (``_poly_roots``, the
    companion matrix built in floats) against np.roots of the same coefficients, with
    the same rule for round-off imaginary parts: equal to the last bit, zeros,
    leading and trailing zero coefficients and double roots included."""
    from feedplan.planners.cj import _poly_roots

    rng = np.random.default_rng(3)
    cases = [[1.0, -2.0, 1.0], [0.0, 0.0, 2.0, -4.0], [3.0, 0.0, 0.0], [0.0, 0.0, 0.0],
             [5e3, -37.2, 0.01, -0.3], [1.0, 0.0, 1.0], [2.5]]
    for _ in range(3000):
        n = int(rng.integers(2, 5))
        c = (rng.normal(size=n) * 10.0 ** rng.integers(-6, 6, size=n)).tolist()
        cases.append([0.0 if rng.random() < 0.2 else v for v in c])
    for c in cases:
        arr = np.array(c)
        nz = np.nonzero(np.abs(arr) > 0)[0]
        if nz.size == 0:
            ref = np.empty(0)
        else:
            r = np.roots(arr[nz[0]:])
            ref = np.real(r[np.abs(np.imag(r)) <= 1e-9 * np.maximum(1.0, np.abs(r))])
        got = _poly_roots(c)
        assert got.shape == ref.shape and np.array_equal(got, ref), c


def test_newton_two_cycle_of_a_blurred_function_ends_by_bisection():
    # f(x) = (x - r) + c sign(x - r) + 10 (x - r)^3: Newton approaches r from below,
    # and within reach of the blur c it lands 2c beyond the root on the other side, so
    # iterates alternate between r - c and r + c, which become the bracket's ends
    # (2c = 6e-15 > xtol: the step test never ends it). This is
    # how round-off blurs x_k(u) near a short blend piece of a G-code chain. The solver
    # must bisect such a step and stop in a few iterations (with the plain safeguard it
    # runs to maxiter).
    r, c = 0.3, 3e-15
    calls = {"array": 0, "scalar": 0}

    def f(x):
        calls["array"] += 1
        return (x - r) + c * np.sign(x - r) + 10 * (x - r) ** 3

    x = solve_monotone(f, lambda x: 1 + 30 * (x - r) ** 2, np.array([0.0, 0.0]),
                       np.zeros(2), np.ones(2), maxiter=100)
    np.testing.assert_allclose(x, r, atol=2 * c)
    assert calls["array"] <= 20

    def g(x):
        calls["scalar"] += 1
        return (x - r) + c * float(np.sign(x - r)) + 10 * (x - r) ** 3

    y = solve_scalar(g, lambda x: 1 + 30 * (x - r) ** 2, 0.0, 0.0, 1.0, maxiter=100)
    assert abs(y - r) <= 2 * c
    assert calls["scalar"] <= 20


@pytest.mark.parametrize("name", list(FUNCTIONS))
def test_settled_brentq_stops_within_its_function_tolerance(name):
    """The back-off searches' brentq with an |f| stop (``_brentq_settled``): the root it
    returns has |f| <= ftol, or is brentq's own root where no iterate settles first,
    and it never evaluates f more often than scipy's brentq on the same bracket."""
    from feedplan.planners.cj.numerics import _brentq_settled

    f = FUNCTIONS[name][0]
    target = 0.5 * (f(0.0) + f(1.0))
    for ftol in (1e-3, 1e-8, 1e-13, 0.0):
        calls = {"settled": 0, "plain": 0}

        def g(u, key, calls=calls):
            calls[key] += 1
            return float(f(u)) - target

        x = _brentq_settled(lambda u: g(u, "settled"), 0.0, 1.0, 1e-15, ftol)
        ref = optimize.brentq(lambda u: g(u, "plain"), 0.0, 1.0, xtol=1e-15)
        assert abs(float(f(x)) - target) <= max(ftol, 1e-14 * max(1.0, abs(target)))
        assert calls["settled"] <= calls["plain"]
        if ftol == 0.0:
            assert x == pytest.approx(ref, abs=2e-15)


#: the touch back-off's phi near a touch: a jerk ramp from rest (phi = 1 - 2 x^2 on the
#: first arc of a run) and a run that stays clear of the limit (phi = 1 exactly, the
#: search's PHI_CLEAR) until just before the root
BACKOFF_FUNCTIONS = {
    "jerk ramp": (lambda u: 1.0 - 2.0 * u * u, float("nan")),
    "clear, then a ramp": (lambda u: 1.0 if u < 0.9
                           else 0.05 - 2.0 * (u - 0.9) - 10.0 * (u - 0.9) ** 2, 1.0),
}


@pytest.mark.parametrize("name", list(FUNCTIONS) + list(BACKOFF_FUNCTIONS))
@pytest.mark.parametrize("ftol", [1e-8, 1e-13, 0.0])
def test_quadratic_root_settles_as_brentq_in_fewer_evaluations(name, ftol):
    """The touch back-off's root search (``_quadratic_root_settled``: Muller steps,
    bracketed): on smooth functions and on phi's shapes the root it returns has |f| <=
    ftol, or is scipy brentq's own root to 2e-15 where no iterate settles first (scipy's
    brentq on the same bracket is the reference), and it evaluates f no more often than
    brentq does."""
    from feedplan.planners.cj.numerics import _quadratic_root_settled

    if name in FUNCTIONS:
        f, flat = FUNCTIONS[name][0], float("nan")
        target = 0.5 * (f(0.0) + f(1.0))
    else:
        (f, flat), target = BACKOFF_FUNCTIONS[name], 0.0
    calls = {"quadratic": 0, "brentq": 0}

    def g(u, key):
        calls[key] += 1
        return float(f(u)) - target

    x = _quadratic_root_settled(lambda u: g(u, "quadratic"), 0.0, 1.0, 1e-15, ftol, flat)
    ref = optimize.brentq(lambda u: g(u, "brentq"), 0.0, 1.0, xtol=1e-15)
    assert abs(float(f(x)) - target) <= max(ftol, 1e-14 * max(1.0, abs(target)))
    assert calls["quadratic"] <= calls["brentq"]
    if ftol == 0.0:
        assert x == pytest.approx(ref, abs=2e-15)
    if name == "jerk ramp":
        # f is a parabola: the ends and the first (secant) step give three points on
        # it, the parabola through them is f, and its root is f's to round-off; one
        # more evaluation settles it or closes the bracket (brentq takes 10)
        assert calls["quadratic"] <= 6


def test_quadratic_root_refuses_a_bracket_without_a_sign_change():
    """As scipy's brentq: ValueError where f(a) and f(b) have the same sign (the touch
    search takes that as no touch in the bracket)."""
    from feedplan.planners.cj.numerics import _quadratic_root_settled

    with pytest.raises(ValueError, match="different signs"):
        _quadratic_root_settled(lambda u: 1.0 + u, 0.0, 1.0, 1e-15, 1e-13, 1.0)
