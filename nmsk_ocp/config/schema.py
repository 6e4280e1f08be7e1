"""Typed schemas for config sections: each value has its type, its range and its unit.

A :class:`Section` checks a mapping before any data is loaded or anything is
built. An error is a :class:`~nmsk_ocp.base.errors.DataError` naming the file, the
dotted key, the value, what is allowed, and the nearest known key for a typo.

Why not pydantic: the checks here are few and flat, the messages must be in the
toolkit's own form (file, dotted key, unit, nearest key), and a config must be
checked in well under 0.2 s from a cold start; a small checker of our own does
all three with no further dependency.

Example
-------
>>> KIN = Section({"cutoff_hz": Field(float, 6.0, lo=0.1, hi=40.0, unit="Hz")})
>>> KIN.check({"cutoff_hz": 3}, "c.yaml", "kinematics.")
{'cutoff_hz': 3.0}
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping

from nmsk_ocp.base.errors import DataError

from .keys import nearest_hint

#: marks a field that has no default: the key must be given
REQUIRED = object()

_KIND_WORDS = {float: "a number", int: "a whole number", bool: "true or false", str: "a text",
               list: "a list", dict: "a mapping"}


@dataclasses.dataclass(frozen=True)
class Field:
    """One value of a config: its type, default, range (``lo``/``hi``, open ends with
    ``lo_open``/``hi_open``), unit, allowed ``choices``, and for lists the ``items`` field
    and ``min_items``. ``nullable`` allows ``null``."""

    kind: type
    default: object = None
    lo: float | None = None
    hi: float | None = None
    unit: str = ""
    choices: tuple | None = None
    items: "Field | None" = None
    min_items: int = 0
    lo_open: bool = False
    hi_open: bool = False
    nullable: bool = False

    def allowed(self) -> str:
        """What this field accepts, in words (for error messages and docs)."""
        if self.choices is not None:
            return "one of " + ", ".join(map(str, self.choices))
        word = _KIND_WORDS.get(self.kind, self.kind.__name__)
        if self.lo is not None or self.hi is not None:
            lo = "-inf" if self.lo is None else f"{self.lo:g}"
            hi = "inf" if self.hi is None else f"{self.hi:g}"
            word += f" in {'(' if self.lo_open else '['}{lo}, {hi}{')' if self.hi_open else ']'}"
        if self.unit:
            word += f" {self.unit}"
        return word

    def check(self, value, key: str, where: str):
        """The checked value (ints widened to float for float fields)."""
        if value is None:
            if self.nullable or self.default is None:
                return None
            raise DataError(f"{where}: {key} is empty; give {self.allowed()}")
        if self.choices is not None:
            if value not in self.choices:
                hint = nearest_hint(value, map(str, self.choices)) if isinstance(value, str) else ""
                raise DataError(f"{where}: {key} = {value!r}; allowed: {', '.join(map(str, self.choices))}{hint}")
            return value
        if self.kind is float:
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise DataError(f"{where}: {key} = {value!r} is not a number; give {self.allowed()}")
            value = float(value)
            if not math.isfinite(value):
                raise DataError(f"{where}: {key} = {value!r}; give a finite number ({self.allowed()})")
        elif self.kind is int:
            if isinstance(value, bool) or not isinstance(value, int):
                raise DataError(f"{where}: {key} = {value!r} is not a whole number; give {self.allowed()}")
        elif self.kind is bool:
            if not isinstance(value, bool):
                raise DataError(f"{where}: {key} = {value!r}; give true or false")
        elif self.kind is str:
            if not isinstance(value, str):
                raise DataError(f"{where}: {key} = {value!r} is not a text; give {self.allowed()}")
        elif self.kind is list:
            if isinstance(value, (str, Mapping)) or not isinstance(value, (list, tuple)):
                raise DataError(f"{where}: {key} must be a list (e.g. [{value}]), got {type(value).__name__} "
                                f"{value!r}")
            if len(value) < self.min_items:
                raise DataError(f"{where}: {key} needs at least {self.min_items} entries, got {len(value)}")
            if self.items is not None:
                value = [self.items.check(v, f"{key}[{i}]", where) for i, v in enumerate(value)]
            return list(value)
        elif self.kind is dict:
            if not isinstance(value, Mapping):
                raise DataError(f"{where}: {key} must be a mapping of keys, got {type(value).__name__} {value!r}")
            return dict(value)
        if self.kind in (int, float):
            below = self.lo is not None and (value <= self.lo if self.lo_open else value < self.lo)
            above = self.hi is not None and (value >= self.hi if self.hi_open else value > self.hi)
            if below or above:
                raise DataError(f"{where}: {key} = {value!r} is out of range; allowed: {self.allowed()}")
        return value


@dataclasses.dataclass(frozen=True)
class Section:
    """A mapping of named :class:`Field` s (or nested sections). ``open_keys`` lists keys
    checked elsewhere (kept as given)."""

    fields: Mapping
    open_keys: tuple = ()

    @property
    def keys(self) -> tuple:
        return tuple(self.fields) + tuple(self.open_keys)

    def check(self, d, where: str, prefix: str = "") -> dict:
        """Check mapping ``d`` (None = empty); returns a new dict with defaults filled in."""
        d = {} if d is None else d
        label = prefix.rstrip(".") or "the config"
        if not isinstance(d, Mapping):
            raise DataError(f"{where}: {label} must be a mapping of keys ({', '.join(self.keys)}), "
                            f"got {type(d).__name__} {d!r}")
        for key in d:
            if key not in self.keys:
                raise DataError(f"{where}: unknown key '{prefix}{key}'{nearest_hint(key, self.keys)}")
        out = {k: d[k] for k in self.open_keys if k in d}
        for key, f in self.fields.items():
            if isinstance(f, Section):
                out[key] = f.check(d.get(key), where, f"{prefix}{key}.")
                continue
            if key not in d:
                if f.default is REQUIRED:
                    raise DataError(f"{where}: '{prefix}{key}' is missing; give {f.allowed()}")
                out[key] = f.default
                continue
            out[key] = f.check(d[key], f"{prefix}{key}", where)
        return out


def plain(value):
    """``value`` in plain YAML types: tuples and read-only mappings as lists and dicts, all the way down.

    Example
    -------
    >>> plain({"a": (1, 2)})
    {'a': [1, 2]}
    """
    if isinstance(value, Mapping):
        return {k: plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    return value


class ConfigRecord(Mapping):
    """The base of a package's typed config (a dataclass whose fields are the YAML keys, defaults
    filled and paths resolved), read as a mapping too: ``cfg["out"]``, ``cfg.get(...)``,
    ``dict(cfg)``. A field whose metadata says ``yaml=False`` is derived (``model_config``) or a
    record of the run, not a YAML key. Setting an item sets a field; an unknown key is a
    :class:`DataError` naming the nearest (a typo must not add a setting that nothing reads);
    ``update`` and ``setdefault`` (a key whose value is None) go through it.

    Example
    -------
    >>> @dataclasses.dataclass
    ... class Demo(ConfigRecord):
    ...     out: str = "results"
    >>> d = Demo(); d["out"] = "/tmp/r"; d.to_yaml()
    {'out': '/tmp/r'}
    """

    def __getitem__(self, key):
        if key in self.__dataclass_fields__:
            return getattr(self, key)
        raise KeyError(key)

    def __iter__(self):
        return iter(self.__dataclass_fields__)

    def __len__(self):
        return len(self.__dataclass_fields__)

    def __contains__(self, key):
        return key in tuple(self)

    def __setitem__(self, key, value):
        if key not in self.__dataclass_fields__:
            raise DataError(f"{type(self).__name__}: unknown key '{key}'{nearest_hint(key, self.__dataclass_fields__)}")
        setattr(self, key, value)

    def update(self, other=(), **values) -> None:
        """Set several keys (a mapping, pairs or keywords), each as ``cfg[key] = value``."""
        for key, value in dict(other, **values).items():
            self[key] = value

    def setdefault(self, key, default=None):
        """The value of ``key``, set to ``default`` first when it is None."""
        if self[key] is None:
            self[key] = default
        return self[key]

    def to_yaml(self) -> dict:
        """The YAML form: every YAML key with its resolved value, in plain YAML types."""
        derived = {f.name for f in dataclasses.fields(self) if not f.metadata.get("yaml", True)}
        return {k: plain(self[k]) for k in self if k not in derived}


def check_number(value, key: str, where: str, unit: str = "", lo: float | None = None, hi: float | None = None,
                 lo_open: bool = False, hi_open: bool = False) -> float:
    """``value`` as a float: a finite number (``true`` refused: ``height: yes`` is not 1 m), within
    ``lo``/``hi`` when given (open ends with ``lo_open``/``hi_open``), in ``unit``. Errors are a
    :class:`DataError` naming ``where`` and ``key``; the range message is :class:`Field`'s.

    Example
    -------
    >>> check_number(1.75, "'height'", "S1.yaml", "m", lo=0.5, hi=2.5)
    1.75
    """
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise DataError(f"{where}: {key} must be a finite number{' in ' + unit if unit else ''}, got {value!r}")
    return Field(float, lo=lo, hi=hi, unit=unit, lo_open=lo_open, hi_open=hi_open).check(value, key, where)


def check_range_pair(pair, key: str, where: str, lo=None, hi=None, unit=""):
    """A ``[low, high]`` pair with low < high (within ``lo``/``hi``)."""
    f = Field(float, lo=lo, hi=hi, unit=unit)
    if isinstance(pair, (str, Mapping)) or not isinstance(pair, (list, tuple)) or len(pair) != 2:
        raise DataError(f"{where}: {key} must be a pair [low, high], got {pair!r}")
    a, b = (f.check(v, f"{key}[{i}]", where) for i, v in enumerate(pair))
    if not a < b:
        raise DataError(f"{where}: {key}: bounds [{a:g}, {b:g}] are empty or reversed; give [low, high] with "
                        f"low < high")
    return [a, b]


class CutoffField(Field):
    """A cut-off [Hz], or ``auto``: the per-trial rule (6 Hz deck-driven, 3 Hz otherwise)."""

    def check(self, value, key, where):
        if value == "auto":
            return "auto"
        return Field(float, lo=0.1, hi=40.0, unit="Hz (or auto)").check(value, key, where)


#: The sections several commands share.
KINEMATICS = Section({"cutoff_hz": CutoffField(object, "auto")})
LEAST_SQUARES_SOLVER = Section({
    "hessian": Field(str, "gauss-newton", choices=("gauss-newton", "exact")),
    "max_iter": Field(int, 100, lo=1, hi=100000),
    "tol": Field(float, 1e-8, lo=0.0, hi=1.0, lo_open=True, hi_open=True),
    "max_wall_time": Field(float, None, lo=0.0, lo_open=True, unit="s", nullable=True),
})
