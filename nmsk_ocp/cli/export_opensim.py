"""``nmsk export-opensim``: the model as an OpenSim ``subject.osim``, with a trial's or a result's motion.

::

    nmsk export-opensim MODEL.yaml|CALIBRATION_DIR --out DIR [--trial TRIAL | --result OCP_DIR]
                        [--muscle-model thelen2003|degroote2016] [--check]

Writes ``DIR/subject.osim``, ``DIR/export.json`` and, with ``--trial`` or
``--result``, ``DIR/motion.mot`` (coordinates as named in the model, angles in
degrees) and ``DIR/activations.sto``. See docs/opensim.md.
"""

from __future__ import annotations

import os


def model_from_input(spec, subject=None, height=None, mass=None):
    """The Model of a model YAML, a parameter set name, or a calibration output folder
    (its ``model_calibrated.yaml``), with an optional subject YAML or height/mass."""
    from nmsk_ocp.base.errors import DataError
    from nmsk_ocp.model.config import model_config
    if os.path.isdir(spec):
        path = os.path.join(spec, "model_calibrated.yaml")
        if not os.path.exists(path):
            raise DataError(f"{spec}: a folder without model_calibrated.yaml; give a model YAML, a parameter "
                            "set name or a calibration output folder")
        spec = path
    section = {"parameters": spec, "subject": subject, "height": height, "mass": mass}
    return model_config({k: v for k, v in section.items() if v is not None}, os.getcwd(), "command line").build()


def run(args) -> int:
    """Export as the flags say; print the files written (and OpenSim's verdict with ``--check``)."""
    from nmsk_ocp.base.errors import DataError
    from nmsk_ocp.export.opensim import export
    if args.trial and args.result:
        raise DataError("give --trial or --result, not both")
    model = model_from_input(args.model, args.subject, args.height, args.mass)
    trial = result = None
    if args.trial:
        from nmsk_ocp.trials.trial import load_trial
        trial = load_trial(args.trial)
    if args.result:
        from ..ocp.result import Result
        result = Result.load(args.result)
    paths = export(model, args.out, trial=trial, result=result, muscle_model=args.muscle_model,
                   cutoff_hz=args.cutoff or None)
    for key in ("model", "motion", "activations", "manifest"):
        if key in paths:
            print(f"wrote {paths[key]}")
    import json
    with open(paths["manifest"]) as f:
        for note in json.load(f)["notes"]:
            print(f"  {note}")
    if args.check:
        from nmsk_ocp.export.opensim_check import opensim_available, run_check
        if not opensim_available():
            raise DataError("--check needs OpenSim in this Python: pip install 'nmsk_ocp[opensim]'")
        answer = run_check("load", paths["model"])
        if answer.get("error"):
            raise DataError(f"OpenSim could not load {paths['model']}: {answer['error']}")
        print(f"OpenSim loaded {paths['model']}: {len(answer['coordinates'])} coordinates, "
              f"{len(answer['muscles'])} muscles, total mass {answer['total_mass']:.2f} kg, "
              f"{len(answer['warnings'])} warning(s)")
        for w in answer["warnings"]:
            print(f"  {w}")
    return 0


def register(subparsers):
    """Add ``nmsk export-opensim`` to the ``nmsk`` subparsers.

    Example
    -------
    >>> from nmsk_ocp.cli import build_parser
    >>> build_parser().parse_args(["export-opensim", "consistent", "--out", "osim"]).muscle_model
    'thelen2003'
    """
    from nmsk_ocp.export.opensim import MUSCLE_CLASSES
    p = subparsers.add_parser(
        "export-opensim", help="write the model as an OpenSim .osim (and a trial's or result's .mot, .sto)",
        description="Write subject.osim (bodies, joints and the seven muscles on Menegaldo's length polynomials), "
                    "and with --trial or --result the motion (.mot, degrees) and activations (.sto). "
                    "Needs no OpenSim; --check loads the file in OpenSim (the 'opensim' extra).")
    p.add_argument("model", help="model YAML, parameter set (consistent, thesis) or calibration output folder")
    p.add_argument("--out", required=True, help="output folder")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--trial", help="trial CSV whose motion and activations to write")
    g.add_argument("--result", help="optimal-control result folder whose motion and activations to write")
    p.add_argument("--muscle-model", choices=tuple(MUSCLE_CLASSES), default="thelen2003",
                   help="OpenSim muscle class (default thelen2003)")
    p.add_argument("--cutoff", type=float, default=6.0,
                   help="trial kinematics low-pass [Hz], as inverse dynamics uses them (0: as recorded)")
    p.add_argument("--subject", default=None, help="subject YAML (height, mass) for a model without one")
    p.add_argument("--height", type=float, default=None, help="body height [m]")
    p.add_argument("--mass", type=float, default=None, help="body mass [kg]")
    p.add_argument("--check", action="store_true", help="load the written model in OpenSim and report")
    p.set_defaults(func=run)
    return p
