"""Export formats: CSV, npz, plan JSON, LinuxCNC G-code and the quadratic feed B-spline.

References: round trips must give back the written arrays exactly (17 significant
digits); the G-code is parsed back by a small independent reader below (and by
feedplan.gcode when present); the B-spline error is recomputed here from the plan.
"""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from feedplan import InvalidInputError, gcode, load_plan
from feedplan.export import (
    FeedSpline,
    column_names,
    decimate,
    feed_of_u,
    fit_feed_spline,
    gcode_lines,
    load_samples,
)
from feedplan.sampling import sample
from test_sampling import example1_ca, example1_cj, parabola_s_curve_plan, s_curve_plan

FIELDS = ("t", "u", "position", "velocity", "acceleration", "jerk", "feed")


@pytest.fixture(scope="module")
def samples():
    return sample(parabola_s_curve_plan(), 1e-3)


# ---------------------------------------------------------------- csv / npz
@pytest.mark.parametrize("ext", [".csv", ".npz"])
def test_table_formats_round_trip_exactly(samples, tmp_path, ext):
    f = tmp_path / f"s{ext}"
    samples.save(f)
    back = load_samples(f)
    for name in FIELDS:
        np.testing.assert_array_equal(getattr(back, name), getattr(samples, name), err_msg=name)
    assert back.period == samples.period
    assert back.stop_times == samples.stop_times
    assert back.method == samples.method and back.limits == samples.limits
    assert back.path is None


def test_csv_has_a_header_row_with_units(samples, tmp_path):
    f = tmp_path / "s.csv"
    samples.save(f)
    lines = f.read_text().splitlines()
    assert json.loads(lines[0][2:])["format"] == "feedplan-samples/1"
    assert lines[1] == ("t [s],u [1],x [mm],y [mm],vx [mm/s],vy [mm/s],ax [mm/s^2],"
                        "ay [mm/s^2],jx [mm/s^3],jy [mm/s^3],feed [mm/s]")
    assert column_names(2) == lines[1].split(",")
    # any CSV reader gets the numbers: plain numpy, comments skipped
    data = np.loadtxt(f, delimiter=",", skiprows=2)
    assert data.shape == (samples.t.size, 11)
    np.testing.assert_array_equal(data[:, 2], samples.position[:, 0])


def test_bad_extension_and_bad_files_are_rejected(samples, tmp_path):
    with pytest.raises(InvalidInputError, match=r"extension must be one of .csv, .npz, .ngc"):
        samples.save(tmp_path / "s.xlsx")
    with pytest.raises(InvalidInputError, match="apply to G-code only"):
        samples.save(tmp_path / "s.csv", chordal_tolerance=0.01)
    with pytest.raises(InvalidInputError, match="samples file not found"):
        load_samples(tmp_path / "missing.csv")
    bad = tmp_path / "bad.csv"
    bad.write_text("1,2,3\n4,5,6\n")
    with pytest.raises(InvalidInputError, match="not a feedplan samples CSV"):
        load_samples(bad)


# ---------------------------------------------------------------- plan JSON
def test_plan_json_round_trip_gives_the_same_samples(tmp_path):
    plan = s_curve_plan()
    f = tmp_path / "plan.json"
    plan.save(f)
    back = load_plan(f)
    assert back.total_time == plan.total_time and len(back.segments) == len(plan.segments)
    a, b = sample(plan, 1e-3), sample(back, 1e-3)
    for name in FIELDS:
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)


def test_fp_ca_plan_json_round_trip(tmp_path):
    plan = example1_ca()
    f = tmp_path / "ca.json"
    plan.save(f)
    back = load_plan(f)
    np.testing.assert_allclose(sample(back, 1e-3).position, sample(plan, 1e-3).position,
                               rtol=0, atol=1e-12)


# ---------------------------------------------------------------- G-code
_WORD = re.compile(r"([A-Z])\s*([-+]?(?:\d+\.?\d*|\.\d+))")


def read_moves(text):
    """Independent tiny reader: (G code, point dict, F) per motion line; comments dropped."""
    moves, modal = [], None
    for raw in text.splitlines():
        line = re.sub(r"\([^)]*\)", "", raw).strip().upper()
        words = _WORD.findall(line)
        g = [float(v) for c, v in words if c == "G"]
        if 0.0 in g or 1.0 in g:
            modal = 0 if 0.0 in g else 1
        pts = {c: float(v) for c, v in words if c in "XYZABC"}
        if pts:
            f = next((float(v) for c, v in words if c == "F"), None)
            moves.append((modal, pts, f))
    return moves


def _points(moves, letters="XY"):
    return np.array([[m[1][c] for c in letters] for m in moves])


def test_gcode_header_and_dialect(samples):
    lines = gcode_lines(samples)
    head = "\n".join(lines[:6])
    assert "method cj" in head and f"total time {samples.total_time:.9f} s" in head
    assert "amax 800 mm/s^2" in head and "jmax 100000 mm/s^3" in head
    assert "G21 G90" in head and "G64 P0.001" in head
    assert lines[-1] == "M2"
    for ln in lines:  # LinuxCNC comments: balanced, not nested
        assert ln.count("(") == ln.count(")") <= 1
    assert "G61" in gcode_lines(samples, exact_stop=True)[5]


def test_gcode_parses_back_to_the_samples(samples, tmp_path):
    f = tmp_path / "s.ngc"
    samples.save(f)
    moves = read_moves(f.read_text())
    assert moves[0][0] == 0 and all(m[0] == 1 for m in moves[1:])
    pts = _points(moves)
    # each printed point is a sample to 1e-6 mm (9 decimals printed); only moves with
    # no motion at the printed resolution are merged, so every sample is matched
    d = np.linalg.norm(pts[:, None, :] - samples.position[None, :, :], axis=2)
    nearest = np.argmin(d, axis=1)
    assert np.all(np.diff(nearest) > 0)
    assert np.max(d[np.arange(len(pts)), nearest]) <= 1e-6
    distinct = np.unique(np.round(samples.position, 9), axis=0).shape[0]
    assert len(pts) == distinct
    # F is the average feed of the move in mm/min: chord / F gives back the sample time
    dt = np.array([np.linalg.norm(b - a) / (m[2] / 60) for a, b, m in
                   zip(pts[:-1], pts[1:], moves[1:], strict=True)])
    assert np.sum(dt) == pytest.approx(samples.total_time, rel=1e-6)


def test_gcode_reads_with_the_package_reader(samples, tmp_path):
    gcode = pytest.importorskip("feedplan.gcode")
    # G61: the package reader does not take the P word of G64 yet (next test)
    text = "\n".join(gcode_lines(samples, exact_stop=True))
    moves, _ = gcode.interpret(text)
    ends = np.array([m.end[:2] for m in moves])
    np.testing.assert_allclose(ends, _points(read_moves(text)), rtol=0, atol=1e-12)
    feeds = np.array([m.feed for m in moves[1:]])
    ours = np.array([m[2] for m in read_moves(text)[1:]]) / 60  # mm/min -> mm/s
    np.testing.assert_allclose(feeds, ours, rtol=1e-12)


def test_gcode_with_g64_blending_reads_with_the_package_reader(samples):
    # (the export writes G64 P: the package's own reader takes it, as LinuxCNC does)
    moves, _ = gcode.interpret("\n".join(gcode_lines(samples)))
    assert len(moves) > 10


def _dist_to_polyline(p, poly):
    a, b = poly[:-1], poly[1:]
    d = b - a
    L2 = np.maximum(np.einsum("ij,ij->i", d, d), 1e-300)
    lam = np.clip(np.einsum("kij,ij->ki", p[:, None, :] - a[None], d) / L2, 0, 1)
    q = a[None] + lam[..., None] * d[None]
    return np.min(np.linalg.norm(p[:, None, :] - q, axis=2), axis=1)


@pytest.mark.parametrize("tol", [1e-4, 1e-2])
def test_decimated_gcode_stays_within_the_chordal_tolerance(samples, tmp_path, tol):
    f = tmp_path / "d.gcode"
    samples.save(f, chordal_tolerance=tol)
    moves = read_moves(f.read_text())
    pts = _points(moves)
    assert len(pts) < samples.t.size / 3
    # every sample lies within tol (+ print rounding) of the programmed polyline
    assert np.max(_dist_to_polyline(samples.position, pts)) <= tol + 1e-8
    # rest points are kept as programmed points
    for ts in samples.stop_times:
        k = int(np.argmin(np.abs(samples.t - ts)))
        assert np.min(np.linalg.norm(pts - samples.position[k], axis=1)) <= 1e-8
    dt = np.array([np.linalg.norm(b - a) / (m[2] / 60) for a, b, m in
                   zip(pts[:-1], pts[1:], moves[1:], strict=True)])
    assert np.sum(dt) == pytest.approx(samples.total_time, rel=1e-6)


def test_decimate_on_a_straight_line_keeps_only_the_ends():
    x = np.linspace(0, 1, 50)[:, None] * np.array([[3.0, 4.0]])
    np.testing.assert_array_equal(decimate(x, 1e-9), [0, 49])
    keep = np.zeros(50, bool)
    keep[20] = True
    np.testing.assert_array_equal(decimate(x, 1e-9, keep), [0, 20, 49])


def test_bad_gcode_options_are_rejected(samples):
    with pytest.raises(InvalidInputError, match="chordal tolerance must be > 0"):
        gcode_lines(samples, chordal_tolerance=0.0)


# ---------------------------------------------------------------- feed B-spline
@pytest.mark.parametrize("maker", [s_curve_plan, example1_ca, example1_cj])
def test_feed_spline_meets_its_tolerance(maker, tmp_path):
    plan = maker()
    tol = 0.05  # mm/s
    fs = fit_feed_spline(plan, tol)
    assert fs.degree == 2
    assert np.all(fs.knots[:3] == fs.knots[0]) and np.all(fs.knots[-3:] == fs.knots[-1])
    assert fs.coefficients.size == fs.knots.size - 3
    assert fs.max_error <= tol
    # independent check on random u (seeded), the planned feed from the time law
    rng = np.random.default_rng(7)
    u = np.sort(rng.uniform(0, 1, 4000))
    err = np.abs(fs(u) - feed_of_u(plan, u))
    assert np.max(err) <= tol
    # the reported max error is the error on its documented check grid
    brk = np.unique(fs.knots)
    grid = (brk[:-1, None] + np.diff(brk)[:, None]
            * np.linspace(0, 1, fs.checks_per_interval)[None, :]).ravel()
    assert fs.max_error == pytest.approx(np.max(np.abs(fs(grid) - feed_of_u(plan, grid))),
                                         rel=1e-9, abs=1e-12)
    # export and read back
    f = tmp_path / "fs.json"
    fs.save(f)
    back = FeedSpline.from_dict(json.loads(f.read_text()))
    np.testing.assert_array_equal(back.knots, fs.knots)
    np.testing.assert_array_equal(back(u), fs(u))


def test_feed_spline_bad_tolerance():
    with pytest.raises(InvalidInputError, match="feed spline tolerance must be > 0"):
        fit_feed_spline(s_curve_plan(), -1.0)


# ---------------------------------------------------------------- output folders
@pytest.mark.parametrize("name", ["parabola.ngc", "parabola.csv", "parabola.npz"])
def test_samples_save_creates_missing_folders(samples, tmp_path, name):
    # README's first snippet: samples.save("out/parabola.ngc") with no out/ folder yet
    f = tmp_path / "out" / "deeper" / name
    samples.save(f)
    assert f.is_file() and f.stat().st_size > 1000
    if f.suffix != ".ngc":
        np.testing.assert_array_equal(load_samples(f).position, samples.position)


def test_plan_and_feed_spline_save_create_missing_folders(tmp_path):
    plan = s_curve_plan()
    f = tmp_path / "plans" / "a" / "plan.json"
    plan.save(f)
    assert load_plan(f).total_time == plan.total_time
    g = tmp_path / "splines" / "fs.json"
    fit_feed_spline(plan, 0.05).save(g)
    assert json.loads(g.read_text())["format"] == "feedplan-feed-spline/1"


def test_save_under_a_file_is_rejected_with_the_reason(samples, tmp_path):
    (tmp_path / "taken").write_text("a file, not a folder")
    with pytest.raises(InvalidInputError, match=r"cannot write .*taken.*: a parent of it "
                                                r"exists and is not a folder"):
        samples.save(tmp_path / "taken" / "s.csv")
    with pytest.raises(InvalidInputError, match="a parent of it exists and is not a folder"):
        s_curve_plan().save(tmp_path / "taken" / "sub" / "plan.json")
