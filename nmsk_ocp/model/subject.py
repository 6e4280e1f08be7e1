"""Subjects: who is standing on the deck (docs/data-formats.md section 2).

A subject is the body height and mass that scale the skeleton (Table 2.3
fractions) plus, optionally, the parameter set of its muscle model. The YAML
file looks like::

    name: S1
    sex: F          # F or M
    age: 30         # years, optional
    height: 1.55    # m
    mass: 46.0      # kg
    model: thesis   # optional: a parameter-set name, or a path to a model YAML

Examples
--------
>>> from nmsk_ocp.model.subject import THESIS_SUBJECTS
>>> THESIS_SUBJECTS["S1"].height
1.55
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from types import MappingProxyType

import yaml

from nmsk_ocp.base.errors import DataError
from nmsk_ocp.config.keys import check_keys
from nmsk_ocp.config.schema import check_number

#: Keys of a subject file, in the order they are written.
SUBJECT_KEYS = ("name", "sex", "age", "height", "mass", "model")
REQUIRED_KEYS = ("name", "sex", "height", "mass")
SEXES = ("F", "M")
#: Open intervals of plausible values; outside them the number is almost
#: certainly in the wrong unit (cm for m, lb for kg), so it is an error.
HEIGHT_RANGE_M = (0.5, 2.5)
MASS_RANGE_KG = (10.0, 300.0)


def is_model_path(model: str) -> bool:
    """True if a ``model`` entry names a file rather than a parameter set.

    A path contains '/' or ends with '.yaml'/'.yml'; anything else is the name
    of a packaged parameter set (e.g. 'thesis', 'consistent').

    Examples
    --------
    >>> is_model_path("thesis"), is_model_path("models/S1.yaml")
    (False, True)
    """
    return "/" in model or model.endswith((".yaml", ".yml"))


def _validate(values: dict, where: str) -> dict:
    """Check and normalise the fields of a subject; return them as a new dict."""
    for key in REQUIRED_KEYS:
        if values.get(key) is None:
            raise DataError(f"{where}: required key '{key}' is missing "
                            f"(a subject needs {', '.join(REQUIRED_KEYS)})")
    out = dict(values)
    if not isinstance(values["name"], (str, int)) or isinstance(values["name"], bool):
        raise DataError(f"{where}: 'name' must be a string, got {values['name']!r}")
    out["name"] = str(values["name"])
    if values["sex"] not in SEXES:
        raise DataError(f"{where}: 'sex' must be 'F' or 'M', got {values['sex']!r}")
    out["height"] = check_number(values["height"], "'height'", where, "m")
    lo, hi = HEIGHT_RANGE_M
    if not lo < out["height"] < hi:
        raise DataError(f"{where}: 'height' = {out['height']} m is outside ({lo}, {hi}) m; "
                        "give the height in metres (e.g. 1.75, not 175)")
    out["mass"] = check_number(values["mass"], "'mass'", where, "kg")
    lo, hi = MASS_RANGE_KG
    if not lo < out["mass"] < hi:
        raise DataError(f"{where}: 'mass' = {out['mass']} kg is outside ({lo}, {hi}) kg; "
                        "give the body mass in kilograms")
    if values.get("age") is not None:
        out["age"] = check_number(values["age"], "'age'", where, "years")
        if out["age"] < 0:
            raise DataError(f"{where}: 'age' = {out['age']} years must be >= 0")
    if values.get("model") is not None and not isinstance(values["model"], str):
        raise DataError(f"{where}: 'model' must be a parameter-set name or a path, "
                        f"got {values['model']!r}")
    return out


@dataclass(frozen=True)
class Subject:
    """One participant: anthropometry and (optionally) the muscle parameter set.

    Parameters
    ----------
    name : str
        Identifier, e.g. ``"S1"``.
    sex : str
        ``"F"`` or ``"M"``.
    height : float
        Body height, m, in (0.5, 2.5).
    mass : float
        Body mass, kg, in (10, 300).
    age : float or None
        Age, years, >= 0.
    model : str or None
        A parameter-set name (``"thesis"``) or an absolute path to a model YAML
        (:func:`load_subject` resolves relative paths against the subject file).

    Examples
    --------
    >>> Subject(name="S9", sex="M", height=1.80, mass=80.0).mass
    80.0
    """

    name: str
    sex: str
    height: float
    mass: float
    age: float | None = None
    model: str | None = None

    def __post_init__(self):
        # The same checks as the file loader, so a Subject can never be invalid.
        fields = _validate({k: getattr(self, k) for k in SUBJECT_KEYS}, f"Subject {self.name!r}")
        for key in ("name", "height", "mass", "age"):
            object.__setattr__(self, key, fields.get(key))


def load_subject(path: str | os.PathLike) -> Subject:
    """Read and validate a subject YAML file.

    A ``model`` entry that is a path (contains '/' or ends with .yaml) is
    resolved relative to the subject file's folder and stored as an absolute
    path; the file must exist.

    Parameters
    ----------
    path : str or path-like
        The subject file.

    Returns
    -------
    Subject

    Raises
    ------
    DataError
        Unknown key (naming the nearest known key), missing required key,
        ``sex`` not F/M, height/mass/age out of range, missing model file.

    Examples
    --------
    >>> s = load_subject("subjects/S1.yaml")        # doctest: +SKIP
    >>> s.height, s.mass                            # doctest: +SKIP
    (1.55, 46.0)
    """
    path = os.fspath(path)
    where = str(path)
    from nmsk_ocp.config.files import parse_yaml, read_text
    try:
        raw = parse_yaml(read_text(path, "subject"), where)
    except OSError as e:
        raise DataError(f"{where}: cannot read the subject file ({e.strerror})") from None
    if raw is None:
        raw = {}
    check_keys(raw, SUBJECT_KEYS, where)
    fields = _validate(raw, where)
    model = fields.get("model")
    if model is not None and is_model_path(model):
        resolved = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(path)), model))
        if not os.path.isfile(resolved):
            raise DataError(f"{where}: 'model' = {model!r}: no such file {resolved} "
                            "(relative paths are relative to the subject file's folder)")
        fields["model"] = resolved
    return Subject(**fields)


def save_subject(subject: Subject, path: str | os.PathLike) -> None:
    """Write a subject YAML file that :func:`load_subject` reads back equal.

    A model path is written relative to the new file's folder (so a folder of
    subjects and models can be moved together), always containing a '/' so
    that it is read back as a path and not as a parameter-set name.

    Examples
    --------
    >>> save_subject(THESIS_SUBJECTS["S3"], "/tmp/S3.yaml")   # doctest: +SKIP
    """
    path = os.fspath(path)
    d = {}
    for key in SUBJECT_KEYS:
        value = getattr(subject, key)
        if value is None:
            continue
        if key == "model" and is_model_path(value):
            folder = os.path.dirname(os.path.abspath(path))
            try:
                value = os.path.relpath(os.path.abspath(value), folder)
            except ValueError:  # different drives on Windows: keep it absolute
                value = os.path.abspath(value)
            if "/" not in value.replace(os.sep, "/"):
                value = "./" + value
            value = value.replace(os.sep, "/")
        d[key] = value
    with open(path, "w", encoding="utf-8") as f:
        # safe_dump writes floats with repr, so the round trip is exact.
        yaml.safe_dump(d, f, sort_keys=False)


#: Participants of thesis Table 3.2 (sex, age [years], height [m], mass [kg]).
THESIS_SUBJECTS = MappingProxyType({
    s.name: s for s in (
        Subject("S1", "F", 1.55, 46.0, age=30.0),
        Subject("S2", "M", 1.83, 77.0, age=30.0),
        Subject("S3", "M", 1.75, 76.0, age=27.0),
        Subject("S4", "M", 1.80, 102.0, age=24.0),
        Subject("S5", "M", 1.85, 74.0, age=25.0),
        Subject("S6", "F", 1.75, 65.0, age=24.0),
        Subject("S7", "M", 1.75, 75.0, age=23.0),
    )
})
