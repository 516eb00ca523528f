"""The registry of planning methods: name -> module, display name, what it confines.

Every method is a module of :mod:`feedplan.planners` with ``plan_span(path, limits, u_a, u_b,
**options) -> (segments, diagnostics)``; adding a method is one entry in
:data:`METHODS`. The registry imports no planner (modules below the planners read it
too: the plan, the plots, the verification); :func:`feedplan.planners.plan` imports
a method's module when the method is first used.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Method:
    """A planning method: its module ``feedplan.planners.<name>`` (which has
    ``plan_span``), its display name, whether its plans are jerk-confined (the jerk
    bound is checked), and whether it honours per-piece feed caps that vary along a span
    (``piece_caps``; a method that does not runs each span under its slowest piece's
    cap), and whether a span it cannot plan is split at a joint of its pieces, with a
    stop there, and its halves planned (``splits``: the default method never gives up
    on a feasible span; the others plan the spans as given or say why not)."""

    name: str
    label: str
    jerk_confined: bool
    summary: str
    piece_caps: bool = False
    splits: bool = False

    def __repr__(self) -> str:  # (error messages list the names)
        return repr(self.name)


#: every method, by name
METHODS: dict[str, Method] = {m.name: m for m in (
    Method("auto", "auto", True, "per span the faster verified plan of FP_CJ (under a budget "
           "of construction steps) and the grid optimizer", piece_caps=True, splits=True),
    Method("cj", "FP_CJ", True, "the paper's greedy jerk-confined construction"),
    Method("lp", "LP", True, "the grid optimizer's station profile, certified", piece_caps=True),
    Method("ca", "FP_CA", False, "the time-optimal acceleration-confined plan"),
)}
#: the method used when none is named (also the CLI's default)
DEFAULT_METHOD = "auto"


def jerk_confined(method: str) -> bool:
    """Whether plans of ``method`` keep the jerk bound (False for unknown names)."""
    m = METHODS.get(method)
    return bool(m and m.jerk_confined)


def piece_caps(method: str) -> bool:
    """Whether ``method`` honours per-piece feed caps varying along a span (False for
    unknown names)."""
    m = METHODS.get(method)
    return bool(m and m.piece_caps)


def splits(method: str) -> bool:
    """Whether a span ``method`` cannot plan is split at a joint and planned in parts
    (False for unknown names)."""
    m = METHODS.get(method)
    return bool(m and m.splits)


def method_label(method: str) -> str:
    """Display name of ``method`` (``"FP_CJ"``, ...; the name itself when unknown)."""
    m = METHODS.get(method)
    return m.label if m else method


#: display name of every method, by name
METHOD_LABELS: dict[str, str] = {name: m.label for name, m in METHODS.items()}
