"""Packages whose public names are imported on first use, so that importing one of their light
modules (a config checker) does not import the heavy ones (CasADi, SciPy, matplotlib).

Example
-------
>>> import sys
>>> import nmsk_ocp.codegen as codegen      # imports none of its modules yet
>>> "nmsk_ocp.codegen.fastcore" in sys.modules
False
>>> codegen.compiled.__module__
'nmsk_ocp.codegen.fastcore'
"""

from __future__ import annotations

import importlib


def lazy_exports(package: str, table: dict, namespace: dict):
    """The ``(__getattr__, __dir__)`` of ``package`` whose public names are ``table``: name -> the
    submodule defining it, or a relative module path such as ``..plots.study`` (a name equal to its
    submodule's is the submodule itself).
    ``namespace`` is the package's ``globals()``; a name, once imported, is stored there."""

    def __getattr__(name):
        if name not in table:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        where = table[name]
        module = importlib.import_module(where if where.startswith(".") else f".{where}", package)
        value = module if name == table[name] and not hasattr(module, name) else getattr(module, name)
        namespace[name] = value          # later look-ups skip this function
        return value

    def __dir__():
        return sorted(set(namespace) | set(table))

    return __getattr__, __dir__
