"""Reading config files and resolving the paths inside them: one reader, one resolver.

Every YAML the toolkit reads (command configs, subjects, models, channel maps)
goes through :func:`read_yaml`, so every command refuses the same bad files the
same way: a missing file, a binary or non-UTF-8 file, invalid YAML, a duplicate
key (both line numbers), or a top level that is not a mapping. A UTF-8 byte-order
mark is accepted.
"""

from __future__ import annotations

import os
from collections.abc import Mapping

import yaml

from nmsk_ocp.base.errors import DataError

from .schema import Field


class _UniqueKeyLoader(yaml.SafeLoader):
    """A safe loader that refuses a key given twice in one mapping (YAML would keep the last)."""

    def construct_mapping(self, node, deep=False):
        seen = {}
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=True)
            try:
                hash(key)
            except TypeError:
                continue            # the base class reports unhashable keys itself
            line = key_node.start_mark.line + 1
            if key in seen:
                raise DataError(f"{self.name}: key '{key}' is given twice, on lines {seen[key]} and {line}; "
                                f"keep one")
            seen[key] = line
        return super().construct_mapping(node, deep)


def read_text(path, what: str = "config") -> str:
    """The text of a UTF-8 file (a byte-order mark dropped); a missing, binary or non-UTF-8
    file is a :class:`DataError` naming it.

    Examples
    --------
    >>> read_text("configs/calibrate_demo.yaml")[:1]      # doctest: +SKIP
    '#'
    """
    path = os.fspath(path)
    if not os.path.exists(path):
        raise DataError(f"{what} file '{path}' does not exist")
    if os.path.isdir(path):
        raise DataError(f"{what} '{path}' is a folder, not a file")
    with open(path, "rb") as f:
        raw = f.read()
    if b"\0" in raw[:8192]:
        raise DataError(f"{path}: a binary file, not a {what} (YAML text)")
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        line = raw[:e.start].count(b"\n") + 1
        raise DataError(f"{path}: not UTF-8 text (byte {e.start}, line {line}); save the {what} as UTF-8") from None


def parse_yaml(text: str, where: str):
    """Parse YAML ``text`` refusing duplicate keys; errors name ``where`` and the line."""
    try:
        loader = _UniqueKeyLoader(text)
    except yaml.YAMLError as e:
        raise DataError(f"{where}: not valid YAML: {e}") from None
    loader.name = where
    try:
        return loader.get_single_data()
    except yaml.YAMLError as e:
        raise DataError(f"{where}: not valid YAML: {e}") from None
    finally:
        loader.dispose()


def read_yaml(path, what: str = "config") -> dict:
    """Read a YAML mapping from ``path`` (see the module docstring for what is refused).

    Examples
    --------
    >>> read_yaml("configs/calibrate_demo.yaml")["model"]      # doctest: +SKIP
    'consistent'
    """
    path = os.fspath(path)
    d = parse_yaml(read_text(path, what), path)
    if d is None:
        return {}
    if not isinstance(d, Mapping):
        raise DataError(f"{path}: expected a mapping of keys at the top, got {type(d).__name__}")
    return dict(d)


def resolve_path(path, folder, key: str = "path", where: str = "config") -> str:
    """``path`` relative to ``folder`` (the config file's folder) unless absolute; ``~`` expanded.
    Anything but a text is a :class:`DataError` naming ``where`` and ``key``.

    Examples
    --------
    >>> resolve_path("S1.yaml", "/data/configs")
    '/data/configs/S1.yaml'
    """
    if not isinstance(path, (str, os.PathLike)) or not str(path).strip():
        raise DataError(f"{where}: {key} must be a file path, got {path!r}")
    path = os.path.expanduser(os.fspath(path))
    return path if os.path.isabs(path) else os.path.normpath(os.path.join(folder, path))


def resolve_paths(value, folder, key: str, where: str = "config", must_exist: bool = True) -> list:
    """A list of file paths from a config (``[a.csv, b.csv]``; a single path is taken as a list of
    one; null as none), each resolved against ``folder`` as :func:`resolve_path` does. With
    ``must_exist``, a file that is not there is a :class:`DataError` naming ``where``, ``key`` and
    the file. Whether the list may be empty is the caller's to say.

    Examples
    --------
    >>> resolve_paths("C.csv", "/data", "trials", must_exist=False)
    ['/data/C.csv']
    >>> resolve_paths(["C.csv", "/lab/V.csv"], "/data", "trials", must_exist=False)
    ['/data/C.csv', '/lab/V.csv']
    """
    value = value or []
    value = [value] if isinstance(value, str) else Field(list).check(value, key, where)
    paths = [resolve_path(t, folder, f"{key}[{i}]", where) for i, t in enumerate(value)]
    for t in paths if must_exist else ():
        if not os.path.exists(t):
            raise DataError(f"{where}: {key}: file {t} does not exist")
    return paths


def looks_like_path(value) -> bool:
    """A model or subject given as a file (has a folder or a YAML ending) rather than a name."""
    value = str(value)
    return "/" in value or os.sep in value or value.endswith((".yaml", ".yml"))
