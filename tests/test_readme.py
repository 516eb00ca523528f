"""README.md's examples run as written.

Every fenced block of README.md is exercised; a block in an unknown language fails.

* ```python blocks run, each in a fresh temporary folder (the current directory during
  the block).
* ```sh / ```console blocks run line by line in that block's folder: ``echo '...' > FILE``
  and ``cat > FILE <<'EOF'`` ... ``EOF`` write their files, every ``feedplan ...`` line
  (after an optional ``$ `` prompt) runs in-process through ``feedplan.cli.main`` and
  must exit with 0, ``make TARGET`` names a target of the Makefile and
  ``pip install -e '.[EXTRA]'`` an extra of pyproject.toml (neither is run: they set up
  a virtual environment); any other line fails. In a console block the lines after a
  ``$`` command, up to the next one, are that command's expected output: numbers must
  agree to 1e-3 relative, every other word exactly.
* ```json blocks must load: a path file through ``feedplan.path_from_dict``, a limits
  object through ``feedplan.Limits.from_dict``.

A command that names an input file that is neither written by its block nor in the
repository fails too: every example must run on a fresh clone.
"""

from __future__ import annotations

import json
import math
import re
import shlex
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"

_FENCE = re.compile(r"^```([\w+-]*)[ \t]*\n(.*?)^```[ \t]*$", re.S | re.M)
_ECHO = re.compile(r"^echo '([^']*)' > (\S+)$")
_HEREDOC = re.compile(r"^cat > (\S+) <<'(\w+)'$")
_MAKE = re.compile(r"^make (\w+)\b")
_PIP = re.compile(r"^pip install -e (?:\.|'\.\[(\w+)\]')(?:\s|$)")
SHELL_LANGS = ("sh", "console")


def _blocks() -> list[tuple[str, int, str]]:
    """(language, first line number, text) of every fenced block of README.md."""
    text = README.read_text()
    return [(m.group(1), text.count("\n", 0, m.start()) + 2, m.group(2))
            for m in _FENCE.finditer(text)]


BLOCKS = _blocks()
PYTHON = [(line, code) for lang, line, code in BLOCKS if lang == "python"]
SHELL = [(lang, line, code) for lang, line, code in BLOCKS if lang in SHELL_LANGS]
JSON = [(line, code) for lang, line, code in BLOCKS if lang == "json"]


@pytest.fixture
def in_tmp(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    return tmp_path


def test_readme_has_examples_in_known_languages():
    assert len(PYTHON) >= 5 and len(SHELL) >= 3 and JSON
    unknown = [(lang, line) for lang, line, _ in BLOCKS
               if lang not in ("python", "json", *SHELL_LANGS)]
    assert not unknown, f"fenced blocks the test does not run: {unknown}"


def test_readme_size_and_links():
    text = README.read_text()
    assert len(text.encode()) < 25_000
    for target in re.findall(r"\]\(([^)#]+)\)", text):
        if "://" not in target:
            assert (ROOT / target).exists(), f"README links to {target}, not in the repository"


@pytest.mark.parametrize("line, code", PYTHON, ids=[f"line{ln}" for ln, _ in PYTHON])
def test_python_block_runs(line, code, in_tmp):
    exec(compile(code, f"README.md:{line}", "exec"), {"__name__": "__readme__"})


@pytest.mark.parametrize("line, code", JSON, ids=[f"line{ln}" for ln, _ in JSON])
def test_json_block_loads(line, code):
    import feedplan

    data = json.loads(code)
    if data.get("type") == "Limits":
        feedplan.Limits.from_dict(data)
    else:
        assert data.get("format") == "feedplan-path/1", f"README.md:{line}: not a path file"
        path = feedplan.path_from_dict(data["path"])
        assert path.evaluate(0.5).shape == (path.dim,)


def _inputs(argv: list[str]) -> list[str]:
    """Arguments that name input files (a suffix; after -o/--out/--plot nothing is read)."""
    out, skip = [], False
    for a in argv:
        if skip:
            skip = False
            continue
        if a in ("-o", "--output", "--out", "--plot", "--json"):
            skip = True
            continue
        if not a.startswith("-") and Path(a).suffix:
            out.append(a)
    return out


def _same_output(expected: list[str], got: list[str]) -> bool:
    """Line by line, word by word: numbers to 1e-3 relative, other words exactly."""
    if len(expected) != len(got):
        return False
    for e_line, g_line in zip(expected, got, strict=True):
        e_words, g_words = e_line.split(), g_line.split()
        if len(e_words) != len(g_words):
            return False
        for e, g in zip(e_words, g_words, strict=True):
            if e == g:
                continue
            try:
                if not math.isclose(float(e), float(g), rel_tol=1e-3, abs_tol=1e-9):
                    return False
            except ValueError:
                return False
    return True


def _commands(code: str) -> list[tuple[int, str, list[str]]]:
    """(offset, command, expected output lines) of a shell block; heredocs as one item."""
    lines = code.splitlines()
    out: list[tuple[int, str, list[str]]] = []
    k = 0
    while k < len(lines):
        raw = lines[k]
        prompt = raw.startswith("$ ")
        cmd = raw.removeprefix("$ ").strip()
        heredoc = _HEREDOC.match(cmd)
        if heredoc:
            end = lines.index(heredoc.group(2), k + 1)
            out.append((k, cmd, lines[k + 1:end]))
            k = end + 1
            continue
        if prompt or not out or not out[-1][1].startswith("$"):
            out.append((k, ("$ " if prompt else "") + cmd, []))
        else:  # output of the last prompted command
            out[-1][2].append(raw)
        k += 1
    return out


@pytest.mark.parametrize("lang, line, code", SHELL, ids=[f"line{ln}" for _, ln, _ in SHELL])
def test_shell_block_runs(lang, line, code, in_tmp, capsys):
    from feedplan.cli import main

    targets = set(re.findall(r"^([\w-]+):", (ROOT / "Makefile").read_text(), re.M))
    extras = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
                 ["optional-dependencies"])
    for k, item, body in _commands(code):
        where = f"README.md:{line + k}"
        cmd = re.sub(r"\s+#.*$", "", item.removeprefix("$ ")).strip()
        if not cmd or cmd.startswith("#"):
            continue
        heredoc, echo = _HEREDOC.match(cmd), _ECHO.match(cmd)
        if heredoc:
            Path(heredoc.group(1)).write_text("\n".join(body) + "\n")
            continue
        if echo:
            Path(echo.group(2)).write_text(echo.group(1) + "\n")
            continue
        if _MAKE.match(cmd):
            assert _MAKE.match(cmd).group(1) in targets, f"{where}: no make target in `{cmd}`"
            continue
        if _PIP.match(cmd):
            extra = _PIP.match(cmd).group(1)
            assert extra is None or extra in extras, f"{where}: no extra {extra!r}"
            continue
        assert cmd.startswith("feedplan "), f"{where}: the test does not run `{cmd}`"
        argv = shlex.split(cmd)[1:]
        missing = [a for a in _inputs(argv) if not Path(a).exists() and not (ROOT / a).exists()]
        assert not missing, f"{where}: needs {missing}, neither written nor in the repository"
        argv = [a if Path(a).exists() or not (ROOT / a).exists() else str(ROOT / a)
                for a in argv]
        capsys.readouterr()
        status = main(argv)
        captured = capsys.readouterr()
        assert status == 0, (f"{where}: `{cmd}` exited with {status}\n"
                             f"{captured.out}\n{captured.err}")
        if lang == "console" and body:
            got = captured.out.rstrip("\n").splitlines()
            assert _same_output(body, got), (f"{where}: `{cmd}` printed\n{captured.out}\n"
                                             f"README shows\n" + "\n".join(body))
