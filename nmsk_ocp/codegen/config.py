"""The ``nmsk codegen`` config: which model, which functions, where the export goes.

Example
-------
>>> CodegenConfig().functions
('muscle_torques', 'inverse_dynamics', 'ode_activation', 'energetics')
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass

from nmsk_ocp.base.errors import DataError
from nmsk_ocp.config import check_keys, looks_like_path, nearest_hint, read_yaml, resolve_path
from nmsk_ocp.model.config import ModelConfig

__all__ = ["CONFIG_KEYS", "MODEL_KEYS", "CodegenConfig", "load_codegen_config"]

#: Top-level keys of the codegen YAML, and those of its ``model`` section.
CONFIG_KEYS = ("model", "functions", "jacobians", "directory", "prefix")
MODEL_KEYS = ("parameters", "subject", "height", "mass", "effects")

#: The model's per-sample Functions that can be exported (model.py's table; defined here so that checking a config
#: needs no CasADi).
MODEL_FUNCTIONS = ("musculotendon", "muscle_torques", "joint_torques", "inverse_dynamics", "forward_dynamics",
                   "ode_torque", "ode_activation", "ode_excitation", "energetics", "energy", "mass_matrix",
                   "points")
#: What ``export_c`` exports from a Model when no names are given.
DEFAULT_FUNCTIONS = ("muscle_torques", "inverse_dynamics", "ode_activation", "energetics")
#: A C identifier: what an export's ``prefix`` must be.
C_IDENTIFIER = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


@dataclass(frozen=True)
class CodegenConfig:
    """The ``nmsk codegen`` YAML, validated (``configs/codegen_S1.yaml`` is an example).

    Keys: ``model`` {``parameters`` (set name or model YAML; default the
    subject's model, else ``consistent``), ``subject`` (a thesis subject name
    such as ``S1`` or a subject YAML) or ``height`` [m] / ``mass`` [kg],
    ``effects`` (list)}; ``functions`` (model function names, default
    :data:`DEFAULT_FUNCTIONS`); ``jacobians`` (bool, default false);
    ``directory`` (default ``build/c/<prefix>``, relative to the working
    folder); ``prefix`` (C identifier, default ``nmsk``). Paths inside ``model``
    are relative to the config file.
    """

    parameters: str | None = None
    subject: str | None = None
    height: float | None = None
    mass: float | None = None
    effects: tuple = ()
    functions: tuple = DEFAULT_FUNCTIONS
    jacobians: bool = False
    directory: str = "build/c/nmsk"
    prefix: str = "nmsk"

    def build_model(self):
        """The configured :class:`~nmsk_ocp.model.Model` (through :class:`~nmsk_ocp.config.ModelConfig`)."""
        return ModelConfig(parameters=self.parameters, subject=self.subject, height=self.height, mass=self.mass,
                           effects=tuple(self.effects)).build()


def load_codegen_config(path) -> CodegenConfig:
    """Read and validate an ``nmsk codegen`` YAML; unknown keys name the nearest known one.

    Example
    -------
    >>> cfg = load_codegen_config("configs/codegen_S1.yaml")     # doctest: +SKIP
    >>> cfg.prefix                                               # doctest: +SKIP
    'nmsk_S1'
    """
    where = str(path)
    raw = read_yaml(path, "codegen config")
    check_keys(raw, CONFIG_KEYS, where)
    mod = raw.get("model") or {}
    check_keys(mod, MODEL_KEYS, f"{where}: model")
    folder = os.path.dirname(os.path.abspath(where))

    def local(value):
        # a name (thesis, S1) stays a name; a path is taken relative to the config file
        return resolve_path(value, folder) if looks_like_path(value) else str(value)

    kw = {}
    if mod.get("parameters") is not None:
        kw["parameters"] = local(mod["parameters"])
    if mod.get("subject") is not None:
        kw["subject"] = local(mod["subject"])
    for k in ("height", "mass"):
        if mod.get(k) is not None:
            if isinstance(mod[k], bool) or not isinstance(mod[k], (int, float)):
                raise DataError(f"{where}: model.{k} must be a number, got {mod[k]!r}")
            kw[k] = float(mod[k])
    effects = mod.get("effects") or []
    if not isinstance(effects, list) or not all(isinstance(e, str) for e in effects):
        raise DataError(f"{where}: model.effects must be a list of effect names, got {effects!r}")
    kw["effects"] = tuple(effects)
    functions = raw.get("functions", list(DEFAULT_FUNCTIONS))
    if not isinstance(functions, list) or not functions or not all(isinstance(n, str) for n in functions):
        raise DataError(f"{where}: functions must be a non-empty list of names ({', '.join(MODEL_FUNCTIONS)})")
    for n in functions:
        if n not in MODEL_FUNCTIONS:
            raise DataError(f"{where}: unknown function '{n}' in functions{nearest_hint(n, MODEL_FUNCTIONS)}")
    kw["functions"] = tuple(functions)
    jac = raw.get("jacobians", False)
    if not isinstance(jac, bool):
        raise DataError(f"{where}: jacobians must be true or false, got {jac!r}")
    kw["jacobians"] = jac
    prefix = raw.get("prefix", "nmsk")
    if not isinstance(prefix, str) or not C_IDENTIFIER.match(prefix):
        raise DataError(f"{where}: prefix must be a C identifier (letters, digits, '_'), got {prefix!r}")
    kw["prefix"] = prefix
    kw["directory"] = str(raw.get("directory") or f"build/c/{prefix}")
    return CodegenConfig(**kw)
