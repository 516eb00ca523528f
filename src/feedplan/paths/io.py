"""JSON (de)serialization of every path type.

A path file is ``{"format": "feedplan-path/1", "path": {"type": ..., ...}}``; the
inner object is what ``path.to_dict()`` returns (documented in the README section
"Path and limits formats"). Floats are written with ``repr`` precision by the json
module, so a round trip reproduces evaluations bit for bit.
"""

from __future__ import annotations

import json
from pathlib import Path as FsPath
from typing import Any

from ..errors import InvalidInputError
from .base import Path, path_to_dict
from .bspline import BSpline
from .composite import Composite
from .polynomial import Bezier, Polynomial
from .primitives import Arc, Helix, Line

PATH_FORMAT = "feedplan-path/1"

# type -> (required fields, optional fields)
_FIELDS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "Line": (("p0", "p1"), ()),
    "Arc": (("center", "radius", "start_angle", "end_angle"), ()),
    "Helix": (("center", "radius", "pitch", "turns"), ("start_angle", "plane")),
    "Polynomial": (("coefficients",), ()),
    "Bezier": (("control_points",), ()),
    "BSpline": (("control_points",), ("degree", "knots", "weights")),
    "ExpressionPath": (("expressions",), ()),
    "Composite": (("pieces",), ("stop_at_joints", "feed_cap")),
}


def _expression_path(**kwargs: Any) -> Path:
    """An ExpressionPath (its module, which brings sympy, is loaded on first use)."""
    from .expression import ExpressionPath

    return ExpressionPath(**kwargs)


# type -> the class (or a function) that builds it from the fields
_CLASSES: dict[str, Any] = {
    "Line": Line, "Arc": Arc, "Helix": Helix, "Polynomial": Polynomial, "Bezier": Bezier,
    "BSpline": BSpline, "ExpressionPath": _expression_path, "Composite": Composite,
}


def path_from_dict(data: Any, where: str = "path") -> Path:
    """Rebuild a path from :func:`path_to_dict` output; bad data raise InvalidInputError."""
    if not isinstance(data, dict):
        raise InvalidInputError(f"{where} must be a JSON object; got {type(data).__name__}")
    if "type" not in data:
        raise InvalidInputError(f"{where}: missing field 'type' (one of {sorted(_FIELDS)})")
    kind = data["type"]
    if kind not in _FIELDS:
        raise InvalidInputError(
            f"{where}: unknown path type {kind!r}; expected one of {sorted(_FIELDS)}"
        )
    required, optional = _FIELDS[kind]
    missing = [f for f in required if f not in data]
    if missing:
        raise InvalidInputError(f"{where} ({kind}): missing field(s) {missing}")
    unknown = sorted(set(data) - {"type", *required, *optional})
    if unknown:
        raise InvalidInputError(f"{where} ({kind}): unknown field(s) {unknown}")
    kwargs = {k: v for k, v in data.items() if k != "type"}
    if kind == "Composite":
        pieces = kwargs.pop("pieces")
        if not isinstance(pieces, list):
            raise InvalidInputError(f"{where} (Composite): 'pieces' must be a list")
        kwargs["pieces"] = [path_from_dict(p, f"{where}.pieces[{i}]")
                            for i, p in enumerate(pieces)]
    try:
        return _CLASSES[kind](**kwargs)
    except InvalidInputError as exc:
        raise InvalidInputError(f"{where} ({kind}): {exc}") from None
    except TypeError as exc:  # e.g. a field of the wrong JSON kind
        raise InvalidInputError(f"{where} ({kind}): {exc}") from None


def save_path(path: Path, file: str | FsPath) -> None:
    """Write ``path`` as JSON ``{"format": "feedplan-path/1", "path": {...}}``."""
    doc = {"format": PATH_FORMAT, "path": path_to_dict(path)}
    FsPath(file).write_text(json.dumps(doc, indent=1))


def load_path(file: str | FsPath) -> Path:
    """Read a path written by :func:`save_path` (or by hand, see the README)."""
    try:
        text = FsPath(file).read_text()
    except FileNotFoundError:
        raise InvalidInputError(f"path file not found: {file}") from None
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InvalidInputError(f"path file {file} is not valid JSON: {exc}") from None
    if not isinstance(doc, dict) or doc.get("format") != PATH_FORMAT:
        got = doc.get("format") if isinstance(doc, dict) else type(doc).__name__
        raise InvalidInputError(
            f"path file {file} must have \"format\": \"{PATH_FORMAT}\"; got {got!r}"
        )
    if "path" not in doc:
        raise InvalidInputError(f"path file {file}: missing field 'path'")
    return path_from_dict(doc["path"])
