"""The reversed view of a span, used for the backward pass of the planners.

On [u_a, u_b] the reversed path is r~(v) = r(u_a + u_b - v). A trajectory planned
forward in time on the reversed path maps to forward time on the real path by
u = u_a + u_b - v, t = T - t~, s = s~, w = -w~, z = z~; axis positions are equal and
axis velocity and jerk change sign (acceleration does not).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..arcs import AxisMotionArc, ConstantSpeedArc, Segment, SpeedArc, State
from ..paths.base import Path

#: (-1)^order for the orders 0..3, shaped to multiply a (4, n, dim) stack
_SIGNS = np.array([1.0, -1.0, 1.0, -1.0])[:, None, None]


class ReversedPath(Path):
    """r~(v) = r(u_a + u_b - v); derivatives pick up (-1)^order."""

    def __init__(self, path: Path, u_a: float, u_b: float):
        self.base = path
        self.u_a, self.u_b = float(u_a), float(u_b)
        self.dim = path.dim
        bp = np.asarray(path.breakpoints, dtype=float)
        self.breakpoints = np.sort(self.u_a + self.u_b - bp[(bp > 0) & (bp < 1)])

    def _mirror(self, u: np.ndarray, side: str) -> tuple[np.ndarray, str]:
        """The base's parameter values for u (clipped: round-off must not leave the span)
        and the side that wins there (a left limit of the reversed path is a right one of
        the base)."""
        return (np.clip(self.u_a + self.u_b - u, self.u_a, self.u_b),
                "left" if side == "right" else "right")

    def _evaluate(self, u: np.ndarray, order: int, side: str) -> np.ndarray:
        v, other = self._mirror(u, side)
        return (-1.0) ** order * self.base._evaluate(v, order, other)

    def _derivatives(self, u: np.ndarray, side: str) -> np.ndarray:
        v, other = self._mirror(u, side)
        # the stack of _evaluate's orders (the base's own _derivatives may round
        # differently), mirrored once; the sign per order is exact
        return np.stack([self.base._evaluate(v, k, other) for k in range(4)]) * _SIGNS

    def _evaluate_axes(self, u: np.ndarray, order: int, side: str, k: int) -> np.ndarray:
        v, other = self._mirror(u, side)
        return (-1.0) ** order * self.base._evaluate_axes(v, order, other, k)

    def _evaluate_axis(self, u: float, order: int, side: str, k: int) -> float:
        other = "left" if side == "right" else "right"
        v = min(max(self.u_a + self.u_b - u, self.u_a), self.u_b)
        return (-1.0) ** order * self.base._evaluate_axis(v, order, other, k)

    def to_dict(self) -> dict[str, Any]:  # pragma: no cover - internal view
        return {"type": "ReversedPath"}


def flip_label(control: str) -> str:
    """Jerk labels change sign under time reversal; acceleration and feed labels do not."""
    if control.startswith(("+J", "-J")):
        return ("-" if control[0] == "+" else "+") + control[1:]
    return control


def unreverse(segments: list[Segment], path: Path, u_a: float, u_b: float) -> list[Segment]:
    """Map segments planned on ReversedPath(path, u_a, u_b) to forward time on ``path``."""
    if not segments:
        return []
    total = segments[-1].t_end
    out: list[Segment] = []
    for seg in reversed(segments):
        dur = seg.duration
        t0, t1 = total - seg.t_end, total - seg.t_start
        ua, ub = u_a + u_b - seg.u_end, u_a + u_b - seg.u_start
        start = State(ua, seg.end.s, -seg.end.w)
        end = State(ub, seg.start.s, -seg.start.w)
        label = flip_label(seg.control)
        if isinstance(seg, AxisMotionArc):
            x, v, a = seg.axis_motion(np.array([dur]))
            out.append(AxisMotionArc(path, label, t0, t1, ua, ub, start, end, axis=seg.axis,
                                     x0=float(x[0]), v0=-float(v[0]), a0=float(a[0]), j=-seg.j))
        elif isinstance(seg, SpeedArc):
            out.append(SpeedArc(path, label, t0, t1, ua, ub, start, end, feed=seg.feed))
        elif isinstance(seg, ConstantSpeedArc):
            out.append(ConstantSpeedArc(path, label, t0, t1, ua, ub, start, end,
                                        speed=seg.speed, axis=seg.axis))
        else:  # pragma: no cover
            raise TypeError(f"cannot reverse {type(seg).__name__}")
    return out
