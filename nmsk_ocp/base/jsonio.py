"""Plain JSON from the toolkit's objects: one conversion for every file it writes.

:func:`jsonable` turns nested mappings, sequences, numpy arrays and scalars into
what :func:`json.dump` writes as standard JSON (no ``NaN`` or ``Infinity``
tokens, which strict readers refuse); :func:`write_json` writes such a file
atomically.

Example
-------
>>> import numpy as np
>>> jsonable({"x": np.array([1.0, np.nan]), 2: (np.int64(3), None)})
{'x': [1.0, None], '2': [3, None]}
"""

from __future__ import annotations

import json
import math
import os
import uuid
from collections.abc import Mapping


def jsonable(obj, infinity: float | None = None):
    """``obj`` as plain JSON values: dicts with string keys, lists, str, int, float, bool, None.

    Parameters
    ----------
    obj : object
        Mappings (keys become strings), lists, tuples and sets (become lists),
        numpy arrays and scalars (through ``tolist``), plain scalars; anything
        else becomes its ``str``.
    infinity : float, optional
        What ``+inf`` and ``-inf`` become: ``+infinity`` and ``-infinity`` (e.g.
        ``1e308``, to keep an unbounded bound's sign), or None (default: null).
        NaN always becomes null.

    Examples
    --------
    >>> jsonable([float("inf"), -float("inf")], infinity=1e308)
    [1e+308, -1e+308]
    >>> jsonable({"a": {1, 2}, "b": object}) == {"a": [1, 2], "b": "<class 'object'>"}
    True
    """
    if isinstance(obj, Mapping):
        return {str(k): jsonable(v, infinity) for k, v in obj.items()}
    if isinstance(obj, (list, tuple, set, frozenset)):
        return [jsonable(v, infinity) for v in obj]
    if hasattr(obj, "tolist"):          # numpy scalars and arrays
        return jsonable(obj.tolist(), infinity)
    if isinstance(obj, float) and not math.isfinite(obj):
        if math.isnan(obj) or infinity is None:
            return None
        return infinity if obj > 0 else -infinity
    if obj is None or isinstance(obj, (str, int, float, bool)):
        return obj
    return str(obj)


def write_json(path, obj, indent: int | None = 1, infinity: float | None = None) -> str:
    """Write ``jsonable(obj, infinity)`` to ``path`` atomically; returns ``path``.

    The text goes to a temporary file beside ``path`` that is renamed over it
    (``os.replace``): a reader, or a run killed meanwhile, never sees half a file.

    Example
    -------
    >>> write_json("/tmp/nmsk_jsonio_example.json", {"x": float("nan")})
    '/tmp/nmsk_jsonio_example.json'
    >>> open("/tmp/nmsk_jsonio_example.json").read()
    '{\\n "x": null\\n}'
    """
    tmp = f"{path}.{uuid.uuid4().hex[:8]}.tmp"
    try:
        with open(tmp, "w") as f:
            json.dump(jsonable(obj, infinity), f, indent=indent)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)
    return path
