"""The one config layer: reading YAML, resolving paths, checking keys, and the model section.

Every command reads its YAML through :func:`read_yaml`, resolves the paths in it
with :func:`resolve_path`, checks its keys with :func:`check_keys`, and builds
its model through :class:`ModelConfig` (:func:`model_config` for a nested
``model:`` section, :func:`flat_model_config` for the flat form).

Example
-------
>>> from nmsk_ocp.config import model_config
>>> model_config({"parameters": "thesis", "height": 1.55, "mass": 46.0}).parameters
'thesis'
"""

from .files import looks_like_path, parse_yaml, read_text, read_yaml, resolve_path
from .keys import check_keys, nearest_hint
from .model import FLAT_MODEL_KEYS, MODEL_KEYS, ModelConfig, flat_model_config, model_config

__all__ = ["read_yaml", "read_text", "parse_yaml", "resolve_path", "looks_like_path", "check_keys",
           "nearest_hint", "ModelConfig", "model_config", "flat_model_config", "MODEL_KEYS", "FLAT_MODEL_KEYS"]
