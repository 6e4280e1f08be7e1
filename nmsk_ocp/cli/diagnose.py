"""``nmsk diagnose CONFIG.yaml`` (or the flags form): rank what the model is missing (effects, parameters)."""

from __future__ import annotations

from nmsk_ocp.base.errors import DataError
from nmsk_ocp.diagnosis.config import HELD_OUT_TARGETS

from .calibrate import checked_cutoff, cutoff_value
from .common import add_config_command, command_config, config_from_flags


def run(args) -> int:
    """Run the diagnosis and print the ranked table; writes ``diagnosis.json`` and ``report.md``."""
    from nmsk_ocp.diagnosis.config import HELD_OUT, NOISE_FLOOR, check_detect, check_measurement
    from nmsk_ocp.diagnosis.ranking import (
        check_candidates,
        format_ranking,
        load_config,
        normalize_config,
    )
    from nmsk_ocp.jobs.run import run_job

    def from_flags():
        if not (args.calibration and args.validation):
            raise DataError("nmsk diagnose needs CONFIG.yaml, or --calibration C.csv --validation V.csv [...] "
                            "--out DIR")
        cfg = config_from_flags(args, {"calibration": args.calibration, "validation": args.validation,
                                       "out": args.out or "results/diagnose"},
                                {"subject": "subject", "model": "model", "greedy": "greedy", "workers": "workers"})
        if args.effects or args.parameters:
            cfg["candidates"] = _candidates(args)
        cfg.update(_noise_flags(args))
        if args.cutoff:
            cfg["kinematics"] = {"cutoff_hz": cutoff_value(args.cutoff)}
        return cfg

    cfg = command_config(args, load_config, normalize_config, from_flags)
    if args.config:
        if args.greedy:
            cfg["greedy"] = True
        if args.effects or args.parameters:
            cfg["candidates"] = check_candidates({**(cfg.get("candidates") or {}), **_candidates(args)}, None,
                                                  "command line")
        if args.workers:
            cfg["workers"] = args.workers
        if args.cutoff:
            cfg["kinematics"] = checked_cutoff(args.cutoff)
        flags = _noise_flags(args)
        if "measurement" in flags:
            cfg["measurement"] = check_measurement(flags["measurement"], "command line")
        if "detect" in flags:
            cfg["detect"] = check_detect(flags["detect"], "command line")
        for key, section in (("noise_floor", NOISE_FLOOR), ("held_out", HELD_OUT)):
            if key in flags:
                cfg[key] = section.check({**(cfg.get(key) or {}), **flags[key]}, "command line", f"{key}.")
    d = run_job("diagnose", cfg)
    print(format_ranking(d))
    print(f"wrote {cfg['out']}/diagnosis.json, report.md and config.yaml ({d['seconds']:.1f} s)")
    return 0


def _names(v):
    """A flag's ``a,b`` as a list of names; ``all`` and ``none`` as given."""
    return v if v in ("all", "none") else [s.strip() for s in v.split(",") if s.strip()]


def _candidates(args) -> dict:
    """``--effects a,b`` / ``--parameters x,y`` (or ``all`` / ``none``) as a ``candidates`` mapping."""
    return {key: _names(getattr(args, key)) for key in ("effects", "parameters") if getattr(args, key)}


def _noise_flags(args) -> dict:
    """``--measurement``, ``--detect``, ``--angle-drift-deg``, ``--held-out`` and ``--residual-sigma``
    as config keys (those given)."""
    out = {key: _names(getattr(args, key)) for key in ("measurement", "detect") if getattr(args, key)}
    if args.angle_drift_deg is not None:
        out["noise_floor"] = {"angle_drift_deg": args.angle_drift_deg}
    held = {k: v for k, v in (("target", args.held_out), ("residual_sigma", args.residual_sigma)) if v is not None}
    if held:
        out["held_out"] = held
    return out


def register(sub) -> None:
    """Add ``nmsk diagnose`` to the ``nmsk`` subparsers."""
    s = add_config_command(sub, "diagnose", "rank what the model is missing (effects and parameters) by held-out error",
                           "diagnosis YAML (or use the flags)")
    s.add_argument("--calibration", nargs="+", help="calibration trial CSV(s)")
    s.add_argument("--validation", nargs="+", help="validation trial CSV(s), never fitted")
    s.add_argument("--greedy", action="store_true", help="also run greedy forward selection")
    s.add_argument("--cutoff", metavar="HZ|auto",
                   help="kinematics low-pass cut-off [Hz], or auto (default): Winter's residual analysis per trial")
    s.add_argument("--effects", help="candidate effects: all (default), none, or name,name")
    s.add_argument("--parameters", help="parameter hypotheses: none, or name,name (e.g. curves.vmax,L0); "
                                        "default the built-in list")
    s.add_argument("--workers", type=int, help="worker processes for the fits (default: the cores, at most 4)")
    s.add_argument("--measurement", help="measurement hypotheses: none, or name,name "
                                         "(default emg_offset,emg_crosstalk)")
    s.add_argument("--detect", help="estimate the detectability of these hypotheses: all, or name,name "
                                    "(e.g. electromechanical_delay,emg_offset); two fits per magnitude tried")
    s.add_argument("--angle-drift-deg", type=float, help="the motion capture's slow angle drift [deg], counted "
                                                         "in the noise floor (the data cannot show it)")
    s.add_argument("--held-out", choices=HELD_OUT_TARGETS,
                   help="compare the validation trials through inverse dynamics (default) or by tracking their "
                        "angles with the model's dynamics (a residual torque, no twice-differentiated noise)")
    s.add_argument("--residual-sigma", type=float, help="with --held-out tracking: the residual torque [N m] "
                                                        "the model is expected to leave (default 3)")
    s.set_defaults(func=run)
