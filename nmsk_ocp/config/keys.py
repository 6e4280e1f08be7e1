"""Checking the keys of a user-written mapping (YAML section, config dict).

A typo in a key must fail loudly and suggest the key that was meant, because
a silently ignored key is a setting the user believes is in force.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping

from nmsk_ocp.base.errors import DataError, nearest_hint

__all__ = ["check_keys", "nearest_hint"]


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


def check_names(names, known: Iterable[str], kind: str, where: str) -> list:
    """The names picked from ``known``: all of them for None, a list of one for a string.

    An unknown name is a :class:`DataError` naming ``where``, the ``kind`` of
    name and the nearest known one.

    Examples
    --------
    >>> check_names("VAS", ["TA", "VAS"], "muscle", "Effort")
    ['VAS']
    >>> check_names(None, ["ankle", "knee"], "joint", "PostureTracking")
    ['ankle', 'knee']
    """
    known = list(known)
    if names is None:
        return known
    names = [names] if isinstance(names, str) else list(names)
    for n in names:
        if n not in known:
            raise DataError(f"{where}: unknown {kind} '{n}'{nearest_hint(n, known)}")
    return names
