"""The study config: :class:`Study` and :class:`Case`, reading and checking the YAML, expanding
the cases (sweeps and explicit lists), templating the case configs (see :mod:`nmsk_ocp.study`).

Example
-------
>>> s = study_from_dict({"command": "calibrate", "base": {}, "out": "/tmp/s", "sweep": {"solver.tol": [1e-6]}})
>>> s.cases[0].id, s.cases[0].config
('1e-06', {'solver': {'tol': 1e-06}})
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import os
import re
from collections.abc import Mapping
from dataclasses import dataclass, field

from nmsk_ocp.base.errors import DataError

from ..config import check_keys, nearest_hint, read_yaml, resolve_path
from .runners import RUNNERS

STUDY_KEYS = ("command", "base", "sweep", "cases", "set", "out", "plot")
PLOT_KEYS = ("metric", "group")
#: Keys of an explicit case that are not variables.
CASE_RESERVED = ("id", "set")
_PLACEHOLDER = re.compile(r"\{\{|\}\}|\{([A-Za-z_][A-Za-z0-9_.]*)\}")
_SAFE_ID = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._+-]*$")
_MAX_ID = 100


@dataclass(frozen=True)
class Case:
    """One case: its id, its variables (name -> value), the command config it runs, and the
    variables' labels (name -> text, as in the id)."""

    id: str
    variables: dict
    config: dict
    labels: dict = field(default_factory=dict)


@dataclass(frozen=True)
class Study:
    """A checked study: the command, the cases and where their results go.

    Attributes
    ----------
    command : str
        ``calibrate``, ``diagnose``, ``ocp`` (or a registered runner's name).
    cases : tuple of Case
        In the order of the sweep (the product, last variable fastest) or of ``cases``.
    variables : tuple of str
        The variables' names, in order (the table's columns).
    out : str
        The study folder (absolute).
    config_dir : str
        Folder that relative paths in the case configs are resolved against.
    plot : dict
        ``metric`` (a dotted path into the result figures) and ``group`` (a variable).
    source : str or None
        The study file.
    """

    command: str
    cases: tuple
    variables: tuple
    out: str
    config_dir: str
    plot: dict = field(default_factory=dict)
    source: str | None = None

    @property
    def cases_dir(self) -> str:
        return os.path.join(self.out, "cases")

    def case(self, case_id: str) -> Case:
        """The case of that id (DataError naming the nearest id)."""
        for c in self.cases:
            if c.id == case_id:
                return c
        raise DataError(f"no case '{case_id}' in this study{nearest_hint(case_id, [c.id for c in self.cases])}")


def load_study(path) -> Study:
    """Read and check a study YAML (see the module docstring).

    Parameters
    ----------
    path : str
        The study file; ``base`` and ``out`` are relative to its folder.

    Returns
    -------
    Study

    Raises
    ------
    DataError
        An unknown key (naming the nearest), a bad sweep, an unknown placeholder.

    Example
    -------
    >>> [c.id for c in load_study("configs/study_demo.yaml").cases][:3]
    ['S1_squat', 'S1_surge_chirp', 'S1_combined']
    """
    path = os.fspath(path)
    d = read_yaml(path, "study config")
    return study_from_dict(d, os.path.dirname(os.path.abspath(path)), os.path.abspath(path))


def study_from_dict(d: dict, folder: str = ".", source: str | None = None) -> Study:
    """Check a study mapping (the YAML form) and expand its cases.

    Parameters
    ----------
    d : dict
        The study: ``command``, ``base``, ``sweep`` or ``cases``, ``set``, ``out``, ``plot``.
    folder : str
        Folder that ``base`` (when a path) and ``out`` are relative to.
    source : str, optional
        Name used in error messages (the file).

    Example
    -------
    >>> s = study_from_dict({"command": "calibrate", "base": {"trials": ["a.csv"]}, "out": "/tmp/s",
    ...                      "sweep": {"solver.max_iter": [10, 50]}})
    >>> [(c.id, c.config["solver"]) for c in s.cases]
    [('10', {'max_iter': 10}), ('50', {'max_iter': 50})]
    """
    where = source or "study config"
    check_keys(d, STUDY_KEYS, where)
    command = d.get("command")
    if not isinstance(command, str) or command not in RUNNERS:
        raise DataError(f"{where}: command must be one of {', '.join(RUNNERS)}, got {command!r}"
                        + (nearest_hint(command, RUNNERS) if isinstance(command, str) else ""))
    base = d.get("base")
    if base is None:
        raise DataError(f"{where}: 'base' is missing: a {command} config (a path or an inline mapping)")
    if isinstance(base, str):
        base_path = resolve_path(base, folder)
        config_dir = os.path.dirname(base_path)
        base = read_yaml(base_path, f"{where}: base config")
    else:
        config_dir = os.path.abspath(folder)
    if not isinstance(base, Mapping):
        raise DataError(f"{where}: base must be a mapping (a {command} config), got {type(base).__name__}")
    if not d.get("out"):
        raise DataError(f"{where}: 'out' is missing: the study folder (relative to {folder})")
    out = resolve_path(str(d["out"]), folder)
    study_set = d.get("set") or {}
    if not isinstance(study_set, dict):
        raise DataError(f"{where}: set must be a mapping of dotted keys to values, got {study_set!r}")
    if "sweep" in d and "cases" in d:
        raise DataError(f"{where}: give 'sweep' (a product of lists) or 'cases' (an explicit list), not both")
    if "sweep" in d:
        names, raw = _sweep_cases(d["sweep"], f"{where}: sweep")
    elif "cases" in d:
        names, raw = _explicit_cases(d["cases"], f"{where}: cases")
    else:
        raise DataError(f"{where}: give 'sweep' (variable -> list of values) or 'cases' (a list of mappings)")
    cases = _make_cases(base, study_set, names, raw, where)
    plot = d.get("plot") or {}
    check_keys(plot, PLOT_KEYS, f"{where}: plot")
    plot = dict(plot)
    if plot.get("group") is not None and plot["group"] not in names:
        raise DataError(f"{where}: plot.group '{plot['group']}' is not a variable{nearest_hint(plot['group'], names)}")
    return Study(command, tuple(cases), tuple(names), out, config_dir, plot, source)


def _sweep_cases(sweep, where):
    """(variable names, [(id or None, {name: (label, value)}, case set)]) of the product."""
    check_keys(sweep, list(sweep) if isinstance(sweep, Mapping) else (), where)
    if not sweep:
        raise DataError(f"{where}: empty: give at least one variable with a list of values")
    axes = []
    for name, spec in sweep.items():
        _check_name(name, where)
        if isinstance(spec, Mapping):
            options = [(_sanitize(str(k)), v) for k, v in spec.items()]
        elif isinstance(spec, list):
            options = [(value_label(v), v) for v in spec]
        else:
            raise DataError(f"{where}.{name}: expected a list of values (or a mapping label -> value), "
                            f"got {type(spec).__name__}")
        if not options:
            raise DataError(f"{where}.{name}: no values")
        labels = [lab for lab, _ in options]
        if len(set(labels)) != len(labels):
            dup = next(lab for lab in labels if labels.count(lab) > 1)
            raise DataError(f"{where}.{name}: two values share the label '{dup}'; "
                            f"give the values as a mapping label -> value")
        axes.append(options)
    names = list(sweep)
    raw = [(None, dict(zip(names, combo)), {}) for combo in itertools.product(*axes)]
    return names, raw


def _explicit_cases(cases, where):
    if not isinstance(cases, list) or not cases:
        raise DataError(f"{where}: expected a non-empty list of mappings (variable: value, optional id and set)")
    names, raw = [], []
    for i, c in enumerate(cases):
        if not isinstance(c, Mapping):
            raise DataError(f"{where}[{i}]: expected a mapping, got {type(c).__name__}")
        cid = c.get("id")
        if cid is not None and not _SAFE_ID.match(str(cid)):
            raise DataError(f"{where}[{i}]: id {cid!r} is not a safe folder name (letters, digits, . _ + -, "
                            f"starting with a letter or digit)")
        case_set = c.get("set") or {}
        if not isinstance(case_set, Mapping):
            raise DataError(f"{where}[{i}].set: expected a mapping key -> value")
        variables = {}
        for k, v in c.items():
            if k in CASE_RESERVED:
                continue
            _check_name(k, f"{where}[{i}]")
            variables[k] = (value_label(v), v)
            if k not in names:
                names.append(k)
        raw.append((None if cid is None else str(cid), variables, dict(case_set)))
    return names, raw


def _check_name(name, where):
    if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_.]*", name):
        raise DataError(f"{where}: variable name {name!r} must be letters, digits, _ and . (a dotted key)")


def _make_cases(base, study_set, names, raw, where):
    mentioned_study = _placeholders(study_set)
    built = []
    for i, (cid, variables, case_set) in enumerate(raw):
        labels = {k: lab for k, (lab, _) in variables.items()}
        values = {k: v for k, (_, v) in variables.items()}
        mentioned = mentioned_study | _placeholders(case_set)
        cfg = copy.deepcopy(dict(base))
        for k, v in values.items():
            if k not in mentioned:
                _set_path(cfg, k, copy.deepcopy(v), f"{where}: variable {k}")
        for setting, w in ((study_set, f"{where}: set"), (case_set, f"{where}: cases[{i}].set")):
            for key, template in setting.items():
                _set_path(cfg, str(key), _render(template, labels, values, f"{w}.{key}"), f"{w}.{key}")
        order = [k for k in names if k in values]
        auto = cid is None
        if auto:
            cid = _sanitize("_".join(labels[k] for k in order)) if order else f"case-{_digest(case_set)}"
        built.append({"id": cid, "auto": auto, "labels": {k: labels[k] for k in order},
                      "variables": {k: values[k] for k in order}, "config": cfg})
    explicit = [b["id"] for b in built if not b["auto"]]
    if len(set(explicit)) != len(explicit):
        dup = next(x for x in explicit if explicit.count(x) > 1)
        raise DataError(f"{where}: two cases share the id '{dup}'")
    # automatic ids that collide (labels that join ambiguously, or sanitize alike) get a hash of the case
    ids = [b["id"] for b in built]
    for b in built:
        if b["auto"] and ids.count(b["id"]) > 1:
            b["id"] = f"{b['id'][:_MAX_ID - 9]}-{_digest([b['variables'], b['config']])}"
    ids = [b["id"] for b in built]
    if len(set(ids)) != len(ids):
        dup = next(x for x in ids if ids.count(x) > 1)
        raise DataError(f"{where}: two cases are the same (id '{dup}'): remove one")
    return [Case(b["id"], b["variables"], b["config"], b["labels"]) for b in built]


def value_label(v) -> str:
    """A short, filesystem-safe text for a value (hash for values that have none).

    Examples
    --------
    >>> value_label(["S1", 2]), value_label(None), value_label("a b/c")
    ('S1+2', 'none', 'a-b-c')
    """
    if v is None:
        return "none"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return _sanitize(repr(v))
    if isinstance(v, str):
        return _sanitize(v) if v else "empty"
    if isinstance(v, list) and all(isinstance(x, (str, int, float, bool)) or x is None for x in v):
        return _sanitize("+".join(value_label(x) for x in v)) if v else "none"
    return f"h{_digest(v)}"


def _sanitize(s: str) -> str:
    s = re.sub(r"[^A-Za-z0-9._+-]+", "-", s).strip("-.")
    s = s or "x"
    return s if len(s) <= _MAX_ID else f"{s[:_MAX_ID - 9]}-{_digest(s)}"


def _digest(obj) -> str:
    return hashlib.sha1(json.dumps(obj, sort_keys=True, default=str).encode()).hexdigest()[:8]


def _placeholders(obj) -> set:
    if isinstance(obj, str):
        return {m.group(1) for m in _PLACEHOLDER.finditer(obj) if m.group(1)}
    if isinstance(obj, Mapping):
        return set().union(*(_placeholders(v) for v in obj.values())) if obj else set()
    if isinstance(obj, list):
        return set().union(*(_placeholders(v) for v in obj)) if obj else set()
    return set()


def _render(obj, labels, values, where):
    if isinstance(obj, str):
        whole = re.fullmatch(r"\{([A-Za-z_][A-Za-z0-9_.]*)\}", obj)
        if whole:
            _known(whole.group(1), labels, where)
            return copy.deepcopy(values[whole.group(1)])

        def sub(m):
            if m.group(0) in ("{{", "}}"):
                return m.group(0)[0]
            _known(m.group(1), labels, where)
            return labels[m.group(1)]
        return _PLACEHOLDER.sub(sub, obj)
    if isinstance(obj, Mapping):
        return {k: _render(v, labels, values, where) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_render(v, labels, values, where) for v in obj]
    return copy.deepcopy(obj)


def _known(name, labels, where):
    if name not in labels:
        raise DataError(f"{where}: placeholder {{{name}}} is not a variable of this case"
                        f"{nearest_hint(name, labels) if labels else ''}")


def _set_path(cfg, dotted, value, where):
    parts = dotted.split(".")
    node = cfg
    for i, part in enumerate(parts):
        last = i == len(parts) - 1
        if isinstance(node, list):
            if not part.isdigit() or int(part) >= len(node):
                raise DataError(f"{where}: '{'.'.join(parts[:i])}' is a list of {len(node)}: "
                                f"'{part}' is not an index in it")
            idx = int(part)
            if last:
                node[idx] = value
            else:
                node = node[idx]
        elif isinstance(node, dict):
            if last:
                node[part] = value
            else:
                if node.get(part) is None:
                    node[part] = {}
                node = node[part]
        else:
            raise DataError(f"{where}: cannot set '{dotted}': '{'.'.join(parts[:i])}' is a "
                            f"{type(node).__name__}, not a mapping or a list")
