"""The OpenSim map: which column of OpenSim's outputs is which joint and muscle, with its sign.

OpenSim's IK, ID and EMG-envelope files name their columns after the OpenSim model's
coordinates (``knee_angle_r``), generalized forces (``knee_angle_r_moment``) and the lab's EMG
channels. A map YAML says which is which, in the model's conventions (docs/model.md section 0:
ankle + dorsiflexion, knee 0 at full extension and negative in flexion, hip + flexion; a
positive torque turns the joint toward its positive angle)::

    coordinates:              # joint -> IK column; a leading minus flips the sign
      ankle: ankle_angle_r
      knee: knee_angle_r      # gait2354, gait2392, gait10dof18musc: negative in flexion, as ours
      hip: hip_flexion_r
    moments:                  # joint -> ID column(s), N m; a list is summed (right + left)
      ankle: ankle_angle_r_moment
      knee: knee_angle_r_moment
      hip: hip_flexion_r_moment
    legs: 1                   # how many legs the moment columns stand for (1: one leg's, as above)
    emg:                      # muscle -> envelope channel, or a list of channels averaged
      GLU: gluteus
      RF: rectus_femoris
      VAS: vastus
      BF: [hamstrings, biceps_femoris]
      TA: tibialis_anterior
      GAS: gastrocnemius
      SOL: soleus
    emg_scale: {GLU: 1.0}     # per muscle (or one number): file value x scale = fraction of MVC

An OpenSim generalized force acts in the direction of its coordinate, so a moment column takes
the sign of its coordinate: ``knee: -knee_angle_r`` (a Rajagopal knee, positive in flexion)
goes with ``knee: -knee_angle_r_moment``. The map checks that the two signs agree.

Example
-------
>>> m = opensim_map_from_dict({"coordinates": {"ankle": "ankle_angle_r", "knee": "-knee_angle_r",
...                                            "hip": "hip_flexion_r"},
...                            "emg": {k: k.lower() for k in ("GLU", "RF", "VAS", "BF", "TA", "GAS", "SOL")}})
>>> m.coordinates["knee"], m.emg["BF"], m.emg_scale["TA"]
(('knee_angle_r', -1.0), ('bf',), 1.0)
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np

from nmsk_ocp.base.errors import DataError
from nmsk_ocp.base.names import JOINTS, MUSCLES

from ..config import check_keys, read_yaml
from .channel_map import require_label

OPENSIM_MAP_KEYS = ("coordinates", "moments", "legs", "emg", "emg_scale")


@dataclass(frozen=True)
class OpenSimMap:
    """A validated OpenSim map.

    Attributes
    ----------
    coordinates : dict[str, (str, float)]
        Joint (names.JOINTS) -> (IK column, sign +-1).
    moments : dict[str, tuple of (str, float)]
        Joint -> the ID columns summed, each with its sign; empty: no moments mapped.
    legs : int or None
        How many legs the moment columns stand for (1 or 2); None without moments.
    emg : dict[str, tuple of str]
        Muscle (names.MUSCLES) -> the envelope channels averaged.
    emg_scale : dict[str, float]
        Muscle -> factor from the file's values to fractions of the MVC peak (1 = MVC).
    source : str
        The YAML file, or a description.
    """

    coordinates: dict
    emg: dict
    moments: dict = field(default_factory=dict)
    legs: int | None = None
    emg_scale: dict = field(default_factory=dict)
    source: str = "OpenSim map"

    def describe(self, joint: str, kind: str = "coordinates") -> str:
        """The map's entry of ``joint`` as written (``'-knee_angle_r'``).

        Example
        -------
        >>> OpenSimMap({"knee": ("knee_angle_r", -1.0)}, {}).describe("knee")
        '-knee_angle_r'
        """
        entries = [self.coordinates[joint]] if kind == "coordinates" else list(self.moments[joint])
        return " + ".join(("-" if s < 0 else "") + lab for lab, s in entries)


def parse_signed(value, where: str) -> tuple[str, float]:
    """A column entry ``'knee_angle_r'`` or ``'-knee_angle_r'`` -> (label, sign).

    Example
    -------
    >>> parse_signed("-knee_angle_r", "map: coordinates.knee")
    ('knee_angle_r', -1.0)
    """
    if not isinstance(value, str) or not value.strip().lstrip("+-").strip():
        raise DataError(f"{where}: expected a column label (text, a leading minus flips the sign), got {value!r}")
    text = value.strip()
    sign = -1.0 if text.startswith("-") else 1.0
    return text.lstrip("+-").strip(), sign


def _joint_section(d, where: str, signed_list: bool) -> dict:
    check_keys(d, JOINTS, where)
    missing = [j for j in JOINTS if j not in d]
    if missing:
        raise DataError(f"{where}: joint(s) {', '.join(missing)} are not mapped; map each of {', '.join(JOINTS)} "
                        "to its column (a leading minus flips the sign)")
    out = {}
    for j in JOINTS:
        v = d[j]
        if signed_list:
            items = v if isinstance(v, (list, tuple)) else [v]
            if not items:
                raise DataError(f"{where}.{j}: an empty list; give a column or a list of columns to sum")
            out[j] = tuple(parse_signed(x, f"{where}.{j}") for x in items)
        else:
            if isinstance(v, (list, tuple)):
                raise DataError(f"{where}.{j}: one IK column per joint, got a list {v!r}")
            out[j] = parse_signed(v, f"{where}.{j}")
    return out


def opensim_map_from_dict(d: dict, where: str = "OpenSim map") -> OpenSimMap:
    """Validate an OpenSim map mapping (the YAML as a dict) into an :class:`OpenSimMap`.

    Raises
    ------
    DataError
        Unknown key (the nearest known one named), a joint or muscle not mapped, ``moments``
        without ``legs``, ``legs`` not 1 or 2, a knee moment whose sign disagrees with the knee
        coordinate's, an ``emg_scale`` that is not a positive number.

    Example
    -------
    >>> opensim_map_from_dict({"coordinates": {"ankle": "a"}})           # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    nmsk_ocp.base.errors.DataError: OpenSim map: coordinates: joint(s) knee, hip are not mapped...
    """
    check_keys(d, OPENSIM_MAP_KEYS, where)
    if not d.get("coordinates"):
        raise DataError(f"{where}: 'coordinates' is missing: map ankle, knee and hip to the IK columns "
                        "(e.g. ankle: ankle_angle_r, knee: knee_angle_r, hip: hip_flexion_r)")
    coords = _joint_section(d["coordinates"], f"{where}: coordinates", False)
    moments = {}
    legs = None
    if d.get("moments"):
        moments = _joint_section(d["moments"], f"{where}: moments", True)
        if d.get("legs") is None:
            raise DataError(f"{where}: 'legs' is missing: say how many legs the moment columns stand for "
                            "(legs: 1 for one leg's moments, as OpenSim's inverse dynamics writes "
                            "knee_angle_r_moment; legs: 2 when they are both legs' sum)")
        for j in JOINTS:
            c_label, c_sign = coords[j]
            for lab, sgn in moments[j]:
                if lab.startswith(c_label) and sgn != c_sign:
                    raise DataError(f"{where}: moments.{j} '{'-' if sgn < 0 else ''}{lab}' and coordinates.{j} "
                                    f"'{'-' if c_sign < 0 else ''}{c_label}' have opposite signs; an OpenSim "
                                    "generalized force acts along its coordinate, so flip both or neither")
    if d.get("legs") is not None:
        legs = d["legs"]
        if legs not in (1, 2) or isinstance(legs, bool):
            raise DataError(f"{where}: legs must be 1 or 2 (how many legs the moment columns stand for), "
                            f"got {legs!r}")
    emg = d.get("emg")
    if not emg:
        raise DataError(f"{where}: 'emg' is missing: map each muscle ({', '.join(MUSCLES)}) to an envelope "
                        "channel or a list of channels to average")
    check_keys(emg, MUSCLES, f"{where}: emg")
    missing = [m for m in MUSCLES if m not in emg]
    if missing:
        raise DataError(f"{where}: emg: muscle(s) {', '.join(missing)} are not mapped; a trial needs all seven "
                        f"({', '.join(MUSCLES)}): map each to its envelope channel(s)")
    out_emg = {}
    for m in MUSCLES:
        items = emg[m] if isinstance(emg[m], (list, tuple)) else [emg[m]]
        labels = []
        for x in items:
            if not isinstance(x, str) or not x.strip() or x.strip().startswith("-"):
                raise DataError(f"{where}: emg.{m}: expected a channel label or a list of them (no sign: an "
                                f"envelope is not negative), got {emg[m]!r}")
            labels.append(x.strip())
        out_emg[m] = tuple(labels)
    scale = d.get("emg_scale", 1.0)
    if isinstance(scale, (int, float)) and not isinstance(scale, bool):
        scale = {m: scale for m in MUSCLES}
    check_keys(scale, MUSCLES, f"{where}: emg_scale")
    out_scale = {}
    for m in MUSCLES:
        v = scale.get(m, 1.0)
        if not isinstance(v, (int, float)) or isinstance(v, bool) or not v > 0:
            raise DataError(f"{where}: emg_scale.{m} must be a positive number (file value x scale = fraction "
                            f"of the MVC peak), got {v!r}")
        out_scale[m] = float(v)
    return OpenSimMap(coords, out_emg, moments, legs, out_scale, where)


def load_opensim_map(path) -> OpenSimMap:
    """Read and validate an OpenSim map YAML file.

    Example
    -------
    >>> m = load_opensim_map("tests/data/opensim/moco_map.yaml")     # doctest: +SKIP
    >>> m.coordinates["knee"]                                         # doctest: +SKIP
    ('knee_angle_r', -1.0)
    """
    path = os.fspath(path)
    return opensim_map_from_dict(read_yaml(path, "OpenSim map"), path)


def mapped_column(labels, data, entries, where: str, role: str) -> np.ndarray:
    """The sum of ``sign * column`` over ``entries`` [(label, sign), ...] of a Storage table (a
    label also finds its OpenSim 4 path column, :func:`column_index`).

    Parameters
    ----------
    labels : list of str
        The file's labels (``labels[0]`` is ``time``).
    data : ndarray (N, ncols)
    entries : sequence of (str, float)
    where : str
        The file, for the message.
    role : str
        What the column is for (``"coordinates.knee in map.yaml"``), for the message.

    Example
    -------
    >>> mapped_column(["time", "a", "b"], np.array([[0.0, 1.0, 2.0]]), [("a", 1.0), ("b", -1.0)],
    ...               "id.sto", "moments.knee").tolist()
    [-1.0]
    """
    total = np.zeros(np.asarray(data).shape[0])
    for lab, sign in entries:
        k = column_index(lab, labels)
        if k is None:
            require_label(lab, labels, "column", where, role)
        total = total + sign * np.asarray(data)[:, k]
    return total


def column_index(label: str, labels) -> int | None:
    """The index of ``label`` in ``labels``: the label itself, or the one OpenSim 4 path whose
    coordinate is ``label`` (``/jointset/knee_r/knee_angle_r/value`` for ``knee_angle_r``);
    None when there is none or more than one.

    Example
    -------
    >>> column_index("knee_angle_r", ["time", "/jointset/knee_r/knee_angle_r/value",
    ...                               "/jointset/knee_r/knee_angle_r/speed"])
    1
    """
    labels = list(labels)
    if label in labels:
        return labels.index(label)
    hits = []
    for i, lab in enumerate(labels):
        parts = [p for p in str(lab).split("/") if p]
        if len(parts) >= 2 and parts[-1] == "value" and parts[-2] == label:
            hits.append(i)
    return hits[0] if len(hits) == 1 else None
