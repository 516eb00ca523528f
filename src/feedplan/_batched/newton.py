"""The safeguarded Newton iteration of :func:`feedplan._roots.solve_monotone` for many
independent problems at once, each keeping the values it has when solved alone.

A problem is a group of elements (the samples of one segment): solved alone, its
function is called on the arrays of its open elements, and once only one is left,
on a one-element array, which some paths evaluate by another form (their one-point
evaluation: e.g. a composite's chain-rule factor divides instead of multiplying)
that rounds differently. Here the open elements of every group are evaluated in one
array call, except a group's last open element, which is evaluated alone, as
there. Every other step is elementwise, so each element takes the iterates it takes
in its own group's solve, bit for bit.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .._roots import first_iterate, newton_step

#: f(x, at): the functions of the elements ``at`` (positions in the problem's arrays,
#: shape (m,), m >= 2) at x (shape (m,)), one array call
ArrayForm = Callable[[np.ndarray, np.ndarray], np.ndarray]
#: f(x, at): the function of element ``at`` alone at x (shape (1,))
AloneForm = Callable[[np.ndarray, int], np.ndarray]


def _each_alone(form: AloneForm, x: np.ndarray, at: np.ndarray) -> np.ndarray:
    return np.array([form(x[i:i + 1], int(at[i]))[0] for i in range(x.size)])


def _values(array_form: ArrayForm, alone_form: AloneForm, x: np.ndarray, at: np.ndarray,
            alone: np.ndarray) -> np.ndarray:
    """The functions at x: elements ``alone`` each by itself, the others in one call."""
    if not alone.any():
        return array_form(x, at)
    out = np.empty(x.size)
    rest = ~alone
    if rest.any():
        out[rest] = array_form(x[rest], at[rest])
    out[alone] = _each_alone(alone_form, x[alone], at[alone])
    return out


def solve_monotone_grouped(
    f: ArrayForm,
    df: ArrayForm,
    f_alone: AloneForm,
    df_alone: AloneForm,
    target: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    group: np.ndarray,
    *,
    xtol: float = 1e-15,
    maxiter: int = 100,
) -> np.ndarray:
    """Solve f(x) = target for x in [lo, hi], elementwise, as
    :func:`~feedplan._roots.solve_monotone` solves each group on its own.

    Parameters
    ----------
    f, df : callables ``(x, at) -> values``
        The functions and their derivatives of the elements ``at`` (shape (m,), m >= 2)
        at x, in one call (their array form).
    f_alone, df_alone : callables ``(x, at) -> values``
        The same for the one element ``at`` at x of shape (1,) (the form the group's
        own solve uses for its last open element).
    target, lo, hi : ndarray, shape (n,)
        Right-hand sides and brackets (lo <= hi); brackets are equal within a group.
    group : ndarray of int, shape (n,)
        The problem each element belongs to; every group has at least two elements.

    Returns
    -------
    ndarray, shape (n,)
    """
    n = target.size
    at = np.arange(n)
    flo = f(lo, at) - target
    fhi = f(hi, at) - target
    increasing, x = first_iterate(flo, fhi, lo, hi)
    # solve_monotone's tolerance: xtol where the group's brackets lie inside [-1, 1]
    in_unit = (np.abs(lo) <= 1.0) & (np.abs(hi) <= 1.0)
    unit = np.ones(int(group.max()) + 1 if n else 0, dtype=bool)
    np.logical_and.at(unit, group, in_unit)
    unit_e = unit[group]
    idx = np.nonzero((flo != 0) & (fhi != 0))[0]
    xi, loi, hii, ti, inc = x[idx], lo[idx], hi[idx], target[idx], increasing[idx]
    gi, ui = group[idx], unit_e[idx]
    with np.errstate(divide="ignore", invalid="ignore"):
        for _ in range(maxiter):
            if xi.size == 0:
                break
            # a group's last open element is evaluated alone, as in its own solve
            alone = np.bincount(gi)[gi] == 1
            tol = np.where(ui, xtol, xtol * np.maximum(1.0, np.abs(xi)))
            xn, loi, hii, done = newton_step(
                xi, _values(f, f_alone, xi, idx, alone) - ti,
                _values(df, df_alone, xi, idx, alone), loi, hii, inc, tol)
            if done.any():
                x[idx[done]] = xn[done]
                keep = ~done
                idx = idx[keep]
                xi, loi, hii, ti, inc = xn[keep], loi[keep], hii[keep], ti[keep], inc[keep]
                gi, ui = gi[keep], ui[keep]
            else:
                xi = xn
    if xi.size:  # out of iterations: the last iterates
        x[idx] = xi
    return x
