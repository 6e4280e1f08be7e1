"""``nmsk synth CONFIG.yaml``: generate physically consistent synthetic trials."""

from __future__ import annotations

import os


def run(args) -> int:
    """Generate the config's trials (``--out`` overrides its ``out``)."""
    from nmsk_ocp.synth.config import check_synth_config
    from nmsk_ocp.synth.generator import synthesize

    from ..config import read_yaml
    cfg = read_yaml(args.config, "synth config")
    check_synth_config(cfg, args.config, allow_large=args.allow_large)
    if args.out:
        cfg["out"] = args.out
    summary = synthesize(cfg, os.path.dirname(os.path.abspath(args.config)))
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
