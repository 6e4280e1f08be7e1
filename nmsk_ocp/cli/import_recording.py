"""``nmsk import CONFIG.yaml`` (or the flags form): a lab recording to a trial, a subject template and a report.

The flags form::

    nmsk import --c3d FILE.c3d [--kinematics FILE.mot|.bvh|.trc|.c3d] [--deck FILE]
                [--mvc FILE.c3d ...] --map MAP.yaml [--normalize mvc|peak]
                [--subject S.yaml] --out TRIAL.csv.gz

``--normalize`` is ``mvc`` when ``--mvc`` files are given; without them the
command refuses unless ``--normalize peak`` is asked for. Every key of the
YAML form is in docs/recording.md.

OpenSim's outputs (docs/tutorial_opensim.md)::

    nmsk import --opensim-ik IK.mot --opensim-emg EMG.sto [--opensim-id ID.sto]
                --map OPENSIM_MAP.yaml [--subject S.yaml] [--window T0 T1] --out TRIAL.csv.gz
"""

from __future__ import annotations

import os

from nmsk_ocp.base.errors import DataError

#: Flags that belong to the flags form only.
_FLAGS = ("c3d", "kinematics", "deck", "mvc", "map", "normalize", "subject", "markerset", "opensim_ik", "opensim_id",
          "opensim_emg", "opensim_emg_mvc", "window")
#: Flags of OpenSim's outputs (the other flags form).
_OPENSIM_FLAGS = ("opensim_ik", "opensim_id", "opensim_emg")


def config_from_args(args) -> dict:
    """The import config of the command line (YAML file, or flags relative to the working folder)."""
    from ..recording.config import load_import_config, normalize_import_config
    if args.config:
        given = [f"--{f}" for f in _FLAGS if getattr(args, f, None)]
        if given:
            raise DataError(f"give either CONFIG.yaml or the flags ({', '.join(given)}), not both")
        cfg = load_import_config(args.config)
        if args.out:
            cfg["out"] = os.path.abspath(args.out)
        return cfg
    if any(getattr(args, f, None) for f in _OPENSIM_FLAGS):
        return _opensim_config(args)
    missing = [f"--{f}" for f in ("c3d", "map", "out") if not getattr(args, f, None)]
    if missing:
        raise DataError(f"nmsk import needs CONFIG.yaml, or --c3d FILE.c3d --map MAP.yaml --out TRIAL.csv.gz "
                        f"(missing {', '.join(missing)})")
    cfg = {"c3d": args.c3d, "map": args.map, "out": args.out, "mvc": args.mvc or []}
    if args.kinematics:
        cfg["kinematics"] = args.kinematics
    if args.deck:
        cfg["deck"] = {"file": args.deck}
    if args.subject:
        cfg["subject"] = args.subject
    if args.markerset:
        cfg["markerset"] = args.markerset
    if args.normalize:
        cfg["emg"] = {"normalize": args.normalize}
    elif not args.mvc:
        raise DataError("no --mvc recordings to normalize the EMG by: give them (--mvc FILE.c3d ...), or ask for "
                        "--normalize peak to divide each channel by its own peak in this trial")
    return normalize_import_config(cfg, os.getcwd(), "command line")


def _opensim_config(args) -> dict:
    """The import config of the OpenSim flags (paths relative to the working folder)."""
    from ..recording.config import normalize_opensim_config
    other = [f"--{f}" for f in ("c3d", "kinematics", "deck", "mvc", "normalize", "markerset") if getattr(args, f, None)]
    if other:
        raise DataError(f"{', '.join(other)} belong to the lab-recording form; with --opensim-ik give the OpenSim "
                        "files, --map, --subject, --window and --out only")
    missing = [f for f, a in (("--opensim-ik", "opensim_ik"), ("--opensim-emg", "opensim_emg"), ("--map", "map"),
                              ("--out", "out")) if not getattr(args, a, None)]
    if missing:
        raise DataError("nmsk import of OpenSim outputs needs --opensim-ik IK.mot --opensim-emg EMG.sto --map MAP.yaml "
                        f"--out TRIAL.csv.gz (missing {', '.join(missing)})")
    cfg = {"opensim_ik": args.opensim_ik, "opensim_emg": args.opensim_emg, "map": args.map, "out": args.out}
    for key in ("opensim_id", "opensim_emg_mvc", "subject"):
        if getattr(args, key, None):
            cfg[key] = getattr(args, key)
    if args.window:
        cfg["window_s"] = list(args.window)
    return normalize_opensim_config(cfg, os.getcwd(), "command line")


def run(args) -> int:
    """Import as the config (or the flags) say; prints a line per stage."""
    from ..jobs.run import run_job
    res = run_job("import", config_from_args(args), progress=not args.quiet)
    for w in res.warnings:
        if args.quiet:
            print("warning:", w)
    if res.warnings:
        print(f"{len(res.warnings)} warning(s) about the input: see {res.report_path}")
    print(f"wrote {res.trial_path} ({res.trial.n_samples} samples at {res.trial.rate:.6g} Hz) and {res.report_path}")
    if res.subject_path:
        print(f"fill in {res.subject_path} (sex, height, mass) before nmsk calibrate")
    return 0


def register(sub) -> None:
    """Add ``nmsk import`` to the ``nmsk`` subparsers."""
    s = sub.add_parser("import", help="import a lab recording (C3D markers and EMG) as a trial CSV with a report",
                       description=__doc__.splitlines()[0])
    s.add_argument("config", nargs="?", default=None, help="import YAML (or use the flags below)")
    s.add_argument("--c3d", help="the recording: EMG analog channels (and markers)")
    s.add_argument("--kinematics", help="joint angles (.mot, .sto, .bvh) or markers (.trc, .c3d); default: --c3d")
    s.add_argument("--deck", help="the deck: a motion-base log or IMU CSV, or a .c3d/.trc with its markers")
    s.add_argument("--mvc", nargs="+", action="extend", metavar="FILE", help="MVC recordings (same channel labels)")
    s.add_argument("--map", help="channel map YAML (muscles -> analog labels, markers, deck markers)")
    s.add_argument("--normalize", choices=("mvc", "peak"), help="EMG normalization (default mvc with --mvc)")
    s.add_argument("--subject", help="subject YAML (else a template is written beside the trial)")
    s.add_argument("--markerset", help="marker set: a shipped name (default) or a YAML file")
    s.add_argument("--opensim-ik", help="OpenSim IK angles (.mot/.sto); with --opensim-emg and --map (an OpenSim map)")
    s.add_argument("--opensim-id", help="OpenSim inverse-dynamics moments (.sto): the trial's measured torques")
    s.add_argument("--opensim-emg", help="EMG envelopes (.sto/.mot), one column per channel")
    s.add_argument("--opensim-emg-mvc", nargs="+", action="extend", metavar="FILE",
                   help="envelopes of MVC trials (same channels): each channel is divided by its peak over them")
    s.add_argument("--window", nargs=2, type=float, metavar=("T0", "T1"),
                   help="OpenSim form: import only T0..T1 s of the IK clock")
    s.add_argument("--out", help="the trial to write, TRIAL.csv.gz (overrides the config's out)")
    s.add_argument("--quiet", action="store_true", help="no per-stage progress")
    s.set_defaults(func=run)
