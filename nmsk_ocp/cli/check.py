"""``nmsk check [MODEL]``: fibre-length operating ranges and parameter consistency."""

from __future__ import annotations


def run(args) -> int:
    """Print the operating-range table of each parameter set (or of ``args.model``)."""
    from nmsk_ocp.model.check import format_ranges, operating_ranges
    from nmsk_ocp.model.parameters import PARAMETER_SETS
    targets = [args.model] if args.model else list(PARAMETER_SETS)
    for t in targets:
        rows = operating_ranges(t)
        print(format_ranges(rows, f"== {t}: normalized fibre length lM = LM/L0 over the joint ranges "
                                  f"(rigid tendon), and at the semi-squat (20, -40, 30) deg"))
        print()
    return 0


def register(sub) -> None:
    """Add ``nmsk check`` to the ``nmsk`` subparsers."""
    c = sub.add_parser("check", help="fibre-length operating ranges and parameter consistency")
    c.add_argument("model", nargs="?", default=None, help="parameter set or model YAML (default: all sets)")
    c.set_defaults(func=run)
