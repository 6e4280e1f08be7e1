"""Markers to sagittal segment and joint angles (docs/model.md section 0).

The steps:

1. :func:`load_markerset` -- the marker-set YAML (shipped default:
   ``nmsk_ocp/data/markersets/default.yaml``: ``RASI RPSI RGTR RKNE RANK RHEE
   RMT5 RACR`` and the deck's ``DECK1..DECKn``).
2. :func:`fill_gaps` -- a gap of at most ``max_gap_s`` (default 0.1 s) inside
   the recording is filled by a cubic spline through the samples around it;
   a longer gap is a :class:`~nmsk_ocp.base.errors.DataError` naming the marker,
   the frame and the time. Gaps at the start or end cannot be filled without
   extrapolating: they shorten the usable span, and the report says so. A
   marker that never appears is an error.
3. :func:`to_model_frame` -- lab axes to the model's: ``x`` forward (surge),
   ``y`` up (heave), ``z = x cross y`` (lateral); the sagittal plane is the
   deck's x-y plane, so the projection keeps ``x`` and ``y``.
4. :func:`segment_angles` -- shank RANK->RKNE, thigh RKNE->RGTR, HAT
   RGTR->RACR, from the vertical, forward tilt positive, rad.
5. :func:`joint_angles` -- ``ankle = shank - pitch``, ``knee = thigh - shank``,
   ``hip = hat - thigh``, degrees; the foot (RHEE->RMT5) stands on the deck and
   :func:`foot_angle` checks that it stays there.
6. :func:`segment_distances` -- how much the distance of two markers on one
   bone varies (skin motion).

Example
-------
>>> import numpy as np
>>> ms = load_markerset("default")
>>> ms.segments["thigh"]
('RKNE', 'RGTR')
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.interpolate import CubicSpline

from nmsk_ocp.base.errors import DataError
from nmsk_ocp.base.names import SEGMENTS

from ..config import check_keys, read_yaml
from .config import MARKER_DEFAULTS

MARKERSET_KEYS = ("name", "markers", "segments", "foot", "ankle", "deck", "distances")
_DATA = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "data", "markersets")


@dataclass(frozen=True)
class MarkerSet:
    """Which markers the import uses and what for.

    Attributes
    ----------
    name : str
    markers : tuple of str
        Every body marker of the set (all must be in the recording).
    segments : dict[str, (str, str)]
        ``shank``, ``thigh``, ``hat`` -> (lower, upper) marker.
    foot : (str, str)
        Heel, toe.
    ankle : str
        The marker whose deck point carries the ankle.
    deck : tuple of str or str
        Deck markers, or a pattern ``"DECK*"`` (``DECK`` + a number).
    distances : tuple of (str, str)
        Marker pairs on one bone, for the skin-motion report.
    source : str
    """

    name: str
    markers: tuple
    segments: dict
    foot: tuple
    ankle: str
    deck: tuple | str
    distances: tuple = ()
    source: str = ""

    def deck_labels(self, labels) -> list:
        """The deck markers among the file's ``labels`` (expanding a ``"DECK*"`` pattern).

        Examples
        --------
        >>> load_markerset().deck_labels(["DECK2", "RKNE", "DECK1", "DECK10"])
        ['DECK1', 'DECK2', 'DECK10']
        """
        if isinstance(self.deck, str) and self.deck.endswith("*"):
            rx = re.compile(re.escape(self.deck[:-1]) + r"(\d+)$")
            found = [(int(m.group(1)), lab) for lab in labels if (m := rx.match(lab))]
            return [lab for _, lab in sorted(found)]
        return list(self.deck)


def load_markerset(name_or_path="default") -> MarkerSet:
    """Read a marker-set YAML (a shipped name such as ``'default'``, or a path).

    Examples
    --------
    >>> load_markerset("default").markers[:3]
    ('RASI', 'RPSI', 'RGTR')
    """
    name_or_path = os.fspath(name_or_path)
    if os.sep not in name_or_path and "/" not in name_or_path and not name_or_path.endswith((".yaml", ".yml")):
        path = os.path.join(_DATA, name_or_path + ".yaml")
        if not os.path.isfile(path):
            shipped = sorted(f[:-5] for f in os.listdir(_DATA) if f.endswith(".yaml"))
            raise DataError(f"marker set '{name_or_path}' is not shipped (shipped: {', '.join(shipped)}); "
                            "give a marker-set YAML path")
    else:
        path = name_or_path
    d = read_yaml(path, "marker set")
    check_keys(d, MARKERSET_KEYS, path)
    for key in ("markers", "segments", "ankle", "deck"):
        if key not in d:
            raise DataError(f"{path}: '{key}' is missing (a marker set needs markers, segments, ankle, deck)")
    markers = tuple(str(m) for m in d["markers"])
    check_keys(d["segments"], SEGMENTS, f"{path}: segments")
    segs = {}
    for s in SEGMENTS:
        pair = d["segments"].get(s)
        if not (isinstance(pair, (list, tuple)) and len(pair) == 2):
            raise DataError(f"{path}: segments.{s} must be [lower, upper] marker names")
        segs[s] = (str(pair[0]), str(pair[1]))
    foot = tuple(str(m) for m in d.get("foot") or ())
    if foot and len(foot) != 2:
        raise DataError(f"{path}: foot must be [heel, toe]")
    used = [m for pair in segs.values() for m in pair] + list(foot) + [str(d["ankle"])]
    for pair in d.get("distances") or ():
        used += [str(m) for m in pair]
    unknown = [m for m in used if m not in markers]
    if unknown:
        raise DataError(f"{path}: marker(s) {', '.join(sorted(set(unknown)))} are used but not listed in "
                        "'markers'")
    deck = d["deck"]
    deck = str(deck) if isinstance(deck, str) else tuple(str(m) for m in deck)
    dist = tuple((str(a), str(b)) for a, b in (d.get("distances") or ()))
    return MarkerSet(str(d.get("name", os.path.basename(path))), markers, segs, foot, str(d["ankle"]), deck,
                     dist, path)


# ---------------------------------------------------------------------------- gaps


@dataclass(frozen=True)
class Gap:
    """A run of missing frames of one marker.

    Attributes
    ----------
    marker : str
    start, stop : int
        Frame indices ``[start, stop)`` in the recording.
    kind : str
        ``'interior'`` (filled by the spline) or ``'start'`` / ``'end'`` (cut).
    time : float
        Time of the first missing frame, s.
    duration : float
        ``(stop - start) / rate``, s.
    """

    marker: str
    start: int
    stop: int
    kind: str
    time: float
    duration: float


def runs(mask) -> list:
    """``[(start, stop), ...]`` of the True runs of a boolean array.

    Examples
    --------
    >>> runs(np.array([0, 1, 1, 0, 1], bool))
    [(1, 3), (4, 5)]
    """
    d = np.diff(np.r_[0, np.asarray(mask, np.int8), 0])
    return list(zip(np.flatnonzero(d == 1).tolist(), np.flatnonzero(d == -1).tolist()))


def fill_gaps(xyz, rate: float, marker: str, max_gap_s: float = 0.1, where: str = "",
              frame_ref=None, t0: float = 0.0):
    """Fill a marker's interior gaps of at most ``max_gap_s`` by a cubic spline.

    The spline passes through the valid samples within
    ``max(10, gap length)`` frames on each side of the gap (scipy
    ``CubicSpline``, not-a-knot ends), per coordinate.

    Parameters
    ----------
    xyz : array (n, 3)
        Positions, m; NaN where missing.
    rate : float
        Frames per second, Hz.
    marker, where : str
        For messages.
    max_gap_s : float
        Longest gap filled, s (a gap of k missing frames lasts ``k / rate``).
    frame_ref : callable, optional
        Frame index -> ``"frame F (t = ... s)"`` (see :meth:`Recording.frame_ref`).
    t0 : float
        Time of frame 0, s.

    Returns
    -------
    (filled, gaps) : (ndarray (n, 3), list of Gap)
        Edge gaps stay NaN.

    Raises
    ------
    DataError
        The marker never appears, or an interior gap is longer than ``max_gap_s``.

    Examples
    --------
    >>> p = np.tile(np.arange(20.0)[:, None], (1, 3)); p[8:11] = np.nan
    >>> filled, gaps = fill_gaps(p, 100.0, "RKNE")
    >>> float(filled[9, 0]), gaps[0].kind
    (9.0, 'interior')
    """
    xyz = np.array(xyz, float)
    n = xyz.shape[0]
    ref = frame_ref or (lambda i: f"frame {i + 1} (t = {t0 + i / rate:.3f} s)")
    missing = ~np.all(np.isfinite(xyz), axis=1)
    if missing.all():
        raise DataError(f"{where}: marker '{marker}' never appears (all {n} frames are missing); check the "
                        "marker's label in the channel map, or remove it from the marker set")
    gaps = []
    xyz[missing] = np.nan
    for a, b in runs(missing):
        dur = (b - a) / rate
        kind = "start" if a == 0 else ("end" if b == n else "interior")
        gaps.append(Gap(marker, a, b, kind, t0 + a / rate, dur))
        if kind != "interior":
            continue
        if dur > max_gap_s + 1e-9:
            raise DataError(f"{where}: marker '{marker}' is missing for {dur:.3g} s ({b - a} frames) from "
                            f"{ref(a)}; gaps up to max_gap_s = {max_gap_s:g} s are filled, a longer one "
                            "would be invented: raise markers.max_gap_s if the motion there is slow, "
                            "fill the gap in the capture software, or cut the recording")
        w = max(10, b - a)
        lo, hi = max(0, a - w), min(n, b + w)
        idx = np.arange(lo, hi)
        ok = idx[~missing[lo:hi]]
        xyz[a:b] = CubicSpline(ok, xyz[ok], axis=0)(np.arange(a, b))
    return xyz, gaps


# ---------------------------------------------------------------------------- frames and angles


def axis_vector(spec: str) -> np.ndarray:
    """``'+x'``, ``'-y'``, ``'z'`` -> a unit vector of the lab frame.

    Examples
    --------
    >>> axis_vector("-y")
    array([ 0., -1.,  0.])
    """
    s = str(spec).strip().lower()
    sign = -1.0 if s.startswith("-") else 1.0
    s = s.lstrip("+-")
    if s not in ("x", "y", "z"):
        raise DataError(f"axis {spec!r}: expected x, y or z with an optional sign, e.g. '+x' or '-y'")
    v = np.zeros(3)
    v["xyz".index(s)] = sign
    return v


def lab_rotation(forward="+x", up="+z") -> np.ndarray:
    """The 3x3 matrix whose rows are the model's x (forward), y (up), z = x cross y in lab axes.

    Examples
    --------
    >>> lab_rotation("+x", "+z")
    array([[ 1.,  0.,  0.],
           [ 0.,  0.,  1.],
           [ 0., -1.,  0.]])
    """
    f, u = axis_vector(forward), axis_vector(up)
    if abs(f @ u) > 0:
        raise DataError(f"axes: forward {forward!r} and up {up!r} must be different lab axes")
    return np.vstack([f, u, np.cross(f, u)])


def to_model_frame(xyz, forward="+x", up="+z") -> np.ndarray:
    """Lab positions (n, 3) -> model axes (n, 3): x forward, y up, z lateral (m).

    Examples
    --------
    >>> to_model_frame(np.array([[0.1, 0.2, 0.9]]))
    array([[ 0.1,  0.9, -0.2]])
    """
    return np.asarray(xyz, float) @ lab_rotation(forward, up).T


def tilt(lower, upper) -> np.ndarray:
    """Angle of the line lower->upper from the vertical, forward tilt positive, rad.

    Parameters
    ----------
    lower, upper : array (n, 2+)
        Model-frame positions (x forward, y up), m.

    Examples
    --------
    >>> float(np.degrees(tilt(np.array([[0.0, 0.0]]), np.array([[0.1, 0.1]]))[0]))
    45.0
    """
    d = np.asarray(upper, float) - np.asarray(lower, float)
    return np.arctan2(d[:, 0], d[:, 1])


def segment_angles(points: dict, markerset: MarkerSet) -> dict:
    """Shank, thigh and HAT angles from the vertical (rad) from model-frame markers.

    Examples
    --------
    >>> ms = load_markerset()
    >>> pts = {"RANK": np.zeros((1, 3)), "RKNE": np.array([[0.1, 0.4, 0.0]]),
    ...        "RGTR": np.array([[0.0, 0.8, 0.0]]), "RACR": np.array([[0.1, 1.3, 0.0]])}
    >>> {k: round(float(np.degrees(v[0])), 2) for k, v in segment_angles(pts, ms).items()}
    {'shank': 14.04, 'thigh': -14.04, 'hat': 11.31}
    """
    return {s: tilt(points[a], points[b]) for s, (a, b) in markerset.segments.items()}


def joint_angles(segments: dict, pitch) -> np.ndarray:
    """Relative joint angles (3, n), degrees: ``ankle = shank - pitch``, ``knee = thigh -
    shank``, ``hip = hat - thigh`` (docs/model.md section 0).

    Parameters
    ----------
    segments : dict
        ``shank``, ``thigh``, ``hat`` -> (n,) rad.
    pitch : array (n,) or float
        Deck pitch, rad, toe-down positive.

    Examples
    --------
    >>> joint_angles({"shank": np.radians([10.0]), "thigh": np.radians([-30.0]),
    ...               "hat": np.radians([5.0])}, 0.0).round(6)
    array([[ 10.],
           [-40.],
           [ 35.]])
    """
    s, t, h = segments["shank"], segments["thigh"], segments["hat"]
    return np.degrees(np.vstack([s - pitch, t - s, h - t]))


def foot_angle(heel, toe) -> np.ndarray:
    """The heel->toe line from the horizontal, toe-down positive (the pitch sense), rad.

    Examples
    --------
    >>> float(np.degrees(foot_angle(np.array([[0.0, 0.0]]), np.array([[0.2, -0.2]]))[0]))
    45.0
    """
    d = np.asarray(toe, float) - np.asarray(heel, float)
    return np.arctan2(-d[:, 1], d[:, 0])


def segment_distances(points: dict, pairs) -> dict:
    """Per marker pair: mean, SD and range of their 3-D distance, m (skin motion).

    Examples
    --------
    >>> d = segment_distances({"A": np.zeros((3, 3)), "B": np.array([[0.4, 0, 0], [0.41, 0, 0],
    ...                        [0.4, 0, 0]])}, [("A", "B")])
    >>> [round(v, 4) for v in d[("A", "B")]]
    [0.4033, 0.0047, 0.01]
    """
    out = {}
    for a, b in pairs:
        if a not in points or b not in points:
            continue
        dist = np.linalg.norm(points[b] - points[a], axis=1)
        dist = dist[np.isfinite(dist)]
        out[(a, b)] = (float(dist.mean()), float(dist.std()), float(np.ptp(dist)))
    return out


# ---------------------------------------------------------------------------- the stage


@dataclass
class MarkerData:
    """Gap-filled markers in model axes, and what was done to them.

    Attributes
    ----------
    time : ndarray (n,)
        Frame times, s.
    rate : float
        Hz.
    points : dict[str, ndarray (n, 3)]
        Marker-set name -> model-frame position (x forward, y up, z lateral), m,
        gaps filled; NaN only in edge gaps.
    deck : dict[str, ndarray (n, 3)]
        Deck marker label -> the same.
    gaps : list of Gap
    span : (int, int)
        Frames ``[i0, i1)`` where every marker is present.
    raw : dict[str, ndarray (n, 3)]
        The same markers before filling (model frame), for the gap figure.
    notes : list of str
    """

    time: np.ndarray
    rate: float
    points: dict
    deck: dict
    gaps: list
    span: tuple
    raw: dict = field(default_factory=dict)
    notes: list = field(default_factory=list)


def prepare_markers(rec, markerset: MarkerSet, point_label=lambda name: name, deck_labels=None,
                    max_gap_s: float = 0.1, axes=None, body: bool = True) -> MarkerData:
    """Steps 2-3 on a recording: find the set's markers, fill gaps, rotate to model axes.

    Parameters
    ----------
    rec : Recording
        With markers.
    markerset : MarkerSet
    point_label : callable
        Marker-set name -> the file's label (:meth:`ChannelMap.point_label`).
    deck_labels : list of str, optional
        The deck's point labels (default: the marker set's).
    max_gap_s : float
        s.
    axes : dict, optional
        ``{"forward": "+x", "up": "+z"}``: the lab axes of surge and up.
    body : bool
        False when the joint angles come from another file: only the deck markers are used.

    Examples
    --------
    >>> md = prepare_markers(read_c3d("S3_lab.c3d"), load_markerset())   # doctest: +SKIP
    >>> md.span                                                           # doctest: +SKIP
    (0, 1001)
    """
    from .channel_map import require_label
    axes = {**MARKER_DEFAULTS["axes"], **(axes or {})}
    R = lab_rotation(axes["forward"], axes["up"])
    labels = list(rec.points)
    n = rec.n_frames
    t = rec.point_time
    pts, raw, gaps, notes = {}, {}, [], []
    names = list(markerset.markers) if body else []
    for name in names:
        lab = point_label(name)
        require_label(lab, labels, "marker", rec.path, f"marker set '{markerset.name}': {name}")
        p0 = rec.points[lab] @ R.T
        raw[name] = p0
        shown = name if lab == name else f"{name}' ('{lab}"       # -> marker 'RKNE' ('S3:RKNE')
        pts[name], g = fill_gaps(p0, rec.point_rate, shown, max_gap_s, rec.path, rec.frame_ref, rec.start_time)
        gaps += [replace(x, marker=name) for x in g]
    deck_labels = list(deck_labels) if deck_labels is not None else markerset.deck_labels(labels)
    deck = {}
    for lab in deck_labels:
        require_label(lab, labels, "marker", rec.path, "deck marker")
        p0 = rec.points[lab] @ R.T
        raw[lab] = p0
        deck[lab], g = fill_gaps(p0, rec.point_rate, lab, max_gap_s, rec.path, rec.frame_ref, rec.start_time)
        gaps += g
    present = np.ones(n, bool)
    for p in list(pts.values()) + list(deck.values()):
        present &= np.all(np.isfinite(p), axis=1)
    if not present.any():
        raise DataError(f"{rec.path}: no frame has every marker of the set (and of the deck) present")
    i0 = int(np.argmax(present))
    i1 = n - int(np.argmax(present[::-1]))
    for g in gaps:
        if g.kind != "interior":
            notes.append(f"marker '{g.marker}' is missing for the {'first' if g.kind == 'start' else 'last'} "
                         f"{g.duration:.3g} s ({g.stop - g.start} frames): the trial "
                         f"{'starts' if g.kind == 'start' else 'ends'} where it appears, nothing is extrapolated")
    return MarkerData(t, rec.point_rate, pts, deck, gaps, (i0, i1), raw, notes)
