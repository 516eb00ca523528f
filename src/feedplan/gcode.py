"""Reading G-code programs (RS274/NGC, LinuxCNC dialect) into feedplan paths.

``read_gcode(text_or_file)`` tokenizes the program, runs the modal state machine
(motion mode, plane, distance modes, units, feed, path-control mode) and returns a
:class:`GcodeProgram`: a :class:`~feedplan.paths.composite.Composite` of every move
(rapids included) with, per piece, the block's feed cap, source line and text, the
list of warnings, the stops and dwells, and the *cutting passes* (runs of feed
moves between rapids).

The meaning of every word follows LinuxCNC's G-code reference (linuxcnc.org
docs, "G Codes", "M Codes", "Overview": order of execution, modal groups) and its
interpreter (``src/emc/rs274ngc``: ``interp_arc.cc``, ``interp_convert.cc``,
``interp_internal.hh``):

* ``G0``/``G1`` straight moves; ``G2`` clockwise / ``G3`` counter-clockwise arcs seen
  from the positive end of the plane's normal axis: ``G17`` XY (offsets I J),
  ``G18`` ZX (I K), ``G19`` YZ (J K); the normal-axis word makes a helix; ``P`` is
  the number of turns. Centre format: I/J/K offsets from the start (``G91.1``, the
  default) or absolute (``G90.1``); the radius to the end may differ from the
  radius to the start by LinuxCNC's ``CENTER_ARC_RADIUS_TOLERANCE`` (0.0028 inch in
  G20, 0.028 mm in G21) and by at most 0.1 % (``SPIRAL_RELATIVE_TOLERANCE``).
  Radius format: ``R > 0`` less than 180 degrees, ``R < 0`` more; R may fall short
  of half the chord by ``RADIUS_TOLERANCE`` (0.00005 inch, 0.00127 mm). An accepted
  arc keeps its start radius and ends on its circle at the programmed end angle;
  the next block starts exactly there (the program position used for G91 stays
  the programmed one, as in LinuxCNC).
* ``G5.2``/``G5.3`` and ``G6.2`` NURBS (see :func:`_nurbs_add`).
* Path control (modal group 13): ``G61`` exact path (a joint that is not C^2
  stops, collinear moves do not), ``G61.1`` exact stop (every joint stops),
  ``G64 P- Q-`` blending: the joint is rounded by a C^2 transition within P
  (:mod:`feedplan.blend`) and runs of G1 moves whose points lie within Q of one
  straight line are merged into it (LinuxCNC's naive CAM detector; Q defaults to P
  when only P is given, and to 0, off, for a plain ``G64``). A plain ``G64`` (or
  ``P0``) has no tolerance in LinuxCNC ("best possible speed"); feedplan uses
  :data:`G64_DEFAULT_TOLERANCE`. Before any G61/G64 the joints are as under G61.
  The mode in force when a move is read decides the joint at its end.
* ``G4 P-`` dwell: a stop, its time (seconds) recorded in ``program.dwells``.
  ``M0``, ``M1``, ``M60`` (pauses) and ``M6`` (tool change) are stops too.
* ``G90``/``G91``, ``G90.1``/``G91.1``, ``G20``/``G21`` (everything is converted to
  mm), ``G17``-``G19``, ``F`` in units per minute (``G94``), kept per block as a feed
  cap; ``G80`` cancels the motion mode (axis words after it with no new motion code
  are an error); ``G53`` (machine coordinates, G0/G1 only): no machine offset is
  known, so the move is read in the current coordinates, with one warning.
* ``G43 H-`` / ``G49`` tool length offsets, ``G54``-``G59.3`` coordinate systems,
  ``G40``, ``G96``/``G97``, ``G98``/``G99``, ``S``, ``T``, ``M3``-``M5``, ``M7``-``M9`` and
  the other M codes that do not move the tool are ignored and listed in the
  warnings with their lines. Axis words in a block without a motion code run in
  the motion mode in force (``G43 H1 Z100`` moves Z).
* ``M2``/``M30`` end the program; a second ``%`` line ends the file. Lines after
  either are not read (listed in the warnings).
* Comments ``( ... )`` and ``; ...``, ``N`` words, lower case, no spaces, CRLF.

Refused with :class:`InvalidInputError` naming the line and the word: O-words,
``#`` parameters and ``[...]`` expressions, cutter compensation ``G41``/``G42``/
``G41.1``/``G42.1`` (unless ``cutter_compensation="ignore"``), canned cycles,
probing, threading, ``G10``/``G28``/``G30``/``G92`` offsets and stored positions,
``G93``/``G95`` feed modes, axes other than X Y Z, unknown letters and codes, and a
file that is not text.

Every piece of the returned composite is a 3-axis (X, Y, Z) path in mm.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field, replace
from pathlib import Path as FsPath
from typing import Any

import numpy as np

from ._validate import as_positive_float
from .blend import blend_joints
from .errors import InvalidInputError
from .paths.base import Path, continuity_order
from .paths.bspline import BSpline
from .paths.composite import Composite
from .paths.primitives import Helix, Line

MM_PER_INCH = 25.4
#: Zero-length feed moves shorter than this (mm) are dropped with a warning.
MIN_MOVE_LENGTH = 1e-9
#: LinuxCNC's CENTER_ARC_RADIUS_TOLERANCE_INCH / _MM (interp_internal.hh): the most
#: the radius to the end of an I/J/K arc may differ from the radius to its start,
#: in program units (2 * 0.001 * sqrt(2) inch, 2 * 0.01 * sqrt(2) mm).
ARC_CENTER_TOL_INCH = 2 * 0.001 * math.sqrt(2)
ARC_CENTER_TOL_MM = 2 * 0.01 * math.sqrt(2)
#: LinuxCNC's SPIRAL_RELATIVE_TOLERANCE: the same difference relative to the radius.
ARC_CENTER_REL_TOL = 1e-3
#: LinuxCNC's RADIUS_TOLERANCE_INCH / _MM: smaller radii are zero-radius arcs, and an
#: R word may fall short of half the chord by this much (program units).
ARC_RADIUS_TOL_INCH = 0.00005
ARC_RADIUS_TOL_MM = 0.00005 * MM_PER_INCH
#: An arc whose computed end lies this close (mm) to the programmed end point ends
#: at the programmed point itself: the next block then starts on its own digits,
#: and the joint's gap stays below 1e-12 mm.
ARC_END_SNAP = 1e-12
#: Blend tolerance (mm) of a plain G64 (or G64 P0), where LinuxCNC sets no limit.
G64_DEFAULT_TOLERANCE = 0.2
#: Longest run of G1 blocks the naive CAM detector merges into one line.
NAIVE_CAM_MAX_RUN = 500

# plane -> (first in-plane axis, second in-plane axis, normal axis), right-handed
_PLANES = {17: (0, 1, 2), 18: (2, 0, 1), 19: (1, 2, 0)}
_PLANE_NAMES = {17: "xy", 18: "zx", 19: "yz"}
_AXIS_WORDS = "XYZ"
_OFFSET_WORDS = "IJK"

_WORD_RE = re.compile(r"([A-Z])([+-]?(?:\d+\.?\d*|\.\d+))")


# ---------------------------------------------------------------------------- records
@dataclass(frozen=True)
class Move:
    """One motion block after modal resolution (all lengths in mm).

    Attributes
    ----------
    kind : {"rapid", "line", "arc", "nurbs"}
    line : int
        1-based source line of the block that ends the move.
    text : str
        Source text of that line.
    start, end : ndarray, shape (3,) [mm]
        Where the tool path of the move starts (the previous move's end) and ends.
    feed : float or None [mm/s]
        The modal F word in force (None for rapids or when no F was given).
    plane : str
        ``"xy"``, ``"zx"`` or ``"yz"`` (arcs and NURBS).
    center : ndarray, shape (3,) [mm]
        Arc centre (its normal-axis coordinate is the start's).
    radius : float [mm]
    start_angle : float [rad]
        Angle of the start point about the centre in the plane's (a, b) axes.
    sweep : float [rad]
        Signed swept angle, > 0 counter-clockwise (G3), < 0 clockwise (G2).
    control_points : ndarray, shape (n, 3) [mm]
    weights : ndarray, shape (n,)
    knots : ndarray, shape (n + degree + 1,)
    degree : int
    control : tuple (mode, p, q)
        Path-control mode in force for the joint at the end of the move: mode is
        ``"default"`` (no G61/G64 yet), ``"G61"``, ``"G61.1"`` or ``"G64"``; p [mm] the
        G64 P tolerance (None for a plain G64), q [mm] the naive CAM tolerance (0: off).
    stop_after : bool
        The tool stops at the end of the move (G4, M0, M1, M6, M60 after it).
    dwell : float [s]
        Dwell time (G4) at the end of the move.
    dwell_line : int
        Line of the (last) G4 block of that dwell.
    first_line : int
        For a run of G1 blocks merged by the naive CAM detector, the line of its
        first block (0 otherwise).
    """

    kind: str
    line: int
    text: str
    start: np.ndarray
    end: np.ndarray
    feed: float | None = None
    plane: str = "xy"
    center: np.ndarray | None = None
    radius: float = 0.0
    start_angle: float = 0.0
    sweep: float = 0.0
    control_points: np.ndarray | None = None
    weights: np.ndarray | None = None
    knots: np.ndarray | None = None
    degree: int = 0
    control: tuple[str, float | None, float] = ("default", None, 0.0)
    stop_after: bool = False
    dwell: float = 0.0
    dwell_line: int = 0
    first_line: int = 0

    @property
    def is_feed(self) -> bool:
        return self.kind != "rapid"

    @property
    def length(self) -> float:
        """Closed-form length [mm] of a line or arc/helix (NaN for NURBS)."""
        if self.kind in ("rapid", "line"):
            return float(np.linalg.norm(self.end - self.start))
        if self.kind == "arc":
            c = _PLANES[_plane_code(self.plane)][2]
            return math.hypot(self.radius * self.sweep, self.end[c] - self.start[c])
        return float("nan")

    def point(self, t: Any) -> np.ndarray:
        """Position at the normalized block parameter t in [0, 1]; shape (n, 3) [mm].

        Independent closed forms (line, circle + linear axial motion, NURBS by de
        Boor), used to check the paths built from the moves.
        """
        tt = np.atleast_1d(np.asarray(t, dtype=float))
        if self.kind in ("rapid", "line"):
            return self.start[None, :] + tt[:, None] * (self.end - self.start)[None, :]
        if self.kind == "arc":
            assert self.center is not None  # an arc move has its centre
            a, b, c = _PLANES[_plane_code(self.plane)]
            ang = self.start_angle + self.sweep * tt
            out = np.empty((tt.size, 3))
            out[:, a] = self.center[a] + self.radius * np.cos(ang)
            out[:, b] = self.center[b] + self.radius * np.sin(ang)
            out[:, c] = self.start[c] + tt * (self.end[c] - self.start[c])
            return out
        # a NURBS move has its control points, weights and knots
        assert (self.control_points is not None and self.weights is not None
                and self.knots is not None)
        lo, hi = self.knots[self.degree], self.knots[-self.degree - 1]
        return _nurbs_point(self.control_points, self.weights, self.knots, self.degree,
                            lo + tt * (hi - lo))


def _plane_code(name: str) -> int:
    return {v: k for k, v in _PLANE_NAMES.items()}[name]


def _nurbs_point(P: np.ndarray, w: np.ndarray, U: np.ndarray, p: int,
                 u: np.ndarray) -> np.ndarray:
    """Rational de Boor evaluation (Piegl & Tiller A4.1 on homogeneous points)."""
    H = np.hstack([P * w[:, None], w[:, None]])
    n = len(P) - 1
    out = np.empty((len(u), P.shape[1]))
    for m, x in enumerate(u):
        k = int(np.clip(np.searchsorted(U, x, side="right") - 1, p, n))
        d = [H[j + k - p].copy() for j in range(p + 1)]
        for r in range(1, p + 1):
            for j in range(p, r - 1, -1):
                i = j + k - p
                den = U[i + p - r + 1] - U[i]
                alpha = 0.0 if den == 0 else (x - U[i]) / den
                d[j] = (1 - alpha) * d[j - 1] + alpha * d[j]
        out[m] = d[p][:-1] / d[p][-1]
    return out


@dataclass
class _Block:
    line: int
    text: str
    words: list[tuple[str, float]]
    after_end: bool = False  # the first line of text after the closing '%'

    def error(self, what: str) -> InvalidInputError:
        return InvalidInputError(f"G-code line {self.line}: {what}: {self.text.strip()!r}")


# ---------------------------------------------------------------------------- tokenizer
def tokenize(text: str) -> list[_Block]:
    """Split a program into blocks of (letter, value) words.

    Comments in parentheses and after ``;`` are removed, spaces are ignored (as in
    RS274/NGC), letters are case-insensitive, CRLF line ends are accepted. A ``%``
    line before any block is skipped; a ``%`` line after blocks ends the program
    (LinuxCNC ignores the rest of the file): if text follows, one block marked
    ``after_end`` stands for it. A ``/`` block-delete prefix is ignored. O-words,
    parameters (``#``), expressions (``[``) and control characters (a binary file)
    raise :class:`InvalidInputError` naming the line and the word.
    """
    blocks: list[_Block] = []
    seen = False
    lines = text.splitlines()
    for no, raw in enumerate(lines, start=1):
        bad = next((ch for ch in raw if (ord(ch) < 32 and ch not in "\t\f\v") or ord(ch) == 127),
                   None)
        if bad is not None:
            raise InvalidInputError(
                f"G-code line {no}: control character {bad!r} (byte 0x{ord(bad):02x}) at "
                f"column {raw.index(bad) + 1}: this is not a text G-code program")
        out = []
        depth = 0
        for ch in raw:
            if depth:
                if ch == ")":
                    depth = 0
                continue
            if ch == "(":
                depth = 1
                continue
            if ch == ";":
                break
            out.append(ch)
        if depth:
            raise InvalidInputError(f"G-code line {no}: unclosed '(' comment: {raw.strip()!r}")
        body = "".join(out).replace(" ", "").replace("\t", "").upper()
        if body.startswith("/"):
            body = body[1:]
        if not body:
            continue
        if body == "%":
            if seen:
                rest = next((k for k in range(no, len(lines)) if _has_content(lines[k])), None)
                if rest is not None:
                    blocks.append(_Block(rest + 1, lines[rest], [], after_end=True))
                break
            continue
        seen = True
        for ch, what in (("#", "parameter"), ("[", "expression"), ("]", "expression")):
            if ch in body:
                k = body.index(ch)
                found = re.match(r"[^A-Z]*[A-Z]?[^A-Z]*", body[max(0, k - 1):])
                assert found is not None  # every part optional: it always matches
                word = found.group(0)
                raise InvalidInputError(
                    f"G-code line {no}: {what} {word!r} is not supported (feedplan reads "
                    f"RS274/NGC with plain numbers: expand parameters and expressions in "
                    f"the CAM or post-processor): {raw.strip()!r}")
        if body.startswith("O"):
            found = re.match(r"O\d*[A-Z]*", body)
            assert found is not None  # the body starts with O
            word = found.group(0)
            raise InvalidInputError(
                f"G-code line {no}: O-word {word!r} (subroutines and control flow) is not "
                f"supported: {raw.strip()!r}")
        pos = 0
        words: list[tuple[str, float]] = []
        for m in _WORD_RE.finditer(body):
            if m.start() != pos:
                break
            words.append((m.group(1), float(m.group(2))))
            pos = m.end()
        if pos != len(body):
            raise InvalidInputError(
                f"G-code line {no}: cannot read {body[pos:]!r} (a word is a letter and a "
                f"number): {raw.strip()!r}"
            )
        blocks.append(_Block(no, raw, words))
    return blocks


def _has_content(raw: str) -> bool:
    body = re.sub(r"\([^)]*\)", "", raw.split(";")[0]).strip()
    return bool(body) and body != "%"


# ---------------------------------------------------------------------------- interpreter
_MOTION_WORDS = {
    "rapid": set("XYZ"),
    "line": set("XYZ"),
    "arc": set("XYZIJKRP"),
}
_ALWAYS_OK = set("NMSTFG")
_KNOWN_LETTERS = set("ABCDFGHIJKLMNPQRSTUVWXYZ")
_OTHER_AXES = set("ABCUVW")

#: modal group of every G code LinuxCNC knows ("Modal Groups" in its G-code reference)
_G_GROUP: dict[str, str] = {}
for _names, _grp in (
    ("G0 G1 G2 G3 G5 G5.1 G5.2 G5.3 G6.2 G33 G33.1 G38.2 G38.3 G38.4 G38.5 G73 G74 G76 "
     "G80 G81 G82 G83 G84 G85 G86 G87 G88 G89", "motion"),
    ("G17 G18 G19 G17.1 G18.1 G19.1", "plane"),
    ("G90 G91", "distance"), ("G90.1 G91.1", "arc distance"), ("G93 G94 G95", "feed rate"),
    ("G20 G21", "units"), ("G40 G41 G42 G41.1 G42.1", "cutter compensation"),
    ("G43 G43.1 G43.2 G49", "tool length offset"), ("G98 G99", "canned cycle return"),
    ("G54 G55 G56 G57 G58 G59 G59.1 G59.2 G59.3", "coordinate system"),
    ("G61 G61.1 G64", "path control"), ("G96 G97", "spindle speed mode"),
    ("G7 G8", "lathe diameter mode"),
    ("G4 G10 G28 G28.1 G30 G30.1 G52 G53 G92 G92.1 G92.2 G92.3", "non-modal"),
):
    for _n in _names.split():
        _G_GROUP[_n] = _grp

#: G codes refused, with what they are
_REFUSED_G = {
    "G5": "cubic spline", "G5.1": "quadratic spline", "G33": "spindle-synchronized motion",
    "G33.1": "rigid tapping", "G38.2": "probing", "G38.3": "probing", "G38.4": "probing",
    "G38.5": "probing", "G73": "canned cycle", "G74": "canned cycle", "G76": "threading cycle",
    **{f"G{k}": "canned cycle" for k in range(81, 90)},
    "G17.1": "UV plane", "G18.1": "WU plane", "G19.1": "VW plane",
    "G93": "inverse-time feed mode; only G94 units/min", "G95": "feed per revolution; only "
    "G94 units/min", "G10": "setting offsets or tool data", "G28": "move to a stored position",
    "G28.1": "storing a position", "G30": "move to a stored position",
    "G30.1": "storing a position", "G52": "local coordinate offset",
    "G92": "coordinate system offset", "G92.1": "coordinate system offset",
    "G92.2": "coordinate system offset", "G92.3": "coordinate system offset",
    "G43.1": "dynamic tool length offset", "G43.2": "additional tool length offset",
    "G7": "lathe diameter mode", "G8": "lathe radius mode",
}
_CUTTER_COMP = ("G41", "G42", "G41.1", "G42.1")

#: M codes that do not move the tool: what they do, and whether the tool stops there
_M_CODES = {
    0: ("program pause", True), 1: ("optional program pause", True),
    2: ("program end", True), 30: ("program end", True), 60: ("pallet change pause", True),
    3: ("spindle on, clockwise", False), 4: ("spindle on, counter-clockwise", False),
    5: ("spindle stop", False), 6: ("tool change", True), 61: ("set current tool", False),
    7: ("mist coolant on", False), 8: ("flood coolant on", False), 9: ("coolant off", False),
    19: ("spindle orientation", True), 48: ("overrides enabled", False),
    49: ("overrides disabled", False), 50: ("feed override control", False),
    51: ("spindle override control", False), 52: ("adaptive feed control", False),
    53: ("feed stop control", False), 62: ("digital output", False),
    63: ("digital output", False), 64: ("digital output", False), 65: ("digital output", False),
    66: ("wait on input", True), 67: ("analog output", False), 68: ("analog output", False),
}
_M_GROUPS = {0: "stopping", 1: "stopping", 2: "stopping", 30: "stopping", 60: "stopping",
             6: "tool change", 61: "tool change", 3: "spindle", 4: "spindle", 5: "spindle",
             7: "coolant", 8: "flood coolant", 9: "coolant", 48: "override", 49: "override",
             50: "override", 51: "override", 52: "override", 53: "override"}
_REFUSED_M = {70: "save modal state", 71: "invalidate modal state",
              72: "restore modal state", 73: "save and autorestore modal state",
              98: "subroutine call", 99: "subroutine return"}


class _Notes:
    """Warnings, aggregated per kind with every line it occurred on, in first-seen order."""

    def __init__(self) -> None:
        self._items: dict[Any, tuple[str, list[int] | None]] = {}

    def add(self, key: Any, line: int, message: str) -> None:
        if key not in self._items:
            self._items[key] = (message, [])
        lines = self._items[key][1]
        assert lines is not None  # a key of add's, never an append's ("raw", n)
        lines.append(line)

    def append(self, text: str) -> None:
        """A warning of its own (already naming its line)."""
        self._items[("raw", len(self._items))] = (text, None)

    def render(self) -> list[str]:
        out = []
        for message, lines in self._items.values():
            if lines is None:
                out.append(message)
            elif len(lines) == 1:
                out.append(f"line {lines[0]}: {message}")
            else:
                out.append(f"lines {_line_ranges(lines)}: {message}")
        return out


def _line_ranges(lines: list[int]) -> str:
    """'3, 7-9, 12' for [3, 7, 8, 9, 12]."""
    parts = []
    start = prev = lines[0]
    for ln in lines[1:] + [None]:
        if ln is not None and ln == prev + 1:
            prev = ln
            continue
        parts.append(str(start) if start == prev else f"{start}-{prev}")
        if ln is not None:
            start = prev = ln
    return ", ".join(parts)


@dataclass
class _State:
    pos: np.ndarray = field(default_factory=lambda: np.zeros(3))  # programmed position
    path_pos: np.ndarray = field(default_factory=lambda: np.zeros(3))  # where the path is
    motion: str | None = None  # "G0", "G1", "G2", "G3", "G5.2", "G6.2"
    plane: int = 17
    absolute: bool = True
    arc_absolute: bool = False
    scale: float = 1.0  # mm per program unit
    feed: float | None = None  # mm/s
    control: tuple[str, float | None, float] = ("default", None, 0.0)
    g80_line: int = 0
    ended: int = 0  # line of M2/M30
    lead_dwell: float = 0.0  # dwell before the first move [s]

    @property
    def inch(self) -> bool:
        return self.scale == MM_PER_INCH


def interpret(text: str, *, units: str = "mm",
              cutter_compensation: str = "refuse") -> tuple[list[Move], list[str]]:
    """Run the modal state machine; return the moves (rapids included) and warnings.

    See :func:`_interpret` (which also returns the dwell time before the first move).
    """
    moves, warnings, _ = _interpret(text, units=units, cutter_compensation=cutter_compensation)
    return moves, warnings


def _interpret(text: str, *, units: str = "mm",
               cutter_compensation: str = "refuse") -> tuple[list[Move], list[str], float]:
    """The modal state machine: moves (rapids included), warnings, lead dwell [s].

    Each block is executed in LinuxCNC's order of execution: feed (F), spindle (S),
    tool (T), tool change (M6), spindle and coolant M codes, dwell (G4), plane,
    units, cutter compensation, tool length offset, coordinate system, path
    control, distance modes, then the motion, then the stopping M codes.

    Parameters
    ----------
    text : str
        The program.
    units : {"mm", "inch"}
        Units in force before the first G20/G21.
    cutter_compensation : {"refuse", "ignore"}
        What to do with G41/G42/G41.1/G42.1: refuse (InvalidInputError naming the
        line) or read the programmed path uncompensated, with a warning.
    """
    if units not in ("mm", "inch"):
        raise InvalidInputError(f"units must be 'mm' or 'inch'; got {units!r}")
    if cutter_compensation not in ("refuse", "ignore"):
        raise InvalidInputError(
            f"cutter_compensation must be 'refuse' or 'ignore'; got {cutter_compensation!r}")
    st = _State(scale=MM_PER_INCH if units == "inch" else 1.0)
    moves: list[Move] = []
    notes = _Notes()
    nurbs: dict[str, Any] | None = None  # open G5.2 / G6.2 collection
    g53_lines: list[int] = []

    def stop_here(dwell: float = 0.0, line: int = 0) -> None:
        if moves:
            moves[-1] = replace(moves[-1], stop_after=True, dwell=moves[-1].dwell + dwell,
                                dwell_line=line or moves[-1].dwell_line)
        else:
            st.lead_dwell += dwell

    def add_move(m: Move) -> None:
        moves.append(replace(m, control=st.control))
        st.path_pos = m.end.copy()

    def close_nurbs(at: _Block | None) -> None:
        nonlocal nurbs
        if nurbs is None:
            return
        kind = nurbs["kind"]
        if kind == "G5.2":
            if at is None or not nurbs.get("closed"):
                where = nurbs["block"]
                raise where.error("G5.2 NURBS block is not closed by G5.3")
            m = _g5_move(nurbs, st)
        else:
            m = _g6_move(nurbs, st)
            if "q" in nurbs:
                notes.append(f"line {nurbs['block'].line}: G6.2 Q{nurbs['q']:g} (the "
                             f"controller's interpolation method) does not change the path")
        moves.append(replace(m, control=nurbs["control"]))
        st.pos = np.array(nurbs["programmed"][-1], dtype=float)
        st.path_pos = m.end.copy()
        nurbs = None

    for blk in tokenize(text):
        if blk.after_end or st.ended:
            why = ("after the closing '%'" if blk.after_end else
                   f"after the program end on line {st.ended}")
            notes.append(f"line {blk.line}: the text from here on is {why} and is not read "
                         f"(as in LinuxCNC)")
            break
        letters = [w for w, _ in blk.words]
        for w, v in blk.words:
            if w in _OTHER_AXES:
                raise blk.error(f"unknown word {w}{v:g}: axis {w} is not planned (feedplan plans "
                                f"X, Y and Z only)")
            if w not in _KNOWN_LETTERS:
                raise blk.error(f"unknown word {w}{v:g}")
        for w in set(letters) - {"G", "M"}:
            if letters.count(w) > 1:
                raise blk.error(f"word {w} given twice")
        codes = [_gname(v) for w, v in blk.words if w == "G"]
        groups: dict[str, str] = {}
        for code in codes:
            grp = _G_GROUP.get(code)
            if grp is None:
                raise blk.error(f"unknown G code {code}")
            if code in _REFUSED_G:
                raise blk.error(f"{code} ({_REFUSED_G[code]}) is not supported")
            if code in _CUTTER_COMP and cutter_compensation == "refuse":
                raise blk.error(
                    f"{code} (cutter radius compensation) is not supported: feedplan plans "
                    f"the programmed path and does not apply cutter compensation; post-process "
                    f"with compensation in the CAM (a tool path of the tool centre), or read "
                    f"with cutter_compensation='ignore' to plan the uncompensated path")
            if grp in groups:
                if grp == "motion":
                    raise blk.error(f"two motion codes {groups[grp]} and {code} in one block")
                raise blk.error(f"two codes of the {grp} group, {groups[grp]} and {code}, in "
                                f"one block")
            groups[grp] = code
        mcodes = []
        mgroups: dict[str, int] = {}
        for w, v in blk.words:
            if w != "M":
                continue
            if v != int(v):
                raise blk.error(f"unknown M code M{v:g}")
            m = int(v)
            if m in _REFUSED_M:
                raise blk.error(f"M{m} ({_REFUSED_M[m]}) is not supported")
            if m not in _M_CODES and not 100 <= m <= 199:
                raise blk.error(f"unknown M code M{m}")
            grp = _M_GROUPS.get(m)
            if grp is not None and grp in mgroups:
                raise blk.error(f"two M codes of the {grp} group, M{mgroups[grp]} and M{m}, "
                                f"in one block")
            if grp is not None:
                mgroups[grp] = m
            mcodes.append(m)
        # words that belong to a non-motion code of the block
        consumed: dict[str, str] = {}
        dwell = _consume(blk, consumed, "P", "G4", required=True) if "G4" in codes else None
        g64_p = _consume(blk, consumed, "P", "G64") if "G64" in codes else None
        g64_q = _consume(blk, consumed, "Q", "G64") if "G64" in codes else None
        h_word = _consume(blk, consumed, "H", "G43") if "G43" in codes else None
        comp = next((c for c in codes if c in _CUTTER_COMP), None)
        d_word = _consume(blk, consumed, "D", comp) if comp else None
        for letter, owner in (("H", "G43"), ("D", "G41/G42")):
            if letter in letters and letter not in consumed:
                raise blk.error(f"{letter} word with no {owner} in the block")
        if "G43" in codes and h_word is None:
            raise blk.error("G43 needs an H word (the tool whose length offset applies)")

        # 1. feed rate, spindle speed, tool
        for w, v in blk.words:
            if w == "F":
                if v <= 0:
                    raise blk.error(f"feed F must be > 0; got {v!r}")
                st.feed = v * st.scale / 60.0
            elif w == "S":
                notes.add("S", blk.line, "S (spindle speed) ignored: it does not change the path")
            elif w == "T":
                notes.add("T", blk.line, "T (tool select) ignored: tool geometry is not known")
        # 2. M codes before the motion: tool change, spindle, coolant, outputs
        for m in mcodes:
            what, stops = _M_CODES.get(m, ("user-defined M code", False))
            if m in (0, 1, 2, 30, 60):
                continue  # after the motion
            if m == 6:
                stop_here()
                notes.add("M6", blk.line, "M6 (tool change) ignored: the tool stops there, "
                          "the change itself is not timed")
            else:
                if stops:
                    stop_here()
                notes.add(f"M{m}", blk.line, f"M{m} ({what}) ignored: it does not change the "
                          f"path" + ("; the tool stops there" if stops else ""))
        # 3. dwell
        if dwell is not None:
            if dwell < 0:
                raise blk.error(f"G4 dwell P must be >= 0 seconds; got {dwell!r}")
            stop_here(dwell, blk.line)
        # 4. modal settings
        for code in codes:
            if code in ("G17", "G18", "G19"):
                st.plane = int(code[1:])
            elif code == "G20":
                st.scale = MM_PER_INCH
            elif code == "G21":
                st.scale = 1.0
            elif code == "G40":
                notes.add("G40", blk.line, "G40 (cutter compensation off) ignored: feedplan "
                          "never applies cutter compensation")
            elif code in _CUTTER_COMP:
                notes.add(code, blk.line, f"{code} (cutter compensation) ignored: the "
                          f"programmed path is planned uncompensated"
                          + (f" (D{d_word:g})" if d_word is not None else ""))
            elif code == "G43":
                notes.add(("G43", h_word), blk.line, f"G43 H{h_word:g} (tool length offset) "
                          f"ignored: no tool table, so Z is the programmed Z")
            elif code == "G49":
                notes.add("G49", blk.line, "G49 (cancel tool length offset) ignored: no "
                          "offset is applied")
            elif _G_GROUP[code] == "coordinate system":
                notes.add(code, blk.line, f"{code} (select coordinate system) ignored: work "
                          f"offsets are not known, coordinates are read as given")
            elif code == "G61":
                st.control = ("G61", None, 0.0)
            elif code == "G61.1":
                st.control = ("G61.1", None, 0.0)
            elif code == "G64":
                for letter, val in (("P", g64_p), ("Q", g64_q)):
                    if val is not None and val < 0:
                        raise blk.error(f"G64 {letter} must be >= 0; got {val!r}")
                p = None if not g64_p else g64_p * st.scale
                # LinuxCNC (convert_control_mode): Q defaults to P, and to 0 (off)
                q = (g64_q if g64_q is not None else (g64_p or 0.0)) * st.scale
                st.control = ("G64", p, q)
            elif code == "G90":
                st.absolute = True
            elif code == "G91":
                st.absolute = False
            elif code == "G90.1":
                st.arc_absolute = True
            elif code == "G91.1":
                st.arc_absolute = False
            elif code in ("G96", "G97"):
                notes.add(code, blk.line, f"{code} (spindle speed mode) ignored: it does not "
                          f"change the path")
            elif code in ("G98", "G99"):
                notes.add(code, blk.line, f"{code} (canned cycle return level) ignored: no "
                          f"canned cycles are read")
            elif code == "G80":
                st.motion = None
                st.g80_line = blk.line
        motion_here: str | None = next((c for c in codes if _G_GROUP[c] == "motion"
                                        and c != "G80"), None)
        if "G53" in codes:
            mode = motion_here or st.motion
            if mode not in ("G0", "G1"):
                raise blk.error("G53 (machine coordinates) needs G0 or G1 in force")
            g53_lines.append(blk.line)
        geometric = [w for w in letters if w not in _ALWAYS_OK and w not in consumed]

        # 5. motion: NURBS collections
        if nurbs is not None:
            if motion_here == "G5.3":
                if nurbs["kind"] != "G5.2":
                    raise blk.error("G5.3 without an open G5.2 NURBS block")
                nurbs["closed"] = True
                nurbs["close_block"] = blk
                close_nurbs(blk)
                st.motion = None
                geometric = []
                motion_here = None
            elif motion_here in (None, nurbs["kind"]) and (geometric or motion_here):
                _nurbs_add(nurbs, blk, st)
                geometric = []
                motion_here = None
            elif motion_here is None and not geometric:
                pass
            else:
                if nurbs["kind"] == "G5.2":
                    raise blk.error("G5.2 NURBS block is not closed by G5.3 before this block")
                close_nurbs(blk)
        if motion_here == "G5.3":
            raise blk.error("G5.3 without an open G5.2 NURBS block")
        if motion_here in ("G5.2", "G6.2"):
            if st.plane not in _PLANES:
                raise blk.error("NURBS needs plane G17, G18 or G19")
            nurbs = {"kind": motion_here, "block": blk, "plane": st.plane, "points": [],
                     "programmed": [], "weights": [], "knots": [], "order": None,
                     "feed": st.feed, "start": st.pos.copy(), "path_start": st.path_pos.copy(),
                     "warnings": notes, "control": st.control}
            if motion_here == "G5.2":
                nurbs["order"] = 3
            _nurbs_add(nurbs, blk, st, first=True)
            st.motion = motion_here
            geometric = []
        else:
            if motion_here is not None:
                st.motion = motion_here
            if geometric:
                mode = st.motion
                if mode is None:
                    words = "".join(sorted(set(geometric)))
                    if st.g80_line:
                        raise blk.error(f"words {words} with no motion mode in force (G80 on "
                                        f"line {st.g80_line} cancelled it; give G0, G1, G2 "
                                        f"or G3)")
                    raise blk.error(f"words {words} with no motion mode in force")
                if mode in ("G5.2", "G6.2"):
                    raise blk.error(f"{mode} control point outside a NURBS block")
                kind = {"G0": "rapid", "G1": "line", "G2": "arc", "G3": "arc"}[mode]
                bad = [w for w in geometric if w not in _MOTION_WORDS[kind]]
                if bad:
                    raise blk.error(f"unknown word {bad[0]} in a {mode} motion block")
                has_axis = any(w in _AXIS_WORDS for w in geometric)
                if has_axis or kind == "arc":
                    end = _end_point(blk, st)
                    if kind == "arc":
                        add_move(_arc_move(blk, st, end, clockwise=(mode == "G2")))
                    else:
                        if kind == "line" and st.feed is None:
                            raise blk.error("G1 feed move with no feed rate F set")
                        add_move(Move(kind, blk.line, blk.text, st.path_pos.copy(), end,
                                      None if kind == "rapid" else st.feed))
                    st.pos = end
        # 6. stopping M codes
        for m in mcodes:
            if m in (0, 1, 60):
                stop_here()
                notes.add(f"M{m}", blk.line, f"M{m} ({_M_CODES[m][0]}): the tool stops there; "
                          f"the pause itself is not timed")
            elif m in (2, 30):
                close_nurbs(blk)
                stop_here()
                st.ended = blk.line
    if nurbs is not None:
        close_nurbs(None)
    if g53_lines:
        others = (f" (and on {len(g53_lines) - 1} more line(s): {_line_ranges(g53_lines[1:])})"
                  if len(g53_lines) > 1 else "")
        notes.append(f"line {g53_lines[0]}: G53 (machine coordinates): no machine offset is "
                     f"known, the move is read in the current coordinates{others}")
    if st.lead_dwell:
        notes.append(f"a dwell of {st.lead_dwell:g} s before the first move is counted in "
                     f"the dwell time")
    return moves, notes.render(), st.lead_dwell


def _consume(blk: _Block, consumed: dict[str, str], letter: str, code: str,
             required: bool = False) -> float | None:
    """The value of ``letter`` as an argument of ``code`` (G4 P, G64 P Q, G43 H, ...),
    which the motion of the block then does not see; one owner per word."""
    if letter not in (w for w, _ in blk.words):
        if required:
            raise blk.error(f"{code} needs a {letter} word")
        return None
    if letter in consumed:
        raise blk.error(f"word {letter} used by both {consumed[letter]} and {code}")
    consumed[letter] = code
    return _word(blk, letter)


def _gname(g: float) -> str:
    return f"G{g:.1f}".rstrip("0").rstrip(".") if g != int(g) else f"G{int(g)}"


def _word(blk: _Block, letter: str) -> float | None:
    vals = [v for w, v in blk.words if w == letter]
    if len(vals) > 1:
        raise blk.error(f"word {letter} given twice")
    return vals[0] if vals else None


def _end_point(blk: _Block, st: _State) -> np.ndarray:
    """Programmed end point: axis words in the current distance mode, from the
    programmed position (not the path's, which an arc may have moved by round-off)."""
    end = st.pos.copy()
    for k, letter in enumerate(_AXIS_WORDS):
        v = _word(blk, letter)
        if v is not None:
            end[k] = v * st.scale if st.absolute else st.pos[k] + v * st.scale
    return end


def _wrap(a: float) -> float:
    """a wrapped to (-pi, pi]."""
    return a - 2 * math.pi * math.ceil((a - math.pi) / (2 * math.pi))


def _arc_move(blk: _Block, st: _State, end: np.ndarray, clockwise: bool) -> Move:
    """An arc block, checked as LinuxCNC's arc_data_ijk / arc_data_r check it.

    The centre comes from the programmed start (``st.pos``); the path starts where
    the previous move ended (``st.path_pos``, equal to the programmed start up to an
    earlier arc's round-off), keeps that start radius and ends on its circle at the
    programmed end's angle, so the next block starts exactly where this one ends.
    """
    if st.feed is None:
        raise blk.error("arc feed move with no feed rate F set")
    a, b, c = _PLANES[st.plane]
    start = st.path_pos.copy()
    prog = st.pos
    unit = "inch" if st.inch else "mm"
    center_tol = (ARC_CENTER_TOL_INCH if st.inch else ARC_CENTER_TOL_MM) * st.scale
    radius_tol = (ARC_RADIUS_TOL_INCH if st.inch else ARC_RADIUS_TOL_MM) * st.scale
    code = "G2" if clockwise else "G3"
    r_word = _word(blk, "R")
    offs = {k: _word(blk, _OFFSET_WORDS[k]) for k in range(3)}
    allowed = {a, b}
    given = {k for k, v in offs.items() if v is not None}
    turns_word = _word(blk, "P")
    turns = 1 if turns_word is None else turns_word
    if turns != int(turns) or turns < 1:
        raise blk.error(f"arc turns P must be an integer >= 1; got {turns_word!r}")
    turns = int(turns)
    if r_word is not None and given:
        raise blk.error("arc with both R and I/J/K (mixed radius and centre format)")
    if r_word is None and not given:
        raise blk.error(f"missing arc centre: {code} needs I/J/K offsets or R in plane "
                        f"G{st.plane}")
    if given - allowed:
        bad = _OFFSET_WORDS[sorted(given - allowed)[0]]
        raise blk.error(f"offset {bad} is not in plane G{st.plane}")
    pa = np.array([prog[a], prog[b]])
    pb = np.array([end[a], end[b]])
    if r_word is not None:
        R = r_word * st.scale
        if R == 0:
            raise blk.error("zero-radius arc: R0")
        chord = pb - pa
        d = float(np.linalg.norm(chord))
        if d <= MIN_MOVE_LENGTH:
            raise blk.error("R-format arc whose end point equals its start point (the "
                            "centre is undefined; use I/J/K for a full circle)")
        half = d / 2
        if half - abs(R) > radius_tol:
            raise blk.error(f"inconsistent R: |R| = {abs(R):.6g} mm is less than half the "
                            f"chord {half:.6g} mm by more than LinuxCNC's "
                            f"{radius_tol:.4g} mm (the end point is out of reach)")
        h = math.sqrt(max(R * R - half * half, 0.0))
        mid = (pa + pb) / 2
        left = np.array([-chord[1], chord[0]]) / d
        # G3 (ccw) with R > 0: centre left of the chord; G2: right; R < 0 flips
        side = (1.0 if not clockwise else -1.0) * (1.0 if R > 0 else -1.0)
        cen = mid + side * h * left
    else:
        if st.arc_absolute:
            missing = [_OFFSET_WORDS[k] for k in (a, b) if offs[k] is None]
            if missing:
                raise blk.error(f"missing arc centre: {missing[0]} word is required in "
                                f"absolute arc centre mode G90.1")
            oa, ob = offs[a], offs[b]
            assert oa is not None and ob is not None  # none missing (checked above)
            cen = np.array([oa * st.scale, ob * st.scale])
        else:
            cen = pa + np.array([(offs[a] or 0.0) * st.scale, (offs[b] or 0.0) * st.scale])
    r1 = float(np.linalg.norm(pa - cen))
    r2 = float(np.linalg.norm(pb - cen))
    if r1 < radius_tol or r2 < radius_tol:
        raise blk.error(f"zero-radius arc: radius to start {r1:.6g} mm, to end {r2:.6g} mm "
                        f"(LinuxCNC's zero radius is below {radius_tol:.4g} mm)")
    dr = abs(r2 - r1)
    if dr > center_tol or dr > ARC_CENTER_REL_TOL * max(r1, r2):
        raise blk.error(f"radius to end of arc {r2:.6g} mm differs from radius to start "
                        f"{r1:.6g} mm by {dr:.3g} mm; LinuxCNC allows {center_tol:.4g} mm in "
                        f"{unit} programs ({'G20' if st.inch else 'G21'}) and "
                        f"{ARC_CENTER_REL_TOL:.1%} of the radius")
    th0 = math.atan2(pa[1] - cen[1], pa[0] - cen[0])
    th1 = math.atan2(pb[1] - cen[1], pb[0] - cen[0])
    sweep = th1 - th0
    full = float(np.linalg.norm(pb - pa)) <= 1e-12 * max(1.0, r1)
    if clockwise:
        sweep = sweep % (-2 * math.pi) if not full else -2 * math.pi
        if sweep == 0.0:
            sweep = -2 * math.pi
        sweep -= 2 * math.pi * (turns - 1)
    else:
        sweep = sweep % (2 * math.pi) if not full else 2 * math.pi
        if sweep == 0.0:
            sweep = 2 * math.pi
        sweep += 2 * math.pi * (turns - 1)
    # the path: from where the tool is, at its radius about the programmed centre,
    # through the same end angle
    ps = np.array([start[a], start[b]])
    rs = float(np.linalg.norm(ps - cen))
    ths = math.atan2(ps[1] - cen[1], ps[0] - cen[0])
    sweep += _wrap(th0 - ths)
    center = start.copy()
    center[a], center[b] = cen
    # the end exactly as the Helix evaluates it (theta = a0 + dtheta, R cos + c)
    n_turns = sweep / (2 * math.pi)
    th_end = ths + 2.0 * np.pi * n_turns
    out = end.copy()
    out[a] = rs * math.cos(th_end) + cen[0]
    out[b] = rs * math.sin(th_end) + cen[1]
    pitch = (end[c] - start[c]) / n_turns
    out[c] = pitch * n_turns + start[c]
    if float(np.max(np.abs(out - end))) <= ARC_END_SNAP:
        out = end.copy()  # on its circle up to round-off: keep the programmed digits
    return Move("arc", blk.line, blk.text, start, out, st.feed, _PLANE_NAMES[st.plane],
                center, rs, ths, sweep)


def _nurbs_add(nurbs: dict[str, Any], blk: _Block, st: _State, first: bool = False) -> None:
    a, b, _ = _PLANES[nurbs["plane"]]
    la, lb = _AXIS_WORDS[a], _AXIS_WORDS[b]
    letters = {w for w, _ in blk.words}
    allowed = {"G5.2": {la, lb, "P", "L"}, "G6.2": {la, lb, "P", "Q", "R", "K"}}[nurbs["kind"]]
    bad = sorted(letters - allowed - _ALWAYS_OK)
    if bad:
        raise blk.error(f"unknown word {bad[0]} in a {nurbs['kind']} NURBS block in plane "
                        f"G{nurbs['plane']} (control point words are {la} and {lb})")
    va, vb = _word(blk, la), _word(blk, lb)
    if (va is None) != (vb is None):
        raise blk.error(f"a NURBS control point needs both {la} and {lb}")
    has_pt = va is not None
    if has_pt:
        assert va is not None and vb is not None  # both or neither (checked above)
        p = st.pos.copy() if not nurbs["points"] else nurbs["programmed"][-1].copy()
        if st.absolute:
            p[a], p[b] = va * st.scale, vb * st.scale
        else:
            p[a] += va * st.scale
            p[b] += vb * st.scale
    if nurbs["kind"] == "G5.2":
        P = _word(blk, "P")
        L = _word(blk, "L")
        if L is not None:
            if L != int(L) or L < 2:
                raise blk.error(f"NURBS order L must be an integer >= 2; got {L!r}")
            if L > 3:
                nurbs["order"] = int(L)
        if P is not None and P <= 0:
            raise blk.error(f"NURBS weight P must be > 0; got {P!r}")
        if first:
            nurbs["points"].append(st.path_pos.copy())
            nurbs["programmed"].append(st.pos.copy())
            nurbs["weights"].append(P if (P is not None and not has_pt) else 1.0)
            if has_pt:
                nurbs["points"].append(p)
                nurbs["programmed"].append(p)
                nurbs["weights"].append(1.0 if P is None else P)
        else:
            if not has_pt:
                if P is not None or L is not None:
                    raise blk.error("P without a control point is only allowed on the "
                                    "opening G5.2 block")
                return
            nurbs["points"].append(p)
            nurbs["programmed"].append(p)
            nurbs["weights"].append(1.0 if P is None else P)
        return
    # G6.2
    P = _word(blk, "P")
    if P is not None:
        if P != int(P) or P < 2:
            raise blk.error(f"G6.2 order P must be an integer >= 2; got {P!r}")
        if nurbs["order"] is not None and int(P) != nurbs["order"]:
            raise blk.error(f"G6.2 order P changed inside the NURBS from {nurbs['order']}")
        nurbs["order"] = int(P)
    Q = _word(blk, "Q")
    if Q is not None:
        nurbs["q"] = Q
    K = _word(blk, "K")
    R = _word(blk, "R")
    if K is None:
        raise blk.error("bad knots: every G6.2 block needs a knot K")
    if has_pt:
        if nurbs.get("knots_only"):
            raise blk.error("bad knots: a G6.2 control point after the trailing knot blocks")
        if R is not None and R <= 0:
            raise blk.error(f"G6.2 weight R must be > 0; got {R!r}")
        nurbs["points"].append(p)
        nurbs["programmed"].append(p)
        nurbs["weights"].append(1.0 if R is None else R)
    else:
        if R is not None:
            raise blk.error("G6.2 weight R without a control point")
        nurbs["knots_only"] = True
    nurbs["knots"].append(K)


def _check_knots(blk: _Block, knots: np.ndarray, n_points: int, order: int) -> None:
    if n_points < order:
        raise blk.error(f"NURBS has {n_points} control points, fewer than its order {order}")
    if len(knots) != n_points + order:
        raise blk.error(f"bad knots: {len(knots)} knots for {n_points} control points of "
                        f"order {order} (need {n_points + order})")
    if np.any(np.diff(knots) < 0):
        i = int(np.argmax(np.diff(knots) < 0))
        raise blk.error(f"bad knots: knot {i + 1} = {float(knots[i + 1])!r} is less than "
                        f"knot {i} = {float(knots[i])!r} (knots must not decrease)")
    if knots[-1] <= knots[0]:
        raise blk.error("bad knots: the knot vector spans an empty interval")
    p = order - 1
    if np.any(knots[:order] != knots[0]) or np.any(knots[-order:] != knots[-1]):
        raise blk.error(f"bad knots: the first and last {order} knots must be equal (clamped "
                        f"ends, so the curve starts and ends at its end control points)")
    inner = knots[order:-order]
    if inner.size:
        _, counts = np.unique(inner, return_counts=True)
        if counts.max() > p:
            raise blk.error(f"bad knots: an interior knot repeats {counts.max()} times, more "
                            f"than the degree {p} (the curve would break)")


def _g5_move(nurbs: dict[str, Any], st: _State) -> Move:
    blk = nurbs["close_block"]
    order = nurbs["order"]
    pts = np.array(nurbs["points"])
    wts = np.array(nurbs["weights"], float)
    # a control point repeating the previous one (common: the opening block restates
    # the current position, which is already the first control point) makes the
    # parameter speed vanish there; it is dropped, with a warning
    keep = np.ones(len(pts), bool)
    keep[1:] = np.linalg.norm(np.diff(pts, axis=0), axis=1) > MIN_MOVE_LENGTH
    if not keep.all():
        nurbs["warnings"].append(
            f"line {nurbs['block'].line}: {int((~keep).sum())} repeated NURBS control "
            f"point(s) dropped (a repeated point gives zero speed)")
        pts, wts = pts[keep], wts[keep]
    n = len(pts) - 1
    if len(pts) < order:
        raise blk.error(f"NURBS has {len(pts)} control points, fewer than its order L = {order}")
    knots = np.array([0.0 if i < order else (i - order + 1 if i <= n else n - order + 2)
                      for i in range(n + order + 1)], dtype=float)
    _check_knots(blk, knots, len(pts), order)
    return Move("nurbs", blk.line, blk.text, pts[0].copy(), pts[-1].copy(), nurbs["feed"],
                _PLANE_NAMES[nurbs["plane"]], control_points=pts,
                weights=wts, knots=knots, degree=order - 1)


def _g6_move(nurbs: dict[str, Any], st: _State) -> Move:
    blk = nurbs["block"]
    order = nurbs["order"]
    if order is None:
        raise blk.error("G6.2 NURBS without its order P")
    pts = np.array(nurbs["points"])
    knots = np.array(nurbs["knots"], dtype=float)
    if len(pts) == 0:
        raise blk.error("G6.2 NURBS without control points")
    _check_knots(blk, knots, len(pts), order)
    if np.linalg.norm(pts[0] - nurbs["start"]) > 1e-9 * max(1.0, np.abs(pts[0]).max()):
        raise blk.error(f"the first G6.2 control point {pts[0].tolist()} is not the current "
                        f"position {nurbs['start'].tolist()}")
    pts[0] = nurbs["path_start"]  # where the previous move ended (continuity)
    return Move("nurbs", blk.line, blk.text, pts[0].copy(), pts[-1].copy(), nurbs["feed"],
                _PLANE_NAMES[nurbs["plane"]], control_points=pts,
                weights=np.array(nurbs["weights"], float), knots=knots, degree=order - 1)


# ---------------------------------------------------------------------------- paths
def move_to_path(move: Move) -> Path:
    """The feedplan path of one move (3 axes, mm): Line, Helix or NURBS BSpline."""
    try:
        if move.kind in ("rapid", "line"):
            return Line(move.start, move.end)
        if move.kind == "arc":
            a, b, c = _PLANES[_plane_code(move.plane)]
            turns = move.sweep / (2 * math.pi)
            pitch = (move.end[c] - move.start[c]) / turns
            return Helix(move.center, move.radius, pitch, turns, move.start_angle, move.plane)
        return BSpline(move.control_points, move.degree, move.knots, move.weights)
    except InvalidInputError as exc:
        raise InvalidInputError(f"G-code line {move.line}: {exc}: {move.text.strip()!r}") from None


def _naive_cam_merge(moves: list[Move]) -> tuple[list[Move], int]:
    """Merge runs of G1 moves lying within their G64 Q of one straight line.

    LinuxCNC's naive CAM detector: consecutive G1 moves (same feed, no stop between)
    whose intermediate end points all lie within the naive CAM tolerance Q of the
    segment from the run's start to its end become that one segment. Greedy: a run
    grows while every intermediate point stays within Q; at most
    ``NAIVE_CAM_MAX_RUN`` blocks. Returns the moves and how many were merged away.
    """
    out: list[Move] = []
    merged = 0
    i, n = 0, len(moves)
    while i < n:
        m = moves[i]
        q = m.control[2] if m.control[0] == "G64" else 0.0
        if m.kind != "line" or q <= 0 or m.stop_after:
            out.append(m)
            i += 1
            continue
        pts = [m.start, m.end]
        j = i
        while j + 1 < n and j - i + 1 < NAIVE_CAM_MAX_RUN:
            nx = moves[j + 1]
            if (nx.kind != "line" or moves[j].stop_after or nx.feed != m.feed
                    or nx.control[0] != "G64" or nx.control[2] <= 0):
                break
            P = np.array(pts[1:] + [nx.end])
            a, b = pts[0], nx.end
            ab = b - a
            L2 = float(ab @ ab)
            t = np.zeros(len(P) - 1) if L2 == 0 else np.clip((P[:-1] - a) @ ab / L2, 0, 1)
            dev = np.linalg.norm(P[:-1] - a - t[:, None] * ab, axis=1)
            if float(dev.max()) > min(q, nx.control[2]):
                break
            pts.append(nx.end)
            j += 1
        if j == i or float(np.linalg.norm(moves[j].end - m.start)) <= MIN_MOVE_LENGTH:
            out.append(m)
            i += 1
            continue
        out.append(replace(moves[j], start=m.start, first_line=m.line))
        merged += j - i
        i = j + 1
    return out, merged


def _drop_zero_moves(moves: list[Move], notes: list[str]) -> list[Move]:
    """Drop moves of (almost) zero length, keeping the chain exactly continuous and
    moving a stop or dwell at their end onto the move before."""
    keep: list[Move] = []
    skipped: list[int] = []
    for k, m in enumerate(moves):
        if (m.kind in ("rapid", "line")
                and float(np.linalg.norm(m.end - m.start)) <= MIN_MOVE_LENGTH):
            if m.kind == "line":
                skipped.append(m.line)
            if keep and (m.stop_after or m.dwell):
                keep[-1] = replace(keep[-1], stop_after=True, dwell=keep[-1].dwell + m.dwell,
                                   dwell_line=m.dwell_line or keep[-1].dwell_line)
            if k + 1 < len(moves) and moves[k + 1].kind in ("rapid", "line"):
                moves[k + 1] = replace(moves[k + 1], start=m.start)
            elif keep and keep[-1].kind in ("rapid", "line"):
                keep[-1] = replace(keep[-1], end=m.end)
            continue
        keep.append(m)
    if skipped:
        where = f"line {skipped[0]}" if len(skipped) == 1 else f"lines {_line_ranges(skipped)}"
        notes.append(f"{where}: zero-length G1 move skipped")
    return keep


def _piece_text(m: Move) -> str:
    text = m.text.strip()
    if m.first_line:
        return (f"lines {m.first_line}-{m.line}, merged by the naive CAM detector "
                f"(G64 Q{m.control[2]:g} mm): {text}")
    return text


class GcodeProgram(Composite):
    """A whole G-code program as one :class:`Composite` (rapids included).

    Every move of the program is a piece, in program order, so that a plan over it
    is one time line. Rapid (G0) pieces have no feed cap (they run at the machine's
    feed bound) and both of their ends are stops, so each cutting pass is planned
    on its own, from rest to rest. Inside a pass the stops are the joints that are
    not C^2, the ends of G61.1 moves, dwells (G4), pauses (M0, M1, M60) and tool
    changes (M6).

    Attributes
    ----------
    warnings : list of str
        Ignored codes and words, with their line numbers.
    lines : list of int
        Source line of each piece (0 for blend transitions).
    piece_lines : tuple of int
        Source line of each piece: the block that ends the piece; for a blend
        transition, the block whose end it rounds; for a run merged by the naive CAM
        detector, its last block (``piece_text`` names the first).
    piece_text : tuple of str
        The text of that block (stripped), or what the transition or run is.
    line_text : dict of int to str
        The text of every source line that holds a block.
    kinds : list of str
        ``"rapid"``, ``"line"``, ``"arc"``, ``"nurbs"`` or ``"blend"`` per piece.
    passes : list of tuple of int
        (first piece, last piece + 1) of each cutting pass (feed moves between rapids).
    feed_cap : list of float or None [mm/s]
        Per piece: the block's F word (None for rapids).
    path_control : tuple of (str, float or None, float)
        Per piece: the path-control mode (mode, P [mm], Q [mm]) for the joint at its
        end, after the ``blend`` / ``exact_stop`` overrides (see :class:`Move`).
    dwells : tuple of (float, float, int)
        (u, seconds, source line) of every G4 dwell; u = 0 for dwells before the
        first move.
    dwell_time : float [s]
        Sum of the dwells: add it to a plan's time for the cycle time.
    n_merged : int
        G1 blocks merged away by the naive CAM detector (G64 Q).
    blend : float or None [mm]
        The ``blend`` override the program was read with.
    source : tuple of str
        The program text, one string per source line (``lines`` index it from 1);
        empty when the program was not built by :func:`read_gcode`.
    """

    source: tuple[str, ...] = ()

    def __init__(self, pieces: list[Path], feed_cap: list[float | None], kinds: list[str],
                 lines: list[int], warnings: list[str], blend: float | None = None, *,
                 stop_after: Any = (), dwells: Any = (), piece_lines: Any = None,
                 piece_text: Any = None, line_text: Any = None, path_control: Any = None,
                 n_merged: int = 0):
        super().__init__(pieces, feed_cap=feed_cap)
        self.kinds = list(kinds)
        self.lines = list(lines)
        self.warnings = list(warnings)
        self.blend = blend
        n = self.n_pieces
        self.piece_lines = tuple(self.lines if piece_lines is None else piece_lines)
        self.piece_text = tuple([""] * n if piece_text is None else piece_text)
        self.line_text = dict(line_text or {})
        self.path_control = tuple([("default", None, 0.0)] * n if path_control is None
                                  else path_control)
        self.dwells = tuple(dwells)
        self.dwell_time = float(sum(d[1] for d in self.dwells))
        self.n_merged = int(n_merged)
        passes: list[tuple[int, int]] = []
        start = None
        for i, k in enumerate(self.kinds + ["rapid"]):
            if k != "rapid" and start is None:
                start = i
            elif k == "rapid" and start is not None:
                passes.append((start, i))
                start = None
        self.passes = passes
        stops = set(self._stops)
        stops.difference_update(self._smooth_blend_joints())
        for i, k in enumerate(self.kinds):
            if k == "rapid":
                stops.update(float(x) for x in self.piece_ranges[i])
        for i in stop_after:
            stops.add(float(self.piece_ranges[i, 1]))
        self._stops = tuple(sorted(s for s in stops if 0.0 < s < 1.0))

    def _smooth_blend_joints(self) -> set[float]:
        """Joints next to a blend transition that are C^2 at the transition's scale.

        The transitions are C^2 by construction, but the composite judges a joint
        against the whole program's length: for a transition of length L_b in a
        program of length L, round-off in its r'' (about eps |P|) is magnified by
        (L / L_b)^2 in the combined parameter and can exceed that tolerance. Here the
        jump is judged in the shorter piece's own parameter instead (derivatives
        times its width^k, length floor its own length).
        """
        out = set()
        for j in self.joints:
            i = j.index
            if not j.stop or "blend" not in (self.kinds[i - 1], self.kinds[i]):
                continue
            w = min(self._width[i - 1], self._width[i])
            k = np.arange(4)[:, None]
            left = self.pieces[i - 1].derivatives(1.0, side="left") * (w / self._width[i - 1]) ** k
            right = self.pieces[i].derivatives(0.0, side="right") * (w / self._width[i]) ** k
            scale = min(self._lengths[i - 1], self._lengths[i])
            if continuity_order(left, right, scale) >= 2:
                out.add(j.u)
        return out

    def __repr__(self) -> str:
        return (f"GcodeProgram({self.n_pieces} pieces, {len(self.passes)} cutting passes, "
                f"{len(self.stops)} stops, {len(self.warnings)} warnings)")


def read_gcode(text_or_file: Any, *, blend: float | None = None, exact_stop: bool = False,
               units: str = "mm", cutter_compensation: str = "refuse") -> GcodeProgram:
    """Read a G-code program into a :class:`GcodeProgram` (a Composite) [mm].

    Parameters
    ----------
    text_or_file : str, os.PathLike or file object
        Program text (a string holding a newline or a G word), a file path, or an
        open text file.
    blend : float [mm] or None
        Overrides the program's path control: every joint inside a cutting pass is
        treated as under ``G64 P<blend>`` (a joint that is not C^2 is replaced by a C^2
        transition within ``blend`` of it, see :mod:`feedplan.blend`). The program's
        own G64 Q (naive CAM merging) still applies where it is given. By default the
        program's G61 / G61.1 / G64 P Q decide, joint by joint.
    exact_stop : bool
        Force G61 (exact path) behaviour: no blending, no merging; every joint that
        is not C^2 is a stop (G61.1 blocks keep stopping at every joint).
    units : {"mm", "inch"}
        Units before the first G20/G21.
    cutter_compensation : {"refuse", "ignore"}
        G41/G42: refuse (the default), or plan the programmed (uncompensated) path.

    Raises
    ------
    InvalidInputError
        A malformed or unsupported block: the message names the line number and
        gives its text; ``blend`` and ``exact_stop`` together.
    """
    if blend is not None:
        blend = as_positive_float("blend tolerance [mm]", blend)
        if exact_stop:
            raise InvalidInputError("read_gcode: give blend= or exact_stop=True, not both "
                                    "(blend rounds the joints, exact_stop stops at them)")
    text = _read_text(text_or_file)
    moves, warnings, lead_dwell = _interpret(text, units=units,
                                             cutter_compensation=cutter_compensation)
    if exact_stop:
        moves = [m if m.control[0] == "G61.1" else replace(m, control=("G61", None, 0.0))
                 for m in moves]
    elif blend is not None:
        moves = [replace(m, control=("G64", blend, m.control[2] if m.control[0] == "G64"
                                     else 0.0)) for m in moves]
    moves = _drop_zero_moves(moves, warnings)
    moves, n_merged = _naive_cam_merge(moves)
    if not any(m.is_feed for m in moves):
        raise InvalidInputError("G-code program has no feed moves (G1, G2, G3, NURBS) to plan")
    pieces = [move_to_path(m) for m in moves]
    caps = [m.feed if m.is_feed else None for m in moves]
    kinds = [m.kind for m in moves]
    lines = [m.line for m in moves]
    # joint i (between piece i - 1 and i) follows piece i - 1's path control
    tols: list[float | None] = [None] * len(moves)
    for i in range(1, len(moves)):
        mode, p, _ = moves[i - 1].control
        if mode == "G64" and not moves[i - 1].stop_after:
            tols[i] = p if p else G64_DEFAULT_TOLERANCE
    if any(t is not None for t in tols):
        pieces, caps, kinds, lines = blend_joints(pieces, caps, kinds, lines, tols)
    # map the moves onto the pieces (transitions of kind "blend" are interleaved)
    index = [j for j, k in enumerate(kinds) if k != "blend"]
    piece_lines = list(lines)
    piece_text = [""] * len(kinds)
    control: list[Any] = [None] * len(kinds)
    for m, j in zip(moves, index, strict=True):
        piece_text[j] = _piece_text(m)
        control[j] = m.control
    where = {j: k for k, j in enumerate(index)}
    for j, k in enumerate(kinds):
        if k == "blend":
            m = moves[where[j + 1] - 1]
            piece_lines[j] = m.line
            tol = m.control[1] or G64_DEFAULT_TOLERANCE
            piece_text[j] = (f"blend within {tol:g} mm of the end of line {m.line} "
                             f"(G64 P): {m.text.strip()}")
            control[j] = m.control
    stop_after = [index[k] for k, m in enumerate(moves)
                  if m.stop_after or m.control[0] == "G61.1"]
    prog = GcodeProgram(pieces, caps, kinds, lines, warnings, blend,
                        stop_after=stop_after, piece_lines=piece_lines, piece_text=piece_text,
                        line_text={}, path_control=control, n_merged=n_merged)
    dwells = [(0.0, lead_dwell, 0)] if lead_dwell else []
    dwells += [(float(prog.piece_ranges[index[k], 1]), m.dwell, m.dwell_line)
               for k, m in enumerate(moves) if m.dwell_line]
    prog.dwells = tuple(dwells)
    prog.dwell_time = float(sum(d[1] for d in dwells))
    prog.line_text = {b.line: b.text.strip() for b in tokenize(text)}
    prog.source = tuple(text.splitlines())  # for messages naming a block's text
    return prog


def _read_text(src: Any) -> str:
    if hasattr(src, "read"):
        data = src.read()
        return _decode(data, getattr(src, "name", "file")) if isinstance(data, bytes) else data
    if isinstance(src, FsPath):
        return _read_file(src)
    if isinstance(src, bytes):
        return _decode(src, "program")
    if isinstance(src, str):
        if "\n" in src or re.search(r"[GgMm]\s*\d", src) and not FsPath(src).suffix:
            return src
        p = FsPath(src)
        if p.suffix.lower() in (".ngc", ".nc", ".gcode", ".tap", ".cnc", ".txt") or p.exists():
            return _read_file(p)
        return src
    raise InvalidInputError(
        f"read_gcode needs program text, a file path or a text file; got {type(src).__name__}"
    )


def _decode(data: bytes, name: Any) -> str:
    """Bytes as text: UTF-8, else Latin-1 (CAM comments); NUL bytes mean a binary file."""
    k = data.find(b"\x00")
    if k >= 0:
        line = data.count(b"\n", 0, k) + 1
        raise InvalidInputError(
            f"G-code line {line}: byte 0x00 in {name}: this is a binary file, not a text "
            f"G-code program")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        return data.decode("latin-1")


def _read_file(p: FsPath) -> str:
    try:
        return _decode(p.read_bytes(), p)
    except FileNotFoundError:
        raise InvalidInputError(f"G-code file not found: {p}") from None


def cutting_passes(program: GcodeProgram) -> list[Composite]:
    """The cutting passes of ``program``: each run of feed moves between rapids.

    Returns
    -------
    list of Composite
        One per pass, with its pieces' feed caps; stops as in the program.
    """
    return [Composite(program.pieces[a:b], feed_cap=program.feed_cap[a:b])
            for a, b in program.passes]
