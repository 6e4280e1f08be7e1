"""``nmsk identify-strategy CONFIG.yaml``: which mix of goals explains a measured deck-driven trial."""

from __future__ import annotations


def run(args) -> int:
    """Identify the goal weights of a config and write ``strategy.json``, ``report.md`` and the figures.

    Bad input raises :class:`~nmsk_ocp.base.errors.DataError`; a forward solve that does not converge
    raises :class:`~nmsk_ocp.base.errors.SolverError` after the outputs are written (both exit code 2).
    """
    import dataclasses

    from nmsk_ocp.ocp.inverse.config import load_identify_config
    cfg = load_identify_config(args.config)          # checked before CasADi is imported
    if args.refine:
        cfg = dataclasses.replace(cfg, refine=True)
    from nmsk_ocp.jobs.run import run_job
    found = run_job("identify-strategy", cfg, progress=not args.quiet, out_dir=args.out, plots=not args.no_plots)
    print("weights: " + ", ".join(f"{k} {v:.3f}" for k, v in found.weights.items())
          + f"; KKT residual {found.kkt.residual:.3g}")
    return 0


def register(subparsers):
    """Add ``nmsk identify-strategy`` to the ``nmsk`` subparsers.

    Example
    -------
    >>> import argparse
    >>> ap = argparse.ArgumentParser(prog="nmsk")
    >>> parser = register(ap.add_subparsers(dest="command"))
    >>> ap.parse_args(["identify-strategy", "configs/identify_strategy_demo.yaml", "--refine"]).refine
    True
    """
    p = subparsers.add_parser(
        "identify-strategy", help="inverse optimal control: the goal weights that explain a measured trial",
        description="Identify non-negative, unit-free goal weights (each goal divided by its value at its own "
                    "pure optimum, summing to 1) under which the optimal-control prediction explains a measured "
                    "deck-driven trial: the inverse KKT method, a forward check against every pure strategy, "
                    "and optionally a bilevel refinement. Writes strategy.json, report.md and figures.")
    p.add_argument("config", help="identification YAML (see docs/inverse-optimal-control.md)")
    p.add_argument("--out", default=None, help="output folder (default: the config's output.directory)")
    p.add_argument("--refine", action="store_true", help="run the bilevel refinement (as refine: true)")
    p.add_argument("--no-plots", action="store_true", help="skip the figures")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.set_defaults(func=run)
    return p
