"""``nmsk synth CONFIG.yaml``: generate physically consistent synthetic trials."""

from __future__ import annotations


def run(args) -> int:
    """Generate the config's trials (``--out`` overrides its ``out``)."""
    from nmsk_ocp.config import resolve_path
    from nmsk_ocp.jobs.run import run_job
    from nmsk_ocp.synth.config import load_synth_config
    cfg = load_synth_config(args.config, allow_large=args.allow_large)
    if args.out:
        cfg["out"] = resolve_path(args.out, cfg.folder)
    summary = run_job("synth", cfg)
    n = sum(len(s["trials"]) for s in summary["subjects"].values())
    print(f"wrote {n} trials for {len(summary['subjects'])} subjects to {summary['out']}")
    return 0


def register(sub) -> None:
    """Add ``nmsk synth`` to the ``nmsk`` subparsers."""
    s = sub.add_parser("synth", help="generate physically consistent synthetic trials from a YAML config")
    s.add_argument("config", help="synth YAML (subjects, truth effects, trials, noise, out)")
    s.add_argument("--out", default=None, help="output folder (overrides the config's 'out')")
    s.add_argument("--allow-large", action="store_true", help="generate data sets above the size cap")
    s.set_defaults(func=run)
