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

import json
import os
from abc import ABC, abstractmethod
from collections.abc import Mapping

from .errors import DataError
from .jsonio import jsonable, write_json
from .result import Summary, summary_text, unknown_table


def read_document(folder, filename: str) -> dict:
    """The JSON document ``folder/filename`` a result (or its job) wrote.

    Raises :class:`DataError` naming the folder when the file is missing or not valid JSON.

    Example
    -------
    >>> read_document("results/study", "study.json")["counts"]           # doctest: +SKIP
    {'done': 21, 'failed': 0, 'pending': 0}
    """
    path = os.path.join(folder, filename)
    if not os.path.exists(path):
        raise DataError(f"{folder}: no {filename} here; give the folder the job wrote its result to")
    try:
        with open(path) as f:
            return json.load(f)
    except json.JSONDecodeError as e:
        raise DataError(f"{path}: not valid JSON (line {e.lineno}): {e.msg}; rerun the job to rewrite it") from None


class ObjectResult(ABC):
    """The protocol members of a result object whose figures are one JSON document.

    Subclasses set ``FILENAME`` (the document's file in a result folder), ``TABLES`` (table name
    -> a function of the document giving its rows) and ``INFINITY`` (what an infinite figure is
    written as, see :func:`~nmsk_ocp.base.jsonio.jsonable`), and define :meth:`to_document` and
    :meth:`from_document`, and give ``success`` and ``status`` (as properties, or as fields of a
    dataclass); they may override :meth:`summary_text`.
    """

    FILENAME = "result.json"
    TABLES: dict = {}
    INFINITY: float | None = None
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

    def summary_text(self, figures: Mapping) -> str:
        """The summary's text (subclasses say what matters first)."""
        return summary_text(figures)

    @property
    def summary(self) -> Summary:
        return Summary(self.document, self.summary_text)

    @property
    def tables(self) -> tuple:
        return tuple(self.TABLES)

    def table(self, name: str) -> list:
        """The rows of table ``name`` (one of :attr:`tables`), each a dict column -> value."""
        if name not in self.TABLES:
            raise unknown_table(name, self.TABLES)
        return [dict(r) for r in self.TABLES[name](self.document)]

    def save(self, folder) -> str:
        """Write the document to ``folder/FILENAME``; returns the path."""
        os.makedirs(folder, exist_ok=True)
        path = os.path.join(folder, self.FILENAME)
        write_json(path, self.document, infinity=self.INFINITY)
        self.folder = os.fspath(folder)
        return path

    @classmethod
    def load(cls, folder):
        """Read a result written by :meth:`save` (or by its job) from ``folder``."""
        document = read_document(folder, cls.FILENAME)
        result = cls.from_document(document, os.fspath(folder))
        result.saved_document = document
        result.folder = os.fspath(folder)
        return result
