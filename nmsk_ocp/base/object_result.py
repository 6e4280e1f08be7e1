"""The result protocol (:mod:`nmsk_ocp.base.result`) for results that are objects: a solve's
outcome that holds models, trials or solver objects, with its figures as one JSON document.

A subclass of :class:`ObjectResult` says how its figures read as a document
(:meth:`~ObjectResult.to_document`) and how a document read back becomes a result
(:meth:`~ObjectResult.from_document`); the protocol members follow. A result made by its job
builds its document from itself; one read back by :meth:`~ObjectResult.load` answers from the
document it read (its live objects, models or solver handles, are not in the files).

Example
-------
>>> class Count(ObjectResult):
...     FILENAME = "count.json"
...     TABLES = {"items": lambda d: [{"item": k} for k in d["items"]]}
...     success, status = True, "done"
...     def __init__(self, items):
...         self.items = list(items)
...     def to_document(self):
...         return {"status": "done", "items": self.items}
...     @classmethod
...     def from_document(cls, document, folder):
...         return cls(document["items"])
>>> Count(["a", "b"]).table("items")
[{'item': 'a'}, {'item': 'b'}]
"""

from __future__ import annotations

import os
from abc import ABC, abstractmethod
from collections.abc import Mapping

from .jsonio import jsonable
from .result import DocumentTables, read_document

__all__ = ["ObjectResult", "read_document"]


class ObjectResult(DocumentTables, ABC):
    """The protocol members of a result object whose figures are one JSON document.

    Subclasses set ``FILENAME`` (the document's file in a result folder), ``TABLES`` (table name
    -> a function of the document giving its rows) and ``INFINITY`` (what an infinite figure is
    written as, see :func:`~nmsk_ocp.base.jsonio.jsonable`), and define :meth:`to_document` and
    :meth:`from_document`, and give ``success`` and ``status`` (as properties, or as fields of a
    dataclass); they may override :meth:`summary_text`.
    """

    #: the document a loaded result was read from (None: the result builds it from itself)
    saved_document: dict | None = None
    #: where the result was written or read (None: made in memory, not saved)
    folder: str | None = None

    @abstractmethod
    def to_document(self) -> dict:
        """The result's figures by name (JSON-ready once through :func:`jsonable`)."""

    @classmethod
    @abstractmethod
    def from_document(cls, document: Mapping, folder):
        """The result a document read back from ``folder`` stands for."""

    @property
    def document(self) -> dict:
        """The figures as plain JSON: the saved document of a loaded result, else :meth:`to_document`'s."""
        if self.saved_document is not None:
            return self.saved_document
        return jsonable(self.to_document(), infinity=self.INFINITY)

    @classmethod
    def load(cls, folder):
        """Read a result written by :meth:`save` (or by its job) from ``folder``."""
        document = read_document(folder, cls.FILENAME)
        result = cls.from_document(document, os.fspath(folder))
        result.saved_document = document
        result.folder = os.fspath(folder)
        return result
