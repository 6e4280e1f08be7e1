"""The ``nmsk`` command line: a thin layer over the Python API.

One module per subcommand, each with ``register(subparsers)``, named by the command table
:data:`nmsk_ocp.jobs.commands.COMMANDS` (which also gives each command's config loader and
runner); the shared model, output and error handling live in :mod:`nmsk_ocp.cli.common`. Run
``nmsk COMMAND --help`` for each command.

Example
-------
>>> from nmsk_ocp.cli import build_parser
>>> build_parser().parse_args(["check", "thesis"]).model
'thesis'
"""

from __future__ import annotations

import argparse
import importlib

from nmsk_ocp.jobs.commands import COMMANDS as TABLE

from .common import run_command

#: The subcommands' modules (in this package), in the order ``nmsk --help`` lists them (from the table).
COMMANDS = tuple(c.cli_module for c in TABLE.values())


def build_parser() -> argparse.ArgumentParser:
    """The ``nmsk`` argument parser with every subcommand of the command table registered."""
    ap = argparse.ArgumentParser(prog="nmsk", description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="command", required=True)
    for name in COMMANDS:
        try:
            mod = importlib.import_module(f"{__name__}.{name}")
        except ModuleNotFoundError as e:
            if e.name != f"{__name__}.{name}":     # a real missing dependency inside the module: say so
                raise
            continue
        mod.register(sub)
    return ap


def main(argv=None) -> int:
    """Run ``nmsk`` with ``argv`` (default: the process's arguments); returns the exit status."""
    args = build_parser().parse_args(argv)
    return run_command(args)
