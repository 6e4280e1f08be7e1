"""C export for users: model Functions as C source, header, shared library, example program
and Makefile in a folder that builds without Python (``nmsk codegen CONFIG.yaml``).

:func:`export_c` writes the folder and its ``manifest.json`` (functions,
signatures, parameter names in ``p`` order, the example's inputs and expected
outputs, the content hash); :class:`ExportedCode` names its files, loads the
compiled functions and compares them with the virtual machine
(:meth:`ExportedCode.verify`, see :mod:`.verify`).

Example
-------
>>> print(_makefile("nmsk", ["-O2"]).splitlines()[2])
CFLAGS ?= -O2
"""

from __future__ import annotations

import json
import os
import shutil
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from nmsk_ocp.base.errors import DataError
from nmsk_ocp.base.result import Summary, unknown_table

from ..config import nearest_hint
from .config import C_IDENTIFIER, DEFAULT_FUNCTIONS, MODEL_FUNCTIONS
from .toolchain import (
    CACHE_FORMAT,
    CASADI_VERSION,
    COMPILE_RECIPE,
    DEFAULT_FLAGS,
    compile_shared,
    compiler_or_vm,
    content_hash,
    read_manifest,
    rename_function,
    sha256_file,
)
from .verify import reference_inputs, verify_exported

__all__ = ["C_IDENTIFIER", "DEFAULT_FUNCTIONS", "MODEL_FUNCTIONS", "ExportedCode", "export_c", "load_external"]

#: The files of an export folder, by manifest key (``manifest.json`` itself besides).
EXPORT_FILES = ("source", "header", "library", "example", "makefile")


@dataclass(frozen=True)
class ExportedCode:
    """A C export (see :func:`export_c`): paths of its files and its manifest.

    Attributes: ``directory``, ``source`` (.c), ``header`` (.h), ``library``
    (.so, or None when not compiled), ``example`` (example.c), ``makefile``,
    ``manifest_path``, ``manifest`` (the parsed manifest.json), ``reused``
    (True when an identical export was already there and nothing was rewritten).

    It follows the result protocol (:mod:`nmsk_ocp.base.result`): ``success``
    (the folder holds every file of the export), ``status`` (``compiled``,
    ``not compiled``, or what is missing), ``summary`` (the export's figures;
    ``summary()`` their text), ``table("functions")`` and
    ``table("parameters")``, ``save(folder)`` (a copy of the export's files)
    and ``ExportedCode.load(folder)``.

    Example
    -------
    >>> out = export_c(model, ("muscle_torques",), "build/c/t", "t")     # doctest: +SKIP
    >>> out.status, out.summary["functions"]                            # doctest: +SKIP
    ('compiled', ['muscle_torques'])
    >>> path = out.save("elsewhere")                                     # doctest: +SKIP
    >>> ExportedCode.load("elsewhere").summary == out.summary           # doctest: +SKIP
    True
    """

    directory: str
    prefix: str
    source: str
    header: str
    library: str | None
    example: str
    makefile: str
    manifest_path: str
    manifest: dict
    reused: bool

    @property
    def functions(self) -> list[str]:
        """Names of the exported functions (model names; Jacobians as ``jac_<name>``)."""
        return [e["name"] for e in self.manifest["functions"]]

    def symbol(self, name: str) -> str:
        """The C symbol of ``name`` (``<prefix>_<name>``; ``jac_<prefix>_<name>`` for a Jacobian)."""
        for e in self.manifest["functions"]:
            if e["name"] == name:
                return e["symbol"]
        raise DataError(f"{self.manifest_path}: no exported function '{name}'{nearest_hint(name, self.functions)}")

    def function(self, name: str) -> ca.Function:
        """The compiled ``name`` loaded with ``casadi.external`` (see :func:`load_external`)."""
        return load_external(self, name)

    def verify(self, reference, n_samples: int = 100, seed: int = 0) -> list[dict]:
        """Compare every exported function with the virtual machine on random in-range inputs.

        Parameters
        ----------
        reference : Model, mapping or sequence of casadi.Function
            What was exported (as given to :func:`export_c`).
        n_samples : int
            Random samples per function.
        seed : int
            Seed of the random inputs.

        Returns
        -------
        list of dict
            One row per function: ``function``, ``max_abs``, ``max_rel``
            (normwise: max |C - VM| / max |VM| per output, the worst output).
        """
        if self.library is None:
            raise DataError(f"{self.directory}: the export was not compiled (export_c(..., compile=True))")
        model, funcs = _resolve_functions(reference, [e["name"] for e in self.manifest["functions"]
                                                      if not e.get("jacobian_of")])
        return verify_exported(self, funcs, model, n_samples, seed)

    # ------------------------------------------------------------------ the result protocol
    @property
    def missing_files(self) -> list[str]:
        """The export's files that are not on disk (the library only when it was compiled)."""
        paths = [self.source, self.header, self.example, self.makefile, self.manifest_path]
        return [os.path.basename(p) for p in paths + ([self.library] if self.library else [])
                if not os.path.isfile(p)]

    @property
    def success(self) -> bool:
        """True when the folder holds every file of the export (a build without a compiler has no library)."""
        return not self.missing_files

    @property
    def status(self) -> str:
        """``compiled``, ``not compiled`` (sources, header, example and Makefile: ``make`` builds them),
        or ``incomplete`` with the missing files."""
        if self.missing_files:
            return f"incomplete: {', '.join(self.missing_files)} missing"
        return "compiled" if self.library else "not compiled"

    @property
    def summary(self) -> Summary:
        """The export's figures (no paths: a copy has the same summary); called, their text."""
        m = self.manifest
        figures = {"status": self.status, "success": self.success, "prefix": self.prefix,
                   "functions": self.functions, "jacobians": bool(m.get("jacobians")),
                   "compiled": self.library is not None, "n_parameters": len(m.get("parameters") or ()),
                   "model": m.get("model"), "hash": m.get("hash"), "casadi_version": m.get("casadi_version")}
        return Summary(figures, _summary_text)

    @property
    def tables(self) -> tuple:
        return ("functions", "parameters")

    def table(self, name: str) -> list:
        """``functions`` (name, symbol, jacobian_of, inputs, outputs as ``name rows x cols``) or
        ``parameters`` (name, value, unit, in ``p`` order; none for Functions given directly)."""
        if name == "functions":
            def shapes(io):
                return ", ".join(f"{x['name']} {x['shape'][0]}x{x['shape'][1]}" for x in io)
            return [{"name": e["name"], "symbol": e["symbol"], "jacobian_of": e.get("jacobian_of"),
                     "inputs": shapes(e["inputs"]), "outputs": shapes(e["outputs"])}
                    for e in self.manifest["functions"]]
        if name == "parameters":
            return [dict(r) for r in self.manifest.get("parameters") or ()]
        raise unknown_table(name, self.tables)

    def save(self, folder) -> str:
        """Copy the export's files (the library too, when compiled) into ``folder``; returns its
        ``manifest.json``. Saving into the export's own folder writes nothing."""
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        target = folder / "manifest.json"
        if folder.resolve() == Path(self.directory).resolve():
            return str(target)
        for key in EXPORT_FILES:
            path = getattr(self, key)
            if path:
                shutil.copy2(path, folder / os.path.basename(path))
        shutil.copy2(self.manifest_path, target)
        return str(target)

    @classmethod
    def load(cls, folder) -> "ExportedCode":
        """The export in ``folder`` (written by :func:`export_c` or :meth:`save`); its library
        counts only when its checksum is the manifest's."""
        folder = Path(folder)
        manifest = read_manifest(folder)
        if manifest is None or "functions" not in manifest or "files" not in manifest:
            raise DataError(f"{folder}: no export manifest.json here; give the folder nmsk codegen wrote")
        paths = {k: folder / manifest["files"][k] for k in EXPORT_FILES if k in manifest["files"]}
        paths["manifest"] = folder / "manifest.json"
        lib = paths.get("library")
        has_library = bool(lib and lib.is_file() and manifest.get("library_sha256")
                           and sha256_file(lib) == manifest["library_sha256"])
        return _exported(folder, manifest["prefix"], paths, manifest, has_library, reused=True)


def _summary_text(figures) -> str:
    """The text of an export's summary: what, how many, which model."""
    lines = [f"C export {figures['prefix']} ({figures['status']}): {len(figures['functions'])} functions "
             f"({', '.join(figures['functions'])})"]
    model = figures.get("model")
    if model:
        lines.append(f"model: {model['parameters']}, effects: {', '.join(model['effects']) or 'none'}, "
                     f"height {model['height']:g} m, mass {model['mass']:g} kg, {figures['n_parameters']} parameters")
    lines.append(f"hash {figures['hash']} (CasADi {figures['casadi_version']})")
    return "\n".join(lines)


def load_external(exported: ExportedCode, name: str) -> ca.Function:
    """The exported function ``name`` as a ``casadi.external`` (same signature as the model's).

    Example
    -------
    >>> tau = load_external(exported, "muscle_torques")        # doctest: +SKIP
    """
    if exported.library is None:
        raise DataError(f"{exported.directory}: the export was not compiled; run `make` there or "
                        "export_c(..., compile=True)")
    return ca.external(exported.symbol(name), exported.library)


def _resolve_functions(model_or_functions, names):
    """(model or None, {name: Function}) for the names asked (None: a default set)."""
    from nmsk_ocp.model.assembly import Model
    if isinstance(model_or_functions, Model):
        model = model_or_functions
        names = list(names or DEFAULT_FUNCTIONS)
        for n in names:
            if n not in MODEL_FUNCTIONS:
                raise DataError(f"no exportable model function '{n}'{nearest_hint(n, MODEL_FUNCTIONS)}")
        return model, {n: model.function(n) for n in names}
    if isinstance(model_or_functions, ca.Function):
        model_or_functions = [model_or_functions]
    available = dict(model_or_functions) if isinstance(model_or_functions, Mapping) \
        else {f.name(): f for f in model_or_functions}
    names = list(names or available)
    for n in names:
        if n not in available:
            raise DataError(f"no function '{n}' among those given{nearest_hint(n, list(available))}")
    return None, {n: available[n] for n in names}


def export_c(model_or_functions, functions=None, directory="build/c/nmsk", prefix="nmsk",
             jacobians=False, compile=True, flags=DEFAULT_FLAGS) -> ExportedCode:
    """Write C code for model Functions into a self-contained folder, and compile it.

    The folder holds ``<prefix>.c`` and ``<prefix>.h`` (CasADi's generated code,
    one C function ``<prefix>_<name>`` per Function with CasADi's calling
    convention), ``lib<prefix>.so``, ``example.c`` (evaluates the first
    function on one sample: the reference posture, zero velocities, 0.1
    activations, the model's default ``p``; prints every output), a
    ``Makefile`` (``make`` builds both without Python; ``make run``) and
    ``manifest.json`` (functions, signatures, parameter names in ``p`` order,
    the example's inputs and expected outputs, the content hash). When the
    folder already holds an export with the same hash nothing is rewritten.

    Parameters
    ----------
    model_or_functions : Model, mapping name -> casadi.Function, or sequence of Functions
    functions : sequence of str, optional
        Names to export; default :data:`DEFAULT_FUNCTIONS` for a Model, all for
        Functions given directly.
    directory : path
        Output folder (created).
    prefix : str
        C identifier used for file names and symbols.
    jacobians : bool
        Also export ``jac_<prefix>_<name>`` (CasADi's exact Jacobian of every
        output w.r.t. every input; ``casadi.external`` then differentiates the
        loaded function through it).
    compile : bool
        Build ``lib<prefix>.so`` with the system C compiler (skipped with a
        notice when there is none: the sources and Makefile are still written).
    flags : sequence of str
        Compiler flags (the Makefile uses ``-O2`` unless ``CFLAGS`` is given).

    Returns
    -------
    ExportedCode

    Example
    -------
    >>> model = nm.build_model("consistent", height=1.55, mass=46.0)                    # doctest: +SKIP
    >>> out = export_c(model, ("muscle_torques",), "build/c/S1", "nmsk_S1")           # doctest: +SKIP
    >>> out.function("muscle_torques")(q, qd, a, model.p0)                             # doctest: +SKIP
    """
    if not isinstance(prefix, str) or not C_IDENTIFIER.match(prefix):
        raise DataError(f"prefix must be a C identifier (letters, digits, '_'), got {prefix!r}")
    model, funcs = _resolve_functions(model_or_functions, functions)
    directory = Path(directory)
    symbols = {n: f"{prefix}_{n}" for n in funcs}
    named = {n: rename_function(f, symbols[n]) for n, f in funcs.items()}
    example_name = next(iter(funcs))
    example_inputs = reference_inputs(funcs[example_name], model, example_name)
    options = {"kind": "export", "prefix": prefix, "jacobians": bool(jacobians), "flags": tuple(flags),
               "names": list(funcs), "example": {k: v.tolist() for k, v in example_inputs.items()}}
    if model is not None:
        options["parameters"] = model.names
    digest = content_hash(list(named.values()), options)
    paths = {"source": directory / f"{prefix}.c", "header": directory / f"{prefix}.h",
             "library": directory / f"lib{prefix}.so", "example": directory / "example.c",
             "makefile": directory / "Makefile", "manifest": directory / "manifest.json"}
    previous = read_manifest(directory)
    if previous and previous.get("hash") == digest and all(paths[k].is_file() for k in paths if k != "library"):
        lib_ok = paths["library"].is_file() and sha256_file(paths["library"]) == previous.get("library_sha256")
        if lib_ok or not compile:
            return _exported(directory, prefix, paths, previous, lib_ok, reused=True)
    directory.mkdir(parents=True, exist_ok=True)
    paths["manifest"].unlink(missing_ok=True)       # an interrupted export must not look complete
    cg = ca.CodeGenerator(f"{prefix}.c", {"with_header": True})
    entries = []
    for n, g in named.items():
        cg.add(g)
        entries.append(_signature_entry(n, g))
    if jacobians:
        for n, g in named.items():
            jac = g.jacobian()
            cg.add(jac)
            entries.append(dict(_signature_entry(f"jac_{n}", jac), jacobian_of=n))
    cg.generate(str(directory) + os.sep)
    example_outputs = [np.array(o, dtype=float) for o in
                       funcs[example_name].call([ca.DM(v) for v in example_inputs.values()])]
    paths["example"].write_text(_example_source(prefix, symbols[example_name], funcs[example_name],
                                                example_inputs, model), encoding="utf-8")
    paths["makefile"].write_text(_makefile(prefix, flags), encoding="utf-8")
    library_sha = None
    compiled_ok = False
    if compile:
        compiler = compiler_or_vm()
        if compiler is not None:
            paths["library"].unlink(missing_ok=True)
            compile_shared(compiler, [paths["source"].name], paths["library"].name, flags, directory)
            library_sha = sha256_file(paths["library"])
            compiled_ok = True
    manifest = {
        "format": CACHE_FORMAT, "hash": digest, "casadi_version": CASADI_VERSION,
        "prefix": prefix, "jacobians": bool(jacobians), "flags": list(flags),
        "files": {k: p.name for k, p in paths.items() if k != "manifest"},
        "library_sha256": library_sha,
        "functions": entries,
        "parameters": ([{"name": nm_, "value": float(v), "unit": model.specs[nm_].unit}
                        for nm_, v in zip(model.names, model.p0)] if model is not None else None),
        "model": _model_summary(model),
        "example": {"function": example_name, "symbol": symbols[example_name],
                    "inputs": {k: v.ravel(order="F").tolist() for k, v in example_inputs.items()},
                    "outputs": {funcs[example_name].name_out(i): o.ravel(order="F").tolist()
                                for i, o in enumerate(example_outputs)}},
    }
    paths["manifest"].write_text(json.dumps(manifest, indent=1), encoding="utf-8")
    return _exported(directory, prefix, paths, manifest, compiled_ok, reused=False)


def _exported(directory, prefix, paths, manifest, has_library, reused) -> ExportedCode:
    return ExportedCode(str(directory), prefix, str(paths["source"]), str(paths["header"]),
                        str(paths["library"]) if has_library else None, str(paths["example"]),
                        str(paths["makefile"]), str(paths["manifest"]), manifest, reused)


def _signature_entry(name, g) -> dict:
    def io(names, sps):
        return [{"name": s, "shape": [sp.size1(), sp.size2()], "nnz": sp.nnz()} for s, sp in zip(names, sps)]
    return {"name": name, "symbol": g.name(),
            "inputs": io(g.name_in(), [g.sparsity_in(i) for i in range(g.n_in())]),
            "outputs": io(g.name_out(), [g.sparsity_out(i) for i in range(g.n_out())])}


def _model_summary(model) -> dict | None:
    if model is None:
        return None
    P = model.parameters
    return {"parameters": P.source or P.name, "effects": [e.name for e in model.effects],
            "muscle_model": model.muscle_model,
            "height": float(model.p0[model.index["subject.height"]]),
            "mass": float(model.p0[model.index["subject.mass"]])}


def _c_array(name, values) -> str:
    body = ", ".join(repr(float(v)) for v in np.ravel(values, order="F"))
    return f"static const casadi_real {name}[{max(1, np.size(values))}] = {{{body or '0'}}};"


def _example_source(prefix, symbol, f, inputs, model) -> str:
    """example.c: evaluate ``symbol`` on the baked sample and print every output."""
    lines = [f"/* Evaluates {symbol} (the model function '{f.name()}') on one sample and prints its outputs.",
             "   Build and run without Python:  make && ./example",
             "   Inputs: the reference posture (ankle 20, knee -40, hip 30 deg, in rad), zero velocities",
             "   and deck motion, activations 0.1, and p = the model's parameters in the order listed in",
             "   manifest.json (\"parameters\"). Generated by nmsk_ocp.codegen. */",
             "#include <stdio.h>", f'#include "{prefix}.h"', ""]
    for i, (name, v) in enumerate(inputs.items()):
        lines.append(f"/* input {i}: {name} {f.size_in(i)[0]}x{f.size_in(i)[1]} */")
        lines.append(_c_array(f"in_{i}", v))
    for i in range(f.n_out()):
        lines.append(f"static casadi_real out_{i}[{max(1, f.nnz_out(i))}];")
    lines += ["", "int main(void) {",
              f"  const casadi_real* arg[{symbol}_SZ_ARG];",
              f"  casadi_real* res[{symbol}_SZ_RES];",
              f"  casadi_int iw[{symbol}_SZ_IW + 1];",
              f"  casadi_real w[{symbol}_SZ_W + 1];",
              "  int mem, flag, k;"]
    lines += [f"  arg[{i}] = in_{i};" for i in range(f.n_in())]
    lines += [f"  res[{i}] = out_{i};" for i in range(f.n_out())]
    lines += [f"  mem = {symbol}_checkout();",
              f"  flag = {symbol}(arg, res, iw, w, mem);",
              f"  {symbol}_release(mem);",
              "  if (flag) {", f'    fprintf(stderr, "{symbol} failed\\n");', "    return 1;", "  }",
              f'  printf("{f.name()} at the reference posture:\\n");']
    for i in range(f.n_out()):
        lines.append(f'  for (k = 0; k < {f.nnz_out(i)}; ++k) printf("{f.name_out(i)}[%d] = %.17g\\n", k, out_{i}[k]);')
    lines += ["  return 0;", "}", ""]
    return "\n".join(lines)


def _makefile(prefix, flags) -> str:
    return "\n".join([
        "# Builds the exported nmsk_ocp functions without Python: `make`, then `./example` (or `make run`).",
        "# Override the compiler or flags as usual: make CC=clang CFLAGS=-O3",
        f"CFLAGS ?= {' '.join(flags)}",
        "LDLIBS = -lm",
        "",
        f"all: lib{prefix}.so example",
        "",
        "# only the API is exported (CasADi's helpers are inlined); errno is never read",
        f"SOFLAGS = -fPIC -shared {' '.join(COMPILE_RECIPE)}",
        "",
        f"lib{prefix}.so: {prefix}.c {prefix}.h",
        f"\t$(CC) $(CFLAGS) $(SOFLAGS) {prefix}.c -o $@ $(LDLIBS)",
        "",
        f"example: example.c {prefix}.c {prefix}.h",
        f"\t$(CC) $(CFLAGS) example.c {prefix}.c -o $@ $(LDLIBS)",
        "",
        "run: example",
        "\t./example",
        "",
        "clean:",
        f"\trm -f example lib{prefix}.so",
        "",
        ".PHONY: all run clean",
        ""])

