"""Checking the keys of a user-written mapping (YAML section, config dict).

Private helper shared by :mod:`nmsk_ocp.subject` and :mod:`nmsk_ocp.deck`:
a typo in a key must fail loudly and suggest the key that was meant, because
a silently ignored key is a setting the user believes is in force.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable, Mapping

from .errors import DataError


def nearest_hint(key: object, known: Iterable[str]) -> str:
    """Return "; did you mean 'x'?" for the closest known key, or list them all.

    Examples
    --------
    >>> nearest_hint("hieght", ["height", "mass"])
    "; did you mean 'height'?"
    """
    known = list(known)
    match = difflib.get_close_matches(str(key), known, n=1, cutoff=0.4)
    return f"; did you mean '{match[0]}'?" if match else f"; known keys: {', '.join(known)}"


def check_keys(d: object, known: Iterable[str], where: str) -> None:
    """Raise :class:`DataError` if ``d`` is not a mapping or has an unknown key.

    Examples
    --------
    >>> check_keys({"mass": 70.0}, ["mass", "height"], "S1.yaml")
    """
    known = list(known)
    if not isinstance(d, Mapping):
        raise DataError(f"{where}: expected a mapping of keys ({', '.join(known)}), "
                        f"got {type(d).__name__}")
    for key in d:
        if key not in known:
            raise DataError(f"{where}: unknown key '{key}'{nearest_hint(key, known)}")


def read_yaml(path, what: str = "config") -> dict:
    """Read a YAML mapping from ``path``; a missing file, invalid YAML or a non-mapping is a
    :class:`DataError` naming the file.

    Examples
    --------
    >>> read_yaml("configs/calibrate_demo.yaml")["model"]      # doctest: +SKIP
    'consistent'
    """
    import os

    import yaml
    path = os.fspath(path)
    if not os.path.exists(path):
        raise DataError(f"{what} file '{path}' does not exist")
    with open(path) as f:
        try:
            d = yaml.safe_load(f)
        except yaml.YAMLError as e:
            raise DataError(f"{path}: not valid YAML: {e}") from None
    if d is None:
        return {}
    if not isinstance(d, Mapping):
        raise DataError(f"{path}: expected a mapping of keys at the top, got {type(d).__name__}")
    return dict(d)
