"""The ``nmsk import`` config: keys, defaults, paths (docs/recording.md lists every key).

A config (paths relative to the config file's folder)::

    c3d: ../nmsk_ocp/data/demo/lab/S3_lab.c3d   # the recording: EMG analogs (and markers)
    kinematics: null          # default: the markers of c3d; or a .mot/.sto/.bvh/.trc/.c3d/.csv
    mvc: [../nmsk_ocp/data/demo/lab/S3_mvc.c3d]  # MVC recordings, same channel labels
    map: ../nmsk_ocp/data/demo/lab/S3_map.yaml  # channel map (or the mapping itself)
    markerset: default        # a shipped marker set or a marker-set YAML
    subject: null             # subject YAML; without one a template is written beside the trial
    out: ../results/import_demo/S3_lab.csv.gz
    emg: {notch_hz: 50}       # see EMG_DEFAULTS
    markers: {max_gap_s: 0.1, axes: {forward: +x, up: +z}}
    deck: {source: auto}      # see DECK_DEFAULTS
    sync: {method: none}      # see SYNC_DEFAULTS

Each stage's defaults are here, and its module (:mod:`.emg`, :mod:`.markers`, :mod:`.deck_pose`,
:mod:`.sync`) imports them from here: checking a config imports no NumPy or SciPy.

Example
-------
>>> cfg = normalize_import_config({"c3d": "t.c3d", "map": "m.yaml", "out": "t.csv.gz",
...                                "emg": {"normalize": "peak"}}, "/data")
>>> cfg["c3d"], cfg["deck"]["source"]
('/data/t.c3d', 'auto')
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Mapping

from nmsk_ocp.base.errors import DataError

from ..config import check_keys, read_yaml, resolve_path
from ..config.schema import ConfigRecord

IMPORT_KEYS = ("c3d", "kinematics", "mvc", "map", "markerset", "subject", "out", "name", "csv_units",
               "emg", "markers", "deck", "sync", "figures")
#: Keys of the OpenSim-outputs form (:func:`normalize_opensim_config`): IK angles, ID moments and
#: EMG envelopes as OpenSim Storage files, with an OpenSim map (:mod:`.opensim_map`).
OPENSIM_IMPORT_KEYS = ("opensim_ik", "opensim_id", "opensim_emg", "opensim_emg_mvc", "map", "subject", "out", "name",
                       "window_s")
MARKER_KEYS = ("max_gap_s", "axes")
AXES_KEYS = ("forward", "up")
CSV_UNIT_DEFAULTS = {"markers": "mm", "analogs": "V"}

#: Defaults of the ``markers`` section and of the marker set (:mod:`.markers`).
MARKER_DEFAULTS = {
    "max_gap_s": 0.1,            # longest gap filled by the spline, s
    "axes": {"forward": "+x", "up": "+z"},   # lab axes of the model's surge (x) and up (y)
    "markerset": "default",      # a shipped marker set or a marker-set YAML
}

#: Defaults of the ``deck`` section (:mod:`.deck_pose`), and its sources.
DECK_DEFAULTS = {
    "source": "auto",            # auto | markers | log | imu | none
    "file": None,                # log CSV, IMU CSV, or a .c3d/.trc with the deck markers
    "static": None,              # a .c3d/.trc of the deck markers at the deck's neutral pose (level, origin)
    "reference_frame": None,     # without static: the frame (0-based index) taken as neutral; None: the first
    "reference_pitch_deg": 0.0,  # the deck's pitch in the reference frame, deg
    "max_residual_mm": 5.0,      # a mean fit residual above this is an error, mm
    "pitch_unit": "rad",         # log: rad | deg
    "length_unit": "m",          # log: m | mm | cm
    "ankle_offset_m": [0.0, 0.0],  # log: the ankle's deck point from the log's reference point, level deck, m
    "time_offset_s": 0.0,        # log/IMU: added to the file's time to put it on the kinematics clock, s
    "imu_channels": None,        # IMU in the analogs: {acc_x: label, acc_y: label, gyro: label}
    "acc_unit": "m/s2",          # IMU: m/s2 | g
    "gyro_unit": "rad/s",        # IMU: rad/s | deg/s
    "highpass_hz": 0.2,          # IMU: drift-removal high-pass after each integration, Hz
}
DECK_KEYS = tuple(DECK_DEFAULTS)
SOURCES = ("auto", "markers", "log", "imu", "none")

#: Defaults of the ``sync`` section (:mod:`.sync`), and its methods.
SYNC_DEFAULTS = {
    "method": "none",            # none | trigger | stomp
    "channel": None,             # trigger: the analog channel's label
    "threshold": None,           # trigger: V; None: half-way between the channel's min and max
    "edge": "rising",            # trigger: rising | falling
    "event_time_s": 0.0,         # trigger: the crossing's time on the kinematics clock, s
    "window_s": [0.0, 15.0],     # stomp: search window on both clocks, s
    "max_lag_s": 5.0,            # stomp: largest |lag| considered, s
}
SYNC_KEYS = tuple(SYNC_DEFAULTS)
METHODS = ("none", "trigger", "stomp")

#: Defaults of the ``emg`` config section (units in the key names or in docs/recording.md).
EMG_DEFAULTS = {
    "dc_removal": True,          # subtract each channel's mean before filtering
    "notch_hz": None,            # mains notch: None, 50, 60, or a list (e.g. [50, 100, 150]), Hz
    "notch_q": 30.0,             # notch quality factor (width = f0 / Q), 1
    "band_hz": [30.0, 450.0],    # band-pass edges, Hz (docs/model.md section 7)
    "band_order": 2,             # Butterworth prototype order, run forward and backward
    "lowpass_hz": 6.0,           # envelope low-pass, Hz (docs/model.md section 7)
    "lowpass_order": 2,          # one-pass order (2 = the thesis's "4th-order zero-lag")
    "normalize": "mvc",          # mvc | peak
    "mvc_window_s": 0.5,         # moving-average window of the MVC peak, s (0: the plain maximum)
    "mvc_ignore_edges_s": 0.25,  # ends of each MVC file left out of the peak search, s
    "dead_rms_v": 2.0e-7,        # RMS below which a channel is dead (disconnected), V
    "clip_min_samples": 20,      # flat-top samples at the extremes that make a channel clipped
    "mains_hz": [50.0, 60.0],    # mains frequencies checked, Hz
    "mains_ratio_max": 10.0,     # mains bin power / neighbouring bins above which it is reported
    "rest_window_s": None,       # [t0, t1] on the EMG clock for the SNR; None: the quietest window
    "snr_window_s": 0.5,         # length of the quietest window when rest_window_s is None, s
}
EMG_KEYS = tuple(EMG_DEFAULTS)
NORMALIZE = ("mvc", "peak")


def emg_config(section: dict | None, where: str = "emg") -> dict:
    """:data:`EMG_DEFAULTS` updated by ``section``, checked (keys, bands, methods).

    Examples
    --------
    >>> emg_config({"lowpass_hz": 4.0})["lowpass_hz"]
    4.0
    """
    section = dict(section or {})
    check_keys(section, EMG_KEYS, where)
    cfg = {**EMG_DEFAULTS, **section}
    band = cfg["band_hz"]
    if not (isinstance(band, (list, tuple)) and len(band) == 2 and 0 < float(band[0]) < float(band[1])):
        raise DataError(f"{where}: band_hz must be [low, high] Hz with 0 < low < high, got {band!r}")
    cfg["band_hz"] = [float(band[0]), float(band[1])]
    if cfg["normalize"] not in NORMALIZE:
        raise DataError(f"{where}: normalize must be 'mvc' or 'peak', got {cfg['normalize']!r}")
    notch_hz = cfg["notch_hz"]
    if notch_hz is not None:
        notch_hz = [notch_hz] if isinstance(notch_hz, (int, float)) else list(notch_hz)
        if not all(isinstance(f, (int, float)) and f > 0 for f in notch_hz):
            raise DataError(f"{where}: notch_hz must be a frequency in Hz or a list of them, got "
                            f"{cfg['notch_hz']!r}")
        cfg["notch_hz"] = [float(f) for f in notch_hz]
    for key in ("lowpass_hz", "notch_q", "dead_rms_v", "mains_ratio_max", "snr_window_s"):
        if not isinstance(cfg[key], (int, float)) or cfg[key] <= 0:
            raise DataError(f"{where}: {key} must be a positive number, got {cfg[key]!r}")
    for key in ("mvc_window_s", "mvc_ignore_edges_s"):
        if not isinstance(cfg[key], (int, float)) or cfg[key] < 0:
            raise DataError(f"{where}: {key} must be a number >= 0 (s), got {cfg[key]!r}")
    rw = cfg["rest_window_s"]
    if rw is not None and not (isinstance(rw, (list, tuple)) and len(rw) == 2 and rw[0] < rw[1]):
        raise DataError(f"{where}: rest_window_s must be [t0, t1] in s with t0 < t1, got {rw!r}")
    return cfg


def _check_out_and_map(out, folder, where, map_kind):
    """The trial file to write (``out``: .csv.gz or .csv) and the map (a YAML path, resolved, or
    the mapping itself) of an import config, checked in place."""
    if not str(out["out"]).endswith((".csv", ".csv.gz")):
        raise DataError(f"{where}: out '{out['out']}' must end with .csv.gz (or .csv): it is the trial file")
    if isinstance(out["map"], dict):
        out["map"] = dict(out["map"])
    elif _is_path_like(out["map"]):
        out["map"] = resolve_path(out["map"], folder)
    else:
        raise DataError(f"{where}: 'map' must be {map_kind} YAML path or the mapping itself")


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


@dataclasses.dataclass
class ImportConfig(ConfigRecord):
    """A checked ``nmsk import`` config, in one of its two forms: a lab recording (``c3d``; the keys
    :data:`IMPORT_KEYS`) or OpenSim's outputs (``opensim_ik``; :data:`OPENSIM_IMPORT_KEYS`). Every
    default is filled and every path absolute; it reads as a mapping of its form's keys
    (``cfg["emg"]["notch_hz"]``), and a key of the other form reads as None.

    Example
    -------
    >>> cfg = normalize_import_config({"c3d": "t.c3d", "map": "m.yaml", "out": "t.csv.gz",
    ...                                "emg": {"normalize": "peak"}}, "/data")
    >>> cfg.form, sorted(cfg)[:3]
    ('recording', ['c3d', 'csv_units', 'deck'])
    """

    out: str
    map: object
    subject: str | None = None
    name: str | None = None
    c3d: str | None = None
    kinematics: str | None = None
    mvc: list = dataclasses.field(default_factory=list)
    markerset: str | None = None
    csv_units: dict | None = None
    emg: dict | None = None
    markers: dict | None = None
    deck: dict | None = None
    sync: dict | None = None
    figures: bool = True
    opensim_ik: str | None = None
    opensim_id: str | None = None
    opensim_emg: str | None = None
    opensim_emg_mvc: list | None = None
    window_s: list | None = None

    @property
    def form(self) -> str:
        """``recording`` (a lab recording, c3d) or ``opensim`` (OpenSim's IK, ID and EMG files)."""
        return "opensim" if self.opensim_ik is not None else "recording"

    def __iter__(self):
        return iter(OPENSIM_IMPORT_KEYS if self.form == "opensim" else IMPORT_KEYS)

    def __len__(self):
        return len(OPENSIM_IMPORT_KEYS if self.form == "opensim" else IMPORT_KEYS)


def normalize_import_config(cfg, folder: str = ".", where: str = "import config") -> ImportConfig:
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
    if isinstance(cfg, Mapping) and any(cfg.get(k) is not None for k in ("opensim_ik", "opensim_id", "opensim_emg")):
        return normalize_opensim_config(cfg, folder, where)
    check_keys(cfg, IMPORT_KEYS, where)
    out = {"kinematics": None, "subject": None, "name": None, **cfg}
    for key in ("c3d", "map", "out"):
        if not out.get(key):
            raise DataError(f"{where}: '{key}' is missing; an import needs c3d (the recording), map (the "
                            "channel map) and out (the trial .csv.gz to write)")
    _resolve_paths(out, ("c3d", "kinematics", "subject", "out"), folder, where)
    _check_out_and_map(out, folder, where, "a channel-map")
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
    return ImportConfig(**out)


def normalize_opensim_config(cfg, folder: str = ".", where: str = "import config") -> ImportConfig:
    """The OpenSim-outputs form of an import config, checked, its paths resolved against ``folder``.

    Keys: ``opensim_ik`` (the IK ``.mot``/``.sto``, required), ``opensim_emg`` (the EMG
    envelopes ``.sto``/``.mot``, required: a trial needs the seven muscles' excitations),
    ``opensim_id`` (the ID moments ``.sto``, optional: then the trial's torques are these measured
    moments), ``map`` (an OpenSim map YAML or the mapping, :mod:`.opensim_map`), ``out`` (the
    trial ``.csv.gz``), ``subject``, ``name``, ``window_s`` (``[t0, t1]`` s on the IK clock:
    only that part is imported), ``opensim_emg_mvc`` (envelope files of MVC trials, the same
    channels: each channel is divided by its peak over them).

    Example
    -------
    >>> cfg = normalize_opensim_config({"opensim_ik": "ik.mot", "opensim_emg": "emg.sto",
    ...                                 "map": "map.yaml", "out": "walk.csv.gz"}, "/lab")
    >>> cfg["opensim_ik"], cfg["opensim_id"], cfg["window_s"]
    ('/lab/ik.mot', None, None)
    """
    if cfg.get("c3d"):
        raise DataError(f"{where}: give either c3d (a lab recording) or opensim_ik (OpenSim's outputs), not both")
    check_keys(cfg, OPENSIM_IMPORT_KEYS, where)
    out = {"opensim_id": None, "subject": None, "name": None, "window_s": None, **cfg}
    for key, what in (("opensim_ik", "the OpenSim IK angles (.mot/.sto)"),
                      ("opensim_emg", "the EMG envelopes (.sto/.mot): a trial needs the seven muscles' excitations"),
                      ("map", "the OpenSim map (which column is which joint and muscle, with its sign)"),
                      ("out", "the trial .csv.gz to write")):
        if not out.get(key):
            raise DataError(f"{where}: '{key}' is missing: {what}")
    _resolve_paths(out, ("opensim_ik", "opensim_id", "opensim_emg", "subject", "out"), folder, where)
    mvc = out.get("opensim_emg_mvc") or []
    if _is_path_like(mvc):
        mvc = [mvc]
    if not isinstance(mvc, (list, tuple)) or not all(_is_path_like(p) for p in mvc):
        raise DataError(f"{where}: opensim_emg_mvc must be a list of MVC envelope files, got {mvc!r}")
    out["opensim_emg_mvc"] = [resolve_path(p, folder) for p in mvc]
    _check_out_and_map(out, folder, where, "an OpenSim map")
    w = out["window_s"]
    if w is not None:
        if not (isinstance(w, (list, tuple)) and len(w) == 2
                and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in w) and w[0] < w[1]):
            raise DataError(f"{where}: window_s must be [t0, t1] in s with t0 < t1, got {w!r}")
        out["window_s"] = [float(w[0]), float(w[1])]
    return ImportConfig(**out)


def load_import_config(path) -> ImportConfig:
    """Read and normalize an import config YAML (paths relative to its folder).

    Examples
    --------
    >>> cfg = load_import_config("configs/import_demo.yaml")    # doctest: +SKIP
    >>> os.path.basename(cfg["out"])                            # doctest: +SKIP
    'S3_lab.csv.gz'
    """
    path = os.fspath(path)
    return normalize_import_config(read_yaml(path, "import config"), os.path.dirname(os.path.abspath(path)), path)


def resolved_config(cfg: ImportConfig, **options):
    """``(trial file, YAML mapping)`` of a checked import config: its form's keys, defaults filled
    and paths absolute (``nmsk import`` writes it beside the trial as ``<trial>.import.yaml``).

    Examples
    --------
    >>> cfg = normalize_import_config({"c3d": "t.c3d", "map": "m.yaml", "out": "t.csv.gz",
    ...                                "emg": {"normalize": "peak"}}, "/data")
    >>> resolved_config(cfg)[1]["sync"]["method"]
    'none'
    """
    return cfg["out"], cfg.to_yaml()
