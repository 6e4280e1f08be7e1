"""The package's shape: no import cycle (counting imports inside functions too), no module
over 600 lines, and no argument parser outside the CLI package."""

from __future__ import annotations

import ast
import os

PACKAGE = os.path.join(os.path.dirname(__file__), "..", "nmsk_ocp")
MAX_LINES = 600


def _modules():
    for root, _, files in os.walk(PACKAGE):
        for f in files:
            if f.endswith(".py"):
                path = os.path.join(root, f)
                rel = os.path.relpath(path, PACKAGE)[:-3].replace(os.sep, ".")
                name = "nmsk_ocp" + ("" if rel == "__init__" else "." + rel.removesuffix(".__init__"))
                yield name, path


def import_graph() -> dict:
    """Module -> the package modules it imports anywhere in its text (top level or in functions)."""
    mods = dict(_modules())
    graph = {}
    for name, path in mods.items():
        is_pkg = path.endswith("__init__.py")
        pkg = name if is_pkg else name.rsplit(".", 1)[0]
        deps = set()
        for node in ast.walk(ast.parse(open(path).read())):
            targets = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = pkg.split(".")
                    base = base[:len(base) - node.level + 1]
                    mod = ".".join(base + ([node.module] if node.module else []))
                else:
                    mod = node.module or ""
                targets = [mod] + [f"{mod}.{a.name}" for a in node.names]
            for t in targets:
                while t and t not in mods:
                    t = t.rsplit(".", 1)[0] if "." in t else ""
                if t and t != name:
                    deps.add(t)
        graph[name] = deps
    return graph


def find_cycle(graph):
    """One import cycle as a list of modules, or None."""
    state, stack = {}, []

    def visit(n):
        state[n] = 1
        stack.append(n)
        for d in sorted(graph.get(n, ())):
            if state.get(d) == 1:
                return stack[stack.index(d):] + [d]
            if d not in state:
                c = visit(d)
                if c:
                    return c
        stack.pop()
        state[n] = 2
        return None

    for n in sorted(graph):
        if n not in state:
            c = visit(n)
            if c:
                return c
    return None


def _is_ancestor_edge(a, b):
    # a module's own package is always initialised before the module: that edge closes no cycle
    return a.startswith(b + ".")


def test_no_import_cycle():
    graph = {n: {d for d in ds if not _is_ancestor_edge(n, d)} for n, ds in import_graph().items()}
    cycle = find_cycle(graph)
    assert cycle is None, "import cycle: " + " -> ".join(cycle)


def test_cycle_finder_finds_a_planted_cycle():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set()}) is None


def test_no_module_over_600_lines():
    long = {n: sum(1 for _ in open(p)) for n, p in _modules()}
    assert not {n: k for n, k in long.items() if k > MAX_LINES}, long


def test_only_the_cli_builds_argument_parsers():
    offenders = [n for n, p in _modules() if not n.startswith("nmsk_ocp.cli")
                 and "ArgumentParser(" in open(p).read()]
    assert not offenders, offenders
