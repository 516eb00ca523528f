"""Outputs a controller or a user consumes: CSV, NumPy, G-code and a feed B-spline.

* :class:`Samples` is a plan sampled at a fixed period (made by
  :func:`feedplan.sampling.sample`; here with its file formats, which it writes and
  is read back from).
* :func:`save_samples` picks the format of ``Samples.save(file)`` from the extension:
  ``.csv`` (:func:`write_csv`), ``.npz`` (:func:`write_npz`), ``.ngc`` / ``.gcode`` /
  ``.nc`` (:func:`write_gcode`). :func:`load_samples` reads the csv and npz back.
* The plan itself is written as JSON by :meth:`feedplan.plan.Plan.save`.
* :func:`fit_feed_spline` fits the feedrate v(u) with a quadratic B-spline to a
  given tolerance (the paper's suggestion, section 4.2) and exports its knots and
  coefficients.

Numbers are written with 17 significant digits (csv) or 9 decimals in mm (G-code),
so that files read back to the written points.
"""

from __future__ import annotations

import io
import json
from dataclasses import dataclass, field
from pathlib import Path as FsPath
from typing import TYPE_CHECKING, Any

import numpy as np

from ._files import output_path
from ._validate import as_positive_float
from .errors import InfeasibleError, InvalidInputError
from .limits import Limits, axis_name

if TYPE_CHECKING:  # pragma: no cover
    from .paths.base import Path
    from .plan import Plan

SAMPLES_FORMAT = "feedplan-samples/1"
FEED_SPLINE_FORMAT = "feedplan-feed-spline/1"
GCODE_EXTENSIONS = (".ngc", ".gcode", ".nc")
SAMPLE_EXTENSIONS = (".csv", ".npz", *GCODE_EXTENSIONS)

#: Decimals of the G-code coordinates [mm] (1e-9 mm resolution; LinuxCNC reads doubles).
GCODE_DECIMALS = 9

_FIELDS = (("position", "", "mm"), ("velocity", "v", "mm/s"),
           ("acceleration", "a", "mm/s^2"), ("jerk", "j", "mm/s^3"))


# ---------------------------------------------------------------------------- samples
@dataclass(eq=False)
class Samples:
    """A plan sampled at a fixed period: the interpolation points and axis kinematics.

    Attributes
    ----------
    t : ndarray, shape (n,) [s]
        Sample times: k * period, plus total_time as the last one (see
        :mod:`feedplan.sampling`).
    u : ndarray, shape (n,)
        Curve parameter u_k = u(t_k).
    position : ndarray, shape (n, dim) [mm]
    velocity : ndarray, shape (n, dim) [mm/s]
    acceleration : ndarray, shape (n, dim) [mm/s^2]
    jerk : ndarray, shape (n, dim) [mm/s^3]
        Axis kinematics from the closed forms. Where the control switches the later
        segment wins (the plan's rule), so a jerk jump shows its right-hand value.
    feed : ndarray, shape (n,) [mm/s]
        Tangential speed |dr/dt|.
    period : float [s]
        Sampling period T.
    stop_times : tuple of float [s]
        Times at which the plan is at rest: 0, every interior stop, total_time.
    method : str
        The planner that made the plan (``"cj"``, ``"ca"``, ...).
    limits : Limits
        The plan's limits.
    path : Path or None
        The tool path (None when the samples were read back from a file).
    """

    t: np.ndarray
    u: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray
    feed: np.ndarray
    period: float
    stop_times: tuple[float, ...]
    method: str
    limits: Limits
    path: Path | None = field(default=None, repr=False)

    @property
    def dim(self) -> int:
        """Number of axes."""
        return int(self.position.shape[1])

    @property
    def total_time(self) -> float:
        """Time of the last sample [s] (the end of the plan)."""
        return float(self.t[-1])

    def __len__(self) -> int:
        return int(self.t.size)

    def __repr__(self) -> str:
        return (f"Samples(n={self.t.size}, dim={self.dim}, period={self.period!r} s, "
                f"total_time={self.total_time:.6f} s, method={self.method!r})")

    def save(self, file: str | FsPath, **options: Any) -> None:
        """Write the samples; the format follows the extension.

        ``.csv`` (header row with units), ``.npz`` (NumPy archive) or ``.ngc`` /
        ``.gcode`` / ``.nc`` (LinuxCNC G1 moves; options of
        :func:`write_gcode`, e.g. ``chordal_tolerance``).
        """
        save_samples(self, file, **options)


# --------------------------------------------------------------------------- dispatch
def save_samples(samples: Samples, file: str | FsPath, **options: Any) -> None:
    """Write ``samples`` in the format given by the extension of ``file``.

    Raises
    ------
    InvalidInputError
        Unknown extension (the message lists the known ones), or options the
        format does not take.
    """
    ext = FsPath(file).suffix.lower()
    if ext == ".csv":
        writer = write_csv
    elif ext == ".npz":
        writer = write_npz
    elif ext in GCODE_EXTENSIONS:
        writer = write_gcode
    else:
        raise InvalidInputError(
            f"samples file extension must be one of {', '.join(SAMPLE_EXTENSIONS)}; "
            f"got {ext or 'none'!r} in {str(file)!r}"
        )
    if options and writer is not write_gcode:
        raise InvalidInputError(
            f"options {sorted(options)} apply to G-code only; not to {ext} files"
        )
    writer(samples, file, **options)


def _metadata(samples: Samples) -> dict[str, Any]:
    return {
        "format": SAMPLES_FORMAT,
        "period": samples.period,
        "stop_times": list(samples.stop_times),
        "method": samples.method,
        "limits": samples.limits.to_dict(),
        "dim": samples.dim,
    }


def column_names(dim: int) -> list[str]:
    """CSV column headers with units: ``t [s]``, ``u [1]``, ``x [mm]``, ``vx [mm/s]``, ..."""
    cols = ["t [s]", "u [1]"]
    for _, prefix, unit in _FIELDS:
        cols += [f"{prefix}{axis_name(k)} [{unit}]" for k in range(dim)]
    cols.append("feed [mm/s]")
    return cols


def _table(samples: Samples) -> np.ndarray:
    return np.column_stack([samples.t, samples.u, samples.position, samples.velocity,
                            samples.acceleration, samples.jerk, samples.feed])


# --------------------------------------------------------------------------- csv
def write_csv(samples: Samples, file: str | FsPath) -> None:
    """CSV: a ``#`` metadata line (JSON), a header row with units, one row per sample.

    Columns: t [s], u [1], x.. [mm], vx.. [mm/s], ax.. [mm/s^2], jx.. [mm/s^3],
    feed [mm/s]; values with 17 significant digits (they read back exactly).
    """
    buf = io.StringIO()
    buf.write("# " + json.dumps(_metadata(samples)) + "\n")
    buf.write(",".join(column_names(samples.dim)) + "\n")
    np.savetxt(buf, _table(samples), delimiter=",", fmt="%.17g")
    output_path(file).write_text(buf.getvalue())


def write_npz(samples: Samples, file: str | FsPath) -> None:
    """NumPy archive: arrays t, u, position, velocity, acceleration, jerk, feed,
    stop_times, and ``metadata`` (a JSON string with period, method and limits)."""
    with open(output_path(file), "wb") as fh:
        np.savez(fh, t=samples.t, u=samples.u, position=samples.position,
                 velocity=samples.velocity, acceleration=samples.acceleration,
                 jerk=samples.jerk, feed=samples.feed,
                 stop_times=np.asarray(samples.stop_times, dtype=float),
                 metadata=np.array(json.dumps(_metadata(samples))))


def _samples_from(meta: dict[str, Any], arrays: dict[str, np.ndarray], file: Any) -> Samples:
    if meta.get("format") != SAMPLES_FORMAT:
        raise InvalidInputError(
            f"{file}: samples format must be {SAMPLES_FORMAT!r}; got {meta.get('format')!r}"
        )
    return Samples(
        t=arrays["t"], u=arrays["u"], position=arrays["position"],
        velocity=arrays["velocity"], acceleration=arrays["acceleration"],
        jerk=arrays["jerk"], feed=arrays["feed"], period=float(meta["period"]),
        stop_times=tuple(float(x) for x in meta["stop_times"]), method=str(meta["method"]),
        limits=Limits.from_dict(meta["limits"]), path=None,
    )


def load_samples(file: str | FsPath) -> Samples:
    """Read samples written by :func:`write_csv` or :func:`write_npz` (``path`` is None).

    Raises
    ------
    InvalidInputError
        Missing file, unknown extension, or a file that is not feedplan samples.
    """
    p = FsPath(file)
    ext = p.suffix.lower()
    if ext not in (".csv", ".npz"):
        raise InvalidInputError(f"load_samples reads .csv or .npz files; got {ext or 'none'!r}")
    if not p.exists():
        raise InvalidInputError(f"samples file not found: {file}")
    if ext == ".npz":
        with np.load(p, allow_pickle=False) as z:
            if "metadata" not in z:
                raise InvalidInputError(f"{file}: not a feedplan samples archive (no metadata)")
            meta = json.loads(str(z["metadata"]))
            arrays = {k: z[k] for k in z.files}
        return _samples_from(meta, arrays, file)
    lines = p.read_text().splitlines()
    if len(lines) < 2 or not lines[0].startswith("# "):
        raise InvalidInputError(f"{file}: not a feedplan samples CSV (no metadata line)")
    try:
        meta = json.loads(lines[0][2:])
    except json.JSONDecodeError as exc:
        raise InvalidInputError(f"{file}: metadata line is not JSON ({exc})") from None
    dim = int(meta.get("dim", 0))
    header = lines[1].split(",")
    if header != column_names(dim):
        raise InvalidInputError(
            f"{file}: header must be {','.join(column_names(dim))!r}; got {lines[1]!r}"
        )
    data = np.loadtxt(lines[2:], delimiter=",", ndmin=2)
    cols = {"t": data[:, 0], "u": data[:, 1], "feed": data[:, -1]}
    for i, (name, _, _) in enumerate(_FIELDS):
        cols[name] = data[:, 2 + i * dim: 2 + (i + 1) * dim]
    return _samples_from(meta, cols, file)


# --------------------------------------------------------------------------- G-code
def decimate(points: np.ndarray, tol: float, keep: np.ndarray | None = None) -> np.ndarray:
    """Indices of points to keep so that every dropped point lies within ``tol`` of
    the chord between the kept points around it.

    Parameters
    ----------
    points : ndarray, shape (n, dim) [mm]
    tol : float [mm]
        Chordal tolerance.
    keep : ndarray of bool, shape (n,), optional
        Points that must be kept (rest points, corners).

    Returns
    -------
    ndarray of int, increasing, starting at 0 and ending at n - 1.
    """
    n = points.shape[0]
    if n <= 2:
        return np.arange(n)
    forced = np.zeros(n, dtype=bool) if keep is None else np.asarray(keep, dtype=bool).copy()
    forced[[0, -1]] = True
    next_forced = np.empty(n, dtype=int)  # first forced index >= i
    nf = n - 1
    for i in range(n - 1, -1, -1):
        if forced[i]:
            nf = i
        next_forced[i] = nf

    def fits(i: int, j: int) -> bool:
        a, b = points[i], points[j]
        mid = points[i + 1: j]
        if mid.size == 0:
            return True
        d = b - a
        L2 = float(d @ d)
        rel = mid - a
        if L2 == 0.0:
            dist = np.linalg.norm(rel, axis=1)
        else:
            lam = np.clip(rel @ d / L2, 0.0, 1.0)
            dist = np.linalg.norm(rel - lam[:, None] * d, axis=1)
        return bool(np.max(dist) <= tol)

    out = [0]
    i = 0
    while i < n - 1:
        cap = next_forced[i + 1]  # never jump over a forced point
        # exponential search, then bisection, for the farthest j that fits
        step, good = 1, i + 1
        while good + step <= cap and fits(i, good + step):
            good += step
            step *= 2
        lo, hi = good, min(good + step, cap + 1)  # fits(lo) true, fits(hi) false or beyond
        while hi - lo > 1:
            mid = (lo + hi) // 2
            if fits(i, mid):
                lo = mid
            else:
                hi = mid
        out.append(lo)
        i = lo
    return np.asarray(out, dtype=int)


def gcode_lines(
    samples: Samples, *, chordal_tolerance: float | None = None, exact_stop: bool = False,
    blend_tolerance: float = 0.001,
) -> list[str]:
    """LinuxCNC G-code of the samples: one ``G1`` move per (kept) sample.

    Each move carries ``F`` = 60 * chord / duration [mm/min], the average feed that
    makes the controller spend the planned time on it. Moves whose printed end
    point equals the previous one are merged into the next move (their time too).

    Parameters
    ----------
    samples : Samples
    chordal_tolerance : float [mm], optional
        Drop samples that lie within this distance of the chord between the kept
        ones (rest points are always kept). None keeps every sample.
    exact_stop : bool
        ``G61`` (exact path) instead of ``G64 P<blend_tolerance>``.
    blend_tolerance : float [mm]
        The ``P`` of ``G64`` (path blending tolerance).
    """
    if samples.dim > 9:
        raise InvalidInputError(f"G-code has at most 9 axes; the samples have {samples.dim}")
    if chordal_tolerance is not None:
        chordal_tolerance = as_positive_float("chordal tolerance", chordal_tolerance)
    blend_tolerance = as_positive_float("G64 blend tolerance", blend_tolerance)
    x, t = samples.position, samples.t
    rest = np.zeros(t.size, dtype=bool)
    for ts in samples.stop_times:
        rest[int(np.argmin(np.abs(t - ts)))] = True
    idx = (np.arange(t.size) if chordal_tolerance is None
           else decimate(x, chordal_tolerance, rest))
    letters = [axis_name(k).upper() for k in range(samples.dim)]
    lim = samples.limits
    lines = [
        "( feedplan G-code, LinuxCNC dialect: units mm, F in mm/min )",
        f"( method {samples.method}, total time {samples.total_time:.9f} s, "
        f"sampling period {samples.period:.9g} s, {idx.size} points )",
        f"( limits: vmax {lim.vmax} mm/s, amax {_fmt_lim(lim.amax)} mm/s^2, "
        f"jmax {_fmt_lim(lim.jmax)} mm/s^3 )",
        "( decimated to a chordal tolerance of "
        f"{chordal_tolerance:.9g} mm )" if chordal_tolerance is not None
        else "( one G1 move per sample )",
        "G21 G90 G17 G94",
        "G61" if exact_stop else f"G64 P{blend_tolerance:.6g}",
    ]
    fmt = f"{{:.{GCODE_DECIMALS}f}}"

    def coords(p: np.ndarray) -> str:
        return " ".join(f"{c}{fmt.format(v)}" for c, v in zip(letters, p, strict=True))

    first = coords(x[idx[0]])
    lines.append(f"G0 {first}")
    prev_text, prev_i = first, idx[0]
    for i in idx[1:]:
        text = coords(x[i])
        if text == prev_text:
            continue  # no motion at the printed resolution: its time joins the next move
        dt = t[i] - t[prev_i]
        chord = float(np.linalg.norm(x[i] - x[prev_i]))
        f = 60.0 * chord / dt
        lines.append(f"G1 {text} F{f:.6f}")
        prev_text, prev_i = text, i
    lines.append("M2")
    return lines


def _fmt_lim(v: Any) -> str:
    if isinstance(v, tuple):
        return "/".join(f"{x:g}" for x in v)
    return "none" if v is None else f"{v:g}"


def write_gcode(samples: Samples, file: str | FsPath, **options: Any) -> None:
    """Write :func:`gcode_lines` to ``file`` (options as there)."""
    lines = gcode_lines(samples, **options)  # (options checked before any folder is made)
    output_path(file).write_text("\n".join(lines) + "\n")


# --------------------------------------------------------------------------- feed spline
@dataclass(frozen=True)
class FeedSpline:
    """A B-spline fit of the feedrate v(u) [mm/s] over u in [0, 1].

    Attributes
    ----------
    knots : ndarray, shape (m + degree + 1,)
        Full knot vector (end knots repeated degree + 1 times).
    coefficients : ndarray, shape (m,) [mm/s]
    degree : int
    tol : float [mm/s]
        The requested tolerance.
    max_error : float [mm/s]
        Largest |fit - v(u)| on the check grid (``checks_per_interval`` evenly spaced
        points per knot interval, ends included).
    checks_per_interval : int
    """

    knots: np.ndarray
    coefficients: np.ndarray
    degree: int
    tol: float
    max_error: float
    checks_per_interval: int

    def __call__(self, u: Any) -> np.ndarray:
        """The fitted feed at ``u`` [mm/s]."""
        from scipy.interpolate import BSpline

        return BSpline(self.knots, self.coefficients, self.degree, extrapolate=False)(u)

    def to_dict(self) -> dict[str, Any]:
        return {"format": FEED_SPLINE_FORMAT, "degree": self.degree,
                "knots": self.knots.tolist(), "coefficients": self.coefficients.tolist(),
                "tol": self.tol, "max_error": self.max_error,
                "checks_per_interval": self.checks_per_interval}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> FeedSpline:
        if not isinstance(data, dict) or data.get("format") != FEED_SPLINE_FORMAT:
            raise InvalidInputError(f"feed spline JSON must have format {FEED_SPLINE_FORMAT!r}")
        return cls(np.asarray(data["knots"], float), np.asarray(data["coefficients"], float),
                   int(data["degree"]), float(data["tol"]), float(data["max_error"]),
                   int(data["checks_per_interval"]))

    def save(self, file: str | FsPath) -> None:
        """Write :meth:`to_dict` as JSON (creating the folder)."""
        output_path(file).write_text(json.dumps(self.to_dict(), indent=1))


def feed_of_u(plan: Plan, u: np.ndarray) -> np.ndarray:
    """The planned feed v(u) = |r'(u)| u-dot(u) [mm/s] (vectorized)."""
    s = np.asarray(plan.u_dot(np.asarray(u, dtype=float)), dtype=float)
    return np.linalg.norm(plan.path.evaluate(u, 1), axis=1) * s


def fit_feed_spline(
    plan: Plan, tol: float, *, degree: int = 2, max_knots: int = 20000,
    checks_per_interval: int = 24,
) -> FeedSpline:
    """Fit v(u) with a B-spline (quadratic by default) to within ``tol`` [mm/s].

    Starts from knots at the plan's segment boundaries, fits by least squares
    (``scipy.interpolate.make_lsq_spline``) and halves every knot interval whose
    error on the check grid exceeds ``tol``, until none does. Near a rest point the
    feed grows like u^(2/3) (a jerk arc from rest), which the halving resolves.

    Raises
    ------
    InvalidInputError
        ``tol`` not > 0, or a degree other than 1..5.
    InfeasibleError
        More than ``max_knots`` knots would be needed.
    """
    from scipy.interpolate import make_lsq_spline

    tol = as_positive_float("feed spline tolerance", tol)
    if degree not in (1, 2, 3, 4, 5):
        raise InvalidInputError(f"feed spline degree must be 1..5; got {degree!r}")
    segs = plan.segments
    u_lo, u_hi = float(segs[0].u_start), float(segs[-1].u_end)
    brk = np.unique(np.concatenate([[u_lo, u_hi], [s.u_start for s in segs]]))
    brk = brk[(brk >= u_lo) & (brk <= u_hi)]
    # at least a few intervals so the first fit is not degenerate
    while brk.size < 5:
        brk = np.unique(np.concatenate([brk, 0.5 * (brk[:-1] + brk[1:])]))
    nfit = degree + 3
    fit_frac = (np.arange(nfit) + 0.5) / nfit
    chk_frac = np.linspace(0.0, 1.0, checks_per_interval)
    while True:
        knots = np.concatenate([[u_lo] * degree, brk, [u_hi] * degree])
        lo, width = brk[:-1], np.diff(brk)
        xf = (lo[:, None] + width[:, None] * fit_frac[None, :]).ravel()
        yf = feed_of_u(plan, xf)
        spl = make_lsq_spline(xf, yf, knots, k=degree)
        xc = (lo[:, None] + width[:, None] * chk_frac[None, :])
        err = np.abs(spl(xc.ravel()) - feed_of_u(plan, xc.ravel())).reshape(xc.shape)
        worst = err.max(axis=1)
        bad = worst > tol
        if not bad.any():
            return FeedSpline(knots, np.asarray(spl.c, dtype=float), degree, tol,
                              float(worst.max()), checks_per_interval)
        if brk.size + int(bad.sum()) > max_knots:
            raise InfeasibleError(
                f"feed spline: tolerance {tol!r} mm/s needs more than {max_knots} knots "
                f"(largest error {worst.max():.3g} mm/s at u = {xc[np.argmax(worst)][0]:.6g})",
                step="feed spline fit",
            )
        brk = np.unique(np.concatenate([brk, lo[bad] + 0.5 * width[bad]]))
