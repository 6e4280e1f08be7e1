"""``nmsk diagnose CONFIG.yaml`` (or the flags form): rank the effects the model is missing."""

from __future__ import annotations

from ..errors import DataError
from .common import add_config_command, command_config, config_from_flags


def run(args) -> int:
    """Run the diagnosis and print the ranked table; writes ``diagnosis.json`` and ``report.md``."""
    from ..diagnosis import format_ranking, load_config, normalize_config, run_diagnosis

    def from_flags():
        if not (args.calibration and args.validation):
            raise DataError("nmsk diagnose needs CONFIG.yaml, or --calibration C.csv --validation V.csv [...] "
                            "--out DIR")
        return config_from_flags(args, {"calibration": args.calibration, "validation": args.validation,
                                        "out": args.out or "results/diagnose"},
                                 {"subject": "subject", "model": "model", "greedy": "greedy"})

    cfg = command_config(args, load_config, normalize_config, from_flags)
    if args.config and args.greedy:
        cfg["greedy"] = True
    d = run_diagnosis(cfg)
    print(format_ranking(d))
    print(f"wrote {cfg['out']}/diagnosis.json and report.md ({d['seconds']:.1f} s)")
    return 0


def register(sub) -> None:
    """Add ``nmsk diagnose`` to the ``nmsk`` subparsers."""
    s = add_config_command(sub, "diagnose", "rank the effects the model is missing, by held-out error",
                           "diagnosis YAML (or use the flags)")
    s.add_argument("--calibration", nargs="+", help="calibration trial CSV(s)")
    s.add_argument("--validation", nargs="+", help="validation trial CSV(s), never fitted")
    s.add_argument("--greedy", action="store_true", help="also run greedy forward selection")
    s.set_defaults(func=run)
