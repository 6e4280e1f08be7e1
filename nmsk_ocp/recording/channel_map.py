"""The channel map: which analog channel is which muscle, which point is which marker.

A map YAML names the lab's labels::

    emg:                      # the model's seven muscles -> analog channel labels (all seven)
      GLU: "Sensor 1.EMG1"
      RF: "Sensor 2.EMG2"
      VAS: "Sensor 3.EMG3"
      BF: "Sensor 4.EMG4"
      TA: "Sensor 5.EMG5"
      GAS: "Sensor 6.EMG6"
      SOL: "Sensor 7.EMG7"
    markers:                  # optional: marker-set names -> point labels (default: the same name)
      RKNE: "S3:RKNE"
    deck_markers: [DECK1, DECK2, DECK3, DECK4]   # optional: point labels of the deck's markers

Every label is checked against the file it is used on: a label that is not
there is a :class:`~nmsk_ocp.base.errors.DataError` naming the label, the labels
the file has, and the nearest match.

Example
-------
>>> m = channel_map_from_dict({"emg": {k: f"EMG{i + 1}" for i, k in
...     enumerate(["GLU", "RF", "VAS", "BF", "TA", "GAS", "SOL"])}})
>>> m.emg["VAS"]
'EMG3'
"""

from __future__ import annotations

import difflib
import os
from dataclasses import dataclass, field

from nmsk_ocp.base.errors import DataError
from nmsk_ocp.base.names import MUSCLES

from ..config import check_keys, read_yaml

MAP_KEYS = ("emg", "markers", "deck_markers")


@dataclass(frozen=True)
class ChannelMap:
    """A validated channel map.

    Attributes
    ----------
    emg : dict[str, str]
        Muscle (names.MUSCLES) -> analog channel label, all seven.
    markers : dict[str, str]
        Marker-set name -> point label; names not listed map to themselves.
    deck_markers : tuple of str or None
        Point labels of the deck markers (None: the marker set's ``deck`` names).
    source : str
        The YAML file, or a description.
    """

    emg: dict
    markers: dict = field(default_factory=dict)
    deck_markers: tuple | None = None
    source: str = "channel map"

    def point_label(self, name: str) -> str:
        """The file's label of marker-set name ``name``.

        Examples
        --------
        >>> ChannelMap({}, {"RKNE": "S3:RKNE"}).point_label("RKNE")
        'S3:RKNE'
        """
        return self.markers.get(name, name)


def nearest_label(label: str, labels) -> str:
    """The closest label of ``labels`` to ``label`` (case-insensitive; a subject prefix such as
    ``'S3:'`` is also tried without), or ``''``.

    Examples
    --------
    >>> nearest_label("Delt_ant.EMG", ["Delt_ant.EMG1", "Biceps.EMG4"])
    'Delt_ant.EMG1'
    >>> nearest_label("RASI", ["Daphnee:PSISr", "Daphnee:ASISr"])
    'Daphnee:ASISr'
    """
    target = str(label).lower()

    def score(lab):
        low = lab.lower()
        return max(difflib.SequenceMatcher(None, target, low).ratio(),
                   difflib.SequenceMatcher(None, target, low.rsplit(":", 1)[-1]).ratio())

    labels = list(labels)
    return max(labels, key=score) if labels else ""


def require_label(label: str, labels, what: str, where: str, role: str = "") -> None:
    """Raise a :class:`DataError` if ``label`` is not in ``labels``, naming the nearest one.

    Parameters
    ----------
    label : str
        The label the map asks for.
    labels : iterable of str
        What the file has.
    what : str
        ``'analog channel'`` or ``'marker'``.
    where : str
        The file.
    role : str
        What the label is for (``"emg.VAS in S3_map.yaml"``), for the message.

    Examples
    --------
    >>> require_label("EMG1", ["EMG1", "EMG2"], "analog channel", "t.c3d")
    """
    labels = list(labels)
    if label in labels:
        return
    near = nearest_label(label, labels)
    shown = ", ".join(f"'{x}'" for x in labels) if labels else "none"
    hint = f"; nearest match '{near}'" if near else ""
    raise DataError(f"{where}: no {what} '{label}'{' (' + role + ')' if role else ''}{hint}. "
                    f"The file's {what}s: {shown}")


def channel_map_from_dict(d: dict, where: str = "channel map") -> ChannelMap:
    """Validate a map mapping (the YAML as a dict) into a :class:`ChannelMap`.

    Raises
    ------
    DataError
        Unknown key (with the nearest known one), a muscle missing from
        ``emg``, a label that is not a non-empty string, one channel mapped to
        two muscles, fewer than three deck markers.

    Examples
    --------
    >>> channel_map_from_dict({"emg": {"GLU": "A"}})                 # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    nmsk_ocp.base.errors.DataError: channel map: emg: muscle(s) RF, VAS, BF, TA, GAS, SOL are not mapped...
    """
    check_keys(d, MAP_KEYS, where)
    emg = d.get("emg")
    if emg is None:
        raise DataError(f"{where}: 'emg' is missing: map each muscle ({', '.join(MUSCLES)}) to an analog "
                        "channel label")
    check_keys(emg, MUSCLES, f"{where}: emg")
    missing = [m for m in MUSCLES if m not in emg]
    if missing:
        raise DataError(f"{where}: emg: muscle(s) {', '.join(missing)} are not mapped; a trial needs all "
                        f"seven ({', '.join(MUSCLES)}): map each to its analog channel label")
    out_emg = {}
    for m in MUSCLES:
        lab = emg[m]
        if not isinstance(lab, (str, int)) or isinstance(lab, bool) or str(lab).strip() == "":
            raise DataError(f"{where}: emg.{m} must be an analog channel label (text), got {lab!r}")
        out_emg[m] = str(lab).strip()
    by_label = {}
    for m, lab in out_emg.items():
        if lab in by_label:
            raise DataError(f"{where}: emg.{by_label[lab]} and emg.{m} both map to '{lab}'; each muscle "
                            "needs its own channel")
        by_label[lab] = m
    markers = d.get("markers") or {}
    if not isinstance(markers, dict):
        raise DataError(f"{where}: 'markers' must map marker-set names to point labels, got "
                        f"{type(markers).__name__}")
    markers = {str(k): str(v).strip() for k, v in markers.items()}
    deck = d.get("deck_markers")
    if deck is not None:
        if not isinstance(deck, (list, tuple)) or not all(isinstance(x, (str, int)) for x in deck):
            raise DataError(f"{where}: 'deck_markers' must be a list of point labels")
        deck = tuple(str(x).strip() for x in deck)
        if len(deck) < 3:
            raise DataError(f"{where}: 'deck_markers' lists {len(deck)} marker(s); a rigid-body fit of the "
                            "deck needs three or more (not on one line)")
    return ChannelMap(out_emg, markers, deck, where)


def load_channel_map(path) -> ChannelMap:
    """Read and validate a channel-map YAML file.

    Examples
    --------
    >>> m = load_channel_map("nmsk_ocp/data/demo/lab/S3_map.yaml")  # doctest: +SKIP
    >>> m.emg["GLU"]                                                 # doctest: +SKIP
    'EMG1 GLU'
    """
    path = os.fspath(path)
    return channel_map_from_dict(read_yaml(path, "channel map"), path)


def check_emg_labels(cmap: ChannelMap, analog_labels, where: str) -> None:
    """Every mapped EMG channel must be among ``analog_labels`` of file ``where``.

    Examples
    --------
    >>> check_emg_labels(cmap, rec.analogs, rec.path)               # doctest: +SKIP
    """
    for m, lab in cmap.emg.items():
        require_label(lab, analog_labels, "analog channel", where, f"emg.{m} in {cmap.source}")
