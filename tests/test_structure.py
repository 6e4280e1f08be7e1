"""The package's shape: subpackages in layers that import only downward, no import cycle
(counting imports inside functions too), no module over 600 lines, and no argument parser
outside the CLI package. docs/architecture.md describes the layers."""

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
                subs = [f"{mod}.{a.name}" for a in node.names]
                # "from pkg import submodule" needs the package initialised, not its other names
                targets = subs + ([mod] if not all(t in mods for t in subs) else [])
            for t in targets:
                while t and t not in mods:
                    t = t.rsplit(".", 1)[0] if "." in t else ""
                if t and t != name:
                    deps.add(t)
        graph[name] = deps
    return graph


#: The package's layers, lowest first: a module may import from its own layer's packages and from
#: lower layers, never from a higher one. The package face (``nmsk_ocp/__init__``) sits above all.
LAYERS = (
    ("base",),                          # names, errors, layouts, registries, worker pool, version
    ("config",),                        # the config machinery: YAML, paths, keys, typed schemas
    ("signals", "physics", "plots"),    # signal processing; the physics; drawing (the only package that draws)
    ("trials",),                        # the one trajectory container and its file formats
    ("deck",),                          # deck motion, profiles, platform limits
    ("model",),                         # parameters, subjects, effects, the Model, simulation
    ("codegen", "export"),              # generated C; export to OpenSim
    ("recording",),                     # lab recordings in
    ("synth",),                         # synthetic data with a known truth
    ("estimation", "ocp"),              # calibration and tracking; optimal control and its inverse
    ("diagnosis",),                     # which effect is missing
    ("jobs", "cli", "study"),           # the applications: one entry point per job, the CLI, studies
)
LAYER_OF = {pkg: i for i, pkgs in enumerate(LAYERS) for pkg in pkgs}


def package_of(module: str):
    """The top-level subpackage of ``module`` (None for the package face itself)."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else None


def upward_imports(graph) -> list:
    """The (importer, imported) pairs that import from a higher layer or from the package face."""
    bad = []
    for n, deps in graph.items():
        a = package_of(n)
        if a is None:
            continue
        for d in deps:
            b = package_of(d)
            if b is None or LAYER_OF[b] > LAYER_OF[a]:
                bad.append((n, d))
    return sorted(bad)


def test_every_subpackage_has_a_layer():
    top = {package_of(n) for n in import_graph()} - {None}
    assert top <= set(LAYER_OF), f"subpackages without a layer in LAYERS: {sorted(top - set(LAYER_OF))}"
    assert not [n for n in import_graph() if package_of(n) and n.count(".") == 1 and
                not os.path.isdir(os.path.join(PACKAGE, package_of(n)))], "modules outside a subpackage"


def test_imports_run_only_down_the_layers():
    bad = upward_imports(import_graph())
    assert not bad, "imports up the layers: " + "; ".join(f"{a} -> {b}" for a, b in bad)


def test_the_layer_check_finds_a_planted_upward_import():
    graph = {"nmsk_ocp.physics.contraction": {"nmsk_ocp.model.assembly"},
             "nmsk_ocp.model.assembly": {"nmsk_ocp.physics.contraction"},
             "nmsk_ocp.ocp.result": {"nmsk_ocp"}}
    assert upward_imports(graph) == [("nmsk_ocp.ocp.result", "nmsk_ocp"),
                                     ("nmsk_ocp.physics.contraction", "nmsk_ocp.model.assembly")]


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


def private_uses(sources: dict) -> list:
    """(module, 'other.module._name') for each private name of a package module that another
    module imports (``from m import _x``) or reaches as an attribute (``import m as k; k._x``).
    ``sources`` maps module names to their text. Dunder names are not private."""
    def private(n):
        return n.startswith("_") and not n.startswith("__")

    bad = []
    for name, src in sources.items():
        pkg = name.split(".") if name.endswith("__init__") else name.split(".")[:-1]
        aliases = {}
        for node in ast.walk(ast.parse(src)):
            if isinstance(node, ast.ImportFrom):
                base = pkg[:len(pkg) - node.level + 1] if node.level else []
                mod = ".".join(base + ([node.module] if node.module else []))
                if not mod.startswith("nmsk_ocp"):
                    continue
                for a in node.names:
                    if private(a.name):
                        bad.append((name, f"{mod}.{a.name}"))
                    elif f"{mod}.{a.name}" in sources:
                        aliases[a.asname or a.name] = f"{mod}.{a.name}"
            elif isinstance(node, ast.Import):
                for a in node.names:
                    if a.name.startswith("nmsk_ocp") and a.asname:
                        aliases[a.asname] = a.name
        for node in ast.walk(ast.parse(src)):
            if (isinstance(node, ast.Attribute) and private(node.attr) and isinstance(node.value, ast.Name)
                    and node.value.id in aliases):
                bad.append((name, f"{aliases[node.value.id]}.{node.attr}"))
    return sorted(set(bad))


def test_no_private_name_is_used_outside_its_module():
    sources = {n: open(p).read() for n, p in _modules()}
    bad = private_uses(sources)
    assert not bad, "private names used outside their module: " + "; ".join(f"{a} uses {b}" for a, b in bad)


def test_the_private_name_check_finds_planted_uses():
    sources = {"nmsk_ocp.physics.contraction": "def _hill(): pass\n",
               "nmsk_ocp.model.assembly": "from nmsk_ocp.physics.contraction import _hill\n",
               "nmsk_ocp.model.check": "from nmsk_ocp.physics import contraction as con\ncon._hill()\n",
               "nmsk_ocp.model.series": "from nmsk_ocp.physics.contraction import __doc__\n"}
    assert private_uses(sources) == [("nmsk_ocp.model.assembly", "nmsk_ocp.physics.contraction._hill"),
                                     ("nmsk_ocp.model.check", "nmsk_ocp.physics.contraction._hill")]


def shadowed_submodules(package_dir: str, public: dict) -> list:
    """Public names of a lazily exporting package that equal one of its submodules' names but are
    defined elsewhere: importing that submodule would replace the exported value on the package."""
    subs = {f[:-3] for f in os.listdir(package_dir) if f.endswith(".py") and f != "__init__.py"}
    subs |= {d for d in os.listdir(package_dir) if os.path.isfile(os.path.join(package_dir, d, "__init__.py"))}
    return sorted(n for n, where in public.items() if n in subs and where != n)


def test_no_public_name_is_shadowed_by_a_submodule():
    import importlib
    bad = {}
    for name, path in _modules():
        if path.endswith("__init__.py") and "lazy_exports" in open(path).read():
            public = getattr(importlib.import_module(name), "PUBLIC", {})
            hits = shadowed_submodules(os.path.dirname(path), public)
            if hits:
                bad[name] = hits
    assert not bad, f"exported names equal to a submodule's name: {bad}"


def test_the_shadow_check_finds_a_planted_collision(tmp_path):
    (tmp_path / "solve.py").write_text("def solve(): pass\n")
    (tmp_path / "result.py").write_text("")
    assert shadowed_submodules(str(tmp_path), {"solve": "solver", "result": "result"}) == ["solve"]
