"""The ``nmsk import`` config: keys, defaults, paths (docs/recording.md lists every key).

A config (paths relative to the config file's folder)::

    c3d: ../nmsk_ocp/data/demo/lab/S3_lab.c3d   # the recording: EMG analogs (and markers)
    kinematics: null          # default: the markers of c3d; or a .mot/.sto/.bvh/.trc/.c3d/.csv
    mvc: [../nmsk_ocp/data/demo/lab/S3_mvc.c3d]  # MVC recordings, same channel labels
    map: ../nmsk_ocp/data/demo/lab/S3_map.yaml  # channel map (or the mapping itself)
    markerset: default        # a shipped marker set or a marker-set YAML
    subject: null             # subject YAML; without one a template is written beside the trial
    out: ../results/import_demo/S3_lab.csv.gz
    emg: {notch_hz: 50}       # see nmsk_ocp.recording.emg.EMG_DEFAULTS
    markers: {max_gap_s: 0.1, axes: {forward: +x, up: +z}}
    deck: {source: auto}      # see nmsk_ocp.recording.deck_pose.DECK_DEFAULTS
    sync: {method: none}      # see nmsk_ocp.recording.sync.SYNC_DEFAULTS

Example
-------
>>> cfg = normalize_import_config({"c3d": "t.c3d", "map": "m.yaml", "out": "t.csv.gz",
...                                "emg": {"normalize": "peak"}}, "/data")
>>> cfg["c3d"], cfg["deck"]["source"]
('/data/t.c3d', 'auto')
"""

from __future__ import annotations

import os

from ..config import check_keys, read_yaml, resolve_path
from ..errors import DataError
from .deck_pose import DECK_DEFAULTS, DECK_KEYS, SOURCES
from .emg import emg_config
from .markers import MARKER_DEFAULTS
from .sync import METHODS, SYNC_DEFAULTS, SYNC_KEYS

IMPORT_KEYS = ("c3d", "kinematics", "mvc", "map", "markerset", "subject", "out", "name", "csv_units",
               "emg", "markers", "deck", "sync", "figures")
MARKER_KEYS = ("max_gap_s", "axes")
AXES_KEYS = ("forward", "up")
CSV_UNIT_DEFAULTS = {"markers": "mm", "analogs": "V"}


def _is_path_like(value) -> bool:
    return isinstance(value, (str, os.PathLike))


def _resolve_paths(section: dict, keys, folder: str, where: str, prefix: str = "") -> None:
    """Resolve the file paths ``section[key]`` given (not None) against ``folder``, in place
    (``prefix`` names the section in errors: ``'deck.'``)."""
    for key in keys:
        if section.get(key) is not None:
            if not _is_path_like(section[key]):
                raise DataError(f"{where}: '{prefix}{key}' must be a file path, got {section[key]!r}")
            section[key] = resolve_path(section[key], folder)


def _section(out: dict, name: str, keys, defaults: dict, where: str, choice: tuple | None = None) -> dict:
    """The mapping ``out[name]`` (absent or null: empty), its keys checked, over ``defaults``;
    ``choice = (key, allowed)`` also checks one of its values."""
    section = dict(out.get(name) or {})
    check_keys(section, keys, f"{where}: {name}")
    section = {**defaults, **section}
    if choice is not None and section[choice[0]] not in choice[1]:
        raise DataError(f"{where}: {name}.{choice[0]} must be one of {', '.join(choice[1])}, "
                        f"got {section[choice[0]]!r}")
    return section


def normalize_import_config(cfg: dict, folder: str = ".", where: str = "import config") -> dict:
    """Check the keys, resolve the paths against ``folder``, fill the defaults; a new dict.

    Raises
    ------
    DataError
        Unknown key (nearest known one named), a missing ``c3d``/``map``/``out``,
        ``normalize: mvc`` without MVC recordings, a bad value.

    Examples
    --------
    >>> normalize_import_config({"c3d": "t.c3d", "map": "m.yaml", "out": "t.csv.gz", "mvc": "mvc.c3d"},
    ...                         "/lab")["mvc"]
    ['/lab/mvc.c3d']
    """
    check_keys(cfg, IMPORT_KEYS, where)
    out = {"kinematics": None, "subject": None, "name": None, **cfg}
    for key in ("c3d", "map", "out"):
        if not out.get(key):
            raise DataError(f"{where}: '{key}' is missing; an import needs c3d (the recording), map (the "
                            "channel map) and out (the trial .csv.gz to write)")
    _resolve_paths(out, ("c3d", "kinematics", "subject", "out"), folder, where)
    if not str(out["out"]).endswith((".csv", ".csv.gz")):
        raise DataError(f"{where}: out '{out['out']}' must end with .csv.gz (or .csv): it is the trial file")
    if isinstance(out["map"], dict):
        out["map"] = dict(out["map"])
    elif _is_path_like(out["map"]):
        out["map"] = resolve_path(out["map"], folder)
    else:
        raise DataError(f"{where}: 'map' must be a channel-map YAML path or the mapping itself")
    mvc = out.get("mvc") or []
    if _is_path_like(mvc):
        mvc = [mvc]
    out["mvc"] = [resolve_path(p, folder) for p in mvc]
    ms = out.get("markerset") or MARKER_DEFAULTS["markerset"]
    if "/" in str(ms) or str(ms).endswith((".yaml", ".yml")):
        ms = resolve_path(ms, folder)
    out["markerset"] = ms
    out["csv_units"] = _section(out, "csv_units", tuple(CSV_UNIT_DEFAULTS), CSV_UNIT_DEFAULTS, where)

    emg = dict(out.get("emg") or {})
    given_normalize = "normalize" in emg
    out["emg"] = emg_config(emg, f"{where}: emg")
    if not given_normalize:
        if not out["mvc"]:
            raise DataError(f"{where}: no MVC recordings (mvc: [...]) to normalize the EMG by; give them, or "
                            "set emg.normalize: peak to divide each channel by its own peak in this trial "
                            "(envelopes are then not comparable across trials or muscles)")
        out["emg"]["normalize"] = "mvc"
    if out["emg"]["normalize"] == "mvc" and not out["mvc"]:
        raise DataError(f"{where}: emg.normalize is 'mvc' but no MVC recordings are given (mvc: [...])")

    mk = dict(out.get("markers") or {})
    check_keys(mk, MARKER_KEYS, f"{where}: markers")
    axes = dict(mk.get("axes") or {})
    check_keys(axes, AXES_KEYS, f"{where}: markers.axes")
    mk["axes"] = {**MARKER_DEFAULTS["axes"], **axes}
    mk["max_gap_s"] = float(mk.get("max_gap_s", MARKER_DEFAULTS["max_gap_s"]))
    if mk["max_gap_s"] < 0:
        raise DataError(f"{where}: markers.max_gap_s must be >= 0 s")
    out["markers"] = mk

    deck = _section(out, "deck", DECK_KEYS, DECK_DEFAULTS, where, ("source", SOURCES))
    _resolve_paths(deck, ("file", "static"), folder, where, "deck.")
    if deck["source"] == "log" and not deck["file"]:
        raise DataError(f"{where}: deck.source 'log' needs deck.file (the motion-base log CSV)")
    if deck["source"] == "imu" and not (deck["file"] or deck["imu_channels"]):
        raise DataError(f"{where}: deck.source 'imu' needs deck.file (an IMU CSV) or deck.imu_channels")
    out["deck"] = deck

    out["sync"] = _section(out, "sync", SYNC_KEYS, SYNC_DEFAULTS, where, ("method", METHODS))
    out["figures"] = bool(out.get("figures", True))
    return out


def load_import_config(path) -> dict:
    """Read and normalize an import config YAML (paths relative to its folder).

    Examples
    --------
    >>> cfg = load_import_config("configs/import_demo.yaml")    # doctest: +SKIP
    >>> os.path.basename(cfg["out"])                            # doctest: +SKIP
    'S3_lab.csv.gz'
    """
    path = os.fspath(path)
    return normalize_import_config(read_yaml(path, "import config"), os.path.dirname(os.path.abspath(path)), path)
