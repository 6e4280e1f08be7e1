"""The config machinery every package's ``config.py`` is written with: reading YAML, resolving
paths, checking keys (an unknown key names the nearest known one) and typed schemas.

Each package owns its own config (:mod:`nmsk_ocp.model.config` the model section,
:mod:`nmsk_ocp.ocp.config` the ``nmsk ocp`` YAML, ...); this package knows none of them.

Example
-------
>>> from nmsk_ocp.config import nearest_hint
>>> nearest_hint("hieght", ["height", "mass"])
"; did you mean 'height'?"
"""

from .files import looks_like_path, parse_yaml, read_text, read_yaml, resolve_path
from .keys import check_keys, nearest_hint
from .schema import Field, Section

__all__ = ["read_yaml", "read_text", "parse_yaml", "resolve_path", "looks_like_path", "check_keys",
           "nearest_hint", "Field", "Section"]
