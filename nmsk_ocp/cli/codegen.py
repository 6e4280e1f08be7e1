"""``nmsk codegen CONFIG.yaml [--check]``: generated C code of the model's functions."""

from __future__ import annotations

import sys
import tempfile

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

    from ..codegen import MODEL_FUNCTIONS, find_compiler, load_codegen_config
    if args.config is None and not args.check:
        raise DataError("give a codegen CONFIG.yaml (or --check to test the code generator)")
    if args.check and find_compiler() is None:
        print("nmsk codegen --check: no C compiler found (set CC or install cc); nothing to check", file=sys.stderr)
        return 2
    if args.config is not None:
        cfg = load_codegen_config(args.config)
        model = cfg.build_model()
        return export_and_report(model, cfg.functions, cfg.directory, cfg.prefix, cfg.jacobians, args)
    model = model_config({"parameters": "consistent", "height": 1.75, "mass": 75.0}).build()
    with tempfile.TemporaryDirectory(prefix="nmsk-codegen-check-") as tmp:
        return export_and_report(model, MODEL_FUNCTIONS, tmp, "nmsk_check", True, args)


def export_and_report(model, functions, directory, prefix, jacobians, args) -> int:
    """Export (and with ``--check`` verify) the functions; print what was written; exit status."""
    from ..codegen import CHECK_RTOL, export_c, format_check_table
    out = export_c(model, functions, directory, prefix, jacobians=jacobians)
    if not args.check:
        state = "unchanged (same hash), not rewritten" if out.reused else "written"
        print(f"{out.directory}: {state}; {len(out.functions)} functions ({', '.join(out.functions)})")
        for key in ("source", "header", "library", "example", "makefile", "manifest_path"):
            if getattr(out, key):
                print(f"  {getattr(out, key)}")
        if out.library is None:
            print("  (not compiled: no C compiler; run `make` in the folder)")
        print(f"build the example without Python: make -C {out.directory} && {out.directory}/example")
        return 0
    rows = out.verify(model, n_samples=args.samples, seed=args.seed)
    print(f"compiled vs CasADi virtual machine, {args.samples} random in-range samples per function "
          f"(relative error normwise per output; tolerance {CHECK_RTOL:g}):")
    print(format_check_table(rows))
    bad = [r["function"] for r in rows if not r["max_rel"] <= CHECK_RTOL]
    if bad:
        print(f"FAILED: {', '.join(bad)}")
        return 1
    print(f"all {len(rows)} functions agree")
    return 0
