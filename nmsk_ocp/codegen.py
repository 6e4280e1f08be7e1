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

from __future__ import annotations

import hashlib
import json
import os
import re
import shlex
import shutil
import subprocess
import sys
import tempfile
import uuid
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from .config.keys import check_keys, nearest_hint
from .errors import DataError
from .names import DECK, JOINT_RANGES_DEG, JOINTS, MUSCLES, N_JOINTS, N_MUSCLES, REFERENCE_POSTURE_DEG

CASADI_VERSION = ca.CasadiMeta.version()
#: Environment variable naming the cache folder of compiled libraries.
CACHE_ENV = "NMSK_CACHE_DIR"
#: Environment variable that, set to anything but "" or "0", disables the C compiler.
NO_COMPILER_ENV = "NMSK_NO_COMPILER"
DEFAULT_CACHE_DIR = Path("~/.cache/nmsk_ocp/codegen")
DEFAULT_FLAGS = ("-O2",)
#: The model's per-sample Functions that can be exported (model.py's table).
MODEL_FUNCTIONS = ("musculotendon", "muscle_torques", "joint_torques", "inverse_dynamics", "forward_dynamics",
                   "ode_torque", "ode_activation", "ode_excitation", "energetics", "energy", "mass_matrix",
                   "points")
#: What ``export_c`` exports from a Model when no names are given.
DEFAULT_FUNCTIONS = ("muscle_torques", "inverse_dynamics", "ode_activation", "energetics")
#: The relative tolerance of ``nmsk codegen --check``.
CHECK_RTOL = 1e-12
_FORMAT = "nmsk_ocp.codegen/1"
_COMPILE_OPTIONS = ("flags", "derivatives", "cache_dir")
_IDENT = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_notice_shown = False
#: Externals built with OpenMP, kept for the life of the process: unloading such a library can
#: unload libgomp under its idle thread pool, which then crashes the process.
_PINNED: list = []


class CompileError(RuntimeError):
    """The C compiler rejected generated code; the message ends with its output."""


# ---------------------------------------------------------------------------- compiler
#: Set to 0 (or false/no/off) to run calibration, diagnosis and optimal control on CasADi's
#: virtual machine even when a C compiler is present.
FAST_CORE_ENV = "NMSK_FAST_CORE"


def fast_core_enabled() -> bool:
    """Whether calibration, diagnosis and optimal control use generated C (the fast core).

    True unless ``$NMSK_FAST_CORE`` is ``0``/``false``/``no``/``off``. (Without a C
    compiler the compiled paths fall back to the virtual machine on their own, with a
    one-line notice.)

    Example
    -------
    >>> import os; os.environ["NMSK_FAST_CORE"] = "0"; fast_core_enabled()
    False
    """
    return os.environ.get(FAST_CORE_ENV, "1").strip().lower() not in ("0", "false", "no", "off")


def find_compiler() -> list[str] | None:
    """The C compiler command as an argv list, or None when there is none.

    ``$NMSK_NO_COMPILER`` (set, not "0") simulates a machine without one.

    Examples
    --------
    >>> find_compiler()                  # doctest: +SKIP
    ['/usr/bin/cc']
    """
    if os.environ.get(NO_COMPILER_ENV, "") not in ("", "0"):
        return None
    cc = os.environ.get("CC", "").strip()
    if cc:
        argv = shlex.split(cc)
        path = shutil.which(argv[0])
        return [path, *argv[1:]] if path else None
    for name in ("cc", "gcc", "clang"):
        path = shutil.which(name)
        if path:
            return [path]
    return None


def _notice_vm() -> None:
    """Say once per process that generated code is not compiled and the virtual machine is used."""
    global _notice_shown
    if not _notice_shown:
        _notice_shown = True
        why = f"{NO_COMPILER_ENV} is set" if os.environ.get(NO_COMPILER_ENV, "") not in ("", "0") \
            else "no C compiler found (set CC or install cc)"
        print(f"nmsk_ocp: {why}; generated code is not compiled, CasADi's virtual machine is used (slower)",
              file=sys.stderr)


def _run_compiler(argv: list[str], cwd: Path) -> None:
    """Run one compiler command; raise :class:`CompileError` with its output on failure."""
    proc = subprocess.run(argv, cwd=cwd, capture_output=True, text=True)
    if proc.returncode != 0:
        tail = (proc.stderr or proc.stdout).strip().splitlines()[-20:]
        raise CompileError(f"C compiler failed ({' '.join(argv)}):\n" + "\n".join(tail))


#: Added to every shared-library build. Hidden visibility exports only the API
#: (CASADI_SYMBOL_EXPORT): CasADi's helpers (casadi_sq, casadi_fmax, ...) bind locally and are
#: inlined instead of called through the PLT, and loaded libraries cannot interpose each other's
#: helpers. -fno-math-errno lets sqrt compile to one instruction (generated code never reads
#: errno). Together about 15% faster, with bit-identical results.
_RECIPE = ("-fno-math-errno", "-fvisibility=hidden", "-DGCC_HASCLASSVISIBILITY")


def _compile_shared(compiler, sources, library, flags, cwd) -> None:
    tail = ["-fPIC", "-shared", *[str(src) for src in sources], "-o", str(library), "-lm"]
    try:
        _run_compiler([*compiler, *flags, *_RECIPE, *tail], Path(cwd))
    except CompileError:
        _run_compiler([*compiler, *flags, *tail], Path(cwd))     # a compiler without these options


# ---------------------------------------------------------------------------- hashing, cache
def cache_dir() -> Path:
    """The folder of cached libraries: ``$NMSK_CACHE_DIR`` or ``~/.cache/nmsk_ocp/codegen``."""
    return Path(os.environ.get(CACHE_ENV) or DEFAULT_CACHE_DIR).expanduser()


_default_cache_dir = cache_dir      # for functions whose ``cache_dir`` argument shadows the name


def _sha256_file(path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def content_hash(functions, options: dict) -> str:
    """SHA-256 of the serialized ``functions``, the JSON of ``options`` and the CasADi version.

    Function-valued options are serialized too. This is the cache key and the
    export manifest's ``hash``.
    """
    h = hashlib.sha256()
    # the compile recipe is part of the key: a library built another way is another entry
    h.update(f"{_FORMAT}|casadi {CASADI_VERSION}|{' '.join(_RECIPE)}|".encode())
    plain = {k: v for k, v in sorted(options.items()) if not isinstance(v, ca.Function)}
    h.update(json.dumps(plain, sort_keys=True, default=str).encode())
    for k, v in sorted(options.items()):
        if isinstance(v, ca.Function):
            h.update(f"|{k}=".encode() + v.serialize().encode())
    for f in functions:
        h.update(b"|" + f.serialize().encode())
    return h.hexdigest()


def _split_options(options) -> tuple[tuple, int, Path]:
    options = dict(options or {})
    for k in options:
        if k not in _COMPILE_OPTIONS:
            raise DataError(f"unknown compile option '{k}'{nearest_hint(k, _COMPILE_OPTIONS)}")
    flags = tuple(options.get("flags", DEFAULT_FLAGS))
    derivatives = int(options.get("derivatives", 0))
    if derivatives not in (0, 1, 2):
        raise DataError(f"compile option 'derivatives' must be 0, 1 or 2, got {derivatives}")
    root = Path(options["cache_dir"]).expanduser() if options.get("cache_dir") else cache_dir()
    return flags, derivatives, root


def _read_manifest(entry: Path) -> dict | None:
    try:
        with open(entry / "manifest.json", encoding="utf-8") as f:
            m = json.load(f)
        return m if isinstance(m, dict) else None
    except (OSError, ValueError):
        return None


def _cached(root: Path, label: str, key: str, build, load, check=lambda obj: True):
    """Load the cache entry ``label-key`` or (re)build it; a damaged entry is never used.

    ``build(folder, libname)`` writes sources into ``folder`` and compiles them
    into ``libname``, which it returns; ``load(path)`` turns a library into a
    Function; ``check(obj)`` compares the loaded object with what was asked for.
    Builds happen in a private folder that is renamed into place, so a
    concurrent process never sees half an entry.
    """
    entry = root / f"{label}-{key[:24]}"
    manifest = _read_manifest(entry)
    if manifest and manifest.get("key") == key and manifest.get("format") == _FORMAT:
        lib = entry / str(manifest.get("library", ""))
        if lib.is_file() and _sha256_file(lib) == manifest.get("library_sha256"):
            try:
                obj = load(lib)
            except Exception:       # a library that does not load is rebuilt below
                obj = None
            if obj is not None and check(obj):
                return obj
    root.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".build-{label}-", dir=root))
    try:
        # a fresh file name per build: the dynamic loader would hand back an
        # already-loaded library of the same path, even one since replaced on disk
        libname = build(tmp, f"lib{label}-{uuid.uuid4().hex[:12]}.so")
        manifest = {"format": _FORMAT, "key": key, "casadi_version": CASADI_VERSION, "label": label,
                    "library": libname, "library_sha256": _sha256_file(tmp / libname)}
        (tmp / "manifest.json").write_text(json.dumps(manifest, indent=1), encoding="utf-8")
        if entry.exists():
            trash = root / f".trash-{uuid.uuid4().hex[:12]}"
            try:
                entry.rename(trash)
                shutil.rmtree(trash, ignore_errors=True)
            except OSError:
                pass
        try:
            tmp.rename(entry)
            path = entry / libname
        except OSError:             # another process installed the entry first: use our own build
            path = tmp / libname
            tmp = None
    finally:
        if tmp is not None and tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    obj = load(path)
    if not check(obj):
        raise CompileError(f"the freshly built library {path} does not match the Function it was built from")
    return obj


def _same_signature(a: ca.Function, b: ca.Function) -> bool:
    return (a.n_in() == b.n_in() and a.n_out() == b.n_out()
            and all(a.sparsity_in(i) == b.sparsity_in(i) for i in range(a.n_in()))
            and all(a.sparsity_out(i) == b.sparsity_out(i) for i in range(a.n_out())))


# ---------------------------------------------------------------------------- fast core
def compiled(f: ca.Function, options: dict | None = None) -> ca.Function:
    """``f`` as compiled C, loaded with ``casadi.external`` from the cache.

    Parameters
    ----------
    f : casadi.Function
        Any code-generatable Function (SX or MX, maps included).
    options : dict, optional
        ``flags`` (compiler flags, default ``("-O2",)``); ``derivatives``
        (0: none, default; 1: also compile ``jac_<name>`` so CasADi can
        differentiate through the external; 2: also ``jac_jac_<name>`` for
        Hessians); ``cache_dir`` (default :func:`cache_dir`).

    Returns
    -------
    casadi.Function
        An external with ``f``'s name, named inputs/outputs and sparsity; ``f``
        itself when no C compiler is available (after a one-line notice).

    Example
    -------
    >>> tau = compiled(model.function("muscle_torques"))           # doctest: +SKIP
    >>> tau(q=q, qdot=qd, a=a, p=model.p0)["tau"]                  # doctest: +SKIP
    """
    flags, derivatives, root = _split_options(options)
    compiler = find_compiler()
    if compiler is None:
        _notice_vm()
        return f
    name = f.name()
    key = content_hash([f], {"kind": "function", "flags": flags, "derivatives": derivatives})

    def build(folder, libname):
        cg = ca.CodeGenerator(f"{name}.c")
        cg.add(f)
        jac = f
        for _ in range(derivatives):
            jac = jac.jacobian()
            cg.add(jac)
        cg.generate(str(folder) + os.sep)
        _compile_shared(compiler, [f"{name}.c"], libname, flags, folder)
        return libname

    return _cached(root, name, key, build, lambda lib: ca.external(name, str(lib)),
                   lambda ext: _same_signature(ext, f))


_MAP_TEMPLATE = r"""
/* ---- nmsk_ocp.codegen: {name} evaluates {base} on {n} samples (columns); inputs {shared} are shared. ---- */
#ifdef _OPENMP
#include <omp.h>
#endif
{sparsities}
CASADI_SYMBOL_EXPORT casadi_int {name}_n_in(void) {{ return {n_in}; }}
CASADI_SYMBOL_EXPORT casadi_int {name}_n_out(void) {{ return {n_out}; }}
CASADI_SYMBOL_EXPORT const char* {name}_name_in(casadi_int i) {{
  switch (i) {{ {names_in} default: return 0; }}
}}
CASADI_SYMBOL_EXPORT const char* {name}_name_out(casadi_int i) {{
  switch (i) {{ {names_out} default: return 0; }}
}}
CASADI_SYMBOL_EXPORT const casadi_int* {name}_sparsity_in(casadi_int i) {{
  switch (i) {{ {sp_in} default: return 0; }}
}}
CASADI_SYMBOL_EXPORT const casadi_int* {name}_sparsity_out(casadi_int i) {{
  switch (i) {{ {sp_out} default: return 0; }}
}}
CASADI_SYMBOL_EXPORT int {name}_work(casadi_int *sz_arg, casadi_int* sz_res, casadi_int *sz_iw, casadi_int *sz_w) {{
  casadi_int a = 0, r = 0, iw = 0, w = 0;
  {base}_work(&a, &r, &iw, &w);
  /* one private set of work vectors per thread, after the {n_in} inputs and {n_out} outputs */
  if (sz_arg) *sz_arg = {n_in} + {threads}*a;
  if (sz_res) *sz_res = {n_out} + {threads}*r;
  if (sz_iw) *sz_iw = {threads}*iw;
  if (sz_w) *sz_w = {threads}*w;
  return 0;
}}
CASADI_SYMBOL_EXPORT int {name}(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem) {{
  casadi_int sa = 0, sr = 0, si = 0, sw = 0, i;
  int flag = 0;
  {base}_work(&sa, &sr, &si, &sw);
#ifdef _OPENMP
  #pragma omp parallel for num_threads({threads}) schedule(static) reduction(|:flag)
#endif
  for (i = 0; i < {n}; ++i) {{
#ifdef _OPENMP
    int t = omp_get_thread_num();
#else
    int t = 0;
#endif
    const casadi_real** a1 = arg + {n_in} + t*sa;
    casadi_real** r1 = res + {n_out} + t*sr;
{bind_in}
{bind_out}
    flag |= {base}(a1, r1, iw + t*si, w + t*sw, 0);
  }}
  return flag;
}}
"""


def compiled_map(f: ca.Function, n: int, broadcast=("p",), threads: int = 1,
                 options: dict | None = None) -> ca.Function:
    """``f`` evaluated on ``n`` samples (columns) in compiled C, with shared inputs not copied.

    ``f.map(n)`` broadcasts ``p`` by copying it ``n`` times (for 20,000 samples
    and 89 parameters, 14 MB per call); here shared inputs are read in place
    and the samples may run on several threads (OpenMP).

    Parameters
    ----------
    f : casadi.Function
        The per-sample Function (an ``SXFunction`` when ``threads > 1``).
    n : int
        Number of samples.
    broadcast : sequence of str
        Names of the inputs shared by all samples (default ``("p",)``).
    threads : int
        Threads of the sample loop (OpenMP; serial when the compiler lacks it).
    options : dict, optional
        ``flags`` and ``cache_dir`` as in :func:`compiled`. The result has no
        derivatives: it is for evaluation (diagnosis, plots, benchmarks).

    Returns
    -------
    casadi.Function
        ``<name>_map<n>``: inputs like ``f``'s with ``n`` columns, except the
        shared ones; outputs with ``n`` columns. Without a compiler:
        ``f.map(n)`` on the virtual machine with the same signature.

    Example
    -------
    >>> tau = compiled_map(model.function("muscle_torques"), 20000)   # doctest: +SKIP
    >>> tau(Q, QD, A, model.p0).shape                                  # doctest: +SKIP
    (3, 20000)
    """
    n, threads = int(n), max(1, int(threads))
    flags, derivatives, root = _split_options(options)
    if derivatives:
        raise DataError("compiled_map() has no derivatives; use compiled(f.map(...), {'derivatives': 1})")
    unknown = [b for b in broadcast if b not in f.name_in()]
    if unknown:
        raise DataError(f"compiled_map(): {f.name()} has no input '{unknown[0]}'"
                        f"{nearest_hint(unknown[0], f.name_in())}")
    shared = [f.index_in(b) for b in broadcast]
    if threads > 1 and not f.is_a("SXFunction"):
        raise DataError("compiled_map(threads > 1) needs an SXFunction (thread-safe without memory objects)")
    name = f"{f.name()}_map{n}"
    compiler = find_compiler()
    if compiler is None:
        _notice_vm()
        return f.map(name, "serial", n, shared, [])
    reference = f.map(name, "serial", n, shared, [])
    key = content_hash([f], {"kind": "map", "n": n, "shared": shared, "threads": threads, "flags": flags})

    def build(folder, libname):
        src = folder / f"{name}.c"
        # the per-sample function gets a name unique to this build: the loop calls it through an
        # exported symbol, which another loaded library of the same Function name could interpose
        base = _renamed(f, f"{name}_sample_{key[:12]}")
        cg = ca.CodeGenerator(f"{name}.c")
        cg.add(base)
        cg.generate(str(folder) + os.sep)
        with open(src, "a", encoding="utf-8") as out:
            out.write(_map_wrapper_source(base, name, n, shared, threads))
        extra = ["-fopenmp"] if threads > 1 else []
        try:
            _compile_shared(compiler, [src.name], libname, [*flags, *extra], folder)
        except CompileError:
            if not extra:
                raise
            # no OpenMP in this compiler: the pragma is skipped and the loop runs serially
            _compile_shared(compiler, [src.name], libname, flags, folder)
        return libname

    ext = _cached(root, name, key, build, lambda lib: ca.external(name, str(lib)),
                  lambda ext: _same_signature(ext, reference))
    if threads > 1:
        _PINNED.append(ext)
    return ext


def _c_sparsity(sp: ca.Sparsity) -> list[int]:
    return [sp.size1(), sp.size2(), 1] if sp.is_dense() else list(sp.compress())


def _map_wrapper_source(f, name, n, shared, threads) -> str:
    base = f.name()
    sps, sp_in, sp_out, bind_in, bind_out = [], [], [], [], []
    for i in range(f.n_in()):
        sp = f.sparsity_in(i) if i in shared else ca.repmat(f.sparsity_in(i), 1, n)
        sps.append(f"static const casadi_int {name}_si{i}[] = {{{', '.join(map(str, _c_sparsity(sp)))}}};")
        sp_in.append(f"case {i}: return {name}_si{i};")
        bind_in.append(f"    a1[{i}] = arg[{i}];" if i in shared else
                       f"    a1[{i}] = arg[{i}] ? arg[{i}] + i*{f.nnz_in(i)} : 0;")
    for i in range(f.n_out()):
        sp = ca.repmat(f.sparsity_out(i), 1, n)
        sps.append(f"static const casadi_int {name}_so{i}[] = {{{', '.join(map(str, _c_sparsity(sp)))}}};")
        sp_out.append(f"case {i}: return {name}_so{i};")
        bind_out.append(f"    r1[{i}] = res[{i}] ? res[{i}] + i*{f.nnz_out(i)} : 0;")
    return _MAP_TEMPLATE.format(
        name=name, base=base, n=n, threads=threads, n_in=f.n_in(), n_out=f.n_out(),
        shared=", ".join(f.name_in(i) for i in shared) or "none", sparsities="\n".join(sps),
        names_in=" ".join(f'case {i}: return "{s}";' for i, s in enumerate(f.name_in())),
        names_out=" ".join(f'case {i}: return "{s}";' for i, s in enumerate(f.name_out())),
        sp_in=" ".join(sp_in), sp_out=" ".join(sp_out), bind_in="\n".join(bind_in), bind_out="\n".join(bind_out))


#: Options of ``casadi.nlpsol`` that only affect the solver run, not the generated code.
_RUNTIME_OPTIONS = ("print_time", "print_in", "print_out", "verbose", "record_time", "error_on_fail",
                    "show_eval_warnings", "verbose_init", "warn_initial_bounds", "iteration_callback",
                    "iteration_callback_step", "iteration_callback_ignore_errors")
#: Custom derivative options of ``casadi.nlpsol`` and the library functions they become.
_CUSTOM_DERIVATIVES = {"grad_f": "nlp_grad_f", "jac_g": "nlp_jac_g", "hess_lag": "nlp_hess_l"}
#: Output names CasADi expects of the NLP functions it loads from a library.
_NLP_OUTPUTS = {"nlp": ["f", "g"], "nlp_f": ["f"], "nlp_g": ["g"], "nlp_grad_f": ["f", "grad_f_x"],
                "nlp_jac_g": ["g", "jac_g_x"], "nlp_hess_l": ["triu_hess_gamma_x_x"],
                "nlp_grad": ["f", "g", "grad_gamma_x", "grad_gamma_p"]}


def compiled_nlpsol(name: str, solver: str, nlp, opts: dict | None = None, *,
                    flags=DEFAULT_FLAGS, cache_dir: str | os.PathLike | None = None) -> ca.Function:
    """A drop-in for ``casadi.nlpsol`` whose NLP functions run as compiled C.

    How (CasADi 3.8): a virtual-machine solver is built once; its functions
    (``nlp``, ``nlp_f``, ``nlp_g``, ``nlp_grad_f``, ``nlp_jac_g``,
    ``nlp_hess_l``, ``nlp_grad``: objective, constraints, their exact
    derivatives and the Hessian of the Lagrangian, or the custom ``grad_f``,
    ``jac_g``, ``hess_lag`` given in ``opts``) are generated into one C file
    and compiled; the solver returned is ``casadi.nlpsol(name, solver,
    "lib....so", opts)``, which takes all of them from the library. The library
    is cached like :func:`compiled`'s, keyed by the serialized NLP, the custom
    derivative Functions, the options that shape the code (all but the
    solver's own ``ipopt.*`` settings, printing and callbacks, which are passed
    on as given) and the CasADi version. On a cache hit nothing is
    differentiated or compiled.

    Parameters
    ----------
    name, solver : str
        As for ``casadi.nlpsol`` (``solver`` e.g. ``"ipopt"``).
    nlp : dict or casadi.Function
        ``{"x": .., "f": .., "g": .., "p": ..}`` of SX/MX expressions, or a
        Function ``(x, p) -> (f, g)`` with those I/O names.
    opts : dict, optional
        ``casadi.nlpsol`` options, e.g. ``{"ipopt": {...}}`` or ``"ipopt.tol"``,
        ``hess_lag`` (e.g. a Gauss-Newton ``J'J``), ``grad_f``, ``jac_g``,
        ``iteration_callback``. ``expand`` is honoured while generating (SX
        code: faster to run, slower to compile).
    flags : sequence of str
        Compiler flags; ``("-O1",)`` compiles large NLPs about twice as fast as
        ``-O2`` for a few percent of run time.
    cache_dir : path, optional
        Default :func:`cache_dir`.

    Returns
    -------
    casadi.Function
        The solver (call it like any nlpsol; ``stats()`` works); the
        virtual-machine ``casadi.nlpsol`` when no C compiler is available
        (after a one-line notice).

    Example
    -------
    >>> x = ca.MX.sym("x", 2)
    >>> nlp = {"x": x, "f": ca.sumsqr(x - 1)}
    >>> solver = compiled_nlpsol("fit", "ipopt", nlp, {"ipopt.print_level": 0})   # doctest: +SKIP
    >>> solver(x0=[0, 0])["x"]                                                    # doctest: +SKIP
    DM([1, 1])
    """
    opts = dict(opts or {})
    compiler = find_compiler()
    if compiler is None:
        _notice_vm()
        return ca.nlpsol(name, solver, nlp, opts)
    oracle = nlp if isinstance(nlp, ca.Function) else _nlp_oracle(nlp)
    code_opts = {k: v for k, v in opts.items()
                 if k != solver and not k.startswith(f"{solver}.") and k not in _RUNTIME_OPTIONS}
    nested = opts.get(solver) if isinstance(opts.get(solver), Mapping) else {}
    hess = opts.get(f"{solver}.hessian_approximation", nested.get("hessian_approximation"))
    if hess is not None:                                 # decides whether a Hessian is generated
        code_opts["hessian_approximation"] = hess
    key = content_hash([oracle], {"kind": "nlpsol", "solver": solver, "flags": tuple(flags), **code_opts})
    run_opts = {k: v for k, v in opts.items() if k != "expand" and k not in _CUSTOM_DERIVATIVES}

    def build(folder, libname):
        vm = ca.nlpsol(name, solver, nlp, opts)
        ref = vm.oracle()
        src = f"{name}_nlp.c"
        cg = ca.CodeGenerator(src)
        cg.add(_as_nlp_function(ref, "nlp", ref))
        for fname in vm.get_function():
            cg.add(_as_nlp_function(vm.get_function(fname), fname, ref))
        cg.generate(str(folder) + os.sep)
        _compile_shared(compiler, [src], libname, tuple(flags), folder)
        return libname

    root = Path(cache_dir).expanduser() if cache_dir else _default_cache_dir()
    return _cached(root, f"nlpsol_{name}", key, build, lambda lib: ca.nlpsol(name, solver, str(lib), run_opts))


def _as_nlp_function(fn: ca.Function, fname: str, oracle: ca.Function) -> ca.Function:
    """``fn`` named and shaped as the library function ``fname`` CasADi's nlpsol loads.

    Custom derivative Functions (``hess_lag`` ...) carry their own names and may
    declare unused inputs as empty; the copy takes the oracle's input shapes and
    the expected I/O names, and the Hessian is made upper triangular.
    """
    outs = _NLP_OUTPUTS.get(fname)
    ins = ["x", "p", "lam_f", "lam_g"][:fn.n_in()]
    if outs is None or (fn.name() == fname and fn.name_out() == outs and fn.name_in() == ins):
        return fn if fn.name() == fname else _renamed(fn, fname)
    if len(fn.name_out()) != len(outs) or fn.n_in() not in (2, 4):
        raise DataError(f"compiled_nlpsol(): the custom {fname} has outputs {fn.name_out()}; "
                        f"CasADi expects {outs}")
    sym = [ca.MX.sym("x", oracle.sparsity_in(0)), ca.MX.sym("p", oracle.sparsity_in(1)),
           ca.MX.sym("lam_f"), ca.MX.sym("lam_g", oracle.size1_out(1))][:fn.n_in()]
    args = [s if fn.sparsity_in(i).numel() else ca.MX(fn.sparsity_in(i)) for i, s in enumerate(sym)]
    out = fn.call(args)
    if fname == "nlp_hess_l":
        out = [ca.triu(o) for o in out]
    return ca.Function(fname, sym, out, ins, outs)


def _nlp_oracle(nlp: Mapping) -> ca.Function:
    """The NLP dict as the Function ``nlp: (x, p) -> (f, g)`` that nlpsol itself builds."""
    check_keys(nlp, ("x", "f", "g", "p"), "compiled_nlpsol(nlp)")
    x = nlp["x"]
    kind = ca.MX if isinstance(x, ca.MX) else ca.SX
    p = nlp.get("p", kind(0, 1))
    f = nlp.get("f", kind.zeros(1, 1))
    g = nlp.get("g", kind(0, 1))
    return ca.Function("nlp", [x, p], [f, g], ["x", "p"], ["f", "g"])


def _renamed(fn: ca.Function, name: str) -> ca.Function:
    """``fn`` under another name: an inlined copy for SX (the same operations), a call for MX."""
    sym = fn.sx_in() if fn.is_a("SXFunction") else fn.mx_in()
    return ca.Function(name, sym, fn.call(sym), fn.name_in(), fn.name_out(), {"allow_duplicate_io_names": True})


def fast_evaluator(f: ca.Function):
    """A callable evaluating ``f`` on numpy arrays without conversion to ``casadi.DM``.

    Converting numpy arrays to DM costs about 65 ns per number, more than the
    compiled torque evaluation itself; a ``FunctionBuffer`` reads and writes
    numpy memory directly. Inputs and outputs must be dense; inputs are given
    positionally with ``f``'s shapes (e.g. ``(3, 20000)``). Not thread-safe.

    Returns
    -------
    callable
        ``call(*arrays)`` -> one numpy array, or a tuple when ``f`` has several
        outputs.

    Example
    -------
    >>> tau = fast_evaluator(compiled_map(model.function("muscle_torques"), 20000))  # doctest: +SKIP
    >>> tau(Q, QD, A, model.p0).shape                                                 # doctest: +SKIP
    (3, 20000)
    """
    for i in range(f.n_in()):
        if not f.sparsity_in(i).is_dense():
            raise DataError(f"fast_evaluator(): input '{f.name_in(i)}' of {f.name()} is not dense")
    for i in range(f.n_out()):
        if not f.sparsity_out(i).is_dense():
            raise DataError(f"fast_evaluator(): output '{f.name_out(i)}' of {f.name()} is not dense")
    buf, run = f.buffer()
    shapes_out = [f.size_out(i) for i in range(f.n_out())]

    def call(*args):
        if len(args) != f.n_in():
            raise TypeError(f"{f.name()} takes {f.n_in()} inputs ({', '.join(f.name_in())}), got {len(args)}")
        keep = []
        for i, a in enumerate(args):
            flat = np.asarray(a, dtype=float).ravel(order="F")      # CasADi stores column-major
            if flat.size != f.nnz_in(i):
                raise ValueError(f"{f.name()}: input '{f.name_in(i)}' needs shape {f.size_in(i)}, got {np.shape(a)}")
            flat = np.ascontiguousarray(flat)
            keep.append(flat)
            buf.set_arg(i, memoryview(flat))
        outs = [np.empty(r * c) for r, c in shapes_out]
        for i, o in enumerate(outs):
            buf.set_res(i, memoryview(o))
        run()
        if buf.ret() != 0:
            raise RuntimeError(f"evaluation of {f.name()} failed (return code {buf.ret()})")
        res = tuple(o.reshape(shape, order="F") for o, shape in zip(outs, shapes_out))
        return res[0] if len(res) == 1 else res

    return call


# ---------------------------------------------------------------------------- C export
@dataclass(frozen=True)
class ExportedCode:
    """A C export (see :func:`export_c`): paths of its files and its manifest.

    Attributes: ``directory``, ``source`` (.c), ``header`` (.h), ``library``
    (.so, or None when not compiled), ``example`` (example.c), ``makefile``,
    ``manifest_path``, ``manifest`` (the parsed manifest.json), ``reused``
    (True when an identical export was already there and nothing was rewritten).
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
        rng = np.random.default_rng(seed)
        rows = []
        for entry in self.manifest["functions"]:
            base = entry.get("jacobian_of") or entry["name"]
            vm = _renamed(funcs[base], entry["symbol"]) if not entry.get("jacobian_of") \
                else _renamed(funcs[base], entry["symbol"][len("jac_"):]).jacobian()
            rows.append(compare_functions(self.function(entry["name"]), vm, n_samples, rng, model,
                                          label=entry["name"], kind=base))
        return rows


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
    from .model import Model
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
    if not isinstance(prefix, str) or not _IDENT.match(prefix):
        raise DataError(f"prefix must be a C identifier (letters, digits, '_'), got {prefix!r}")
    model, funcs = _resolve_functions(model_or_functions, functions)
    directory = Path(directory)
    symbols = {n: f"{prefix}_{n}" for n in funcs}
    renamed = {n: _renamed(f, symbols[n]) for n, f in funcs.items()}
    example_name = next(iter(funcs))
    example_inputs = reference_inputs(funcs[example_name], model, example_name)
    options = {"kind": "export", "prefix": prefix, "jacobians": bool(jacobians), "flags": tuple(flags),
               "names": list(funcs), "example": {k: v.tolist() for k, v in example_inputs.items()}}
    if model is not None:
        options["parameters"] = model.names
    digest = content_hash(list(renamed.values()), options)
    paths = {"source": directory / f"{prefix}.c", "header": directory / f"{prefix}.h",
             "library": directory / f"lib{prefix}.so", "example": directory / "example.c",
             "makefile": directory / "Makefile", "manifest": directory / "manifest.json"}
    previous = _read_manifest(directory)
    if previous and previous.get("hash") == digest and all(paths[k].is_file() for k in paths if k != "library"):
        lib_ok = paths["library"].is_file() and _sha256_file(paths["library"]) == previous.get("library_sha256")
        if lib_ok or not compile:
            return _exported(directory, prefix, paths, previous, lib_ok, reused=True)
    directory.mkdir(parents=True, exist_ok=True)
    paths["manifest"].unlink(missing_ok=True)       # an interrupted export must not look complete
    cg = ca.CodeGenerator(f"{prefix}.c", {"with_header": True})
    entries = []
    for n, g in renamed.items():
        cg.add(g)
        entries.append(_signature_entry(n, g))
    if jacobians:
        for n, g in renamed.items():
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
        compiler = find_compiler()
        if compiler is None:
            _notice_vm()
        else:
            paths["library"].unlink(missing_ok=True)
            _compile_shared(compiler, [paths["source"].name], paths["library"].name, flags, directory)
            library_sha = _sha256_file(paths["library"])
            compiled_ok = True
    manifest = {
        "format": _FORMAT, "hash": digest, "casadi_version": CASADI_VERSION,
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
            "height": float(model.p0[model.index["subject.height"]]),
            "mass": float(model.p0[model.index["subject.mass"]])}


def _x_layout(model, kind: str | None, nnz: int):
    """(variable, index) of each row of the ODE state ``x`` of model function ``kind``, or None."""
    if model is None or kind not in model.state_names or len(model.state_names[kind]) != nnz:
        return None
    order = {"q": JOINTS, "qdot": JOINTS, "a": MUSCLES, "LM": MUSCLES}
    rows = []
    for label in model.state_names[kind]:
        var, item = label.split("_", 1)
        rows.append((var, order[var].index(item)))
    return rows


def _assemble(f, values: dict, model, kind, fill) -> list[np.ndarray]:
    """Nonzeros of every input of ``f``: ``values[name]`` where it fits, ``x`` from its parts, else ``fill``."""
    out = []
    for i, name in enumerate(f.name_in()):
        nnz = f.nnz_in(i)
        layout = _x_layout(model, kind, nnz) if name == "x" else None
        if layout is not None:
            v = np.array([values[var][k] for var, k in layout])
        elif name in values and np.size(values[name]) == nnz and f.sparsity_in(i).is_dense():
            v = np.asarray(values[name], dtype=float).ravel()
        else:
            v = fill(nnz)
        out.append(np.asarray(v, dtype=float))
    return out


def reference_inputs(f: ca.Function, model=None, kind: str | None = None) -> dict:
    """One sample of ``f``'s inputs by name: the reference posture and the model's ``p``.

    ``q`` is the semi-squat of ``names.REFERENCE_POSTURE_DEG`` (rad); velocities,
    accelerations, torques and deck motion are 0; activations and excitations
    0.1; fibre lengths the static equilibrium (compliant tendon); ``p`` the
    model's ``p0``; an ODE state ``x`` of model function ``kind`` (default
    ``f.name()``) stacks these. Other inputs are 0. Arrays have ``f``'s shapes.
    """
    q = np.radians([REFERENCE_POSTURE_DEG[j] for j in JOINTS])
    a = np.full(N_MUSCLES, 0.1)
    values = {"q": q, "qdot": np.zeros(N_JOINTS), "qddot": np.zeros(N_JOINTS), "tau": np.zeros(N_JOINTS),
              "deck": np.zeros(len(DECK)), "a": a, "u": a.copy()}
    if model is not None:
        values["p"] = model.p0.copy()
        if model.compliant:
            values["LM"] = model.equilibrium_fibre_length(q, a)
    nz = _assemble(f, values, model, kind or f.name(), np.zeros)
    return {name: v.reshape(f.size_in(i), order="F") for i, (name, v) in enumerate(zip(f.name_in(), nz))}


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
        f"SOFLAGS = -fPIC -shared {' '.join(_RECIPE)}",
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


# ---------------------------------------------------------------------------- verification
def random_inputs(f: ca.Function, rng: np.random.Generator, model=None, kind: str | None = None) -> list:
    """One random in-range sample of ``f``'s inputs (nonzeros, in input order).

    Joint angles are uniform in ``names.JOINT_RANGES_DEG`` (rad); speeds in
    +/-3 rad/s, accelerations +/-20 rad/s^2, torques +/-150 N m, deck motion
    +/-0.1 (SI); activations and excitations in [0.01, 1]; fibre lengths in
    [0.7, 1.3] L0; ``p`` is ``p0`` scaled by U(0.95, 1.05); an ODE state ``x``
    of model function ``kind`` (default ``f.name()``) stacks these. Inputs
    with other names are U(-1, 1).
    """
    lo = np.radians([JOINT_RANGES_DEG[j][0] for j in JOINTS])
    hi = np.radians([JOINT_RANGES_DEG[j][1] for j in JOINTS])
    values = {"q": rng.uniform(lo, hi), "qdot": rng.uniform(-3, 3, N_JOINTS),
              "qddot": rng.uniform(-20, 20, N_JOINTS), "tau": rng.uniform(-150, 150, N_JOINTS),
              "deck": rng.uniform(-0.1, 0.1, len(DECK)), "a": rng.uniform(0.01, 1, N_MUSCLES),
              "u": rng.uniform(0.01, 1, N_MUSCLES)}
    if model is not None:
        L0 = np.array([model.p0[model.index[f"{m}.L0"]] for m in MUSCLES])
        values["LM"] = L0 * rng.uniform(0.7, 1.3, N_MUSCLES)
        values["p"] = model.p0 * rng.uniform(0.95, 1.05, model.p0.size)
    return _assemble(f, values, model, kind or f.name(), lambda nnz: rng.uniform(-1, 1, nnz))


def compare_functions(fc: ca.Function, fvm: ca.Function, n_samples: int, rng, model=None, label=None,
                      kind=None) -> dict:
    """Max absolute and normwise-relative difference of ``fc`` and ``fvm`` on random samples.

    ``kind`` names the model function whose input ranges apply (default
    ``fvm``'s name). Returns ``{"function", "max_abs", "max_rel"}``; NaN in
    both counts as equal, in one only as an infinite error.
    """
    if not _same_signature(fc, fvm):
        raise DataError(f"{label or fc.name()}: the compiled function's signature differs from the CasADi one")
    c_cols = [[] for _ in range(fvm.n_out())]
    v_cols = [[] for _ in range(fvm.n_out())]
    for _ in range(n_samples):
        nz = random_inputs(fvm, rng, model, kind)
        args = [ca.DM(fvm.sparsity_in(i), v) for i, v in enumerate(nz)]
        for k, (oc, ov) in enumerate(zip(fc.call(args), fvm.call(args))):
            c_cols[k].append(np.array(oc.nonzeros()))
            v_cols[k].append(np.array(ov.nonzeros()))
    max_abs = max_rel = 0.0
    for cs, vs in zip(c_cols, v_cols):
        c, v = np.concatenate(cs) if cs else np.zeros(0), np.concatenate(vs) if vs else np.zeros(0)
        if c.size == 0:
            continue
        both_nan = np.isnan(c) & np.isnan(v)
        diff = np.where(both_nan, 0.0, np.abs(c - v))
        diff = np.where(np.isnan(diff), np.inf, diff)
        scale = np.max(np.abs(np.where(np.isnan(v), 0.0, v)))
        err = float(np.max(diff))
        max_abs = max(max_abs, err)
        max_rel = max(max_rel, err / scale if scale > 0 else err)
    return {"function": label or fc.name(), "max_abs": max_abs, "max_rel": max_rel}


def format_check_table(rows, rtol=CHECK_RTOL) -> str:
    """The ``nmsk codegen --check`` table: one line per function, worst errors, verdict."""
    width = max([len("function")] + [len(r["function"]) for r in rows])
    lines = [f"{'function':<{width}}  {'max abs error':>13}  {'max rel error':>13}  ok",
             "-" * (width + 35)]
    for r in rows:
        ok = "yes" if r["max_rel"] <= rtol else "NO"
        lines.append(f"{r['function']:<{width}}  {r['max_abs']:13.3e}  {r['max_rel']:13.3e}  {ok}")
    return "\n".join(lines)


# ---------------------------------------------------------------------------- config and CLI
CONFIG_KEYS = ("model", "functions", "jacobians", "directory", "prefix")
MODEL_KEYS = ("parameters", "subject", "height", "mass", "effects")


@dataclass(frozen=True)
class CodegenConfig:
    """The ``nmsk codegen`` YAML, validated (``configs/codegen_S1.yaml`` is an example).

    Keys: ``model`` {``parameters`` (set name or model YAML; default the
    subject's model, else ``consistent``), ``subject`` (a thesis subject name
    such as ``S1`` or a subject YAML) or ``height`` [m] / ``mass`` [kg],
    ``effects`` (list)}; ``functions`` (model function names, default
    :data:`DEFAULT_FUNCTIONS`); ``jacobians`` (bool, default false);
    ``directory`` (default ``build/c/<prefix>``, relative to the working
    folder); ``prefix`` (C identifier, default ``nmsk``). Paths inside ``model``
    are relative to the config file.
    """

    parameters: str | None = None
    subject: str | None = None
    height: float | None = None
    mass: float | None = None
    effects: tuple = ()
    functions: tuple = DEFAULT_FUNCTIONS
    jacobians: bool = False
    directory: str = "build/c/nmsk"
    prefix: str = "nmsk"

    def build_model(self):
        """The configured :class:`~nmsk_ocp.model.Model` (through :class:`~nmsk_ocp.config.ModelConfig`)."""
        from .config import ModelConfig
        return ModelConfig(parameters=self.parameters, subject=self.subject, height=self.height, mass=self.mass,
                           effects=tuple(self.effects)).build()


def load_codegen_config(path) -> CodegenConfig:
    """Read and validate an ``nmsk codegen`` YAML; unknown keys name the nearest known one.

    Example
    -------
    >>> cfg = load_codegen_config("configs/codegen_S1.yaml")     # doctest: +SKIP
    >>> cfg.prefix                                               # doctest: +SKIP
    'nmsk_S1'
    """
    from .config import read_yaml
    where = str(path)
    raw = read_yaml(path, "codegen config")
    check_keys(raw, CONFIG_KEYS, where)
    mod = raw.get("model") or {}
    check_keys(mod, MODEL_KEYS, f"{where}: model")
    folder = os.path.dirname(os.path.abspath(where))

    def local(value):
        # a name (thesis, S1) stays a name; a path is taken relative to the config file
        value = str(value)
        return os.path.normpath(os.path.join(folder, value)) if "/" in value or value.endswith((".yaml", ".yml")) \
            else value

    kw = {}
    if mod.get("parameters") is not None:
        kw["parameters"] = local(mod["parameters"])
    if mod.get("subject") is not None:
        kw["subject"] = local(mod["subject"])
    for k in ("height", "mass"):
        if mod.get(k) is not None:
            if isinstance(mod[k], bool) or not isinstance(mod[k], (int, float)):
                raise DataError(f"{where}: model.{k} must be a number, got {mod[k]!r}")
            kw[k] = float(mod[k])
    effects = mod.get("effects") or []
    if not isinstance(effects, list) or not all(isinstance(e, str) for e in effects):
        raise DataError(f"{where}: model.effects must be a list of effect names, got {effects!r}")
    kw["effects"] = tuple(effects)
    functions = raw.get("functions", list(DEFAULT_FUNCTIONS))
    if not isinstance(functions, list) or not functions or not all(isinstance(n, str) for n in functions):
        raise DataError(f"{where}: functions must be a non-empty list of names ({', '.join(MODEL_FUNCTIONS)})")
    for n in functions:
        if n not in MODEL_FUNCTIONS:
            raise DataError(f"{where}: unknown function '{n}' in functions{nearest_hint(n, MODEL_FUNCTIONS)}")
    kw["functions"] = tuple(functions)
    jac = raw.get("jacobians", False)
    if not isinstance(jac, bool):
        raise DataError(f"{where}: jacobians must be true or false, got {jac!r}")
    kw["jacobians"] = jac
    prefix = raw.get("prefix", "nmsk")
    if not isinstance(prefix, str) or not _IDENT.match(prefix):
        raise DataError(f"{where}: prefix must be a C identifier (letters, digits, '_'), got {prefix!r}")
    kw["prefix"] = prefix
    kw["directory"] = str(raw.get("directory") or f"build/c/{prefix}")
    return CodegenConfig(**kw)
