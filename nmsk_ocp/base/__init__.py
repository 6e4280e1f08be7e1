"""The foundation every other package stands on: the names of muscles, joints and deck signals,
the errors, named vector layouts, JSON helpers, the registries of effect, goal and hypothesis
names, the worker pool, lazy exports and the version. It imports nothing else of the package.
"""

from .lazy import lazy_exports

#: public name -> the submodule that defines it (the submodules themselves too)
PUBLIC = {
    "errors": "errors", "jsonio": "jsonio", "layout": "layout", "lazy": "lazy", "names": "names",
    "registry": "registry", "worker_pool": "worker_pool",
}

__getattr__, __dir__ = lazy_exports(__name__, PUBLIC, globals())
