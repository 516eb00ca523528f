"""The package's import structure: no import circles, none hidden in a function.

* The module-level import graph of ``feedplan`` (read from the sources with ``ast``)
  has no cycle. An import counts where it runs when its module is imported: in the
  module's body, its class bodies and its ``if`` / ``try`` / ``with`` blocks, but not
  in ``if TYPE_CHECKING:`` (annotations only) nor in a function. ``from X import n``
  is an edge to the module ``X.n`` where that is a module, else to ``X`` (a name of its
  ``__init__``); importing a module also runs its packages' ``__init__``, an edge to
  each of them (except the importer's own packages, which are running already).
* No function imports a feedplan module, by an import statement or by
  ``importlib.import_module``, except the entries of :data:`LAZY`: each loads a heavy
  dependency on first use, which keeps ``import feedplan`` and the command line's
  start-up short. A deferred import that hides a circle is refused by the first test
  once it is moved to the module level, and by the second while it stays deferred;
  the graph with the imports of :data:`LAZY` added has no cycle either (they wait for
  their cost only).
"""

from __future__ import annotations

import ast
import importlib.util
import subprocess
import sys
from fnmatch import fnmatch
from pathlib import Path

import pytest

# (found, not imported: the graph is read even where a circle breaks the import)
PACKAGE = Path(importlib.util.find_spec("feedplan").origin).resolve().parent

#: (module, function, imported module) -> why the import waits for the first call
LAZY = {
    ("feedplan", "__getattr__", "feedplan.vibration"):
        "scipy.signal (~0.8 s, where `import feedplan` takes ~1.3 s)",
    ("feedplan", "__getattr__", "feedplan.paths"):
        "ExpressionPath, through feedplan.paths.__getattr__ (sympy, ~0.5 s)",
    ("feedplan.paths", "__getattr__", "feedplan.paths.expression"): "sympy (~0.5 s)",
    ("feedplan.paths.io", "_expression_path", "feedplan.paths.expression"):
        "sympy, for an ExpressionPath in a path file only",
    ("feedplan.planners", "_plan_span", "feedplan.planners.*"):
        "a method's module on the method's first use (FP_CJ, the grid optimizer with "
        "highspy and the default method: ~0.1 s, several per cent of `import feedplan`)",
    ("feedplan.cli", "_vibration", "feedplan.vibration"): "scipy.signal",
    ("feedplan.demo", "_vibration", "feedplan.vibration"): "scipy.signal",
}


def _modules() -> dict[str, tuple[Path, bool]]:
    """Module name -> (file, whether it is a package's ``__init__``)."""
    out = {}
    for f in sorted(PACKAGE.rglob("*.py")):
        parts = list(f.relative_to(PACKAGE.parent).with_suffix("").parts)
        is_pkg = parts[-1] == "__init__"
        out[".".join(parts[:-1] if is_pkg else parts)] = (f, is_pkg)
    return out


MODULES = _modules()


def _packages(name: str) -> list[str]:
    """The packages containing module ``name``, outermost first."""
    parts = name.split(".")
    return [".".join(parts[:i]) for i in range(1, len(parts))]


def _internal(name: str) -> bool:
    return name == "feedplan" or name.startswith("feedplan.")


def _targets(module: str, is_pkg: bool, node: ast.Import | ast.ImportFrom) -> set[str]:
    """The feedplan modules that ``node`` in ``module`` runs (see the module notes)."""
    if isinstance(node, ast.Import):
        named = [a.name for a in node.names]
    else:
        if node.level:
            base = module.split(".") if is_pkg else module.split(".")[:-1]
            base = base[:len(base) - node.level + 1]
            source = ".".join(base + ([node.module] if node.module else []))
        else:
            source = node.module or ""
        named = [f"{source}.{a.name}" if f"{source}.{a.name}" in MODULES else source
                 for a in node.names]
    running = {module, *_packages(module)}
    out = set()
    for name in filter(_internal, named):
        out.add(name)
        out.update(p for p in _packages(name) if p not in running)
    return out


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING"
            or isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _import_time_nodes(body: list[ast.stmt]):
    """The import statements of ``body`` that run when the module is imported."""
    for node in body:
        if isinstance(node, ast.Import | ast.ImportFrom):
            yield node
        elif isinstance(node, ast.If):
            if not _is_type_checking(node.test):
                yield from _import_time_nodes(node.body)
            yield from _import_time_nodes(node.orelse)
        elif isinstance(node, ast.Try | ast.TryStar):
            for block in (node.body, *(h.body for h in node.handlers), node.orelse,
                          node.finalbody):
                yield from _import_time_nodes(block)
        elif isinstance(node, ast.With | ast.For | ast.While | ast.ClassDef):
            yield from _import_time_nodes(node.body)
            yield from _import_time_nodes(getattr(node, "orelse", []))


def import_graph() -> dict[str, set[str]]:
    """Module -> the feedplan modules its import runs."""
    graph = {}
    for module, (file, is_pkg) in MODULES.items():
        tree = ast.parse(file.read_text(), str(file))
        graph[module] = set().union(*(_targets(module, is_pkg, n)
                                      for n in _import_time_nodes(tree.body))) - {module}
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One cycle of ``graph`` as [m0, m1, ..., m0], or None."""
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    path: list[str] = []

    def visit(m: str) -> list[str] | None:
        state[m] = 1
        path.append(m)
        for n in sorted(graph.get(m, ())):
            if state.get(n) == 1:
                return [*path[path.index(n):], n]
            if n not in state and (found := visit(n)):
                return found
        path.pop()
        state[m] = 2
        return None

    for m in sorted(graph):
        if m not in state and (found := visit(m)):
            return found
    return None


def _dynamic_name(module: str, is_pkg: bool, arg: ast.expr) -> str:
    """The module an ``importlib.import_module`` argument names; ``*`` for a part only
    known at run time (``?`` for the whole name)."""
    package = module if is_pkg else module.rpartition(".")[0]
    if isinstance(arg, ast.Constant) and isinstance(arg.value, str):
        return arg.value
    if isinstance(arg, ast.JoinedStr):
        parts = []
        for v in arg.values:
            if isinstance(v, ast.Constant):
                parts.append(str(v.value))
            elif isinstance(v.value, ast.Name) and v.value.id == "__name__":
                parts.append(module)
            elif isinstance(v.value, ast.Name) and v.value.id == "__package__":
                parts.append(package)
            else:
                parts.append("*")
        return "".join(parts)
    return "?"


def _is_import_call(node: ast.Call) -> bool:
    """``importlib.import_module(...)``, ``import_module(...)`` or ``__import__(...)``."""
    return (bool(node.args)
            and (isinstance(node.func, ast.Attribute) and node.func.attr == "import_module"
                 or isinstance(node.func, ast.Name)
                 and node.func.id in ("import_module", "__import__")))


def _deferred_in(module: str, is_pkg: bool, node: ast.AST, where: tuple[str, ...],
                 in_function: bool, found: set[tuple[str, str, str]]) -> None:
    for child in ast.iter_child_nodes(node):
        if isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
            _deferred_in(module, is_pkg, child, (*where, child.name),
                         in_function or not isinstance(child, ast.ClassDef), found)
            continue
        if isinstance(child, ast.Lambda):
            _deferred_in(module, is_pkg, child, (*where, "<lambda>"), True, found)
            continue
        if in_function and isinstance(child, ast.Import | ast.ImportFrom):
            found.update((module, ".".join(where), name)
                         for name in _targets(module, is_pkg, child))
        if in_function and isinstance(child, ast.Call) and _is_import_call(child):
            name = _dynamic_name(module, is_pkg, child.args[0])
            if name == "?" or _internal(name):
                found.add((module, ".".join(where), name))
        _deferred_in(module, is_pkg, child, where, in_function, found)


def deferred_imports() -> set[tuple[str, str, str]]:
    """(module, function, imported module) for every import of a feedplan module in a
    function (``?``: a name only known at run time)."""
    found: set[tuple[str, str, str]] = set()
    for module, (file, is_pkg) in MODULES.items():
        _deferred_in(module, is_pkg, ast.parse(file.read_text(), str(file)), (), False, found)
    return found


def test_the_model_reads_the_package():
    graph = import_graph()
    assert len(graph) > 40
    assert "feedplan.planners" in graph["feedplan"]
    assert "feedplan.paths.base" in graph["feedplan.plan"]
    # importing a module of a package runs the package's __init__
    assert "feedplan.paths" in graph["feedplan.plan"]
    assert not any(p in graph["feedplan.paths.io"] for p in ("feedplan", "feedplan.paths"))


def test_the_cycle_finder_finds_a_cycle():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a", "d"}, "d": set()}) == [
        "a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set()}) is None


def test_no_import_circle():
    cycle = find_cycle(import_graph())
    assert cycle is None, "import circle: " + " -> ".join(cycle or [])


def test_no_function_level_import_of_a_feedplan_module_but_the_lazy_ones():
    found = deferred_imports()
    hidden = sorted(found - set(LAZY))
    assert not hidden, "deferred imports of feedplan modules (move them to the module " \
                       "level, or add them to LAZY with the reason):\n" + \
                       "\n".join(f"  {m}: {f} imports {n}" for m, f, n in hidden)
    assert not set(LAZY) - found, f"stale LAZY entries: {sorted(set(LAZY) - found)}"


def test_the_lazy_imports_hide_no_circle():
    # each would be a plain module-level import but for its cost
    graph = import_graph()
    for module, _, target in LAZY:
        graph[module] |= {m for m in MODULES if fnmatch(m, target)} - {module}
    cycle = find_cycle(graph)
    assert cycle is None, "import circle through LAZY: " + " -> ".join(cycle or [])


def test_the_lazy_dependencies_stay_out_of_import_feedplan():
    code = ("import sys, feedplan, feedplan.cli\n"
            "print(sorted(m for m in ('sympy', 'scipy.signal', 'matplotlib', 'casadi')"
            " if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, cwd=PACKAGE.parent)
    assert out.stdout.strip() == "[]"


@pytest.mark.parametrize("module", ["feedplan.verify", "feedplan.sampling",
                                    "feedplan.paths.io", "feedplan._batched.table",
                                    "feedplan.cli"])
def test_a_module_imports_first_in_a_fresh_interpreter(module):
    subprocess.run([sys.executable, "-c", f"import {module}"], check=True,
                   cwd=PACKAGE.parent)
