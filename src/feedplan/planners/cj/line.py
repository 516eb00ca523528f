"""A straight span: the seven-phase S-curve in closed form.

Built from the arcs of the greedy construction (which finds the same profile).
"""

from __future__ import annotations

import numpy as np

from ...arcs import Segment, State
from ...errors import InfeasibleError
from ...limits import Limits
from ...paths.base import Path
from .._phase import Control, SpanModel
from .._scurve import scurve_phases
from .controls import build_arc
from .trajectory import cut


def _line_span(path: Path, limits: Limits, u_a: float, u_b: float, r1: np.ndarray):
    """A straight span: the seven-phase S-curve in closed form (:mod:`._scurve`), built
    from the same arcs as the greedy construction (which finds the same profile)."""
    model = SpanModel(path, limits, u_a, u_b)
    ratio = np.abs(r1)

    def binding(bound: np.ndarray) -> tuple[int, float]:
        """The axis whose bound allows the least of u's derivative, and that least."""
        per_u = np.full(ratio.shape, np.inf)
        np.divide(bound, ratio, out=per_u, where=ratio > 0)
        k = int(np.argmin(per_u))
        return k, float(per_u[k])

    k_j, j = binding(model.J)
    k_a, a = binding(model.A) if model.A is not None else (k_j, np.inf)
    v = np.inf if model.V is None else float(model.V / np.linalg.norm(r1))
    segs: list[Segment] = []
    st, t = State(u_a, 0.0, 0.0), 0.0
    phases = scurve_phases(u_b - u_a, v, a, j)
    for i, (sign, kind, dur) in enumerate(phases):
        if kind == "V":
            c = Control("V")
        else:
            k = k_j if kind == "J" else k_a
            c = Control(kind, k, sign * (1 if r1[k] > 0 else -1))
        arc, tau_max, why = build_arc(model, c, st, t)
        # the phase durations are exact; the arc's own end must agree with them, except
        # on the last phase: it ends at rest on the span end, a multiple root of the
        # axis cubic that a polynomial root finder splits (found to ~1e-4 only; the
        # final guard verifies the end state instead)
        if i < len(phases) - 1 and dur > tau_max * (1 + 1e-9):
            raise InfeasibleError(
                f"FP_CJ: the S-curve phase {c} of a straight span ends at {why} after "
                f"{tau_max:.9g} s, before its {dur:.9g} s", step="straight span", u=st.u)
        piece = cut(arc, 0.0, dur)
        segs.append(piece)
        st, t = piece.end, piece.t_end
    # (the phases are exact closed forms: the final guard that every caller runs on a
    # span plan, auto's and the driver's, checks this plan's continuity, rest at both
    # ends and limits; FP_CJ's own check of it too cost as much again on a program of
    # many lines)
    half = int(np.ceil(len(segs) / 2))
    return segs, {"forward": segs[:half], "backward": segs[half:]}
