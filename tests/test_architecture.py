"""The layers hold: every import in the package (module- and function-level alike) goes down the
layers or stays in its own, and the module import graph has no cycle.

Layers, bottom to top (issue 9; docs: the layout in PROTOCOL/README):
trajectories -> physics -> checking -> optimisation -> shows -> front (problem files, CLI, demo,
plots). ``errors``, ``_validate``, ``limits`` and ``_cache`` are the base every layer may use. A module
of a new package must be given a layer in :data:`LAYERS` before it is merged.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parent.parent / "src"
PACKAGE = "quadopt"

#: Layer of each module, by the longest matching dotted prefix; lower numbers lower.
LAYERS = {
    "quadopt.errors": 0,
    "quadopt._validate": 0,
    "quadopt.limits": 0,  # resource limits, read by the checker and the optimisers
    "quadopt._cache": 0,
    "quadopt.trajectories": 1,
    "quadopt.physics": 2,
    "quadopt.checking": 3,
    "quadopt.optimisation": 4,
    "quadopt.shows": 5,
    "quadopt.music": 5,  # beside shows: the song analysis; the front uses both
    "quadopt.flight": 5.5,  # above shows: flies primitives, paths and shows in rotorpy; the front uses it
    "quadopt.problem": 6,
    "quadopt._problem_fleet": 6,
    "quadopt._problem_envelope": 6,
    "quadopt.plot": 6,
    "quadopt._console": 6,
    "quadopt.demo": 6,
    "quadopt.cli": 6,
    "quadopt._outputs": 6,
    "quadopt.__main__": 6,
    "quadopt": 6,  # the package itself: its lazy __getattr__ exposes every layer
}

#: Upward imports left today, each with why and whose it is. The test fails when one disappears
#: (then remove it here) as much as when a new one appears.
KNOWN_UPWARD: dict[tuple[str, str], str] = {}
#: Import cycles left today (the modules of each), each with why and whose it is.
KNOWN_CYCLES: dict[frozenset[str], str] = {}


def _modules(root: Path) -> dict[str, Path]:
    out = {}
    for path in sorted((root / PACKAGE).rglob("*.py")):
        parts = list(path.relative_to(root).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def _resolve(name: str, modules: dict[str, Path]) -> str | None:
    """The module of the package that the dotted ``name`` (a module, or a name in one) is in."""
    while name and name not in modules:
        name = name.rpartition(".")[0]
    return name or None


def import_graph(modules: dict[str, Path]) -> dict[str, set[str]]:
    """Module -> the package's modules it imports, anywhere in its body (function-level too)."""
    graph = {}
    for module, path in modules.items():
        is_package = path.name == "__init__.py"
        targets: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:  # relative: from the module's package, up level - 1 more
                    anchor = module.split(".")[: len(module.split(".")) - node.level + is_package]
                    base = ".".join(anchor + ([base] if base else []))
                # "from pkg import sub" imports the module pkg.sub; "from mod import name", mod
                names = [f"{base}.{a.name}" if f"{base}.{a.name}" in modules else base
                         for a in node.names]
            else:
                continue
            for name in names:
                if name == PACKAGE or name.startswith(PACKAGE + "."):
                    target = _resolve(name, modules)
                    if target is not None and target != module:
                        targets.add(target)
        graph[module] = targets
    return graph


def layer_of(module: str) -> int | None:
    matches = [p for p in LAYERS if module == p or module.startswith(p + ".")]
    return LAYERS[max(matches, key=len)] if matches else None


def cycles(graph: dict[str, set[str]]) -> list[frozenset[str]]:
    """The strongly connected components of more than one module (Tarjan's algorithm)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    out: list[frozenset[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = {stack.pop()}
            while v not in comp:
                comp.add(stack.pop())
            if len(comp) > 1:
                out.append(frozenset(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


MODULES = _modules(SRC)
GRAPH = import_graph(MODULES)


def test_every_module_has_a_layer():
    missing = sorted(m for m in MODULES if layer_of(m) is None)
    assert not missing, f"give these modules a layer in LAYERS (tests/test_architecture.py): {missing}"


def test_imports_go_down_the_layers():
    found = {(m, t) for m, ts in GRAPH.items() for t in ts if layer_of(t) > layer_of(m)}
    new = sorted(found - set(KNOWN_UPWARD))
    assert not new, "imports from a higher layer: " + ", ".join(f"{m} -> {t}" for m, t in new)
    gone = sorted(set(KNOWN_UPWARD) - found)
    assert not gone, f"fixed: remove from KNOWN_UPWARD: {gone}"


def test_no_import_cycle():
    found = set(cycles(GRAPH))
    new = [sorted(c) for c in found - set(KNOWN_CYCLES)]
    assert not new, f"import cycles (function-level imports included): {new}"
    gone = [sorted(c) for c in set(KNOWN_CYCLES) - found]
    assert not gone, f"fixed: remove from KNOWN_CYCLES: {gone}"


# -- the graph and the cycle finder on cases with known answers ---------------------------------------
def test_the_graph_sees_function_level_imports_and_submodules():
    # function-level: the context builds its CasADi NLP on first use; cmd_demo imports the demo
    assert "quadopt.optimisation._constraints" in GRAPH["quadopt.optimisation._context"]
    assert "quadopt.demo" in GRAPH["quadopt.cli._plot"]
    # "from quadopt.optimisation._x import name" is an edge to that module, not to the package
    assert "quadopt.optimisation._repair" in GRAPH["quadopt.optimisation"]
    assert "quadopt.optimisation" not in GRAPH["quadopt.optimisation._repair"]


def test_the_graph_resolves_relative_imports(tmp_path):
    pkg = tmp_path / PACKAGE / "sub"
    pkg.mkdir(parents=True)
    (tmp_path / PACKAGE / "__init__.py").write_text("")
    (tmp_path / PACKAGE / "base.py").write_text("X = 1\n")
    (pkg / "__init__.py").write_text("from .a import f\n")
    (pkg / "a.py").write_text("def f():\n    from ..base import X\n    from . import b\n    return X\n")
    (pkg / "b.py").write_text("from quadopt.sub.a import f\n")
    graph = import_graph(_modules(tmp_path))
    assert graph["quadopt.sub"] == {"quadopt.sub.a"}
    assert graph["quadopt.sub.a"] == {"quadopt.base", "quadopt.sub.b"}
    assert cycles(graph) == [frozenset({"quadopt.sub.a", "quadopt.sub.b"})]


def test_cycle_finder_on_small_graphs():
    assert cycles({"a": {"b"}, "b": {"c"}, "c": set()}) == []
    assert set(cycles({"a": {"b"}, "b": {"a", "c"}, "c": {"d"}, "d": {"c"}})) == {
        frozenset("ab"), frozenset("cd")}
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == [frozenset("abc")]


@pytest.mark.parametrize(("module", "layer"), [("quadopt.physics.dynamics", 2), ("quadopt.cli", 6),
                                               ("quadopt.optimisation._repair", 4), ("quadopt", 6),
                                               ("quadopt._validate", 0)])
def test_layer_lookup(module, layer):
    assert layer_of(module) == layer


# -- sizes: no function over ~80 lines, no module over ~550, without a reason beside it -------------
#: Longest a function may be (decorators, signature, docstring and body), lines.
MAX_FUNCTION_LINES = 80
#: Longest a module may be, lines.
MAX_MODULE_LINES = 550
#: A function may be longer when this comment, with its reason, is on its def line or in the comment
#: lines just above it.
LONG_MARK = "# long:"
#: Long functions ("module:function") and modules left today, each with whose it is. The test fails
#: when one is fixed (then remove it here) as much as when a new one appears.
LONG_ALLOWED: dict[str, str] = {}


def _has_reason(lines: list[str], node: ast.AST) -> bool:
    """``# long:`` on the def line, or in the comment block just above the def (or its decorators)."""
    if LONG_MARK in lines[node.lineno - 1]:
        return True
    i = min([node.lineno] + [d.lineno for d in node.decorator_list]) - 2
    while i >= 0 and lines[i].lstrip().startswith("#"):
        if LONG_MARK in lines[i]:
            return True
        i -= 1
    return False


def long_code(modules: dict[str, Path]) -> dict[str, int]:
    """``module`` or ``module:function`` -> its length in lines, for those over the limits with no
    ``# long:`` reason beside them (a module's reason goes in its first five lines)."""
    out = {}
    for module, path in modules.items():
        text = path.read_text(encoding="utf-8")
        lines = text.splitlines()
        if len(lines) > MAX_MODULE_LINES and not any(LONG_MARK in line for line in lines[:5]):
            out[module] = len(lines)
        for node in ast.walk(ast.parse(text, str(path))):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                first = min([node.lineno] + [d.lineno for d in node.decorator_list])
                n = node.end_lineno - first + 1
                if n > MAX_FUNCTION_LINES and not _has_reason(lines, node):
                    out[f"{module}:{node.name}"] = n
    return out


def test_no_long_function_or_module_without_a_reason():
    found = long_code(MODULES)
    new = {k: n for k, n in found.items() if k not in LONG_ALLOWED}
    assert not new, (f"longer than {MAX_FUNCTION_LINES} lines (functions) or {MAX_MODULE_LINES} "
                     f"(modules): {new}; split them, or write '{LONG_MARK} <reason>' on the def line "
                     "or the line above")
    gone = sorted(set(LONG_ALLOWED) - set(found))
    assert not gone, f"fixed: remove from LONG_ALLOWED: {gone}"


def test_the_length_check_on_a_small_package(tmp_path):
    pkg = tmp_path / PACKAGE
    pkg.mkdir()
    body = "".join(f"    x{i} = {i}\n" for i in range(MAX_FUNCTION_LINES))
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text(f"def long():\n{body}\n\ndef short():\n    return 1\n\n\n"
                              f"# long: a reason\n# on two lines\n@staticmethod\ndef excused():\n{body}\n\n"
                              f"# long: not this one: code between\nx = 1\ndef far():\n{body}\n\n"
                              f"def excused_too():  # long: a reason\n{body}")
    (pkg / "b.py").write_text("x = 1\n" * (MAX_MODULE_LINES + 1))
    (pkg / "c.py").write_text("# long: a reason\n" + "x = 1\n" * (MAX_MODULE_LINES + 1))
    assert long_code(_modules(tmp_path)) == {"quadopt.a:long": MAX_FUNCTION_LINES + 1,
                                             "quadopt.a:far": MAX_FUNCTION_LINES + 1,
                                             "quadopt.b": MAX_MODULE_LINES + 1}
