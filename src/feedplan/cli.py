"""The ``feedplan`` command: plan, sample, verify, compare, demo.

Every error is one line on stderr, ``feedplan: error: ...``, and a non-zero exit
status, never a traceback:

====  =====================================================================
code  meaning
====  =====================================================================
0     success
1     ``verify`` found a limit violated
2     bad input: option, number, missing or unreadable file, malformed JSON
3     the planning problem is infeasible or the planner cannot resolve it
4     internal error (a bug; set ``FEEDPLAN_DEBUG=1`` to see the traceback)
5     planning stopped at its time limit (``--time-limit``)
====  =====================================================================

Numeric options take negative values as written (``--jmax -1e4``): they reach the
project's own checks (``--jmax -10000: jmax must be > 0; got -10000.0``, naming the
option and its value) instead of being read as an unknown option.

Limit options: ``--vmax``, ``--amax``, ``--jmax``, ``--axis-vmax`` (per-axis velocity,
one value or one per axis) and ``--chord-error`` with its interpolation ``--period``
(default 1 ms; refused without ``--chord-error``; on ``sample`` and ``compare`` the
verb's own sampling ``--period`` is that period). They set the :class:`Limits` fields
of the same names (``axis_vmax``, ``chord_error``, ``period``: the keys of the limits
in plan and samples files).

Long work reports progress on stderr: a bar on a terminal, otherwise a line every
few seconds; ``--quiet`` silences it. A path whose spans cannot all be planned fails
with status 3 and one message that lists every failing span (its G-code lines, text
and reason); no partial plan is written (a plan covers the whole path).

Units are mm and s throughout: feed and axis velocity in mm/s, acceleration in
mm/s^2, jerk in mm/s^3, chord error in mm, periods in s.
"""

from __future__ import annotations

import argparse
import functools
import inspect
import json
import os
import re
import sys
import threading
import time
from collections import Counter
from collections.abc import Callable, Iterable, Iterator, Sequence
from pathlib import Path as FsPath
from typing import Any, NoReturn, TypeVar

import numpy as np

from . import __version__, planners, sampling
from .blocks import block_table, source_at
from .cycle import cycle_time
from .demo import CASE_TIME_LIMIT, DEMO_BUDGET, EXPERIMENT_TIME_LIMIT, run_demo
from .errors import FeedplanError, InfeasibleError, InvalidInputError, TimeLimitError
from .export import load_samples
from .gcode import read_gcode
from .kinematics import axis_kinematics
from .limits import Limits, axis_name
from .methods import METHOD_LABELS as METHOD_NAMES
from .paths.io import load_path
from .plan import Plan
from .planners import DEFAULT_METHOD, METHODS
from .planners.driver import PROGRESS_PERIOD
from .plotting import FORMATS, save_figure, spectrum_figure, write_comparison, write_figures
from .verify import verify

EXIT_OK = 0
EXIT_VERIFY_FAILED = 1
EXIT_BAD_INPUT = 2
EXIT_INFEASIBLE = 3
EXIT_INTERNAL = 4
EXIT_TIME_LIMIT = 5

#: Interpolation period [s] of --chord-error when --period is not given.
DEFAULT_CHORD_PERIOD = 1e-3

#: The option that sets each :class:`Limits` field (the field names are the keys of the
#: limits in plan and samples files, :meth:`Limits.to_dict`).
LIMIT_OPTIONS = {"vmax": "--vmax", "amax": "--amax", "jmax": "--jmax",
                 "axis_vmax": "--axis-vmax", "chord_error": "--chord-error",
                 "period": "--period"}

#: File suffixes read as G-code (through :func:`feedplan.read_gcode`).
GCODE_SUFFIXES = (".ngc", ".nc", ".gcode", ".tap")
#: File suffixes read as samples (through :func:`feedplan.load_samples`).
SAMPLE_SUFFIXES = (".csv", ".npz")

#: a value that starts like a negative number (argparse would take it for an option)
_NEGATIVE = re.compile(r"^-(\d|\.\d|inf|nan)", re.IGNORECASE)

T = TypeVar("T")


# ===================================================================== argument parsing
class _Parser(argparse.ArgumentParser):
    """argparse with a one-line error message (no usage block) and exit status 2, and
    negative numbers accepted as option values.

    argparse reads a token that starts with ``-`` as an option unless it matches its
    negative-number pattern (``-5``, ``-.5``; not ``-1e4``, ``-inf`` nor ``-800,800``), so
    ``--jmax -1e4`` failed with "expected one argument". Such a token right after an
    option that takes one value is attached to it (``--jmax=-1e4``), which argparse
    always reads as the value.
    """

    def parse_known_args(self, args: Iterable[str] | None = None,
                         namespace: Any = None) -> tuple[Any, list[str]]:
        args = list(sys.argv[1:] if args is None else args)
        out: list[str] = []
        for k, tok in enumerate(args):
            if tok == "--":
                out.extend(args[k:])
                break
            if out and _NEGATIVE.match(tok) and self._takes_one_value(out[-1]):
                out[-1] = f"{out[-1]}={tok}"
            else:
                out.append(tok)
        return super().parse_known_args(out, namespace)

    def _takes_one_value(self, tok: str) -> bool:
        if not tok.startswith("-") or "=" in tok:
            return False
        action = self._option_string_actions.get(tok)
        if action is None and self.allow_abbrev and tok.startswith("--"):
            hits = {a for name, a in self._option_string_actions.items() if name.startswith(tok)}
            action = hits.pop() if len(hits) == 1 else None
        return action is not None and action.nargs is None

    def error(self, message: str) -> NoReturn:
        hint = f" (see '{self.prog} --help')"
        sys.stderr.write(f"feedplan: error: {_one_line(message)}{hint}\n")
        raise SystemExit(EXIT_BAD_INPUT)


def _one_line(text: object) -> str:
    return " ".join(str(text).split())


def _positive(name: str, unit: str):
    """argparse type: a finite number > 0, with a message naming quantity and rule."""

    def parse(text: str) -> float:
        try:
            x = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"{name} must be a number [{unit}]; got {text!r}") from None
        if not np.isfinite(x) or x <= 0:
            raise argparse.ArgumentTypeError(
                f"{name} must be a finite number > 0 [{unit}]; got {text!r}")
        return x

    parse.__name__ = name
    return parse


def _number(name: str, unit: str):
    """argparse type: a number; its rule (finite, > 0) is checked by :class:`Limits`."""

    def parse(text: str) -> float:
        try:
            return float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"{name} must be a number [{unit}]; got {text!r}") from None

    parse.__name__ = name
    return parse


def _per_axis(name: str, unit: str):
    """argparse type: ``800`` (every axis) or ``800,800,300`` (per axis x, y, z...);
    numbers only, the rule (finite, > 0) is checked by :class:`Limits`."""

    one = _number(name, unit)

    def parse(text: str) -> float | tuple[float, ...]:
        parts = [p.strip() for p in text.split(",")]
        if len(parts) == 1:
            return one(parts[0])
        values = []
        for k, p in enumerate(parts):
            try:
                values.append(float(p))
            except ValueError:
                raise argparse.ArgumentTypeError(
                    f"{name} for axis {axis_name(k)} must be a number [{unit}]; "
                    f"got {p!r} in {text!r}") from None
        return tuple(values)

    parse.__name__ = name
    return parse


def _formats(text: str) -> tuple[str, ...]:
    fmts = tuple(f.strip().lower().lstrip(".") for f in text.split(",") if f.strip())
    bad = [f for f in fmts if f not in FORMATS]
    if bad or not fmts:
        raise argparse.ArgumentTypeError(
            f"figure format must be a comma list of {', '.join(FORMATS)}; got {text!r}")
    return fmts


def _modes(text: str) -> list[tuple[float, float]]:
    modes = []
    for item in text.split(","):
        parts = item.split(":")
        if len(parts) != 2:
            raise argparse.ArgumentTypeError(
                f"modes must be FREQUENCY:DAMPING pairs [Hz:-] such as 100:0.05; got {item!r}")
        f = _positive("mode frequency", "Hz")(parts[0])
        z = _positive("mode damping ratio", "-")(parts[1])
        if z >= 1:
            raise argparse.ArgumentTypeError(
                f"mode damping ratio must be < 1 (underdamped); got {parts[1]!r}")
        modes.append((f, z))
    return modes


def _add_limits(p: argparse.ArgumentParser, method: bool = True, period: bool = True) -> None:
    """The limit options; ``period=False`` where the verb's own ``--period`` (its
    sampling period) is also the interpolation period of ``--chord-error``."""
    g = p.add_argument_group("machine limits (needed when the input is a path)")
    g.add_argument("--vmax", type=_number("vmax", "mm/s"), metavar="V",
                   help="tangential feed bound V [mm/s]")
    g.add_argument("--amax", type=_per_axis("amax", "mm/s^2"), metavar="A",
                   help="axis acceleration bound [mm/s^2]: one value, or one per axis "
                        "as 800,800,300")
    g.add_argument("--jmax", type=_per_axis("jmax", "mm/s^3"), metavar="J",
                   help="axis jerk bound [mm/s^3]: one value, or one per axis as 1e4,1e4,5e3")
    g.add_argument("--axis-vmax", type=_per_axis("axis-vmax", "mm/s"), metavar="V[,V,...]",
                   help="axis velocity bound |v_k| <= V_k [mm/s]: one value, or one per axis "
                        "as 100,100,50")
    g.add_argument("--chord-error", type=_number("chord-error", "mm"), metavar="DELTA",
                   help="chord error bound [mm]: the chords between interpolation points "
                        "one period apart stay within DELTA of the path" +
                        ("" if period else " (the period is --period)"))
    if period:
        g.add_argument("--period", dest="chord_period", type=_number("period", "s"),
                       metavar="T", default=None,
                       help="interpolation period of --chord-error [s] (default "
                            f"{DEFAULT_CHORD_PERIOD:g} s; only with --chord-error)")
    if method:
        g.add_argument("--method", choices=tuple(METHODS), default=DEFAULT_METHOD,
                       help="cj: jerk-confined FP_CJ (needs --jmax); ca: acceleration-"
                            f"confined FP_CA (needs --amax); default {DEFAULT_METHOD}")
        _add_planning(p)


def _gcode_options() -> set[str]:
    """The keyword options of this installation's :func:`feedplan.read_gcode`."""
    return set(inspect.signature(read_gcode).parameters)


def _add_planning(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("planning")
    g.add_argument("--workers", type=int, default=None, metavar="N",
                   help="processes to plan the spans in (default: one per CPU, at most 8, "
                        "on programs of at least 64 spans; else 1)")
    g.add_argument("--time-limit", type=_positive("time-limit", "s"), default=None,
                   metavar="S", help="stop planning with an error (exit status 5) after S "
                                     "seconds [s] of wall time per path")
    g.add_argument("-q", "--quiet", action="store_true",
                   help="no progress on stderr")
    known = _gcode_options()
    if "blend" in known:
        g.add_argument("--blend", type=_positive("blend", "mm"), default=None, metavar="TOL",
                       help="G-code: blend corners within TOL [mm] instead of stopping")
    if "exact_stop" in known:
        g.add_argument("--exact-stop", action="store_true",
                       help="G-code: stop at every block end (as G61)")


def _add_plot(p: argparse.ArgumentParser, default: str | None = None) -> None:
    p.add_argument("--plot", metavar="DIR", default=default,
                   help="write figures into folder DIR" +
                        (f" (default {default})" if default else ""))
    p.add_argument("--format", type=_formats, default=("png",), metavar="FMT",
                   help="figure formats, comma separated: png, svg (default png)")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``feedplan`` command."""
    parser = _Parser(
        prog="feedplan",
        description="Time-optimal feedrate planning along CNC tool paths: jerk-confined "
                    "FP_CJ and acceleration-confined FP_CA. Units: mm, s.",
        epilog="Exit status: 0 ok, 1 verify found a violation, 2 bad input, "
               "3 infeasible, 4 internal error, 5 time limit reached.",
    )
    parser.add_argument("--version", action="version", version=f"feedplan {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    p = sub.add_parser(
        "plan", help="plan the feedrate along a path and print a summary",
        description="Plan the time-optimal feedrate along one or more tool paths (path JSON "
                    f"or G-code {', '.join(GCODE_SUFFIXES)}) and print the total time [s], "
                    "the segments with their controls, and each limit's peak ratio.")
    p.add_argument("paths", nargs="+", metavar="PATH", help="path JSON or G-code file(s)")
    _add_limits(p)
    p.add_argument("-o", "--output", metavar="FILE",
                   help="write the plan as JSON (with several PATHs: a folder, one "
                        "<name>.plan.json each)")
    _add_plot(p)
    p.add_argument("--max-rows", type=int, default=30, metavar="N",
                   help="segments listed in the summary (default 30)")
    p.add_argument("--blocks", action="store_true",
                   help="also print a table per G-code block: line, F cap [mm/min], time "
                        "in the block [s], peak feed [mm/min]")
    p.set_defaults(func=cmd_plan)

    p = sub.add_parser(
        "sample", help="sample a plan at a fixed period and export it",
        description="Sample a plan (plan JSON, or a path planned with the limit options) "
                    "at a fixed period [s] and write CSV, NPZ or G-code by the suffix of -o.")
    p.add_argument("input", metavar="PLAN_OR_PATH", help="plan JSON, path JSON or G-code")
    p.add_argument("--period", type=_positive("period", "s"), default=1e-3, metavar="T",
                   help="sampling period [s] (default 1e-3); also the interpolation period "
                        "of --chord-error")
    p.add_argument("-o", "--output", required=True, metavar="FILE",
                   help="output file: .csv, .npz or .ngc")
    _add_limits(p, period=False)
    p.set_defaults(func=cmd_sample)

    p = sub.add_parser(
        "verify", help="check a plan or samples against the limits",
        description="Independently check a plan JSON or a samples file (.csv, .npz) against "
                    "its limits (or the limits given here); exit status 1 if any is "
                    "exceeded.")
    p.add_argument("input", metavar="PLAN_OR_SAMPLES", help="plan JSON, .csv or .npz samples")
    _add_limits(p, method=False)
    p.add_argument("--rtol", type=_positive("rtol", "ratio"), default=None, metavar="R",
                   help="relative tolerance on each limit (default: the verifier's)")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress on stderr")
    p.set_defaults(func=cmd_verify)

    p = sub.add_parser(
        "compare", help="FP_CA and FP_CJ side by side on one path",
        description="Plan one path with FP_CA and FP_CJ and print both total times [s], "
                    "the time ratio, and the peak axis accelerations [mm/s^2] and jerks "
                    "[mm/s^3]; write figures of both.")
    p.add_argument("path", metavar="PATH", help="path JSON or G-code file")
    _add_limits(p, method=False, period=False)
    _add_plot(p, default="feedplan-out/compare")
    p.add_argument("--no-plot", action="store_true", help="write no figures")
    p.add_argument("--modes", type=_modes, default=None, metavar="F:ZETA[,F:ZETA]",
                   help="also simulate structural vibration with these modes on every axis: "
                        "natural frequency [Hz] and damping ratio [-], e.g. 100:0.05")
    p.add_argument("--period", type=_positive("period", "s"), default=1e-3, metavar="T",
                   help="sampling period of the vibration simulation [s] (default 1e-3); "
                        "also the interpolation period of --chord-error")
    p.set_defaults(func=cmd_compare)

    p = sub.add_parser(
        "demo", help="run the paper's examples and experiment; write figures and a report",
        description="Plan the paper's Example 1, Example 2 (V = 200 and 100 mm/s) and the "
                    "five-copy experiment (FP_CA vs FP_CJ), and write figures and "
                    "report.md into DIR.")
    p.add_argument("--out", default="feedplan-out", metavar="DIR",
                   help="output folder (default ./feedplan-out/)")
    p.add_argument("--format", type=_formats, default=("png",), metavar="FMT",
                   help="figure formats, comma separated: png, svg (default png)")
    p.add_argument("--cases", metavar="KEYS", default=None,
                   help="comma list of cases to run: example1, example2-v200, example2-v100, "
                        "five-copies (default all)")
    p.add_argument("--time-limit", type=_positive("time-limit", "s"), default=CASE_TIME_LIMIT,
                   metavar="S", help=f"wall-clock budget of each planner run [s] (default "
                                     f"{CASE_TIME_LIMIT:g}, {EXPERIMENT_TIME_LIMIT:g} for the "
                                     f"five-copy experiment; all runs together get at most "
                                     f"{DEMO_BUDGET:g})")
    p.add_argument("-q", "--quiet", action="store_true",
                   help="no progress on stderr (by default a bar on a terminal, otherwise "
                        f"a line every {PROGRESS_PERIOD:g} s)")
    p.set_defaults(func=cmd_demo)
    return parser


# ===================================================================== helpers
def progress(items: Iterable[T], total: int | None = None, desc: str = "",
             quiet: bool = False, lines: bool = False,
             name: Callable[[T], str] | None = None) -> Iterator[T]:
    """Iterate with progress on stderr.

    A tqdm bar when stderr is a terminal (its postfix ``name(item)``, the item being
    worked on); otherwise, with ``lines``, a plain line every ``PROGRESS_PERIOD`` s once
    the work has run that long (items done, seconds, the item being worked on) and a
    last line at the end; nothing when ``quiet``.
    """
    if quiet:
        yield from items
        return
    if sys.stderr.isatty():
        try:
            from tqdm import tqdm
        except ImportError:  # pragma: no cover - tqdm is a dependency
            pass
        else:
            bar = tqdm(items, total=total, desc=desc, file=sys.stderr, leave=False)
            try:
                for item in bar:
                    if name is not None:
                        bar.set_postfix_str(name(item))
                    yield item
            finally:
                bar.close()
            return
    if not lines:
        yield from items
        return
    with _Heartbeat(desc, total) as beat:
        for item in items:
            beat.current = "" if name is None else name(item)
            yield item
            beat.done += 1


class _Heartbeat:
    """Plain progress lines on stderr from a timer thread: one every ``PROGRESS_PERIOD`` s
    (items done of ``total``, seconds since the start, the item being worked on) and,
    when any was written, a last one at the end."""

    def __init__(self, desc: str, total: int | None):
        self.desc, self.total = desc, total
        self.done, self.current = 0, ""
        self.printed = False
        self.stop = threading.Event()

    def _line(self, final: bool = False) -> None:
        of = f"/{self.total}" if self.total is not None else ""
        now = "" if final or not self.current else f"; running {self.current}"
        sys.stderr.write(f"feedplan: {self.desc}: {self.done}{of} done, "
                         f"{time.monotonic() - self.t0:.1f} s{now}\n")
        sys.stderr.flush()
        self.printed = True

    def _beat(self) -> None:
        while not self.stop.wait(PROGRESS_PERIOD):
            self._line()

    def __enter__(self) -> _Heartbeat:
        self.t0 = time.monotonic()
        self.thread = threading.Thread(target=self._beat, daemon=True)
        self.thread.start()
        return self

    def __exit__(self, *exc: Any) -> None:
        self.stop.set()
        self.thread.join()
        if self.printed:
            self._line(final=True)


def _limit_values(args: argparse.Namespace, base: Limits | None = None) -> dict[str, Any]:
    """The Limits fields given by the options of ``args`` (absent ones left out).

    ``--period`` belongs to ``--chord-error``: without it (and without a chord error in
    ``base``) it is refused; ``--chord-error`` without it takes the verb's sampling
    period (``sample``, ``compare``), the period of ``base``, or ``DEFAULT_CHORD_PERIOD``.
    """
    given = {f: getattr(args, f, None) for f in ("vmax", "amax", "jmax", "axis_vmax",
                                                 "chord_error")}
    out = {f: v for f, v in given.items() if v is not None}
    if hasattr(args, "chord_period"):
        period = args.chord_period
        if period is not None and args.chord_error is None and (
                base is None or base.chord_error is None):
            raise InvalidInputError(
                f"--period {_option_text(period)}: the interpolation period [s] belongs to "
                f"the chord error bound; give --chord-error DELTA [mm] with it (or leave "
                f"--period out)")
    else:  # the verb's own --period, its sampling period
        period = getattr(args, "period", None) if args.chord_error is not None else None
    if period is None and args.chord_error is not None:
        period = base.period if base is not None and base.period is not None \
            else DEFAULT_CHORD_PERIOD
    if period is not None:
        out["period"] = period
    return out


def _option_text(value: Any) -> str:
    if isinstance(value, tuple):
        return ",".join(f"{v:g}" for v in value)
    return f"{value:g}" if isinstance(value, float) else str(value)


def _named(exc: InvalidInputError, values: dict[str, Any]) -> InvalidInputError:
    """``exc`` with the option and value that set the field it names, when one did."""
    m = re.match(r"[a-z_]+", str(exc))
    field = m.group(0) if m else ""
    if field in values:
        return InvalidInputError(f"{LIMIT_OPTIONS[field]} {_option_text(values[field])}: {exc}")
    return exc


def _limits_from(values: dict[str, Any], base: Limits | None = None) -> Limits:
    try:
        return (base or Limits()).replace(**values)
    except InvalidInputError as exc:
        raise _named(exc, values) from None


def _check_axes(limits: Limits, dim: int, values: dict[str, Any]) -> None:
    """Per-axis counts against the path's ``dim``, naming the option that gave them."""
    try:
        limits.for_dim(dim)
    except InvalidInputError as exc:
        raise _named(exc, values) from None


def _limits(args: argparse.Namespace) -> Limits:
    if args.vmax is None and args.amax is None and args.jmax is None:
        raise InvalidInputError("limits: give at least one of --vmax [mm/s], --amax [mm/s^2], "
                                "--jmax [mm/s^3] to plan a path")
    return _limits_from(_limit_values(args))


def _override_limits(args: argparse.Namespace, base: Limits | None) -> Limits | None:
    values = _limit_values(args, base)
    if not values:
        return base
    return _limits_from(values, base)


def _existing(file: str) -> FsPath:
    p = FsPath(file)
    if not p.exists():
        raise InvalidInputError(f"file not found: {file}")
    if p.is_dir():
        raise InvalidInputError(f"expected a file, got the folder {file}")
    return p


def _read_json(p: FsPath) -> Any:
    try:
        return json.loads(p.read_text())
    except json.JSONDecodeError as exc:
        raise InvalidInputError(
            f"{p} is not valid JSON: {exc.msg} at line {exc.lineno} column {exc.colno}"
        ) from None
    except UnicodeDecodeError:
        raise InvalidInputError(f"{p} is not a text (UTF-8) JSON file") from None


def load_input(file: str, kinds: Sequence[str] = ("plan", "path"),
               gcode: dict[str, Any] | None = None) -> tuple[str, Any]:
    """Read ``file`` as a plan, a path or samples; return ``(kind, object)``.

    The kind is chosen by content and suffix: G-code suffixes give a path (through
    :func:`feedplan.read_gcode`, with the keyword options ``gcode``), ``.csv``/``.npz``
    give samples, JSON with ``"format": "feedplan-plan/1"`` gives a plan, any other
    JSON a path.

    Raises
    ------
    InvalidInputError
        Missing file, malformed JSON or content, or a kind not in ``kinds``.
    """
    p = _existing(file)
    suffix = p.suffix.lower()
    if suffix in GCODE_SUFFIXES:
        kind, obj = "path", _read_gcode(p, gcode or {})
    elif suffix in SAMPLE_SUFFIXES:
        kind, obj = "samples", load_samples(p)
    else:
        data = _read_json(p)
        if isinstance(data, dict) and str(data.get("format", "")).startswith("feedplan-plan"):
            kind, obj = "plan", _plan_from_dict(p, data)
        else:
            kind, obj = "path", _load_path(p, data)
    if kind not in kinds:
        raise InvalidInputError(f"{file}: expected {' or '.join(kinds)}, got a {kind} file")
    return kind, obj


def _plan_from_dict(p: FsPath, data: dict[str, Any]) -> Any:
    # (the planners' own segment types, FP_CA's and the grid optimizer's, register
    # when the package is imported)
    try:
        return Plan.from_dict(data)
    except (KeyError, TypeError, IndexError) as exc:
        raise InvalidInputError(f"{p}: malformed plan JSON ({type(exc).__name__}: "
                                f"{_one_line(exc)})") from None


def _load_path(p: FsPath, data: Any) -> Any:
    try:
        return load_path(p)
    except (KeyError, TypeError, IndexError, AttributeError) as exc:
        raise InvalidInputError(f"{p}: malformed path JSON ({type(exc).__name__}: "
                                f"{_one_line(exc)})") from None


def _read_gcode(p: FsPath, options: dict[str, Any]) -> Any:
    result = read_gcode(p, **options)
    warnings = list(getattr(result, "warnings", []) or [])
    if warnings:
        more = f" (and {len(warnings) - 1} more)" if len(warnings) > 1 else ""
        sys.stderr.write(f"feedplan: note: {p.name}: {_one_line(warnings[0])}{more}\n")
    return getattr(result, "path", result)


def _plan(path: Any, limits: Limits, method: str, args: argparse.Namespace | None = None) -> Any:
    """``feedplan.plan`` (the one road: feed caps, spans, pool, guard) with the planning
    options of ``args`` (``--workers``, ``--time-limit``, ``--quiet``)."""
    opts: dict[str, Any] = {}
    if args is not None:
        opts = {"workers": getattr(args, "workers", None),
                "time_limit": getattr(args, "time_limit", None)}
        if getattr(args, "quiet", False):
            opts["progress"] = False
    opts = {k: v for k, v in opts.items() if v is not None}
    return planners.plan(path, limits, method, **opts)


def _gcode_kwargs(args: argparse.Namespace) -> dict[str, Any]:
    """``read_gcode`` options given on the command line (``--blend``, ``--exact-stop``)."""
    out: dict[str, Any] = {}
    if getattr(args, "blend", None) is not None:
        out["blend"] = args.blend
    if getattr(args, "exact_stop", False):
        out["exact_stop"] = True
    return out


def _obtain_plan(args: argparse.Namespace, file: str) -> Any:
    kind, obj = load_input(file, gcode=_gcode_kwargs(args))
    if kind == "plan":
        flags = (args.vmax, args.amax, args.jmax, args.axis_vmax, args.chord_error,
                 getattr(args, "chord_period", None))
        if any(v is not None for v in flags):
            raise InvalidInputError(f"{file} is already a plan; limit options apply to paths only")
        return obj
    limits = _limits(args)
    _check_axes(limits, obj.dim, _limit_values(args))
    return _plan(obj, limits, args.method, args)


class _Stage:
    """A start line on stderr once a long step has run ``PROGRESS_PERIOD`` s, and an end
    line after it (nothing for short work, nothing when quiet)."""

    def __init__(self, what: str, quiet: bool = False):
        self.what, self.quiet = what, quiet
        self.started = False

    def _start(self) -> None:
        self.started = True
        sys.stderr.write(f"feedplan: {self.what} ...\n")
        sys.stderr.flush()

    def __enter__(self) -> _Stage:
        self.t0 = time.monotonic()
        self.timer = None
        if not self.quiet:
            self.timer = threading.Timer(PROGRESS_PERIOD, self._start)
            self.timer.daemon = True
            self.timer.start()
        return self

    def __exit__(self, *exc: Any) -> None:
        if self.timer is not None:
            self.timer.cancel()
        if self.started:
            sys.stderr.write(f"feedplan: {self.what}: done in "
                             f"{time.monotonic() - self.t0:.1f} s\n")


# ===================================================================== printing
def _fmt(x: float | None, digits: int = 6) -> str:
    if x is None:
        return "-"
    return f"{x:.{digits}g}"


def _table(rows: Sequence[Sequence[str]], header: Sequence[str] | None = None) -> str:
    all_rows = ([list(header)] if header else []) + [list(r) for r in rows]
    widths = [max(len(r[i]) for r in all_rows if i < len(r)) for i in range(len(all_rows[0]))]
    lines = []
    for n, r in enumerate(all_rows):
        lines.append("  ".join(c.ljust(w) for c, w in zip(r, widths, strict=False)).rstrip())
        if header and n == 0:
            lines.append("  ".join("-" * w for w in widths))
    return "\n".join(lines)


def plan_summary_text(plan: Any, name: str = "", max_rows: int = 30) -> str:
    """The summary printed by ``feedplan plan``: time, segments, peak ratios."""
    method = METHOD_NAMES.get(plan.method, plan.method)
    nspans = max(len(plan.stops) - 1, 1)
    out = [f"{name + ': ' if name else ''}{method}, total time {plan.total_time:.6f} s, "
           f"{len(plan.segments)} segments, {nspans} span{'s' if nspans > 1 else ''}"]
    if getattr(plan.path, "kinds", None) is not None:  # a G-code program
        out.append(str(cycle_time(plan)))
    out += _constructions_text(plan)
    rows = []
    for i, s in enumerate(plan.segments[:max_rows]):
        rows.append([str(i + 1), s.control, f"{s.u_start:.4f}", f"{s.u_end:.4f}",
                     f"{s.t_start:.4f}", f"{s.t_end:.4f}"])
    out.append(_table(rows, ["#", "control", "u from", "u to", "t from [s]", "t to [s]"]))
    if len(plan.segments) > max_rows:
        out.append(f"... {len(plan.segments) - max_rows} more segments")
    ratios = plan.peak_ratios()
    dim = plan.path.dim
    header = ["peak / limit"] + [axis_name(k) for k in range(dim)]
    prow = []
    for key in ("feed", "velocity", "acceleration", "jerk", "chord error", "feed cap"):
        if key not in ratios:
            continue
        if isinstance(ratios[key], dict):
            prow.append([key] + [f"{ratios[key][axis_name(k)]:.4f}" for k in range(dim)])
        else:
            prow.append([key] + [f"{ratios[key]:.4f}"] + [""] * (dim - 1))
    if prow:
        out.append(_table(prow, header))
    return "\n".join(out)


def _constructions_text(plan: Any) -> list[str]:
    """For a default ("auto") plan: how many spans each construction took, and on a
    plan of one span both times (the measured gap of the greedy FP_CJ)."""
    spans = [d for d in plan.diagnostics.get("spans") or [] if "construction" in d]
    if not spans:
        return []
    taken = Counter(d["construction"] for d in spans)
    parts = [f"{METHOD_NAMES.get(k, k)} {n}" for k, n in sorted(taken.items())]
    line = f"spans by construction: {', '.join(parts)}"
    if len(spans) == 1:
        d = spans[0]
        cj = (f"FP_CJ {d['time_cj']:.6f} s" if d.get("time_cj") is not None
              else f"FP_CJ gave up ({_first_line(d.get('cj_error'))})")
        lp = "" if d.get("time_lp") is None else f", LP {d['time_lp']:.6f} s"
        line += f" ({cj}{lp})"
    return [line]


def _first_line(text: Any, width: int = 90) -> str:
    t = str(text or "").splitlines()[0] if text else ""
    return t if len(t) <= width else t[:width - 3] + "..."


def block_table_text(plan: Any) -> str:
    """The per-block table of ``feedplan plan --blocks`` (see :func:`feedplan.block_table`):
    a row per piece and per G4 dwell (where the program dwells), then the machining,
    rapid, dwell and cycle time (see :func:`feedplan.cycle_time`)."""
    path = plan.path
    dwells = sorted(getattr(path, "dwells", ()), key=lambda d: d[0])
    source = dict(getattr(path, "line_text", {}) or {})
    rows = []
    k = 0

    def dwell_rows(until: float) -> None:
        nonlocal k
        while k < len(dwells) and dwells[k][0] <= until:
            _, seconds, line = dwells[k]
            text = source.get(line, "")
            rows.append([str(line) if line else "-", "dwell", "-", f"{seconds:.6f}", "0",
                         text if len(text) <= 32 else text[:29] + "..."])
            k += 1

    for r in block_table(plan):
        dwell_rows(r.u_start)
        line = "-" if r.lines is None else (str(r.lines[0]) if r.lines[0] == r.lines[1]
                                            else f"{r.lines[0]}-{r.lines[1]}")
        text = r.text if len(r.text) <= 32 else r.text[:29] + "..."
        rows.append([line, r.kind, "-" if r.feed_cap is None else f"{r.feed_cap:.6g}",
                     f"{r.time:.6f}", f"{r.peak_feed:.6g}", text])
    dwell_rows(np.inf)
    table = _table(rows, ["line", "kind", "F cap [mm/min]", "time [s]",
                          "peak feed [mm/min]", "block"])
    c = cycle_time(plan)
    totals = [["machining (feed moves)", f"{c.machining:.6f}"],
              ["rapid (G0)", f"{c.rapid:.6f}"], ["dwell (G4)", f"{c.dwell:.6f}"],
              ["cycle time", f"{c.total:.6f}"]]
    return table + "\n" + _table(totals, ["", "time [s]"])


def _peaks(plan: Any, per: int = 64) -> dict[str, Any]:
    """Peak |a_k| and |j_k| inside segments, and the largest jump of a_k between them."""
    dim = plan.path.dim
    acc_max = np.zeros(dim)
    jerk_max = np.zeros(dim)
    feed_max = 0.0
    ends = []
    for seg in plan.segments:
        u, s, w, z = seg.state(np.linspace(seg.t_start, seg.t_end, per))
        _, _, acc, jerk, feed = axis_kinematics(plan.path, u, s, w, z)
        acc_max = np.maximum(acc_max, np.nanmax(np.abs(acc), axis=0))
        jerk_max = np.maximum(jerk_max, np.nanmax(np.abs(jerk), axis=0))
        feed_max = max(feed_max, float(np.nanmax(feed)))
        ends.append((acc[0], acc[-1]))
    jump = np.zeros(dim)
    for (_, a_end), (a_next, _) in zip(ends[:-1], ends[1:], strict=True):
        jump = np.maximum(jump, np.abs(a_next - a_end))
    return {"feed": feed_max, "acceleration": acc_max, "jerk": jerk_max, "accel_jump": jump}


def _speed_bound_rows(ra: dict[str, Any], rb: dict[str, Any], dim: int) -> list[list[str]]:
    """Rows of peak / bound for the axis velocity, the chord error and the feed caps."""
    rows = []
    if "velocity" in ra or "velocity" in rb:
        for k in range(dim):
            a = axis_name(k)
            rows.append([f"peak |v_{a}| / axis velocity bound",
                         *(_fmt(r["velocity"][a], 4) if "velocity" in r else "-"
                           for r in (ra, rb))])
    for key, label in (("chord error", "peak chord error / bound"),
                       ("feed cap", "peak feed / block feed cap")):
        if key in ra or key in rb:
            rows.append([label, *(_fmt(r.get(key), 4) for r in (ra, rb))])
    return rows


def compare_text(plan_ca: Any, plan_cj: Any, label: str = "FP_CJ") -> str:
    """The side-by-side table printed by ``feedplan compare``; ``label`` names the
    jerk-limited column."""
    dim = plan_ca.path.dim
    pa, pj = _peaks(plan_ca), _peaks(plan_cj)
    rows = [
        ["total time [s]", f"{plan_ca.total_time:.6f}", f"{plan_cj.total_time:.6f}"],
        ["segments", str(len(plan_ca.segments)), str(len(plan_cj.segments))],
        ["peak feed [mm/s]", _fmt(pa["feed"]), _fmt(pj["feed"])],
    ]
    for k in range(dim):
        a = axis_name(k)
        rows.append([f"peak |a_{a}| [mm/s^2]", _fmt(pa["acceleration"][k]),
                     _fmt(pj["acceleration"][k])])
    for k in range(dim):
        a = axis_name(k)
        rows.append([f"peak |j_{a}| in segments [mm/s^3]", _fmt(pa["jerk"][k]),
                     _fmt(pj["jerk"][k])])
    for k in range(dim):
        a = axis_name(k)
        rows.append([f"largest jump of a_{a} [mm/s^2]", _fmt(pa["accel_jump"][k], 4),
                     _fmt(pj["accel_jump"][k], 4)])
    rows += _speed_bound_rows(plan_ca.peak_ratios(), plan_cj.peak_ratios(), dim)
    text = _table(rows, ["", "FP_CA", label])
    ratio = plan_cj.total_time / plan_ca.total_time
    return text + f"\ntime ratio {label} / FP_CA = {ratio:.4f}"


# ===================================================================== commands
def cmd_plan(args: argparse.Namespace) -> int:
    files = list(args.paths)
    many = len(files) > 1
    out_dir = FsPath(args.output) if (many and args.output) else None
    texts = []
    for file in progress(files, total=len(files), desc="planning", quiet=args.quiet):
        plan = _obtain_plan(args, file)
        name = FsPath(file).stem
        texts.append(plan_summary_text(plan, name if many else "", args.max_rows))
        if args.blocks:
            texts.append(block_table_text(plan))
        if args.output:
            target = out_dir / f"{name}.plan.json" if out_dir else FsPath(args.output)
            target.parent.mkdir(parents=True, exist_ok=True)
            plan.save(target)
            texts.append(f"plan written to {target}")
        if args.plot:
            written = write_figures(plan, args.plot, stem=name, formats=args.format)
            texts.append(f"{len(written)} figures written to {args.plot}/")
        print("\n".join(texts))
        texts.clear()
    return EXIT_OK


def cmd_sample(args: argparse.Namespace) -> int:
    plan = _obtain_plan(args, args.input)
    with _Stage(f"sampling {plan.total_time:.6g} s of motion every {args.period:g} s",
                args.quiet):
        samples = sampling.sample(plan, args.period)
    out = FsPath(args.output)
    out.parent.mkdir(parents=True, exist_ok=True)
    samples.save(out)
    n = len(np.atleast_1d(getattr(samples, "t", [])))
    print(f"{n} samples at period {args.period:g} s over {plan.total_time:.6f} s "
          f"written to {out}")
    return EXIT_OK


def _verdict(result: Any) -> bool:
    for name in ("ok", "passed", "passes", "feasible"):
        if hasattr(result, name):
            v = getattr(result, name)
            return bool(v() if callable(v) else v)
    return bool(result)


def cmd_verify(args: argparse.Namespace) -> int:
    kind, obj = load_input(args.input, kinds=("plan", "samples"))
    base = obj.limits if kind == "plan" else getattr(obj, "limits", None)
    limits = _override_limits(args, base)
    kwargs: dict[str, Any] = {}
    if limits is not None and limits is not base:
        kwargs["limits"] = limits
    if limits is not None and limits is not base:
        _check_axes(limits, obj.path.dim if kind == "plan" else obj.dim,
                    _limit_values(args, base))
    if args.rtol is not None:
        kwargs["rtol"] = args.rtol
    with _Stage(f"verifying {args.input}", args.quiet):
        result = verify(obj, **kwargs)
    print(str(result))
    where = _violation_sources(result, getattr(obj, "path", None))
    if where:
        print("\n".join(where))
    return EXIT_OK if _verdict(result) else EXIT_VERIFY_FAILED


def _violation_sources(result: Any, path: Any) -> list[str]:
    """The G-code block of each failed peak and rest check, when the path keeps its
    source lines (a plan over a :class:`~feedplan.gcode.GcodeProgram` in memory)."""
    out = []
    checks = [p for d in getattr(result, "peaks", {}).values() for p in d.values()]
    checks += list(getattr(result, "rest", []))
    for c in checks:
        if getattr(c, "ok", True) or getattr(c, "u", None) is None:
            continue
        src = source_at(path, c.u)
        if src:
            what = getattr(c, "quantity", "rest")
            out.append(f"{what} at u = {c.u:.6f}: {src}")
    return out


def cmd_compare(args: argparse.Namespace) -> int:
    _, path = load_input(args.path, kinds=("path",))
    limits = _limits(args)
    _check_axes(limits, path.dim, _limit_values(args))
    plans = {}
    label = "FP_CJ"
    for method in progress(("ca", "cj"), total=2, desc="planning"):
        try:
            plans[method] = _plan(path, limits, method)
        except InvalidInputError as exc:
            # FP_CJ refuses the axis velocity bound on a curved span; the jerk-limited
            # side is then the default method's plan, which honours it, and says so
            if method != "cj" or limits.axis_vmax is None:
                raise
            sys.stderr.write(f"feedplan: {_one_line(str(exc))}; the jerk-limited column "
                             f"is the default method's plan (auto)\n")
            plans[method], label = _plan(path, limits, "auto"), "auto"
    print(f"{FsPath(args.path).name}: FP_CA vs {label}")
    print(compare_text(plans["ca"], plans["cj"], label))
    vib = None
    if args.modes:
        vib = _vibration(plans["ca"], plans["cj"], args.modes, args.period, label)
    if args.plot and not args.no_plot:
        stem = FsPath(args.path).stem
        files = write_figures(plans["ca"], args.plot, f"{stem}-ca", args.format)
        files += write_figures(plans["cj"], args.plot, f"{stem}-cj", args.format)
        files += write_comparison(plans["ca"], plans["cj"], args.plot, f"{stem}-compare",
                                  args.format)
        if vib is not None:
            fig = spectrum_figure([vib["result_a"], vib["result_b"]], ["FP_CA", label])
            files += [save_figure(fig, FsPath(args.plot) / f"{stem}-spectrum.{fmt}")
                      for fmt in args.format]
        print(f"{len(files)} figures written to {args.plot}/")
    return EXIT_OK


def _vibration(plan_ca: Any, plan_cj: Any, modes: list[tuple[float, float]],
               period: float, label: str = "FP_CJ") -> dict[str, Any]:
    from .vibration import compare  # (scipy.signal: loaded for the vibration only)

    vib = compare(sampling.sample(plan_ca, period), sampling.sample(plan_cj, period), modes)
    a, b = vib["a"], vib["b"]
    rows = [
        ["peak structural acceleration [g]", _fmt(a["peak_g"], 4), _fmt(b["peak_g"], 4),
         _fmt(vib["peak_ratio"], 4)],
        ["largest residual at stops [mm]", _fmt(a["residual_mm"], 4), _fmt(b["residual_mm"], 4),
         _fmt(vib["residual_ratio"], 4)],
        ["contour error [mm]", _fmt(a["contour_error_mm"], 4), _fmt(b["contour_error_mm"], 4),
         _fmt(vib["contour_ratio"], 4)],
    ]
    text = ", ".join(f"{f:g} Hz zeta {z:g}" for f, z in modes)
    print(f"vibration (modes {text}; samples every {period:g} s)")
    print(_table(rows, ["", "FP_CA", label, f"{label} / FP_CA"]))
    return vib


def cmd_demo(args: argparse.Namespace) -> int:
    only = None if args.cases is None else [c.strip() for c in args.cases.split(",") if c.strip()]
    report = run_demo(args.out, formats=args.format,
                      progress=functools.partial(progress, quiet=args.quiet, lines=True),
                      only=only, time_limit_s=args.time_limit)
    print(f"demo report: {report}")
    print(f"figures: {report.parent}/")
    return EXIT_OK


# ===================================================================== entry point
def _fail(message: str, code: int) -> int:
    sys.stderr.write(f"feedplan: error: {_one_line(message)}\n")
    return code


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``feedplan`` command with ``argv`` (default ``sys.argv[1:]``); return the
    exit status."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version, or a usage error already printed
        return int(exc.code or 0) if not isinstance(exc.code, str) else EXIT_BAD_INPUT
    try:
        return int(args.func(args) or 0)
    except InfeasibleError as exc:
        where = []
        if getattr(exc, "step", ""):
            where.append(f"step {exc.step}")
        if getattr(exc, "u", None) is not None:
            where.append(f"u = {exc.u:.6g}")
        return _fail(f"infeasible{' (' + ', '.join(where) + ')' if where else ''}: {exc}",
                     EXIT_INFEASIBLE)
    except TimeLimitError as exc:
        return _fail(str(exc), EXIT_TIME_LIMIT)
    except (FeedplanError, json.JSONDecodeError) as exc:
        return _fail(str(exc), EXIT_BAD_INPUT)
    except OSError as exc:
        what = exc.strerror or str(exc)
        return _fail(f"{exc.filename}: {what}" if exc.filename else what, EXIT_BAD_INPUT)
    except KeyboardInterrupt:
        return _fail("interrupted", 130)
    except Exception as exc:  # a bug: one line unless asked for the traceback
        if os.environ.get("FEEDPLAN_DEBUG"):
            raise
        return _fail(f"internal error {type(exc).__name__}: {exc} "
                     "(set FEEDPLAN_DEBUG=1 for the traceback)", EXIT_INTERNAL)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
