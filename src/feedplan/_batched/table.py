"""A plan's segments as one table: boundary states stacked, and each segment class's
batch form over its segments, for the plan's ``state_at_time``.

Built once per plan, on first use (a plan and its segments do not change after the
plan is made). Samples are evaluated by their segment's batch form where the segment
has one and at least two samples in the call; the others by the segment's own
``state``, as before: a class without a form (e.g. a user's own segment), the rows a
form leaves to the segment (e.g. an axis arc on a passage), and a segment with a
single sample (its one-point forms may round differently from the array forms).
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from ..arcs import Segment, stored_at_boundaries
from . import axis, closed  # noqa: F401  (the forms of the classes of feedplan.arcs register)
from .forms import BATCH_FORMS, BatchForm


def runs(idx: np.ndarray) -> Iterator[tuple[int, slice | np.ndarray]]:
    """(segment index, where) for each segment that ``idx`` (shape (n,)) names, in
    increasing order; ``where`` selects its entries in their order (a slice where
    ``idx`` is sorted, as on a time grid). One pass over ``idx``, not one per segment."""
    if idx.size == 0:
        return
    order = None if np.all(idx[1:] >= idx[:-1]) else np.argsort(idx, kind="stable")
    ordered = idx if order is None else idx[order]
    cuts = np.flatnonzero(ordered[1:] != ordered[:-1]) + 1
    for a, b in zip(np.r_[0, cuts], np.r_[cuts, idx.size], strict=True):
        yield int(ordered[a]), slice(a, b) if order is None else order[a:b]


class SegmentTable:
    """The segments of a plan, for evaluating many samples at once.

    Parameters
    ----------
    segments : list of Segment
        The plan's segments, in time order.
    """

    def __init__(self, segments: list[Segment]) -> None:
        self.segments = segments
        n = len(segments)
        self.t_start = np.array([s.t_start for s in segments])
        self.t_end = np.array([s.t_end for s in segments])
        self.u_start = np.array([s.u_start for s in segments])
        self.u_end = np.array([s.u_end for s in segments])
        # Segment.time_at gives a segment's ends in closed form (its own time solve is
        # discarded there); a class that overrides time_at is asked for them
        self.ends_closed = np.array([type(s).time_at is Segment.time_at for s in segments],
                                    dtype=bool)
        self.start = np.array([s.start.as_tuple() for s in segments]).reshape(n, 3)
        self.end = np.array([s.end.as_tuple() for s in segments]).reshape(n, 3)
        groups: dict[tuple[type[BatchForm], int], list[int]] = {}
        for i, s in enumerate(segments):
            form = BATCH_FORMS.get(type(s))
            if form is not None:
                groups.setdefault((form, id(s.path)), []).append(i)
        #: the form of each segment (-1: none) and its row in that form
        self.form_of = np.full(n, -1, dtype=np.intp)
        self.row_of = np.zeros(n, dtype=np.intp)
        self.forms: list[BatchForm] = []
        for (form, _), members in groups.items():
            self.form_of[members] = len(self.forms)
            self.row_of[members] = np.arange(len(members))
            self.forms.append(form([segments[i] for i in members]))

    def state(self, idx: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, ...]:
        """(u, s, w, z) at times ``t`` [s] (shape (n,), each within its segment's range
        or clipped to it) of segments ``idx`` (shape (n,)), as each segment's ``state``
        gives them: the boundary states stored where t is a boundary (the end's where
        both are)."""
        out = self._evaluate(idx, t, False)
        return out[0], out[1], out[2], out[3]

    def u(self, idx: np.ndarray, t: np.ndarray) -> np.ndarray:
        """u of :meth:`state` alone (the forms skip what only the rates need, e.g. the
        path's derivatives at the axis arcs' solutions), the same values."""
        return self._evaluate(idx, t, True)[0]

    def _evaluate(self, idx: np.ndarray, t: np.ndarray, u_only: bool) -> np.ndarray:
        """:meth:`state` as one array, shape (4, n) (only row 0 set with ``u_only``)."""
        out = np.empty((1 if u_only else 4, t.size))
        counts = np.bincount(idx, minlength=len(self.segments))
        form_of = np.where(counts[idx] >= 2, self.form_of[idx], -1)
        own = form_of < 0
        for f, form in enumerate(self.forms):
            sel = np.flatnonzero(form_of == f)
            if not sel.size:
                continue
            if np.any(idx[sel][1:] < idx[sel][:-1]):  # each segment's samples together
                sel = sel[np.argsort(idx[sel], kind="stable")]
            rows = self.row_of[idx[sel]]
            covered = np.zeros(len(form.segments), dtype=bool)
            # (rows are sorted: each segment's samples are together)
            present = rows[np.flatnonzero(np.r_[True, rows[1:] != rows[:-1]])]
            covered[present[form.covers(present)]] = True
            ok = covered[rows]
            if not ok.all():
                own[sel[~ok]] = True
                sel, rows = sel[ok], rows[ok]
            if sel.size:
                out[:, sel] = self._form_state(form, rows, idx[sel], t[sel], u_only)
        where = np.flatnonzero(own)
        for i, m in runs(idx[where]):
            out[:, where[m]] = self.segments[i].state(t[where[m]])[:out.shape[0]]
        return out

    def _form_state(self, form: BatchForm, rows: np.ndarray, seg: np.ndarray,
                    t: np.ndarray, u_only: bool = False) -> np.ndarray:
        """:meth:`Segment.state` of segments ``seg`` (rows ``rows`` of ``form``) at t
        (its u alone, shape (1, n), with ``u_only``)."""
        t0 = self.t_start[seg]
        tt = np.clip(t, t0, self.t_end[seg])
        if u_only:
            u = form.u(rows, tt - t0)
            for tb, bu in ((t0, self.start[seg, 0]), (self.t_end[seg], self.end[seg, 0])):
                m = tt == tb  # (stored_at_boundaries on u alone)
                if m.any():
                    u = np.where(m, bu, u)
            return u[None, :]
        u, s, w, z = form.state(rows, tt - t0)
        u, s, w = stored_at_boundaries(tt, u, s, w, ((t0, *self.start[seg].T),
                                                     (self.t_end[seg], *self.end[seg].T)))
        return np.stack([u, s, w, z])

    def time_at(self, idx: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Times [s] at parameter values ``u`` (shape (n,)) of segments ``idx``, as each
        segment's ``time_at`` gives them. Where every value of a segment is one of its
        ends (as at the stops), the closed values ``Segment.time_at`` returns there,
        without its time solve; otherwise its ``time_at`` on all of them (the same
        array as before: its one-point forms depend on the size)."""
        out = np.empty(u.shape)
        uu = np.clip(u, self.u_start[idx], self.u_end[idx])
        t0 = self.t_start[idx]
        at_end = np.where(uu <= self.u_start[idx], 0.0,
                          np.where(uu >= self.u_end[idx], self.t_end[idx] - t0, np.nan))
        inner = np.isnan(at_end) | ~self.ends_closed[idx]
        asked = np.zeros(len(self.segments), dtype=bool)
        asked[idx[inner]] = True
        ask = asked[idx]
        rest = np.flatnonzero(~ask)
        out[rest] = t0[rest] + at_end[rest]
        where = np.flatnonzero(ask)
        for i, m in runs(idx[where]):
            out[where[m]] = self.segments[i].time_at(u[where[m]])
        return out
