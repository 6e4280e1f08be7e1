"""``nmsk animate``: the body on the moving deck, its muscles coloured by activation, as a GIF or MP4.

::

    nmsk animate INPUT --out FILE.gif|.mp4|.png [--fps 30] [--speed 1.0] [--trail head|none]

INPUT is a trial file, a calibration output folder, an optimal-control result
folder or a bracing-study folder (one panel per strategy). See
docs/visualisation.md.
"""

from __future__ import annotations

from .common import add_model_args, model_config_from_args


def run(args) -> int:
    """Render the animation as the flags say; print the file written."""
    from nmsk_ocp.jobs.animation_inputs import load_input

    from ..plots.animation import animate
    given = any(getattr(args, k) for k in ("model", "subject", "height", "mass", "effects"))
    model = model_config_from_args(args).build() if given else None
    loaded = load_input(args.input, model=model, trial=args.trial)
    for note in loaded.notes:
        print(note)
    path = animate(loaded.model, loaded.motions, args.out, fps=args.fps, speed=args.speed, trail=args.trail,
                   title=args.title if args.title is not None else loaded.title, dpi=args.dpi,
                   progress=False if args.quiet else None, at=args.at)
    print(f"wrote {path}")
    return 0


def register(subparsers):
    """Add ``nmsk animate`` to the ``nmsk`` subparsers.

    Example
    -------
    >>> from nmsk_ocp.cli import build_parser
    >>> build_parser().parse_args(["animate", "results/bracing_surge", "--out", "b.gif"]).fps
    30.0
    """
    p = subparsers.add_parser(
        "animate", help="animate a trial, calibration, OCP result or bracing study (GIF, MP4 or a PNG frame)",
        description="Draw the three-link body on the deck in the deck's motion (world frame), the seven muscles "
                    "coloured by activation, the head's trail and the deck's surge, heave and pitch; a "
                    "bracing-study folder gives one panel per strategy on one time axis.")
    p.add_argument("input", help="trial CSV, calibration output folder, OCP result folder or bracing-study folder")
    p.add_argument("--out", required=True, help="output file: .gif, .mp4 (needs the 'video' extra) or .png")
    p.add_argument("--fps", type=float, default=30.0, help="frames per second (default 30)")
    p.add_argument("--speed", type=float, default=1.0, help="playback speed, 2 = twice real time (default 1)")
    p.add_argument("--trail", choices=("head", "none"), default="head", help="draw the head's fading path")
    p.add_argument("--trial", default=None,
                   help="calibration folder: which trial (a file, or a name it fitted; default the first)")
    p.add_argument("--at", type=float, default=None, help=".png: the time [s] of the frame (default the middle)")
    p.add_argument("--dpi", type=float, default=100.0, help="pixels per inch (default 100)")
    p.add_argument("--title", default=None, help="figure title (default: the input's name)")
    p.add_argument("--quiet", action="store_true", help="no progress line")
    add_model_args(p)
    p.set_defaults(func=run)
    return p
