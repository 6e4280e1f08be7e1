"""``nmsk diagnose CONFIG.yaml`` (or the flags form): rank the effects the model is missing."""

from __future__ import annotations

import os

from ..errors import DataError
from .common import config_from_flags


def run(args) -> int:
    """Run the diagnosis and print the ranked table; writes ``diagnosis.json`` and ``report.md``."""
    from ..diagnosis import format_ranking, load_config, normalize_config, run_diagnosis
    if args.config:
        cfg = load_config(args.config)
        if args.out:
            cfg["out"] = os.path.abspath(args.out)
        if args.greedy:
            cfg["greedy"] = True
    else:
        if not (args.calibration and args.validation):
            raise DataError("nmsk diagnose needs CONFIG.yaml, or --calibration C.csv --validation V.csv [...] "
                            "--out DIR")
        cfg = config_from_flags(args, {"calibration": args.calibration, "validation": args.validation,
                                       "out": args.out or "results/diagnose"},
                                {"subject": "subject", "model": "model", "greedy": "greedy"})
        cfg = normalize_config(cfg, os.getcwd(), "command line")
    d = run_diagnosis(cfg)
    print(format_ranking(d))
    print(f"wrote {cfg['out']}/diagnosis.json and report.md ({d['seconds']:.1f} s)")
    return 0


def register(sub) -> None:
    """Add ``nmsk diagnose`` to the ``nmsk`` subparsers."""
    s = sub.add_parser("diagnose", help="rank the effects the model is missing, by held-out error")
    s.add_argument("config", nargs="?", default=None, help="diagnosis YAML (or use the flags)")
    s.add_argument("--subject", help="subject YAML")
    s.add_argument("--calibration", nargs="+", help="calibration trial CSV(s)")
    s.add_argument("--validation", nargs="+", help="validation trial CSV(s), never fitted")
    s.add_argument("--model", help="parameter set or model YAML")
    s.add_argument("--greedy", action="store_true", help="also run greedy forward selection")
    s.add_argument("--out", help="output folder")
    s.set_defaults(func=run)
