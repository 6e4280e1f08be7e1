"""The one result protocol every command's result follows.

Whatever a job returns (a calibration, a diagnosis, an optimal-control run, a synthetic
data set, a C export, a study, an import), it answers the same five questions:

============================  ===========================================================
member                        what it gives
============================  ===========================================================
``success``                   True when the job did what was asked (solver converged,
                              every case done, ...)
``status``                    one word or phrase: the solver's status, ``"done"``, ...
``summary``                   the result's figures by name (a JSON-ready mapping);
                              ``summary()`` called is the text a person reads
``table(name)``               one of the result's tables (``tables`` lists their names)
                              as a list of rows, each a dict column -> value
``save(folder)`` / ``load``   write the result to a folder and read it back
                              (``type(result).load(folder)``)
============================  ===========================================================

:class:`Summary` is the figures-by-name mapping that can also be called for its text.
:class:`DocumentResult` is the base of results that are one JSON document (the diagnosis,
the synthetic data set): they read as that document (``result["verdict"]``) and add the
protocol around it. :func:`follows_protocol` is the check the tests apply to each result.

Example
-------
>>> s = Summary({"status": "done", "rmse_N_m": 1.25})
>>> s["rmse_N_m"]
1.25
>>> print(s())
status: done
rmse_N_m: 1.25
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Iterator, Mapping

from .errors import DataError, nearest_hint
from .jsonio import write_json

#: The members every result has (see the module table).
PROTOCOL = ("success", "status", "summary", "table", "tables", "save", "load")


def summary_text(figures: Mapping, width: int = 100) -> str:
    """The default text of a summary: one ``key: value`` line per top-level figure, nested mappings
    and long lists shortened so that a line stays under ``width`` characters.

    Example
    -------
    >>> print(summary_text({"a": 1, "b": {"c": 2}}))
    a: 1
    b: {'c': 2}
    """
    lines = []
    for k, v in figures.items():
        text = f"{k}: {v}"
        lines.append(text if len(text) <= width else text[: width - 3] + "...")
    return "\n".join(lines)


class Summary(dict):
    """A result's figures by name (a ``dict``, JSON-ready). Called, it returns the text a person
    reads: ``text(figures)`` when given, else one line per figure (:func:`summary_text`).

    Example
    -------
    >>> s = Summary({"verdict": "none"}, text=lambda f: f"verdict: {f['verdict']}")
    >>> s(), dict(s)
    ('verdict: none', {'verdict': 'none'})
    """

    def __init__(self, figures: Mapping | None = None, text: Callable[[Mapping], str] | None = None):
        super().__init__(figures or {})
        self.text = text

    def __call__(self) -> str:
        return self.text(self) if self.text is not None else summary_text(self)


def follows_protocol(result) -> list:
    """The protocol members ``result`` lacks, or whose values have the wrong kind (empty: it follows).

    Example
    -------
    >>> follows_protocol(object())
    ['success', 'status', 'summary', 'table', 'tables', 'save', 'load']
    """
    missing = [m for m in PROTOCOL if not hasattr(result, m)]
    if missing:
        return missing
    bad = []
    if not isinstance(result.success, bool):
        bad.append("success")
    if not isinstance(result.status, str):
        bad.append("status")
    if not (isinstance(result.summary, Mapping) and callable(result.summary)):
        bad.append("summary")
    if not all(isinstance(t, str) for t in result.tables):
        bad.append("tables")
    return bad


def unknown_table(name: str, tables) -> DataError:
    """The error for a table name a result does not have, naming the ones it has."""
    return DataError(f"no table '{name}'{nearest_hint(name, list(tables))}")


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


class DocumentTables:
    """The protocol members of a result whose figures are one JSON document ``self.document``:
    ``summary()``, ``tables``, ``table(name)`` and ``save(folder)``.

    Subclasses set ``FILENAME`` (the document's file in a result folder), ``TABLES`` (table name
    -> a function of the document giving its rows) and ``INFINITY`` (what an infinite figure is
    written as, see :func:`~nmsk_ocp.base.jsonio.jsonable`; None: the default), and may override
    :meth:`summary_text`.
    """

    FILENAME = "result.json"
    TABLES: dict = {}
    INFINITY: float | None = None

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


class DocumentResult(DocumentTables, Mapping):
    """A result that is one JSON document (``FILENAME`` in its folder), read as that document.

    Subclasses set ``FILENAME`` and ``TABLES`` (table name -> a function of the document giving
    its rows), and may override :meth:`success`, :meth:`status` and :meth:`summary_text`.
    ``folder`` is where the document was written or read (None for one made in memory).
    """

    FILENAME = "result.json"
    TABLES: dict = {}

    def __init__(self, document: Mapping, folder: str | None = None):
        self.document = dict(document)
        self.folder = folder

    # the document's keys, as a read-only mapping (``result["verdict"]``)
    def __getitem__(self, key):
        return self.document[key]

    def __iter__(self) -> Iterator:
        return iter(self.document)

    def __len__(self) -> int:
        return len(self.document)

    def __repr__(self):
        return f"<{type(self).__name__} {self.status}{f' in {self.folder}' if self.folder else ''}>"

    @property
    def success(self) -> bool:
        return bool(self.document.get("success", True))

    @property
    def status(self) -> str:
        return str(self.document.get("status", "done"))


    @classmethod
    def load(cls, folder):
        """Read a result written by :meth:`save` (or by its job) from ``folder``."""
        return cls(read_document(folder, cls.FILENAME), os.fspath(folder))
