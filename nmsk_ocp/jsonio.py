"""Plain JSON from the toolkit's objects: one conversion for every file it writes.

:func:`jsonable` turns nested mappings, sequences, numpy arrays and scalars into
what :func:`json.dump` writes as standard JSON (no ``NaN`` or ``Infinity``
tokens, which strict readers refuse).

Example
-------
>>> import numpy as np
>>> jsonable({"x": np.array([1.0, np.nan]), 2: (np.int64(3), None)})
{'x': [1.0, None], '2': [3, None]}
"""

from __future__ import annotations

import math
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
