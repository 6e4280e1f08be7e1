"""``nmsk simulate``: forward simulation under a deck motion; writes a CSV and a plot."""

from __future__ import annotations

import os

import numpy as np

from .common import add_model_args, model_config_from_args


def run(args) -> int:
    """Simulate as the flags say and write ``simulation.csv`` and ``simulation.png`` in ``--out``."""
    from nmsk_ocp.base.names import JOINTS, MUSCLES
    from nmsk_ocp.deck.motion import DeckMotion
    from nmsk_ocp.model.forward_simulation import PostureController, simulate

    from .. import plots
    from ..config import read_yaml
    model = model_config_from_args(args).build()
    deck = None
    if args.deck != "still":
        deck = DeckMotion.from_config({"profile": "preset", "name": args.deck}) if "." not in args.deck \
            else DeckMotion.from_config(read_yaml(args.deck, "deck"))
    q0 = [float(v) for v in args.posture.split(",")]
    kwargs = {}
    if args.drive == "activation":
        kwargs["activations"] = np.full(len(MUSCLES), args.activation)
    else:
        kwargs["controller"] = PostureController(model, tuple(q0)) if args.controller == "pd" else None
    res = simulate(model, args.duration, args.rate, q0_deg=q0, deck=deck, **kwargs)
    os.makedirs(args.out, exist_ok=True)
    csv_path = os.path.join(args.out, "simulation.csv")
    res.to_csv(csv_path)
    png = plots.simulation(res, os.path.join(args.out, "simulation.png"), f"{args.drive}-driven, deck: {args.deck}")
    for w in res.warnings:
        print("warning:", w)
    span = np.ptp(res.q_deg, axis=1)
    print(f"simulated {args.duration:g} s at {args.rate:g} Hz; joint excursions (deg): "
          + ", ".join(f"{j} {s:.2f}" for j, s in zip(JOINTS, span)))
    print(f"wrote {csv_path}\nwrote {png}")
    return 0


def register(sub) -> None:
    """Add ``nmsk simulate`` to the ``nmsk`` subparsers."""
    s = sub.add_parser("simulate", help="forward simulation under a deck motion; writes CSV and a plot")
    add_model_args(s)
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
    s.set_defaults(func=run)
