"""``nmsk calibrate CONFIG.yaml`` (or the flags form): calibrate a model to a subject's trials."""

from __future__ import annotations

from nmsk_ocp.base.errors import DataError

from .common import add_config_command, command_config, config_from_flags, split_list


def run(args) -> int:
    """Calibrate as the config (or the flags) say and write every output in ``out``."""
    from nmsk_ocp.estimation.calibration_job import load_config, normalize_config
    from nmsk_ocp.jobs.run import run_job
    if args.config and (args.trial or args.subject):
        raise DataError("give either a CONFIG.yaml or --subject/--trial flags, not both")

    def from_flags():
        if not args.trial:
            raise DataError("nmsk calibrate needs CONFIG.yaml, or --trial C.csv (with --subject S.yaml) and --out DIR")
        cfg = config_from_flags(args, {"trials": args.trial, "validation": args.validation or [],
                                       "out": args.out or "results/calibrate"},
                                {"subject": "subject", "model": "model"})
        if args.effects:
            cfg["effects"] = split_list(args.effects)
        if args.cutoff:
            cfg["kinematics"] = {"cutoff_hz": cutoff_value(args.cutoff)}
        if args.method:
            cfg["method"] = args.method
        return cfg

    cfg = command_config(args, load_config, normalize_config, from_flags)
    if args.config and args.cutoff:
        cfg["kinematics"] = checked_cutoff(args.cutoff)
    if args.config and args.method:
        cfg["method"] = args.method
    run_job("calibrate", cfg, progress=not args.quiet)
    print(f"wrote {cfg['out']}/summary.json, report.md, config.yaml, tables, figures and .sto files")
    return 0


def cutoff_value(text: str):
    """A ``--cutoff`` flag's value: ``'auto'`` as it is, a number of Hz as a float (anything else is
    left for the config check to name).

    Example
    -------
    >>> cutoff_value("auto"), cutoff_value("14")
    ('auto', 14.0)
    """
    text = str(text).strip()
    if text == "auto":
        return text
    try:
        return float(text)
    except ValueError:
        return text


def checked_cutoff(text: str) -> dict:
    """The ``kinematics`` section of a ``--cutoff`` flag, checked as a config's is.

    Example
    -------
    >>> checked_cutoff("6")
    {'cutoff_hz': 6.0}
    """
    from nmsk_ocp.config.schema import KINEMATICS
    return dict(KINEMATICS.check({"cutoff_hz": cutoff_value(text)}, "command line", "--cutoff: kinematics."))


def register(sub) -> None:
    """Add ``nmsk calibrate`` to the ``nmsk`` subparsers."""
    s = add_config_command(sub, "calibrate", "calibrate a model to a subject's trials (Ipopt least squares)",
                           "calibration YAML (or use the flags below)")
    s.add_argument("--trial", action="append", help="training trial CSV (repeat for a joint fit)")
    s.add_argument("--validation", action="append", help="validation trial CSV (repeatable)")
    s.add_argument("--effects", default="", help="comma-separated effects to add and calibrate")
    s.add_argument("--cutoff", metavar="HZ|auto",
                   help="kinematics low-pass cut-off [Hz], or auto (default): Winter's residual analysis per trial")
    s.add_argument("--method", choices=("inverse_dynamics", "dynamic"),
                   help="inverse_dynamics (default): fit torques of the differentiated angles; dynamic: the "
                        "dynamic estimation, angles and EMG through their sensors (docs/estimation.md)")
    s.add_argument("--quiet", action="store_true", help="no per-iteration progress")
    s.set_defaults(func=run)
