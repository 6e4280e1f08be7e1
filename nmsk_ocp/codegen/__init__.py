"""Generated C code: the fast core (cached, compiled Functions and NLPs) and C export for users.

Two jobs, one toolchain (CasADi's code generator and the system C compiler):

* **The fast core.** :func:`compiled` turns a ``casadi.Function`` into a
  ``casadi.external`` loaded from a compiled shared library;
  :func:`compiled_map` does the same for a Function mapped over samples with
  shared (broadcast) inputs such as ``p``; :func:`compiled_nlpsol` is a drop-in
  for ``casadi.nlpsol`` whose NLP functions (objective, constraints, their
  derivatives and the Hessian of the Lagrangian) run as compiled C.
  Libraries are cached in ``~/.cache/nmsk_ocp/codegen`` (or ``$NMSK_CACHE_DIR``),
  keyed by a SHA-256 of the serialized Functions, the options and the CasADi
  version, so a second run does not recompile. An entry whose manifest, key or
  library checksum does not match, or that fails to load, is rebuilt, never
  used. Without a C compiler (or with ``NMSK_NO_COMPILER=1``) everything falls
  back to CasADi's virtual machine after a one-line notice on stderr.
* **C export.** :func:`export_c` writes C source, a header, a shared library,
  a ``manifest.json`` and a standalone example program with a Makefile into a
  folder that builds on a machine without Python. ``nmsk codegen CONFIG.yaml``
  is the command-line form and ``nmsk codegen --check`` compares every
  generated function with the virtual machine.

For calibration and optimal control, ``compiled_nlpsol(name, "ipopt", nlp,
opts)`` replaces ``casadi.nlpsol(name, "ipopt", nlp, opts)`` unchanged (custom
``grad_f``, ``jac_g``, ``hess_lag`` and callbacks included). Keep the generated
code small: trial data as NLP parameters ``p`` rather than constants (constants
are compiled into the code, and new data would mean a new library), and
derivatives from per-sample SX Functions mapped over the samples rather than
MX AD through a long map (whose code grows with the number of samples).

Compiler: ``$CC`` if set (may carry flags, e.g. ``CC="gcc -m64"``), else the
first of ``cc``, ``gcc``, ``clang`` on the PATH; the command is
``CC -O2 -fPIC -shared source.c -o lib.so -lm``.

Modules: :mod:`.toolchain` (the compiler, the compile recipe, the cache),
:mod:`.fastcore` (compiled Functions and NLPs), :mod:`.export` (the C export),
:mod:`.verify` (comparison with the virtual machine), :mod:`.check` (``nmsk
codegen --check``), :mod:`.config` (the ``nmsk codegen`` YAML). Every public name is importable from here.

Example
-------
>>> import numpy as np
>>> import nmsk_ocp as nm
>>> from nmsk_ocp.codegen import compiled
>>> model = nm.build_model("consistent", height=1.75, mass=75.0)
>>> tau = compiled(model.function("muscle_torques"))     # doctest: +SKIP
>>> q = np.radians([20.0, -40.0, 30.0])
>>> np.array(tau(q, np.zeros(3), np.full(7, 0.1), model.p0)).shape   # doctest: +SKIP
(3, 1)
"""

# Each module's ``__all__`` is its public names; this package re-exports all of them, each imported on
# first use (so that checking a codegen config does not import CasADi).
from nmsk_ocp.base.lazy import lazy_exports

_MODULE_NAMES = {
    "fastcore": ("FAST_CORE_ENV", "compiled", "compiled_map", "compiled_nlpsol", "fast_core_enabled",
                 "fast_evaluator", "nlpsol_cached"),
    "export": ("C_IDENTIFIER", "DEFAULT_FUNCTIONS", "MODEL_FUNCTIONS", "ExportedCode", "export_c", "load_external"),
    "verify": ("CHAIN_RANGES", "CHECK_RTOL", "compare_functions", "format_check_table", "random_inputs",
               "reference_inputs", "verify_exported"),
    "check": ("CodegenCheck", "check_export", "check_model"),
    "config": ("CONFIG_KEYS", "MODEL_KEYS", "CodegenConfig", "load_codegen_config"),
    "toolchain": ("CACHE_ENV", "CACHE_FORMAT", "CASADI_VERSION", "COMPILE_RECIPE", "DEFAULT_CACHE_DIR",
                  "DEFAULT_FLAGS", "NO_COMPILER_ENV", "CompileError", "cache_dir", "cached_build", "compile_options",
                  "compile_shared", "compiler_or_vm", "content_hash", "find_compiler", "notice_vm", "read_manifest",
                  "rename_function", "run_compiler", "same_signature", "sha256_file"),
}
#: public name -> the module that defines it (the modules themselves too)
PUBLIC = {**{m: m for m in _MODULE_NAMES}, **{n: m for m, names in _MODULE_NAMES.items() for n in names}}

__all__ = [n for names in _MODULE_NAMES.values() for n in names]

__getattr__, __dir__ = lazy_exports(__name__, PUBLIC, globals())
