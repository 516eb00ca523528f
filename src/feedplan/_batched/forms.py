"""The batch form of a segment class: its closed form for many segments at once.

A form is built from the segments of one class on one path (its rows) and stacks their
constants into arrays; :meth:`BatchForm.state` evaluates any rows at any local times in
one pass. A class without a registered form (a user's own segment, or a subclass that
overrides its parent's evaluation) is evaluated segment by segment, by its own
``state``; so are the rows a form does not cover (:meth:`BatchForm.covers`).

Every form reproduces its class's ``_state`` bit for bit on the samples of a segment
that has at least two of them in one call (a single sample goes through the class's
one-point forms, which some paths round differently; the table leaves those to the
segment).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..arcs import Segment

#: segment class -> its batch form (exact classes: a subclass has none of its own)
BATCH_FORMS: dict[type[Segment], type[BatchForm]] = {}


class BatchForm:
    """The closed form of one segment class for the segments ``segments`` (its rows).

    Parameters
    ----------
    segments : list of Segment
        Segments of one class on one path, in plan order.
    """

    def __init__(self, segments: list[Segment]) -> None:
        self.segments = segments
        self.path = segments[0].path

    def covers(self, rows: np.ndarray) -> np.ndarray:
        """Which of ``rows`` (shape (m,), distinct) this form evaluates; the others are
        evaluated by their segment's ``state``. All by default."""
        return np.ones(rows.shape, dtype=bool)

    def state(self, rows: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, ...]:
        """(u, s, w, z) of row ``rows[i]`` at local time ``tau[i]`` [s] (each shape (n,),
        tau within the row's duration), as the segment's ``_state`` gives them.

        The elements of a row are contiguous and in the order of its own call; every
        row has at least two."""
        raise NotImplementedError

    def u(self, rows: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """u of :meth:`state` alone, shape (n,); override where it costs less."""
        return self.state(rows, tau)[0]


def register_batch_form(*classes: type[Segment]) -> Any:
    """Class decorator: make a :class:`BatchForm` the batch form of ``classes``."""

    def deco(form: type[BatchForm]) -> type[BatchForm]:
        for cls in classes:
            BATCH_FORMS[cls] = form
        return form

    return deco


def stacked(segments: list[Segment], name: str, dtype: Any = float) -> np.ndarray:
    """Attribute ``name`` of every segment as one array, shape (m,)."""
    return np.array([getattr(s, name) for s in segments], dtype=dtype)
