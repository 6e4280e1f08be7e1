"""The study table: one row per case from the case folders, written as ``study.json``,
``study.csv`` and ``study.png`` in the study folder.

Example
-------
>>> _flatten({"case": "S1", "scale": {"VAS": 1.1}, "trials": ["a", "b"], "error": None})
{'case': 'S1', 'scale.VAS': 1.1, 'trials': 'a+b', 'error': ''}
"""

from __future__ import annotations

import csv
import json
import os
import uuid
from collections.abc import Mapping

from nmsk_ocp.base.jsonio import write_json

from ..plots.study import plot_study
from .caseio import case_record
from .config import Study, value_label
from .runners import DEFAULT_METRIC
from .values import METRIC_UNITS, metric_value

#: Columns of every table row after the variables and the result figures.
ROW_TRAILING = ("error", "wall_time_s", "worker")


def table_rows(study: Study) -> list:
    """One row per case, from the case folders: ``case``, ``outcome`` (done, failed, pending),
    the variables, the result figures, ``error``, ``wall_time_s`` [s] and ``worker``.

    A result figure named like a variable or a fixed column is kept as
    ``result.<name>`` unless it equals it.

    Example
    -------
    >>> [r["outcome"] for r in table_rows(load_study("configs/study_demo.yaml"))][:2]   # doctest: +SKIP
    ['done', 'done']
    """
    rows = []
    for case in study.cases:
        rec = case_record(study, case) or {"outcome": "pending"}
        row = {"case": case.id, "outcome": rec.get("outcome", "pending")}
        for k, v in case.variables.items():
            row[k] = v if _plain(v) else case.labels.get(k, value_label(v))
        for k, v in (rec.get("figures") or {}).items():
            if k in row or k in ROW_TRAILING:
                if row.get(k) == v:
                    continue
                k = f"result.{k}"
            row[k] = v
        err = rec.get("error")
        row["error"] = f"{err['type']}: {err['message']}" if err else None
        row["wall_time_s"] = rec.get("wall_time_s")
        row["worker"] = rec.get("worker")
        rows.append(row)
    return rows


def _plain(v) -> bool:
    """A value that reads well in a table cell: a scalar, or a list of scalars."""
    scalar = (str, int, float, bool, type(None))
    return isinstance(v, scalar) or (isinstance(v, list) and all(isinstance(x, scalar) for x in v))


def write_table(study: Study, rows: list | None = None) -> list:
    """Write ``study.json``, ``study.csv`` and ``study.png`` in the study folder; returns their paths.

    ``study.csv`` flattens nested figures into ``a.b`` columns and lists of
    plain values into ``x+y``. The figure is left out (with a note in
    ``study.json``) when no done case has the plotted metric.

    Example
    -------
    >>> write_table(load_study("configs/study_demo.yaml"))          # doctest: +SKIP
    ['.../study.json', '.../study.csv', '.../study.png']
    """
    rows = table_rows(study) if rows is None else rows
    os.makedirs(study.out, exist_ok=True)
    metric = study.plot.get("metric") or DEFAULT_METRIC.get(study.command)
    group = study.plot.get("group") or (study.variables[0] if study.variables else None)
    png = os.path.join(study.out, "study.png")
    labels = [{v: c.labels[v] if v in c.labels else value_label(r[v])
               for v in study.variables if v in c.labels or v in r} for c, r in zip(study.cases, rows)]
    drawn = plot_study(rows, list(study.variables), metric, group, png,
                       f"{study.command} study: {os.path.basename(study.out)}", labels=labels,
                       values=[metric_value(r, metric) if r["outcome"] == "done" else None for r in rows],
                       unit=METRIC_UNITS.get(metric.split(".")[-1])) if metric else None
    counts = {"done": 0, "failed": 0, "pending": 0}
    for r in rows:
        counts[r["outcome"]] = counts.get(r["outcome"], 0) + 1
    doc = {"command": study.command, "source": study.source, "out": study.out, "variables": list(study.variables),
           "counts": counts, "plot": {"metric": metric, "group": group, "file": "study.png" if drawn else None},
           "rows": rows}
    paths = [os.path.join(study.out, "study.json"), os.path.join(study.out, "study.csv")]
    write_json(paths[0], doc)
    flat = [_flatten(r) for r in rows]
    keys = list(dict.fromkeys(k for r in flat for k in r if k not in ROW_TRAILING))
    keys += [k for k in ROW_TRAILING if any(k in r for r in flat)]
    tmp = f"{paths[1]}.{uuid.uuid4().hex[:8]}.tmp"
    with open(tmp, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        for r in flat:
            w.writerow({k: r.get(k, "") for k in keys})
    os.replace(tmp, paths[1])
    if drawn:
        paths.append(drawn)
    elif os.path.exists(png):
        os.remove(png)      # a stale figure would contradict the table
    return paths


def _flatten(row, prefix=""):
    out = {}
    for k, v in row.items():
        key = f"{prefix}{k}"
        if isinstance(v, Mapping):
            out.update(_flatten(v, f"{key}."))
        elif isinstance(v, list):
            plain = all(isinstance(x, (str, int, float, bool)) for x in v)
            out[key] = "+".join(map(str, v)) if plain else json.dumps(v)
        elif v is None:
            out[key] = ""
        else:
            out[key] = v
    return out
