"""``nmsk ocp CONFIG.yaml``: optimal control by direct collocation (a YAML study config)."""

from __future__ import annotations


def run(args) -> int:
    """Solve the config's problem or strategies; exit code 0 when all converged.

    Bad input raises :class:`~nmsk_ocp.base.errors.DataError`; a solve that does
    not converge raises :class:`~nmsk_ocp.base.errors.SolverError` after the
    results are written (both become exit code 2).
    """
    import dataclasses

    from nmsk_ocp.ocp.build import check_size

    from ..jobs.run import run_job
    from ..ocp import load_config
    cfg = load_config(args.config)
    check_size(cfg, allow_large=args.allow_large)
    if args.print_level is not None or args.max_iter is not None:
        changes = {}
        if args.print_level is not None:
            changes["print_level"] = args.print_level
        if args.max_iter is not None:
            changes["max_iter"] = args.max_iter
        # the flags win over the config's solver settings, a strategy's own included
        strategies = {n: {**st, "solver": {**st["solver"], **changes}} if st.get("solver") else st
                      for n, st in cfg.strategies.items()}
        cfg = dataclasses.replace(cfg, solver=dataclasses.replace(cfg.solver, **changes), strategies=strategies)
    only = [s.strip() for s in args.strategy.split(",")] if args.strategy else None
    run_job("ocp", cfg, out_dir=args.out, plots=not args.no_plots, only=only, workers=args.workers)
    return 0


def register(subparsers):
    """Add ``nmsk ocp`` to the ``nmsk`` subparsers.

    Example
    -------
    >>> from nmsk_ocp.cli import build_parser
    >>> build_parser().parse_args(["ocp", "configs/ocp_hold_posture.yaml"]).config
    'configs/ocp_hold_posture.yaml'
    """
    p = subparsers.add_parser("ocp", help="optimal control by direct collocation (a YAML study config)",
                              description="Solve the optimal-control problem (or each strategy) of a YAML "
                                          "config; write trajectories (CSV, .sto), summary.json and figures.")
    p.add_argument("config", help="study YAML (see docs/optimal-control.md)")
    p.add_argument("--out", default=None, help="output folder (default: the config's output.directory)")
    p.add_argument("--strategy", default=None, help="comma-separated strategies to run (default: all)")
    p.add_argument("--no-plots", action="store_true", help="skip the figures")
    p.add_argument("--print-level", type=int, default=None, help="Ipopt print level (0-12)")
    p.add_argument("--max-iter", type=int, default=None, help="Ipopt iteration limit")
    p.add_argument("--workers", type=int, default=None,
                   help="worker processes for the strategies (default: one per core, or $NMSK_OCP_WORKERS; "
                        "1: one after the other in this process)")
    p.add_argument("--allow-large", action="store_true",
                   help="build problems above the size cap (see the estimate in the refusal)")
    p.set_defaults(func=run)
    return p
