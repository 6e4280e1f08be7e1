"""The fast core: model Functions and NLPs as compiled C, for calibration, diagnosis and optimal control.

:func:`compiled` turns a ``casadi.Function`` into a ``casadi.external`` loaded
from a cached shared library; :func:`compiled_map` does the same for a Function
mapped over samples with shared (broadcast) inputs such as ``p``;
:func:`compiled_nlpsol` is a drop-in for ``casadi.nlpsol`` whose NLP functions
(objective, constraints, their derivatives and the Hessian of the Lagrangian)
run as compiled C; :func:`fast_evaluator` calls a Function on numpy arrays
without conversion. :func:`fast_core_enabled` is the switch calibration and
optimal control read (``$NMSK_FAST_CORE``). Without a C compiler everything
falls back to CasADi's virtual machine (see :mod:`.toolchain`).

Example
-------
>>> import casadi as ca
>>> x = ca.SX.sym("x", 2)
>>> f = ca.Function("sq", [x], [x * x], ["x"], ["y"])
>>> fast_evaluator(f)([1.0, 3.0]).ravel().tolist()
[1.0, 9.0]
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path

import casadi as ca
import numpy as np

from nmsk_ocp.base.errors import DataError

from ..config import check_keys, nearest_hint
from .toolchain import (
    DEFAULT_FLAGS,
    CompileError,
    cached_build,
    compile_options,
    compile_shared,
    compiler_or_vm,
    content_hash,
    find_compiler,
    read_manifest,
    rename_function,
    same_signature,
)
from .toolchain import cache_dir as default_cache_dir  # compiled_nlpsol's argument shadows the name

__all__ = ["FAST_CORE_ENV", "compiled", "compiled_map", "compiled_nlpsol", "fast_core_enabled", "fast_evaluator",
           "nlpsol_cached"]

#: Externals built with OpenMP, kept for the life of the process: unloading such a library can
#: unload libgomp under its idle thread pool, which then crashes the process.
_PINNED: list = []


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


def compiled(f: ca.Function, options: dict | None = None, background: bool = False,
             spawn: bool = True) -> ca.Function:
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
    background : bool
        Under the ``background`` compile policy (``$NMSK_COMPILE``, the default), a
        Function not yet in the cache is returned as it is (the virtual machine) while
        its library compiles in a detached process for the next run.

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
    flags, derivatives, root = compile_options(options)
    compiler = compiler_or_vm()
    if compiler is None:
        return f
    name = f.name()
    key = content_hash([f], {"kind": "function", "flags": flags, "derivatives": derivatives})

    def generate(folder):
        return generate_function_sources(folder, f, derivatives), f

    def defer(folder):
        if folder is not None:
            save_functions(folder, {"f": f}, {"kind": "function", "derivatives": derivatives})
        return None, f

    def build(folder, libname):
        generate(folder)
        compile_shared(compiler, [f"{name}.c"], libname, flags, folder)
        return libname

    return cached_build(root, name, key, build, lambda lib: ca.external(name, str(lib)),
                        lambda ext: same_signature(ext, f), background=defer if background else None,
                        compiler=compiler, flags=flags, spawn=spawn)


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
    flags, derivatives, root = compile_options(options)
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
    compiler = compiler_or_vm()
    if compiler is None:
        return f.map(name, "serial", n, shared, [])
    reference = f.map(name, "serial", n, shared, [])
    key = content_hash([f], {"kind": "map", "n": n, "shared": shared, "threads": threads, "flags": flags})

    def build(folder, libname):
        src = folder / f"{name}.c"
        # the per-sample function gets a name unique to this build: the loop calls it through an
        # exported symbol, which another loaded library of the same Function name could interpose
        base = rename_function(f, f"{name}_sample_{key[:12]}")
        cg = ca.CodeGenerator(f"{name}.c")
        cg.add(base)
        cg.generate(str(folder) + os.sep)
        with open(src, "a", encoding="utf-8") as out:
            out.write(_map_wrapper_source(base, name, n, shared, threads))
        extra = ["-fopenmp"] if threads > 1 else []
        try:
            compile_shared(compiler, [src.name], libname, [*flags, *extra], folder)
        except CompileError:
            if not extra:
                raise
            # no OpenMP in this compiler: the pragma is skipped and the loop runs serially
            compile_shared(compiler, [src.name], libname, flags, folder)
        return libname

    ext = cached_build(root, name, key, build, lambda lib: ca.external(name, str(lib)),
                  lambda ext: same_signature(ext, reference))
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
                    flags=DEFAULT_FLAGS, cache_dir: str | os.PathLike | None = None,
                    background: bool = False, spawn: bool = True) -> ca.Function:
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
    background : bool
        Under the ``background`` compile policy (``$NMSK_COMPILE``, the default), a
        solver not yet in the cache is the virtual machine's for this run while the
        library compiles in a detached process for the next (a first solve does not
        wait for the compiler). With ``NMSK_COMPILE=wait``, or False here, it waits.
        ``spawn=False`` returns the virtual machine's solver without compiling (call
        again with ``spawn=True`` when a solve showed that compiling pays).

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
    compiler = compiler_or_vm()
    if compiler is None:
        return ca.nlpsol(name, solver, nlp, opts)
    oracle, key = _nlpsol_key(solver, nlp, opts, flags)
    run_opts = {k: v for k, v in opts.items() if k != "expand" and k not in _CUSTOM_DERIVATIVES}

    def generate(folder):
        vm = ca.nlpsol(name, solver, nlp, opts)
        if folder is None:
            return None, vm
        return generate_nlpsol_sources(folder, name, vm), vm

    def defer(folder):
        # the detached process generates the code too: here only the NLP and its options are saved
        vm = ca.nlpsol(name, solver, nlp, opts)
        if folder is not None:
            save_functions(folder, {"oracle": oracle, **{k: v for k, v in opts.items() if isinstance(v, ca.Function)}},
                           {"kind": "nlpsol", "name": name, "solver": solver,
                            "options": {k: v for k, v in opts.items() if not isinstance(v, ca.Function)}})
        return None, vm

    def build(folder, libname):
        sources, _ = generate(folder)
        compile_shared(compiler, sources, libname, tuple(flags), folder)
        return libname

    root = Path(cache_dir).expanduser() if cache_dir else default_cache_dir()
    return cached_build(root, f"nlpsol_{name}", key, build, lambda lib: ca.nlpsol(name, solver, str(lib), run_opts),
                        background=defer if background else None, compiler=compiler, flags=tuple(flags),
                        spawn=spawn)


def generate_function_sources(folder, f: ca.Function, derivatives: int = 0) -> list:
    """Write the C of ``f`` (and ``derivatives`` levels of Jacobians) into ``folder``; the source names."""
    cg = ca.CodeGenerator(f"{f.name()}.c")
    cg.add(f)
    jac = f
    for _ in range(derivatives):
        jac = jac.jacobian()
        cg.add(jac)
    cg.generate(str(folder) + os.sep)
    return [f"{f.name()}.c"]


def generate_nlpsol_sources(folder, name: str, vm: ca.Function) -> list:
    """Write the C of a virtual-machine nlpsol's functions (the library ``casadi.nlpsol`` loads)."""
    ref = vm.oracle()
    src = f"{name}_nlp.c"
    cg = ca.CodeGenerator(src)
    cg.add(_as_nlp_function(ref, "nlp", ref))
    for fname in vm.get_function():
        cg.add(_as_nlp_function(vm.get_function(fname), fname, ref))
    cg.generate(str(folder) + os.sep)
    return [src]


def save_functions(folder, functions: Mapping, spec: dict) -> None:
    """Save Functions (``<name>.casadi``) and a JSON spec into ``folder`` for :func:`generate_saved`."""
    folder = Path(folder)
    for key, fn in functions.items():
        fn.save(str(folder / f"{key}.casadi"))
    (folder / "generate.json").write_text(json.dumps({**spec, "functions": list(functions)}, default=str),
                                         encoding="utf-8")


def generate_saved(folder) -> list:
    """Generate the C sources of what :func:`save_functions` left in ``folder``; the source names.

    This runs in the detached compile process, so a first run never waits for code generation.
    """
    folder = Path(folder)
    spec = json.loads((folder / "generate.json").read_text(encoding="utf-8"))
    fns = {k: ca.Function.load(str(folder / f"{k}.casadi")) for k in spec["functions"]}
    if spec["kind"] == "function":
        return generate_function_sources(folder, fns["f"], int(spec["derivatives"]))
    opts = dict(spec["options"], **{k: v for k, v in fns.items() if k != "oracle"})
    vm = ca.nlpsol(spec["name"], spec["solver"], fns["oracle"], opts)
    return generate_nlpsol_sources(folder, spec["name"], vm)


def _nlpsol_key(solver: str, nlp, opts: dict, flags) -> tuple:
    """(the NLP's oracle Function, the cache key of its compiled library)."""
    oracle = nlp if isinstance(nlp, ca.Function) else _nlp_oracle(nlp)
    code_opts = {k: v for k, v in opts.items()
                 if k != solver and not k.startswith(f"{solver}.") and k not in _RUNTIME_OPTIONS}
    nested = opts.get(solver) if isinstance(opts.get(solver), Mapping) else {}
    hess = opts.get(f"{solver}.hessian_approximation", nested.get("hessian_approximation"))
    if hess is not None:                                 # decides whether a Hessian is generated
        code_opts["hessian_approximation"] = hess
    return oracle, content_hash([oracle], {"kind": "nlpsol", "solver": solver, "flags": tuple(flags), **code_opts})


def nlpsol_cached(name: str, solver: str, nlp, opts: dict | None = None, *, flags=DEFAULT_FLAGS,
                  cache_dir: str | os.PathLike | None = None) -> bool:
    """Whether :func:`compiled_nlpsol` with these arguments would load a cached library.

    Example
    -------
    >>> x = ca.MX.sym("x"); nlpsol_cached("never_built", "ipopt", {"x": x, "f": x**2})
    False
    """
    if find_compiler() is None:
        return False
    _, key = _nlpsol_key(solver, nlp, dict(opts or {}), flags)
    root = Path(cache_dir).expanduser() if cache_dir else default_cache_dir()
    manifest = read_manifest(root / f"nlpsol_{name}-{key[:24]}")
    return bool(manifest and manifest.get("key") == key)


def _as_nlp_function(fn: ca.Function, fname: str, oracle: ca.Function) -> ca.Function:
    """``fn`` named and shaped as the library function ``fname`` CasADi's nlpsol loads.

    Custom derivative Functions (``hess_lag`` ...) carry their own names and may
    declare unused inputs as empty; the copy takes the oracle's input shapes and
    the expected I/O names, and the Hessian is made upper triangular.
    """
    outs = _NLP_OUTPUTS.get(fname)
    ins = ["x", "p", "lam_f", "lam_g"][:fn.n_in()]
    if outs is None or (fn.name() == fname and fn.name_out() == outs and fn.name_in() == ins):
        return fn if fn.name() == fname else rename_function(fn, fname)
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

