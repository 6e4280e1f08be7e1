"""The resolved configs of ``nmsk ocp``, ``nmsk identify-strategy`` and ``nmsk codegen``: a checked
config back in its YAML form, every default filled and every path absolute, with the folder its
results go to (the ``resolver`` of :data:`nmsk_ocp.jobs.commands.COMMANDS`).

Loading the written mapping gives the same config again: ``resolve(load(resolved)) == resolved``.

Example
-------
>>> from nmsk_ocp.jobs.commands import load_config
>>> folder, mapping = ocp_config(load_config("ocp", "configs/ocp_hold_posture.yaml"))   # doctest: +SKIP
>>> mapping["transcription"]["scheme"]                                               # doctest: +SKIP
'hermite-simpson'
"""

from __future__ import annotations

import dataclasses
import os

from nmsk_ocp.config.files import looks_like_path, resolve_path


def model_paths(section, base_dir) -> dict:
    """A nested ``model:`` section with its ``parameters`` and ``subject`` files absolute (names,
    such as ``consistent`` or the thesis subject ``S1``, kept)."""
    from nmsk_ocp.model.subject import THESIS_SUBJECTS
    out = dict(section or {})
    p = out.get("parameters")
    if isinstance(p, str) and looks_like_path(p):
        out["parameters"] = resolve_path(p, base_dir)
    s = out.get("subject")
    if isinstance(s, str) and (looks_like_path(s) or s not in THESIS_SUBJECTS):
        out["subject"] = resolve_path(s, base_dir)
    return out


def model_section(mc) -> dict:
    """The nested ``model:`` section of a :class:`~nmsk_ocp.model.config.ModelConfig` (unset keys left out)."""
    effects = list(mc.effects)
    if mc.effect_values:
        effects = {e: dict(mc.effect_values.get(e, {})) for e in mc.effects}
    section = {"parameters": mc.parameters, "subject": mc.subject, "height": mc.height, "mass": mc.mass,
               "effects": effects, "muscle_model": mc.muscle_model, "moment_arms": mc.moment_arms,
               "fibre_velocity": mc.fibre_velocity, "activation_smoothing": mc.activation_smoothing}
    return {k: v for k, v in section.items() if v not in (None, [], {})}


def _goals(goals, base_dir) -> list:
    """Goal mappings with a tracking goal's ``trial`` file absolute."""
    return [{**g, "trial": resolve_path(g["trial"], base_dir)} if isinstance(g.get("trial"), str) else dict(g)
            for g in goals]


def ocp_config(cfg, out_dir=None, **options):
    """``(results folder, YAML mapping)`` of an :class:`~nmsk_ocp.ocp.config.OCPConfig` (``out_dir``:
    the runner's output folder, else the config's ``output.directory``, else ``results/<name>``)."""
    from nmsk_ocp.ocp.config import TRANSCRIPTION
    base = cfg.base_dir
    folder = os.path.abspath(out_dir or cfg.output.get("directory") or os.path.join("results", cfg.name))
    deck = cfg.deck
    if isinstance(deck, dict) and isinstance(deck.get("path"), str):
        deck = {**deck, "path": resolve_path(deck["path"], base)}
    guess = cfg.guess
    if isinstance(guess, str) and guess != "static":
        guess = resolve_path(guess, base)
    strategies = {name: {**s, "goals": _goals(s["goals"], base)} for name, s in cfg.strategies.items()}
    d = {"name": cfg.name, "model": model_paths(cfg.model, base), "actuation": cfg.actuation,
         "deck": deck if deck is not None else "still",
         "horizon": {"start": cfg.start, "duration": cfg.duration} if cfg.start is not None else cfg.duration,
         "transcription": TRANSCRIPTION.check(cfg.transcription, "config", "transcription."),
         "goals": _goals(cfg.goals, base), "bounds": cfg.bounds, "initial": cfg.initial, "final": cfg.final,
         "periodic": cfg.periodic, "guess": guess, "solver": dataclasses.asdict(cfg.solver),
         "output": {**cfg.output, "directory": folder}, "strategies": strategies,
         "tendon_dynamics": cfg.tendon_dynamics}
    return folder, d


def identify_config(cfg, out_dir=None, **options):
    """``(results folder, YAML mapping)`` of an :class:`~nmsk_ocp.ocp.inverse.config.IdentifyConfig`."""
    folder = os.path.abspath(out_dir or cfg.output.get("directory") or os.path.join("results", cfg.name))
    goals = [{**g, "label": label} for g, label in zip(_goals(cfg.goals, cfg.base_dir), cfg.labels)]
    horizon = None
    if cfg.duration is not None or cfg.start is not None:
        horizon = {k: v for k, v in (("start", cfg.start), ("duration", cfg.duration)) if v is not None}
    d = {"name": cfg.name, "trial": cfg.trial, "model": model_paths(cfg.model, cfg.base_dir), "horizon": horizon,
         "transcription": dict(cfg.transcription), "goals": goals, "bounds": cfg.bounds,
         "initial": {"activation": cfg.initial_activation}, "final": cfg.final, "measurement": dict(cfg.measurement),
         "kkt": dict(cfg.kkt), "refine": cfg.refine, "refinement": dict(cfg.refinement), "solver": dict(cfg.solver),
         "output": {**cfg.output, "directory": folder}}
    return folder, d


def codegen_config(cfg, **options):
    """``(results folder, YAML mapping)`` of a :class:`~nmsk_ocp.codegen.config.CodegenConfig`."""
    folder = os.path.abspath(cfg.directory)
    return folder, {"model": model_section(cfg.model), "functions": list(cfg.functions),
                    "jacobians": cfg.jacobians, "directory": folder, "prefix": cfg.prefix}
