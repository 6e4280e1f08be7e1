"""What an animation shows, sampled at its frame times (no drawing here: see nmsk_ocp.plots.animation).

A :class:`Motion` is one body's movement on the deck (joint angles, deck pose,
activations) on its own time grid; :func:`load_input` reads one from a trial
file, a calibration output folder or an optimal-control result folder, and
one per strategy from a bracing-study folder. :func:`build_scene` samples a
motion at the frame times and places every drawn point in the world frame:

* the ankle at the deck's point, the knee, hip and head from the model's
  CasADi ``points`` Function (forward kinematics is never re-written here);
* the foot under the ankle along the deck (Winter's foot), the deck slab
  under the foot, in the deck's pose;
* each muscle's origin and insertion placed on those segments by the table
  ``data/muscle_attachments.yaml`` (the drawn line is a picture: its length
  is not Menegaldo's LMT).

Example
-------
>>> import numpy as np, nmsk_ocp as nm
>>> from nmsk_ocp.plots.scenes import Motion, build_scene
>>> model = nm.build_model("consistent", height=1.75, mass=75.0)
>>> t = np.linspace(0.0, 1.0, 11)
>>> m = Motion("still", t, np.radians([[20.0], [-40.0], [30.0]]) + 0 * t, np.zeros((3, 11)), None)
>>> s = build_scene(model, m, t[:3])
>>> s.points["head"].shape
(2, 3)
"""

from __future__ import annotations

from dataclasses import dataclass, field
from importlib import resources

import numpy as np
import yaml

from nmsk_ocp.base.errors import DataError
from nmsk_ocp.base.names import DECK, JOINTS, MUSCLES

SEGMENT_ENDS = {"shank": ("ankle", "knee"), "thigh": ("knee", "hip"), "hat": ("hip", "head"),
                "foot": ("heel", "toe")}
#: Thickness [m] and reach behind the heel / beyond the toe [m] of the drawn deck slab.
DECK_THICKNESS, DECK_BEHIND, DECK_AHEAD = 0.03, 0.25, 0.25
#: Largest distance [m] between a result's own head trajectory and the model's head before
#: the model is refused as not the result's.
HEAD_TOLERANCE = 0.005


@dataclass
class Motion:
    """A movement to draw: ``time`` (N,) [s], joint angles ``q`` (3, N) [rad], deck pose
    ``deck`` (3, N) (surge x, heave y [m], pitch [rad]), ``activation`` (7, N) or None.

    ``sampled`` is True for a recording (each sample stands for one interval, so the
    motion lasts ``N dt``), False for a trajectory on ``[time[0], time[-1]]``.
    """

    name: str
    time: np.ndarray
    q: np.ndarray
    deck: np.ndarray
    activation: np.ndarray | None = None
    sampled: bool = False

    def __post_init__(self):
        self.time = np.asarray(self.time, float).ravel()
        self.q = np.asarray(self.q, float).reshape(3, -1)
        self.deck = np.asarray(self.deck, float).reshape(3, -1)
        if self.activation is not None:
            self.activation = np.asarray(self.activation, float).reshape(len(MUSCLES), -1)
        keep = np.concatenate([[True], np.diff(self.time) > 1e-12])    # repeated times (mesh joins) once
        if not keep.all():
            self.time, self.q, self.deck = self.time[keep], self.q[:, keep], self.deck[:, keep]
            if self.activation is not None:
                self.activation = self.activation[:, keep]
        n = self.time.size
        if n < 2 or self.q.shape[1] != n or self.deck.shape[1] != n:
            raise DataError(f"motion '{self.name}': time, q and deck must have the same samples (at least 2)")

    @property
    def duration(self) -> float:
        """What the animation spans [s]: ``N dt`` for a recording, ``t[-1] - t[0]`` otherwise."""
        span = float(self.time[-1] - self.time[0])
        return span + (span / (self.time.size - 1) if self.sampled else 0.0)

    def at(self, times):
        """``q``, ``deck`` and activations linearly interpolated at ``times`` (held at the ends)."""
        def interp(X):
            return None if X is None else np.array([np.interp(times, self.time, x) for x in X])
        return interp(self.q), interp(self.deck), interp(self.activation)


@dataclass
class Scene:
    """One panel's drawing, sampled at ``time`` (F,): every point (2, F) in the world frame [m].

    ``points``: ankle, knee, hip, head, heel, toe; ``muscles``: per muscle an
    (origin, insertion) pair of (2, F) arrays; ``deck_outline``: (4, 2, F) corners
    of the deck slab; ``activation``: (7, F) or None; ``deck``: the deck pose
    (3, F); ``series_time``, ``series``: the deck pose at the motion's own samples.
    """

    name: str
    time: np.ndarray
    points: dict
    muscles: dict
    deck_outline: np.ndarray
    activation: np.ndarray | None
    deck: np.ndarray
    series_time: np.ndarray
    series: np.ndarray
    extent: tuple = field(default=(0.0, 1.0, 0.0, 1.0))


def load_attachments(path=None) -> dict:
    """The muscle attachments table (``data/muscle_attachments.yaml`` or ``path``), checked."""
    if path is None:
        with (resources.files("nmsk_ocp") / "data" / "muscle_attachments.yaml").open() as f:
            table = yaml.safe_load(f)
    else:
        with open(path) as f:
            table = yaml.safe_load(f)
    where = path or "muscle_attachments.yaml"
    for m in MUSCLES:
        entry = table.get("muscles", {}).get(m)
        if entry is None:
            raise DataError(f"{where}: no attachments for muscle {m}")
        for end in ("origin", "insertion"):
            seg = entry.get(end, {}).get("segment")
            if seg not in SEGMENT_ENDS:
                raise DataError(f"{where}: {m}.{end}.segment must be one of {', '.join(SEGMENT_ENDS)}, got {seg!r}")
    return table


def frame_times(duration: float, start: float = 0.0, fps: float = 30.0, speed: float = 1.0) -> np.ndarray:
    """``round(duration fps / speed)`` frame times from ``start``, ``speed / fps`` seconds apart.

    >>> frame_times(2.0, fps=30).size
    60
    """
    if fps <= 0 or speed <= 0:
        raise DataError(f"fps and speed must be positive, got fps={fps}, speed={speed}")
    n = max(1, int(round(duration * fps / speed)))
    return start + np.arange(n) * speed / fps


def _on_segment(points, seg, spec):
    a, b = (points[k] for k in SEGMENT_ENDS[seg])
    d = b - a
    length = np.hypot(d[0], d[1])
    e = d / np.where(length > 0, length, 1.0)
    normal = np.array([-e[1], e[0]]) if seg == "foot" else np.array([e[1], -e[0]])   # up / forward
    return a + float(spec.get("along", 0.0)) * d + float(spec.get("offset", 0.0)) * length * normal


def build_scene(model, motion: Motion, times, attachments=None, p=None) -> Scene:
    """Sample ``motion`` at ``times`` and place every drawn point (see the module docstring)."""
    table = attachments or load_attachments()
    times = np.asarray(times, float)
    q, deck3, act = motion.at(times)
    n = times.size
    D = np.zeros((len(DECK), n))
    D[:3] = deck3
    out = model.evaluate("points", p=p, q=q, deck=D)
    pts = {"ankle": deck3[:2].copy()}
    for k in ("knee", "hip", "head"):
        pts[k] = np.asarray(out[k], float).reshape(2, n)
    H = model.values(p)["subject.height"]
    foot = table["foot"]
    fl, fh, heel = foot["length"] * H, foot["height"] * H, foot["heel"]
    pitch = deck3[2]
    u = np.array([np.cos(pitch), -np.sin(pitch)])       # along the deck, forward
    nrm = np.array([np.sin(pitch), np.cos(pitch)])      # the deck's normal, up
    sole = pts["ankle"] - fh * nrm
    pts["heel"] = sole - heel * fl * u
    pts["toe"] = sole + (1.0 - heel) * fl * u
    muscles = {m: (_on_segment(pts, table["muscles"][m]["origin"]["segment"], table["muscles"][m]["origin"]),
                   _on_segment(pts, table["muscles"][m]["insertion"]["segment"], table["muscles"][m]["insertion"]))
               for m in MUSCLES}
    top_back, top_front = pts["heel"] - DECK_BEHIND * u, pts["toe"] + DECK_AHEAD * u
    outline = np.array([top_back, top_front, top_front - DECK_THICKNESS * nrm, top_back - DECK_THICKNESS * nrm])
    every = np.hstack([v for v in pts.values()] + [o for pair in muscles.values() for o in pair]
                      + [outline[i] for i in range(4)])
    extent = (float(every[0].min()), float(every[0].max()), float(every[1].min()), float(every[1].max()))
    return Scene(motion.name, times, pts, muscles, outline, act, deck3, motion.time.copy(), motion.deck.copy(),
                 extent)


# ----------------------------------------------------------------------------- inputs

def motion_from_trial(model, trial, activations=None, name=None) -> Motion:
    """A recorded trial as drawn: its angles and deck as recorded, the activations the model
    computes from its EMG (or ``activations`` (7, N) when given)."""
    A = model.activations(trial.emg, trial.dt) if activations is None else activations
    return Motion(name or trial.name, trial.time, np.radians(trial.angles_deg), trial.platform, A, sampled=True)


def motion_from_result(result, name=None) -> Motion:
    """An optimal-control result (its whole grid; activations when it has muscles)."""
    tr = result.trajectories
    missing = [c for c in JOINTS + DECK[:3] if c not in tr]
    if missing:
        raise DataError(f"the result has no trajectory {', '.join(missing)}")
    act = np.array([tr[f"activation_{m}"] for m in MUSCLES]) if f"activation_{MUSCLES[0]}" in tr else None
    nm = name or result.summary.get("problem", {}).get("name", "result")
    return Motion(nm, result.time, np.array([tr[j] for j in JOINTS]), np.array([tr[c] for c in DECK[:3]]), act)
