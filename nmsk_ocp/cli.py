"""The ``nmsk`` command line: a thin layer over the Python API.

Commands: ``check``, ``simulate`` (and, as they land, ``synth``,
``calibrate``, ``diagnose``, ``ocp``, ``codegen``, ``study``). Run
``nmsk COMMAND --help`` for each.
"""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np

from .errors import DataError, SolverError


def _add_model_args(ap):
    ap.add_argument("--model", default=None, help="parameter set (consistent, thesis) or model YAML")
    ap.add_argument("--subject", default=None, help="subject YAML (height, mass, optional model)")
    ap.add_argument("--height", type=float, default=None, help="body height [m] (without --subject)")
    ap.add_argument("--mass", type=float, default=None, help="body mass [kg] (without --subject)")
    ap.add_argument("--effects", default="", help="comma-separated effects to switch on")


def _model_from_args(args):
    from .model import build_model
    subject = None
    model_spec = args.model
    if args.subject:
        from .subject import load_subject
        subject = load_subject(args.subject)
        if model_spec is None and subject.model:
            model_spec = subject.model
    effects = [e.strip() for e in (args.effects or "").split(",") if e.strip()]
    return build_model(model_spec or "consistent", subject, effects, height=args.height, mass=args.mass)


def cmd_check(args):
    from .check import format_ranges, operating_ranges
    from .parameters import PARAMETER_SETS
    targets = [args.model] if args.model else list(PARAMETER_SETS)
    for t in targets:
        rows = operating_ranges(t)
        print(format_ranges(rows, f"== {t}: normalized fibre length lM = LM/L0 over the joint ranges "
                                  f"(rigid tendon), and at the semi-squat (20, -40, 30) deg"))
        print()
    return 0


def cmd_simulate(args):
    from . import plots
    from .simulate import PostureController, simulate
    model = _model_from_args(args)
    deck = None
    if args.deck != "still":
        from .deck import DeckMotion
        deck = DeckMotion.from_config({"profile": "preset", "name": args.deck}) if "." not in args.deck \
            else DeckMotion.from_config(_read_yaml(args.deck))
    q0 = [float(v) for v in args.posture.split(",")]
    kwargs = {}
    if args.drive == "activation":
        a = np.full(7, args.activation)
        kwargs["activations"] = a
    else:
        kwargs["controller"] = PostureController(model, tuple(q0)) if args.controller == "pd" else None
    res = simulate(model, args.duration, args.rate, q0_deg=q0, deck=deck, **kwargs)
    os.makedirs(args.out, exist_ok=True)
    csv_path = os.path.join(args.out, "simulation.csv")
    res.to_csv(csv_path)
    png = plots.simulation(res, os.path.join(args.out, "simulation.png"),
                           f"{args.drive}-driven, deck: {args.deck}")
    for w in res.warnings:
        print("warning:", w)
    span = np.ptp(res.q_deg, axis=1)
    print(f"simulated {args.duration:g} s at {args.rate:g} Hz; joint excursions (deg): "
          + ", ".join(f"{j} {s:.2f}" for j, s in zip(("ankle", "knee", "hip"), span)))
    print(f"wrote {csv_path}\nwrote {png}")
    return 0


def _read_yaml(path):
    import yaml
    with open(path) as f:
        return yaml.safe_load(f)


#: Modules that add a subcommand: each defines ``add_cli(subparsers)``, which
#: registers its parser and sets ``func`` (a function of the parsed args
#: returning an exit code). Kept here so the order of ``nmsk --help`` is fixed.
COMMAND_MODULES = ("nmsk_ocp.synth", "nmsk_ocp.calibration", "nmsk_ocp.diagnosis", "nmsk_ocp.ocp",
                   "nmsk_ocp.codegen", "nmsk_ocp.study")


def build_parser():
    import importlib
    ap = argparse.ArgumentParser(prog="nmsk", description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="command", required=True)
    c = sub.add_parser("check", help="fibre-length operating ranges and parameter consistency")
    c.add_argument("model", nargs="?", default=None, help="parameter set or model YAML (default: all sets)")
    c.set_defaults(func=cmd_check)
    s = sub.add_parser("simulate", help="forward simulation under a deck motion; writes CSV and a plot")
    _add_model_args(s)
    s.add_argument("--drive", choices=("torque", "activation"), default="torque")
    s.add_argument("--controller", choices=("pd", "none"), default="pd",
                   help="torque drive: PD posture control about --posture (default) or zero torque")
    s.add_argument("--activation", type=float, default=0.1, help="constant activation (activation drive)")
    s.add_argument("--deck", default="surge_chirp",
                   help="a deck preset (surge_chirp, heave_chirp, pitch_chirp, combined), 'still', or a YAML file")
    s.add_argument("--posture", default="20,-40,30", help="initial ankle,knee,hip [deg]")
    s.add_argument("--duration", type=float, default=20.0, help="s")
    s.add_argument("--rate", type=float, default=100.0, help="output rate [Hz]")
    s.add_argument("--out", default="results/simulate", help="output folder")
    s.set_defaults(func=cmd_simulate)
    for name in COMMAND_MODULES:
        try:
            mod = importlib.import_module(name)
        except ModuleNotFoundError as e:
            if e.name != name:      # a real missing dependency inside the module: say so
                raise
            continue
        if hasattr(mod, "add_cli"):     # a module without a command of its own adds none
            mod.add_cli(sub)
    return ap


def main(argv=None):
    ap = build_parser()
    args = ap.parse_args(argv)
    try:
        return args.func(args) or 0
    except (DataError, SolverError) as e:
        print(f"nmsk {args.command}: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
