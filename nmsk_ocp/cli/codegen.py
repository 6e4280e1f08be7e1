"""``nmsk codegen CONFIG.yaml [--check]``: generated C code of the model's functions."""

from __future__ import annotations

import sys

from nmsk_ocp.base.errors import DataError


def register(subparsers) -> None:
    """Add ``nmsk codegen`` to the ``nmsk`` subparsers."""
    p = subparsers.add_parser(
        "codegen", help="generate, compile and export C code of model functions; --check compares it with CasADi",
        description="Generate C source, header, shared library, example program and Makefile for the functions "
                    "of CONFIG.yaml; with --check, compile, load and compare every generated function with "
                    "CasADi's virtual machine on random in-range inputs (exit 1 above 1e-12 relative).")
    p.add_argument("config", nargs="?", default=None, help="codegen YAML (model, functions, jacobians, directory, "
                                                           "prefix); optional with --check")
    p.add_argument("--check", action="store_true",
                   help="compare the compiled functions with the virtual machine (without CONFIG: every model "
                        "function and its Jacobian, default model, in a temporary folder)")
    p.add_argument("--samples", type=int, default=100, help="random samples per function for --check")
    p.add_argument("--seed", type=int, default=0, help="seed of the random inputs for --check")
    p.set_defaults(func=run)


def run(args) -> int:
    """Export the config's functions as C, or (``--check``) compare compiled code with the virtual machine."""
    from nmsk_ocp.model.config import model_config

    from ..codegen import check_model, find_compiler, load_codegen_config
    if args.config is None and not args.check:
        raise DataError("give a codegen CONFIG.yaml (or --check to test the code generator)")
    if args.check and find_compiler() is None:
        print("nmsk codegen --check: no C compiler found (set CC or install cc); nothing to check", file=sys.stderr)
        return 2
    if args.config is None:
        model = model_config({"parameters": "consistent", "height": 1.75, "mass": 75.0}).build()
        return report_check(check_model(model, n_samples=args.samples, seed=args.seed))
    cfg = load_codegen_config(args.config)
    if args.check:
        return report_check(check_model(cfg.build_model(), cfg.functions, cfg.directory, cfg.prefix, cfg.jacobians,
                                        n_samples=args.samples, seed=args.seed))
    from ..jobs.run import run_job
    out = run_job("codegen", cfg)
    state = "unchanged (same hash), not rewritten" if out.reused else "written"
    print(f"{out.directory}: {state}; {len(out.functions)} functions ({', '.join(out.functions)})")
    for key in ("source", "header", "library", "example", "makefile", "manifest_path"):
        if getattr(out, key):
            print(f"  {getattr(out, key)}")
    if out.library is None:
        print("  (not compiled: no C compiler; run `make` in the folder)")
    print(f"build the example without Python: make -C {out.directory} && {out.directory}/example")
    return 0


def report_check(check) -> int:
    """Print a :class:`~nmsk_ocp.codegen.CodegenCheck`; the exit status (1 when a function disagrees)."""
    print(check.text())
    return 0 if check.ok else 1
