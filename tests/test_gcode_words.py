"""G-code words as CAM tools write them, each against LinuxCNC's G-code reference.

References (LinuxCNC documentation, docs/src/gcode/g-code.adoc, m-code.adoc,
overview.adoc, and its interpreter src/emc/rs274ngc) are cited per test as
"LinuxCNC G-code ref, <section>". The real programs of ../shared/gcode (next to the
repository; or $FEEDPLAN_SHARED_GCODE) are read in the last tests.
"""

from __future__ import annotations

import math
import os
from pathlib import Path as FsPath

import numpy as np
import pytest

from feedplan.errors import InvalidInputError
from feedplan.gcode import (
    ARC_CENTER_TOL_INCH,
    ARC_CENTER_TOL_MM,
    G64_DEFAULT_TOLERANCE,
    MM_PER_INCH,
    interpret,
    read_gcode,
)


def stops_between(prog, u0: float, u1: float) -> list[float]:
    return [s for s in prog.stops if u0 < s < u1]


def joint_u(prog, i: int) -> float:
    """u of the joint at the start of piece i."""
    return float(prog.piece_ranges[i, 0])


SQUARE = "G1 X10 F600\nX20\nY10\n"  # collinear X10 -> X20, then a 90 degree corner


# --------------------------------------------------------------------------- path control
def test_g61_exact_path_stops_at_corners_not_on_collinear_moves():
    # LinuxCNC G-code ref, G61: "moves will slow or stop as needed to reach every
    # programmed point. If two sequential moves are exactly co-linear movement will
    # not stop."
    prog = read_gcode("G61 G0 X0 Y0\n" + SQUARE)
    assert prog.kinds == ["line", "line", "line"]
    assert joint_u(prog, 1) not in prog.stops  # collinear X10 -> X20
    assert joint_u(prog, 2) in prog.stops  # the corner
    assert prog.path_control[0] == ("G61", None, 0.0)


def test_g61_1_exact_stop_stops_at_every_joint():
    # LinuxCNC G-code ref, G61.1: "the tool will come to a precise stop at the end
    # of each programmed segment"
    prog = read_gcode("G61.1 G0 X0 Y0\n" + SQUARE)
    assert joint_u(prog, 1) in prog.stops and joint_u(prog, 2) in prog.stops


def test_g64_p_blends_the_corner_within_p():
    # LinuxCNC G-code ref, G64: "P - motion blending tolerance": the corner is
    # rounded, the tool keeps moving, and the path stays within P of the corner
    # (Q defaults to P: the collinear X10 and X20 moves are merged into one line)
    prog = read_gcode("G64 P0.05 G0 X0 Y0\n" + SQUARE)
    assert prog.kinds == ["line", "blend", "line"] and prog.n_merged == 1
    b = prog.kinds.index("blend")
    lo, hi = prog.piece_ranges[b]
    assert not stops_between(prog, 0.0, 1.0)
    pts = prog.evaluate(np.linspace(lo, hi, 201))
    assert np.max(np.linalg.norm(pts - [20.0, 0.0, 0.0], axis=1)) <= 0.05 + 1e-12
    assert prog.piece_lines[b] == 3  # the transition rounds the end of line 3 (X20)
    assert "G64 P" in prog.piece_text[b]


@pytest.mark.parametrize("text,control", [
    # LinuxCNC G-code ref, G64: "G64 <P- <Q->>"; interp_convert.cc convert_control_mode:
    # "if no naivecam_tolerance specified use same for both"; plain G64: P and Q 0
    ("G64p.001q.005", ("G64", 0.001, 0.005)),
    ("g64 P0.1", ("G64", 0.1, 0.1)),
    ("G64", ("G64", None, 0.0)),
    ("G20 G64 P0.001 Q0.002", ("G64", 0.001 * MM_PER_INCH, 0.002 * MM_PER_INCH)),
])
def test_g64_words(text, control):
    prog = read_gcode(f"{text}\nG0 X0 Y0\nG1 X1 F60\n")
    mode, p, q = prog.path_control[-1]
    assert mode == control[0] and q == pytest.approx(control[2], rel=1e-12)
    assert (p is None) if control[1] is None else p == pytest.approx(control[1], rel=1e-12)


def test_plain_g64_blends_with_the_documented_default():
    prog = read_gcode("G64 G0 X0 Y0\n" + SQUARE)
    b = prog.kinds.index("blend")
    pts = prog.evaluate(np.linspace(*prog.piece_ranges[b], 201))
    dev = np.max(np.linalg.norm(pts - [20.0, 0.0, 0.0], axis=1))
    assert 0.5 * G64_DEFAULT_TOLERANCE < dev <= G64_DEFAULT_TOLERANCE + 1e-12


def test_g64_q_merges_collinear_g1_runs_as_the_naive_cam_detector():
    # LinuxCNC G-code ref, G64: "Q - naive cam tolerance": consecutive G1 moves whose
    # points lie within Q of a straight line become one move
    rng = np.random.default_rng(3)
    xs = np.linspace(0, 10, 41)[1:]
    ys = np.round(rng.uniform(-0.002, 0.002, xs.size), 4)
    body = "".join(f"G1 X{x:.4f} Y{y:.4f}\n" for x, y in zip(xs, ys, strict=True))
    body = body.replace(f"Y{ys[-1]:.4f}", "Y0.0000")
    merged = read_gcode("G64 P0.01 Q0.005 G0 X0 Y0\nF600\n" + body)
    assert merged.kinds == ["line"] and merged.n_merged == 39
    assert "merged by the naive CAM detector" in merged.piece_text[0]
    # Q below the scatter: nothing merged (the joints are blended within P instead)
    kept = read_gcode("G64 P0.01 Q0.001 G0 X0 Y0\nF600\n" + body)
    assert kept.n_merged < 39 and kept.kinds.count("line") > 1


def test_read_gcode_overrides_blend_and_exact_stop():
    g64 = "G64 P0.05 G0 X0 Y0\n" + SQUARE
    assert "blend" not in read_gcode(g64, exact_stop=True).kinds
    assert joint_u(read_gcode(g64, exact_stop=True), 2) in read_gcode(g64, exact_stop=True).stops
    prog = read_gcode("G61 G0 X0 Y0\n" + SQUARE, blend=0.02)
    b = prog.kinds.index("blend")
    pts = prog.evaluate(np.linspace(*prog.piece_ranges[b], 201))
    assert np.max(np.linalg.norm(pts - [20.0, 0.0, 0.0], axis=1)) <= 0.02 + 1e-12
    with pytest.raises(InvalidInputError, match="not both"):
        read_gcode(g64, blend=0.1, exact_stop=True)


def test_sketchucam_like_circles_have_no_stop_inside_under_g64_p0_01():
    # full circles, each of 12 R-word arcs with end points rounded to 4 decimals (so
    # consecutive arcs have slightly different centres: joints not C^2)
    lines = ["G21 G90 G64 P0.01", "G0 X15 Y10 Z1", "G1 Z-1 F300"]
    r, cx, cy = 5.0, 10.0, 10.0
    for k in range(1, 25):  # two turns
        a = 2 * math.pi * k / 12
        lines.append(f"G3 X{cx + r * math.cos(a):.4f} Y{cy + r * math.sin(a):.4f} R{r:.4f}")
    lines += ["G0 Z1", "M2"]
    prog = read_gcode("\n".join(lines) + "\n")
    arcs = [i for i, k in enumerate(prog.kinds) if k == "arc"]
    assert len(arcs) == 24
    u0, u1 = prog.piece_ranges[arcs[0], 0], prog.piece_ranges[arcs[-1], 1]
    assert stops_between(prog, u0, u1) == []
    assert prog.kinds.count("blend") >= 23


# --------------------------------------------------------------------------- modal words
def test_g43_with_axis_words_moves_z():
    # LinuxCNC G-code ref, "Modal groups"/G43: axis words in a block without a
    # motion code run in the motion mode in force; G43 H1 Z100 moves Z to 100
    prog = read_gcode("G0 X1 Y2\nG43 H1 Z100\nG1 X5 F100\n")
    rapid = prog.pieces[1]
    assert np.allclose(rapid.evaluate(0.0), [1, 2, 0]) and np.allclose(rapid.evaluate(1.0),
                                                                       [1, 2, 100])
    assert any("line 2: G43 H1" in w for w in prog.warnings)


def test_g80_cancels_the_motion_mode_and_axis_words_after_it_are_an_error():
    # LinuxCNC G-code ref, G80: "It is an error if axis words are programmed when
    # G80 is active" (no motion mode)
    prog = read_gcode("G1 X1 F100\nG80\nG0 X2\n")
    assert prog.kinds == ["line", "rapid"]
    with pytest.raises(InvalidInputError, match=r"line 3: words X with no motion mode in "
                                                r"force \(G80 on line 2"):
        read_gcode("G1 X1 F100\nG80\nX2\n")


def test_g53_moves_in_current_coordinates_with_one_warning():
    # LinuxCNC G-code ref, G53: a move in machine coordinates, only with G0/G1; no
    # machine offset is known here, so it is read as a move in the current ones
    prog = read_gcode("G0 G53 Z-10\nG0 X5\nG53 Z-5\nG1 X6 F100\n")
    assert np.allclose(prog.pieces[0].evaluate(1.0), [0, 0, -10])
    w = [x for x in prog.warnings if "G53" in x]
    assert len(w) == 1 and w[0].startswith("line 1: G53") and "1 more line(s): 3" in w[0]
    with pytest.raises(InvalidInputError, match="line 2: G53 .* needs G0 or G1"):
        read_gcode("G1 X1 F100\nG2 G53 X2 I1\n")


def test_coordinate_systems_planes_and_modes_repeated():
    # G54-G59.3 select a work offset (unknown here: listed, coordinates as given);
    # G17-G19 may be repeated; G40 / G49 cancel what is never applied
    text = ("G17 G40 G49 G54\nG17 G0 X0 Y0\nG55 G1 X1 F100\nG59.3\nG18\nG17\nG56 G1 X2\n")
    prog = read_gcode(text)
    joined = "\n".join(prog.warnings)
    for needle in ("line 1: G40", "line 1: G49", "line 1: G54", "line 3: G55", "line 4: G59.3",
                   "line 7: G56"):
        assert needle in joined
    assert np.allclose(prog.pieces[-1].evaluate(1.0), [2, 0, 0])


def test_incremental_mode_continues_from_the_programmed_point():
    # G91: increments from the programmed position (LinuxCNC keeps the programmed
    # end of an arc as the current point even when the arc's radius differs)
    r_err = 0.004  # mm, inside the tolerance
    prog = read_gcode(f"G21 G91 G0 X10 Y0\nG3 X-20 Y0 I-10 J0 F600\nG3 X20 Y{r_err} I10 J0\n"
                      f"G1 X5 Y0\n")
    end = prog.pieces[-1].evaluate(1.0)
    assert np.allclose(end, [15.0, r_err, 0.0], atol=1e-12)


def test_g20_g21_and_units_of_every_word():
    mm = read_gcode("G21 G0 X0 Y0\nG1 X25.4 F60\n")
    inch = read_gcode("G20 G0 X0 Y0\nG1 X1 F2.3622047244094486\n")
    assert mm.length == pytest.approx(inch.length, rel=1e-15)
    assert inch.feed_cap[-1] == pytest.approx(1.0, rel=1e-12)


def test_g4_dwell_is_a_stop_with_its_time_recorded():
    # LinuxCNC G-code ref, G4: "P - seconds to dwell"; pcb2gcode writes G04 P0 so that
    # "G64 should not smooth over this point": a dwell of 0 s still stops
    prog = read_gcode("G64 P0.1 G0 X0 Y0\nG1 X10 F600\nG04 P0\nX20\nY10\nG4 P2.5\nY20\n")
    assert joint_u(prog, 1) in prog.stops  # at the dwell, collinear or not
    assert prog.dwell_time == 2.5
    assert [(s, line) for _, s, line in prog.dwells] == [(0.0, 3), (2.5, 6)]
    with pytest.raises(InvalidInputError, match="line 1: G4 needs a P word"):
        read_gcode("G4\nG1 X1 F10\n")


def test_lexical_forms_n_words_percent_comments_crlf_lower_case_no_spaces():
    text = ("%\r\n(header comment)\r\nN10 g21g90 ; trailing\r\nn20g0x0y0\r\n"
            "N30 G1X10.Y-.5F600(inline)\r\n%\r\nG1 X99\r\n")
    prog = read_gcode(text)
    assert prog.n_pieces == 1
    assert np.allclose(prog.pieces[0].evaluate(1.0), [10, -0.5, 0])
    assert any("line 7:" in w and "after the closing '%'" in w for w in prog.warnings)


def test_tool_spindle_coolant_words_and_program_ends():
    # T, M6, S, M3-M5, M7-M9 do not move the tool: listed with their lines; M6 and
    # M0 stop the tool; M2 / M30 end the program (LinuxCNC M-code ref)
    text = ("T1 M6\nS12000 M3\nM8\nG0 X0 Y0\nG1 X10 F600\nM0\nX20\nM9 M5\nM30\nG1 X40\n")
    prog = read_gcode(text)
    joined = "\n".join(prog.warnings)
    for needle in ("line 1: T (tool", "line 1: M6", "line 2: S", "line 2: M3", "line 3: M8",
                   "line 6: M0", "line 8: M9", "line 8: M5",
                   "line 10: the text from here on is after the program end on line 9"):
        assert needle in joined, needle
    # (the rapid to X0 Y0 has zero length: the program starts there)
    assert joint_u(prog, 1) in prog.stops  # M0 between the two collinear moves
    assert prog.n_pieces == 2  # the G1 X40 after M30 is not read


def test_warnings_list_every_line_compactly():
    prog = read_gcode("G0 X0\n" + "".join(f"G1 X{k} F100 S{1000 + k}\n" for k in range(1, 6)))
    assert "lines 2-6: S (spindle speed) ignored" in "\n".join(prog.warnings)


# --------------------------------------------------------------------------- arcs
@pytest.mark.parametrize("units,tol", [("G21", ARC_CENTER_TOL_MM), ("G20", ARC_CENTER_TOL_INCH)])
def test_arc_end_off_its_circle_by_half_the_tolerance_is_accepted_and_continuous(units, tol):
    # LinuxCNC interp_arc.cc arc_data_ijk: |r_end - r_start| must not exceed
    # CENTER_ARC_RADIUS_TOLERANCE (interp_internal.hh: 2*0.001*sqrt(2) inch,
    # 2*0.01*sqrt(2) mm) nor 0.1 % of the radius
    R = 100.0 if units == "G21" else 4.0  # large enough for the absolute bound to rule
    prog = read_gcode(f"{units} G0 X{R} Y0\nG3 X0 Y{R + tol / 2!r} I{-R} J0 F60\nG1 X-5\n")
    arc, line = prog.kinds.index("arc"), prog.kinds.index("arc") + 1
    left = prog.evaluate(prog.piece_ranges[arc, 1], side="left")
    right = prog.evaluate(prog.piece_ranges[line, 0], side="right")
    assert np.max(np.abs(left - right)) <= 1e-12
    assert np.max(np.abs(prog.pieces[arc].evaluate(1.0) - prog.pieces[line].evaluate(0.0))) \
        <= 1e-12


@pytest.mark.parametrize("units,tol", [("G21", ARC_CENTER_TOL_MM), ("G20", ARC_CENTER_TOL_INCH)])
def test_arc_end_off_its_circle_by_twice_the_tolerance_is_refused(units, tol):
    R = 100.0 if units == "G21" else 4.0
    scale = 1.0 if units == "G21" else MM_PER_INCH
    text = f"{units} G0 X{R} Y0\nG3 X0 Y{R + 2 * tol!r} I{-R} J0 F60\n"
    r1, r2 = R * scale, (R + 2 * tol) * scale
    with pytest.raises(InvalidInputError, match=(
            rf"line 2: radius to end of arc {r2:.6g} mm differs from radius to start "
            rf"{r1:.6g} mm by .* allows {tol * scale:.4g} mm")):
        read_gcode(text)


def test_arc_relative_tolerance_rules_small_arcs():
    # 0.1 % of a 1 mm radius is 0.001 mm, below the absolute 0.028 mm
    read_gcode("G0 X1 Y0\nG3 X0 Y1.0009 I-1 J0 F60\n")
    with pytest.raises(InvalidInputError, match="line 2: radius to end of arc"):
        read_gcode("G0 X1 Y0\nG3 X0 Y1.002 I-1 J0 F60\n")


# --------------------------------------------------------------------------- refused input
@pytest.mark.parametrize("text,line,what", [
    ("G0 X0\nG1 X1 E5 F100\n", 2, "unknown word E5"),
    ("G0 X0\nG12 X1\n", 2, "unknown G code G12"),
    ("G0 X0\nM123.5\n", 2, "unknown M code"),
    ("G0 X0 Y0\nF100\nG2 X10 Y0\n", 3, "missing arc centre: G2 needs I/J/K"),
    ("G0 X0 Y0\nF100\nG2 X0 Y0 I0 J0\n", 3, "zero-radius arc"),
    ("G0 X0 Y0\nF100\nG2 X10 Y0 R0\n", 3, "zero-radius arc: R0"),
    ("G0 X0\nO100 sub\n", 2, "O-word 'O100SUB'"),
    ("G0 X0\nG1 X#1 F100\n", 2, "parameter 'X#1'"),
    ("G0 X0\nG1 X[2*3] F100\n", 2, r"expression 'X\[2\*3\]'"),
    ("G0 X0\nG81 X1 Y1 Z-1 R1 F100\n", 2, r"G81 \(canned cycle\) is not supported"),
    ("G0 X0\nG92 X0\n", 2, r"G92 \(coordinate system offset\)"),
    ("G0 X0\nG41 D1\n", 2, r"G41 \(cutter radius compensation\) is not supported: feedplan "
                           r"plans the programmed path"),
    ("G0 X0\nG42.1 D3\n", 2, r"G42.1 \(cutter radius compensation\)"),
    ("G17 G18\n", 1, "two codes of the plane group"),
    ("G1 X1 H2 F100\n", 1, "H word with no G43"),
    ("G0 X0\nG1 X1 F100\nG1 B20\n", 3, "unknown word B20: axis B"),
])
def test_bad_gcode_names_the_line_and_the_word(text, line, what):
    with pytest.raises(InvalidInputError, match=rf"G-code line {line}: .*{what}"):
        read_gcode(text)


def test_cutter_compensation_can_be_read_uncompensated_on_request():
    prog = read_gcode("G0 X0\nG42 D8\nG1 X1 F100\nG40\n", cutter_compensation="ignore")
    assert any("line 2: G42 (cutter compensation) ignored" in w for w in prog.warnings)


def test_binary_file_is_refused_naming_the_line(tmp_path):
    f = tmp_path / "part.nc"
    f.write_bytes(b"G0 X0\nG1 X1 F100\n\x89PNG\x00\x01\x02")
    with pytest.raises(InvalidInputError, match=r"G-code line 3: byte 0x00 .* binary file"):
        read_gcode(f)
    with pytest.raises(InvalidInputError, match=r"G-code line 2: control character"):
        read_gcode("G0 X0\nG1\x07 X1 F100\n")


# --------------------------------------------------------------------------- real programs
def _shared_gcode() -> FsPath | None:
    env = os.environ.get("FEEDPLAN_SHARED_GCODE")
    here = FsPath(env) if env else FsPath(__file__).resolve().parents[1].parent / "shared" / "gcode"
    return here if here.is_dir() else None


SHARED = _shared_gcode()
PROGRAMS = sorted(p for sub in ("cam", "linuxcnc") for p in (SHARED / sub).glob("*")
                  if p.suffix.lower() in (".ngc", ".nc", ".gcode")) if SHARED else []


def read_as_user(path: FsPath):
    """Read a user's program; one that uses cutter compensation is refused by default
    (naming the line), then read uncompensated on request."""
    try:
        return read_gcode(path), "refuse"
    except InvalidInputError as exc:
        if "cutter radius compensation" not in str(exc):
            raise
        assert str(exc).startswith("G-code line ")
        return read_gcode(path, cutter_compensation="ignore"), "ignore"


@pytest.mark.skipif(SHARED is None, reason="../shared/gcode (the real programs) is not beside "
                                           "the repository; set FEEDPLAN_SHARED_GCODE")
@pytest.mark.parametrize("path", [
    # a program of over 100 kB takes 25 s or more to read (pcb2gcode's: 6,020 pieces)
    pytest.param(p, marks=pytest.mark.slow) if p.stat().st_size > 100_000 else p
    for p in PROGRAMS], ids=[p.name for p in PROGRAMS])
def test_real_program_reads_and_keeps_its_length(path):
    prog, comp = read_as_user(path)
    assert prog.n_pieces >= 1 and len(prog.piece_lines) == prog.n_pieces
    moves, _ = interpret(path.read_text(errors="replace"), cutter_compensation=comp)
    own = 0.0
    # closed forms from the blocks; NURBS by polylines of 2,000 and 4,000 chords and
    # Richardson's step (butterfly's: 2e-8 mm from 8,000 and 16,000 chords, 6e-11 of it)
    for m in moves:
        if m.kind == "nurbs":
            lp = [float(np.sum(np.linalg.norm(np.diff(m.point(np.linspace(0.0, 1.0, n)),
                                                      axis=0), axis=1))) for n in (2001, 4001)]
            own += lp[1] + (lp[1] - lp[0]) / 3
        else:
            own += m.length
    # each blend changes the length by at most 2 tol, each merged joint by 2 Q
    tol = sum(2 * (c[1] or G64_DEFAULT_TOLERANCE)
              for k, c in zip(prog.kinds, prog.path_control, strict=True) if k == "blend")
    q = max((c[2] for c in prog.path_control), default=0.0)
    bound = tol + 2 * q * prog.n_merged + 1e-7 * own
    assert abs(prog.length - own) <= bound, (prog.length, own, bound)
