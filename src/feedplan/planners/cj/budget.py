"""FP_CJ's step budget: a count of construction steps, not a clock.

Events of a run, back-offs and bisection steps each count one against the ``budget``
of :func:`~feedplan.planners.cj.plan_span`.
"""

from __future__ import annotations

from contextvars import ContextVar

from ...errors import BudgetExceededError

#: the remaining ``budget`` of the current plan_span, in construction steps (events of a
#: run, back-offs and bisection steps): a count, not a clock, so that which plan a budget
#: lets through is the same on every machine and under any load (a CPU-time budget let
#: one curve through on one run and not on the next, and round-off of how the curve is
#: written changed the plan by way of its evaluation cost). None: no budget.
_STEPS_LEFT: ContextVar[list[int] | None] = ContextVar("feedplan_cj_steps_left", default=None)


def _check_budget(u: float) -> None:
    """Count one construction step against plan_span's budget; raise BudgetExceededError
    when it is spent (called at every event of a run, every back-off and every bisection
    step)."""
    left = _STEPS_LEFT.get()
    if left is None:
        return
    left[0] -= 1
    if left[0] < 0:
        raise BudgetExceededError(f"FP_CJ: step budget spent near u = {u:.6g}",
                                  step="budget", u=u)
