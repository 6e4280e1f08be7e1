"""What every ``nmsk`` subcommand shares: the model arguments, and one error path.

A :class:`~nmsk_ocp.base.errors.DataError` or :class:`~nmsk_ocp.base.errors.SolverError`
becomes one clear line on stderr and exit status 2. Any other exception is a
bug in the toolkit: one line says so, and the traceback goes to a log file
whose path that line gives.
"""

from __future__ import annotations

import os
import sys
import tempfile
import traceback

from nmsk_ocp.base.errors import DataError, SolverError


def add_model_args(ap) -> None:
    """Add ``--model --subject --height --mass --effects`` to a subcommand's parser."""
    ap.add_argument("--model", default=None, help="parameter set (consistent, thesis) or model YAML")
    ap.add_argument("--subject", default=None, help="subject YAML (height, mass, optional model)")
    ap.add_argument("--height", type=float, default=None, help="body height [m] (without --subject)")
    ap.add_argument("--mass", type=float, default=None, help="body mass [kg] (without --subject)")
    ap.add_argument("--effects", default="", help="comma-separated effects to switch on")


def split_list(text) -> list:
    """``"a, b,,c"`` -> ``['a', 'b', 'c']`` (comma-separated flag values)."""
    return [e.strip() for e in (text or "").split(",") if e.strip()]


def model_config_from_args(args):
    """The :class:`~nmsk_ocp.config.ModelConfig` of the model arguments (paths relative to the working folder)."""
    from nmsk_ocp.model.config import model_config
    section = {"parameters": args.model, "subject": args.subject, "height": args.height, "mass": args.mass,
               "effects": split_list(args.effects)}
    return model_config({k: v for k, v in section.items() if v not in (None, [])}, os.getcwd(), "command line")


def config_from_flags(args, cfg: dict, flags: dict) -> dict:
    """``cfg`` with the flags that were given: ``flags`` maps a config key to the attribute of
    ``args`` holding it (empty flags are left out)."""
    out = dict(cfg)
    for key, attr in flags.items():
        value = getattr(args, attr, None)
        if value:
            out[key] = value
    return out


def add_config_command(sub, name: str, help: str, config_help: str):
    """The parser of a subcommand run from a CONFIG.yaml or, without one, from flags.

    It has the optional positional ``config`` and the flags every such command
    shares (``--subject --model --out``); the caller adds its own flags.
    """
    s = sub.add_parser(name, help=help)
    s.add_argument("config", nargs="?", default=None, help=config_help)
    s.add_argument("--subject", help="subject YAML")
    s.add_argument("--model", help="parameter set or model YAML")
    s.add_argument("--out", help="output folder")
    return s


def command_config(args, load_config, normalize_config, from_flags) -> dict:
    """The config of a CONFIG.yaml-or-flags command.

    With ``args.config``: ``load_config(args.config)``, ``--out`` replacing its
    ``out``. Without: ``from_flags()`` (a raw config section, paths relative to
    the working folder) through ``normalize_config``.
    """
    if args.config:
        cfg = load_config(args.config)
        if args.out:
            cfg["out"] = os.path.abspath(args.out)
        return cfg
    return normalize_config(from_flags(), os.getcwd(), "command line")


def bug_log_path() -> str:
    """Where the traceback of an unexpected exception is written."""
    return os.path.join(tempfile.gettempdir(), f"nmsk-error-{os.getpid()}.log")


def run_command(args) -> int:
    """Run a parsed subcommand through the one error path; returns the exit status."""
    try:
        return args.func(args) or 0
    except (DataError, SolverError) as e:
        print(f"nmsk {args.command}: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"nmsk {args.command}: interrupted", file=sys.stderr)
        return 130
    except Exception as e:      # noqa: BLE001 - the one place that turns a bug into a clear line
        path = bug_log_path()
        with open(path, "w") as f:
            traceback.print_exc(file=f)
        print(f"nmsk {args.command}: internal error ({type(e).__name__}: {e}). This is a bug in nmsk_ocp, "
              f"not in your input; the traceback is in {path}", file=sys.stderr)
        return 3
