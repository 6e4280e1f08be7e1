"""The ``nmsk codegen`` config: which model, which functions, where the export goes.

The ``model`` section is read by :func:`nmsk_ocp.model.config.model_config`, as in
every other command (same keys, defaults and errors), so a model section is the
same model in ``nmsk codegen`` as in ``nmsk ocp`` or ``nmsk calibrate``.

Example
-------
>>> CodegenConfig().functions
('muscle_torques', 'inverse_dynamics', 'ode_activation', 'energetics')
>>> CodegenConfig().model.parameters is None       # the subject's model, else consistent
True
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field

from nmsk_ocp.base.errors import DataError
from nmsk_ocp.config import check_keys, nearest_hint, read_yaml
from nmsk_ocp.model.config import MODEL_KEYS, ModelConfig, model_config

__all__ = ["CONFIG_KEYS", "MODEL_KEYS", "CodegenConfig", "load_codegen_config"]

#: Top-level keys of the codegen YAML (those of its ``model`` section are the model config's ``MODEL_KEYS``).
CONFIG_KEYS = ("model", "functions", "jacobians", "directory", "prefix")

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

    Keys: ``model`` (the model section of every command,
    :class:`~nmsk_ocp.model.config.ModelConfig`: ``parameters``, ``subject``,
    ``height`` [m], ``mass`` [kg], ``effects`` (a list, or a mapping effect ->
    initial parameter values), ``muscle_model``, ``moment_arms``,
    ``fibre_velocity``, ``activation_smoothing``; paths relative to the config
    file); ``functions`` (model function names, default
    :data:`DEFAULT_FUNCTIONS`); ``jacobians`` (bool, default false);
    ``directory`` (default ``build/c/<prefix>``, relative to the working
    folder); ``prefix`` (C identifier, default ``nmsk``).
    """

    model: ModelConfig = field(default_factory=ModelConfig)
    functions: tuple = DEFAULT_FUNCTIONS
    jacobians: bool = False
    directory: str = "build/c/nmsk"
    prefix: str = "nmsk"

    def build_model(self):
        """The configured :class:`~nmsk_ocp.model.Model` (:meth:`ModelConfig.build`, as in every command)."""
        return self.model.build()


def load_codegen_config(path) -> CodegenConfig:
    """Read and validate an ``nmsk codegen`` YAML; unknown keys name the nearest known one.

    Example
    -------
    >>> cfg = load_codegen_config("configs/codegen_S1.yaml")     # doctest: +SKIP
    >>> cfg.prefix, cfg.model.subject                            # doctest: +SKIP
    ('nmsk_S1', 'S1')
    """
    where = str(path)
    raw = read_yaml(path, "codegen config")
    check_keys(raw, CONFIG_KEYS, where)
    kw = {"model": model_config(raw.get("model"), os.path.dirname(os.path.abspath(where)), where)}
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
