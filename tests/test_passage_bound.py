"""The VSC1 passage search bounded by the touch already found (``after``): the
greedy pass compares the two and keeps the passage only where its back-off time is
later, so the bounded search must return the unbounded one's passage wherever that
is later than the bound, and nothing later than the bound otherwise. Checked on every
passage search of Example 2 (V = 100) and of the lissajous curve (20 sin pi u,
15 sin 2 pi u), both planned by FP_CJ's quick depth: the unbounded search (all the
sample's trial runs) is run beside each bounded one."""

from __future__ import annotations

import numpy as np
import pytest

import feedplan as fp
from feedplan.planners.cj import greedy, passage

CASES = {
    "example 2, V 100": (fp.Polynomial([[0, 10], [0, 100, -400, 300]]),
                         fp.Limits(vmax=100, jmax=1e4)),
    "lissajous pi u": (fp.ExpressionPath(["20*sin(pi*u)", "15*sin(2*pi*u)"]),
                       fp.Limits(vmax=100, amax=1000, jmax=2e4)),
}


@pytest.mark.parametrize("name", list(CASES))
def test_bounded_passage_search_keeps_every_later_passage(name, monkeypatch):
    path, limits = CASES[name]
    searches = []  # (bound, bounded result's t_P or None, unbounded result's t_P or None)

    def both(model, traj, anchor, t_anchor, out, barrier, samples=13, after=-np.inf):
        bounded = passage._vsc1_passage(model, traj, anchor, t_anchor, out, barrier,
                                        samples, after)
        whole = passage._vsc1_passage(model, traj, anchor, t_anchor, out, barrier, samples)
        searches.append((after, bounded and bounded[3], whole and whole[3]))
        if whole is not None and whole[3] > after:
            assert bounded is not None and bounded[3] == whole[3]
            assert [a.t_end for a in bounded[1]] == [a.t_end for a in whole[1]]
        else:
            assert bounded is None or bounded[3] <= after
        return bounded

    monkeypatch.setattr(greedy, "_vsc1_passage", both)
    plan = fp.plan(path, limits, method="cj", search="quick")
    assert fp.verify(plan).ok
    bounded = [s for s in searches if np.isfinite(s[0])]
    assert bounded, "no passage search ran after a touch: the bound was not exercised"
    # the bound saved trial runs somewhere: a search whose whole sample found a passage
    # only earlier than the touch, or none
    assert any(s[2] is None or s[2] <= s[0] for s in bounded)
