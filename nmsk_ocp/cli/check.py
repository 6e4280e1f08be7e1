"""``nmsk check [MODEL]``: fibre-length operating ranges and parameter consistency;
``nmsk check --config COMMAND FILE``: check a command's config file without running it."""

from __future__ import annotations


def run(args) -> int:
    """Print the operating-range table of each parameter set (or of ``args.model``), or check
    ``args.config`` (command, file) through the command table's loader."""
    if args.config:
        from nmsk_ocp.jobs.commands import load_config
        command, path = args.config
        load_config(command, path)
        print(f"{path}: a valid nmsk {command} config")
        return 0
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
    from nmsk_ocp.jobs.commands import COMMANDS
    with_file = [c.name for c in COMMANDS.values() if c.has_config_file]
    c = sub.add_parser("check", help="fibre-length operating ranges and parameter consistency; --config checks "
                                     "a command's config file")
    c.add_argument("model", nargs="?", default=None, help="parameter set or model YAML (default: all sets)")
    c.add_argument("--config", nargs=2, metavar=("COMMAND", "FILE"), default=None,
                   help=f"check FILE as a config of COMMAND ({', '.join(with_file)}) without running it")
    c.set_defaults(func=run)
