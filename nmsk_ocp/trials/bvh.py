"""Biovision Hierarchy (BVH) motion capture: read, write, forward kinematics,
and the sagittal-plane joint angles of thesis section 3.4.1 (eqs 3.5-3.10).

The thesis exported OptiTrack Arena recordings to BVH, took the right hip,
knee, ankle, toe and neck joint centres, projected them on the sagittal plane
and computed segment angles. This module does that directly in the model's
conventions (docs/model.md section 0), so the BVH-convention angles of
eqs 3.5-3.10 are never needed:

* segment angles from the vertical, forward tilt (toward +surge) positive:
  shank ``th1`` (ankle -> knee), thigh ``th2`` (knee -> hip), HAT ``th3``
  (hip -> neck);
* deck pitch proxy ``ths``: the foot line (ankle -> toe) from the horizontal,
  toe-down positive (the same rotation sense as a forward segment tilt),
  relative to its angle on the level deck;
* relative joint angles ``ankle = th1 - ths``, ``knee = th2 - th1``,
  ``hip = th3 - th2``.

Examples
--------
>>> bvh = read_bvh("S1_pitch.bvh")                          # doctest: +SKIP
>>> cols = bvh_to_trial_columns(bvh, rate=100.0)            # doctest: +SKIP
>>> sorted(cols)                                            # doctest: +SKIP
['ankle', 'hip', 'knee', 'time']
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from nmsk_ocp.base.errors import DataError
from nmsk_ocp.config.keys import nearest_hint
from nmsk_ocp.trials.storage import read_header_lines

#: Joint names of MotionBuilder-style skeletons (OptiTrack Motive exports these).
MOTIONBUILDER_JOINTS = {"hip": "RightUpLeg", "knee": "RightLeg", "ankle": "RightFoot",
                        "toe": "RightToeBase", "neck": "Neck"}
#: Joint centre names of the thesis's Figure 3.6 (OptiTrack Arena skeleton).
ARENA_JOINTS = {"hip": "RHip", "knee": "RKnee", "ankle": "RAnkle", "toe": "RToe", "neck": "Neck"}

_AXES = {"x": 0, "y": 1, "z": 2}


@dataclass(frozen=True)
class BVHJoint:
    """One node of the hierarchy.

    Attributes
    ----------
    name : str
        Joint name; an End Site is named ``<parent>_End``.
    parent : int
        Index of the parent in :attr:`BVH.joints`, -1 for the root.
    offset : tuple of 3 float
        Offset from the parent's origin, in the parent's frame (file units).
    channels : tuple of str
        Declared channels, e.g. ``("Zrotation", "Xrotation", "Yrotation")``.
    end_site : bool
        True for an End Site (no channels).
    """

    name: str
    parent: int
    offset: tuple
    channels: tuple = ()
    end_site: bool = False


@dataclass(eq=False)
class BVH:
    """A parsed BVH file.

    Attributes
    ----------
    joints : list of BVHJoint
        Depth-first order as in the file; parents come before children.
    frame_time : float
        s per frame.
    motion : ndarray (n_frames, n_channels)
        Channel values, rotations in degrees, positions in file units.
    source : str or None

    Examples
    --------
    >>> bvh = read_bvh("walk.bvh")                           # doctest: +SKIP
    >>> bvh.n_frames, bvh.frame_time                         # doctest: +SKIP
    (1200, 0.008333)
    """

    joints: list
    frame_time: float
    motion: np.ndarray
    source: str | None = None

    @property
    def n_frames(self) -> int:
        """Number of frames."""
        return int(self.motion.shape[0])

    @property
    def time(self) -> np.ndarray:
        """Frame times, s, starting at 0."""
        return np.arange(self.n_frames) * self.frame_time

    @property
    def names(self) -> list[str]:
        """Joint names in file order (End Sites included)."""
        return [j.name for j in self.joints]

    def index(self, name: str) -> int:
        """Index of a joint by name; a DataError suggests the nearest name."""
        for i, j in enumerate(self.joints):
            if j.name == name:
                return i
        raise DataError(f"{self.source or 'BVH'}: no joint named '{name}'"
                        f"{nearest_hint(name, self.names)}")


def _rotation(axis: str, deg: np.ndarray) -> np.ndarray:
    """(F,3,3) right-handed rotation matrices about a coordinate axis."""
    a = np.radians(deg)
    c, s = np.cos(a), np.sin(a)
    one, zero = np.ones_like(a), np.zeros_like(a)
    if axis == "X":
        rows = [[one, zero, zero], [zero, c, -s], [zero, s, c]]
    elif axis == "Y":
        rows = [[c, zero, s], [zero, one, zero], [-s, zero, c]]
    else:
        rows = [[c, -s, zero], [s, c, zero], [zero, zero, one]]
    return np.moveaxis(np.array(rows), -1, 0)


def read_bvh(path: str | os.PathLike) -> BVH:
    """Parse a BVH file (HIERARCHY with ROOT/JOINT/End Site, then MOTION).

    Parameters
    ----------
    path : str or path-like

    Returns
    -------
    BVH

    Raises
    ------
    DataError
        Malformed hierarchy, unknown channel name, a frame count or a frame
        length that differs from the declarations (naming the line).

    Examples
    --------
    >>> bvh = read_bvh("S1_surge.bvh")                       # doctest: +SKIP
    """
    where, lines, motion_line = read_header_lines(path, "MOTION", "BVH file", "no MOTION section")
    tokens = []
    for ln, s in enumerate(lines[:motion_line], start=1):
        tokens += [(tok, ln) for tok in s.split()]
    joints: list[BVHJoint] = []
    stack: list[int] = []
    pos = 0

    def take():
        nonlocal pos
        if pos >= len(tokens):
            raise DataError(f"{where}: the HIERARCHY ends early (before MOTION)")
        pos += 1
        return tokens[pos - 1]

    tok, ln = take()
    if tok.upper() != "HIERARCHY":
        raise DataError(f"{where}: line {ln}: expected HIERARCHY, got {tok!r}")
    pending = None  # (name, parent, end_site) of the node whose '{' comes next
    current = None  # fields of the node being filled
    while pos < len(tokens):
        tok, ln = take()
        key = tok.upper()
        if key in ("ROOT", "JOINT"):
            name, _ = take()
            pending = (name, stack[-1] if stack else -1, False)
        elif key == "END":
            take()                                   # "Site"
            parent = stack[-1]
            pending = (f"{joints[parent].name}_End", parent, True)
        elif tok == "{":
            if pending is None:
                raise DataError(f"{where}: line {ln}: '{{' without ROOT/JOINT/End Site")
            name, parent, end = pending
            joints.append(BVHJoint(name, parent, (0.0, 0.0, 0.0), (), end))
            stack.append(len(joints) - 1)
            current, pending = len(joints) - 1, None
        elif tok == "}":
            if not stack:
                raise DataError(f"{where}: line {ln}: unbalanced '}}'")
            stack.pop()
        elif key == "OFFSET":
            try:
                off = tuple(float(take()[0]) for _ in range(3))
            except ValueError:
                raise DataError(f"{where}: line {ln}: OFFSET needs three numbers") from None
            j = joints[current]
            joints[current] = BVHJoint(j.name, j.parent, off, j.channels, j.end_site)
        elif key == "CHANNELS":
            n = int(take()[0])
            chans = tuple(take()[0] for _ in range(n))
            for c in chans:
                if c[0].upper() not in "XYZ" or c[1:].lower() not in ("rotation", "position"):
                    raise DataError(f"{where}: line {ln}: unknown channel {c!r}")
            j = joints[current]
            joints[current] = BVHJoint(j.name, j.parent, j.offset, chans, j.end_site)
        else:
            raise DataError(f"{where}: line {ln}: unexpected {tok!r} in HIERARCHY")
    if stack or not joints:
        raise DataError(f"{where}: the HIERARCHY has unbalanced braces or no ROOT")

    header = [s.strip() for s in lines[motion_line + 1: motion_line + 3]]
    try:
        n_frames = int(header[0].split(":", 1)[1])
        frame_time = float(header[1].split(":", 1)[1])
    except (IndexError, ValueError):
        raise DataError(f"{where}: line {motion_line + 2}: expected 'Frames: N' and "
                        "'Frame Time: dt' after MOTION") from None
    n_channels = sum(len(j.channels) for j in joints)
    rows = [(ln, s) for ln, s in enumerate(lines[motion_line + 3:], start=motion_line + 4)
            if s.strip()]
    if len(rows) != n_frames:
        raise DataError(f"{where}: 'Frames: {n_frames}' but {len(rows)} frame lines follow")
    motion = np.empty((n_frames, n_channels))
    for r, (ln, s) in enumerate(rows):
        cells = s.split()
        if len(cells) != n_channels:
            raise DataError(f"{where}: line {ln} (frame {r + 1}) has {len(cells)} values, the "
                            f"hierarchy declares {n_channels} channels")
        try:
            motion[r] = [float(c) for c in cells]
        except ValueError:
            raise DataError(f"{where}: line {ln} (frame {r + 1}): a value is not a number") from None
    return BVH(joints, frame_time, motion, source=where)


def write_bvh(bvh: BVH, path: str | os.PathLike) -> None:
    """Write a BVH file that :func:`read_bvh` reads back to the same numbers.

    Examples
    --------
    >>> write_bvh(bvh, "/tmp/copy.bvh")                      # doctest: +SKIP
    """
    children = {i: [] for i in range(len(bvh.joints))}
    for i, j in enumerate(bvh.joints):
        if j.parent >= 0:
            children[j.parent].append(i)
    out = ["HIERARCHY"]

    def emit(i, depth):
        j, pad = bvh.joints[i], "\t" * depth
        if j.end_site:
            out.append(f"{pad}End Site")
        else:
            out.append(f"{pad}{'ROOT' if j.parent < 0 else 'JOINT'} {j.name}")
        out.append(pad + "{")
        out.append(f"{pad}\tOFFSET {' '.join(repr(float(v)) for v in j.offset)}")
        if not j.end_site:
            out.append(f"{pad}\tCHANNELS {len(j.channels)} {' '.join(j.channels)}")
        for c in children[i]:
            emit(c, depth + 1)
        out.append(pad + "}")

    for i, j in enumerate(bvh.joints):
        if j.parent < 0:
            emit(i, 0)
    out += ["MOTION", f"Frames: {bvh.n_frames}", f"Frame Time: {bvh.frame_time!r}"]
    out += [" ".join(repr(v) for v in row) for row in bvh.motion.tolist()]
    with open(os.fspath(path), "w", encoding="utf-8") as f:
        f.write("\n".join(out) + "\n")


def forward_kinematics(bvh: BVH) -> dict[str, np.ndarray]:
    """World position of every joint (and End Site) in every frame.

    Each joint's local transform is a translation by its OFFSET plus any
    position channels, then the rotation channels composed in their declared
    order (``Zrotation Xrotation Yrotation`` gives ``R = Rz Rx Ry``, the
    first listed outermost), angles in degrees, as the BVH format defines.

    Returns
    -------
    dict[str, ndarray (n_frames, 3)]
        Positions in the file's units and axes.

    Examples
    --------
    >>> p = forward_kinematics(bvh)                           # doctest: +SKIP
    >>> p["RightFoot"].shape                                  # doctest: +SKIP
    (1200, 3)
    """
    F = bvh.n_frames
    rot = [None] * len(bvh.joints)
    pos = [None] * len(bvh.joints)
    col = 0
    for i, j in enumerate(bvh.joints):
        local_t = np.tile(np.asarray(j.offset, dtype=float), (F, 1))
        local_r = np.tile(np.eye(3), (F, 1, 1))
        for c in j.channels:
            values = bvh.motion[:, col]
            col += 1
            axis = c[0].upper()
            if c[1:].lower() == "position":
                local_t[:, _AXES[axis.lower()]] += values
            else:
                local_r = local_r @ _rotation(axis, values)
        if j.parent < 0:
            pos[i], rot[i] = local_t, local_r
        else:
            pr = rot[j.parent]
            pos[i] = pos[j.parent] + np.einsum("fij,fj->fi", pr, local_t)
            rot[i] = pr @ local_r
    return {j.name: pos[i] for i, j in enumerate(bvh.joints)}


def _axis_vector(spec: str) -> np.ndarray:
    s = spec.strip().lower()
    sign = -1.0 if s.startswith("-") else 1.0
    s = s.lstrip("+-")
    if s not in _AXES:
        raise DataError(f"axis {spec!r}: expected x, y or z with an optional sign, e.g. '-x'")
    v = np.zeros(3)
    v[_AXES[s]] = sign
    return v


def _resolve_joints(bvh: BVH, joints: dict | None) -> dict:
    if joints is not None:
        for name in joints.values():
            bvh.index(name)                      # raises with the nearest name
        return dict(joints)
    names = set(bvh.names)
    for scheme in (MOTIONBUILDER_JOINTS, ARENA_JOINTS):
        if all(n in names for n in scheme.values()):
            return dict(scheme)
    missing = [n for n in MOTIONBUILDER_JOINTS.values() if n not in names]
    raise DataError(f"{bvh.source or 'BVH'}: the skeleton has neither the MotionBuilder "
                    f"joints {list(MOTIONBUILDER_JOINTS.values())} nor the Arena joints "
                    f"{list(ARENA_JOINTS.values())} (missing e.g. '{missing[0]}'"
                    f"{nearest_hint(missing[0], bvh.names)}); pass joints={{'hip': ..., "
                    "'knee': ..., 'ankle': ..., 'toe': ..., 'neck': ...}")


def sagittal_angles(bvh: BVH, joints: dict | None = None, forward_axis: str = "z",
                    up_axis: str = "y", foot_offset_deg: float | None = None) -> dict:
    """Sagittal segment and joint angles from BVH joint centres (thesis 3.4.1).

    Parameters
    ----------
    bvh : BVH
    joints : dict, optional
        Landmark -> BVH joint name for ``hip``, ``knee``, ``ankle``, ``toe``,
        ``neck`` (the right leg). Default: :data:`MOTIONBUILDER_JOINTS`, or
        :data:`ARENA_JOINTS` if the file has those names instead.
    forward_axis, up_axis : str
        File axes of the surge direction and of the vertical, e.g. ``'z'``,
        ``'-x'``. The default (forward +z, up +y) is the OptiTrack frame of
        thesis section 3.4, whose +z is the model's +x (surge).
    foot_offset_deg : float, optional
        Angle of the ankle->toe line (toe-down positive, degrees) on the level
        deck; the deck pitch proxy is the foot angle minus it. Default: the
        foot angle of the first frame, i.e. the deck is taken as level at the
        start, as every thesis profile starts at zero pitch.

    Returns
    -------
    dict of ndarray (n_frames,)
        ``time`` [s]; in degrees: ``shank``, ``thigh``, ``hat`` (segment
        angles from the vertical, forward tilt positive), ``foot`` (ankle->toe
        from the horizontal, toe-down positive), ``deck_pitch`` (``foot`` minus
        the offset), and ``ankle = shank - deck_pitch``, ``knee = thigh -
        shank``, ``hip = hat - thigh`` (docs/model.md section 0).

    Examples
    --------
    >>> a = sagittal_angles(read_bvh("S1_heave.bvh"))        # doctest: +SKIP
    >>> a["knee"].max() <= 0                                  # doctest: +SKIP
    True
    """
    names = _resolve_joints(bvh, joints)
    fwd, up = _axis_vector(forward_axis), _axis_vector(up_axis)
    if abs(fwd @ up) > 0:
        raise DataError(f"forward_axis {forward_axis!r} and up_axis {up_axis!r} must differ")
    world = forward_kinematics(bvh)
    # Sagittal projection: keep the forward and vertical coordinates only,
    # which drops the lateral offset between the hip centre and the neck.
    u = {k: world[n] @ fwd for k, n in names.items()}
    v = {k: world[n] @ up for k, n in names.items()}

    def tilt(lower, upper):
        return np.degrees(np.arctan2(u[upper] - u[lower], v[upper] - v[lower]))

    shank, thigh, hat = tilt("ankle", "knee"), tilt("knee", "hip"), tilt("hip", "neck")
    foot = np.degrees(np.arctan2(-(v["toe"] - v["ankle"]), u["toe"] - u["ankle"]))
    offset = foot[0] if foot_offset_deg is None else float(foot_offset_deg)
    pitch = foot - offset
    return {"time": bvh.time, "shank": shank, "thigh": thigh, "hat": hat, "foot": foot,
            "deck_pitch": pitch, "ankle": shank - pitch, "knee": thigh - shank,
            "hip": hat - thigh}


def bvh_to_trial_columns(bvh: BVH, rate: float | None = None, include_pitch: bool = False,
                         **sagittal_kwargs) -> dict[str, np.ndarray]:
    """The ``time``, ``ankle``, ``knee``, ``hip`` columns of a trial CSV from a BVH.

    Parameters
    ----------
    bvh : BVH
    rate : float, optional
        Resample to this rate, Hz (cubic spline, inside the recording only);
        default: the BVH frame rate.
    include_pitch : bool
        Also return ``platform_pitch`` [rad] from the foot (a proxy: the
        platform's own record is better when there is one).
    **sagittal_kwargs
        Passed to :func:`sagittal_angles` (joints, axes, foot offset).

    Returns
    -------
    dict[str, ndarray (N,)]
        Angles in degrees (geometry convention), ``time`` in s.

    Examples
    --------
    >>> cols = bvh_to_trial_columns(read_bvh("S1.bvh"), rate=100.0)   # doctest: +SKIP
    >>> cols["knee"][:3]                                              # doctest: +SKIP
    array([-40.1, -40.2, -40.2])
    """
    from nmsk_ocp.signals.processing import resample  # local: processing is the heavier module

    a = sagittal_angles(bvh, **sagittal_kwargs)
    keys = ["ankle", "knee", "hip"]
    out = {k: a[k] for k in keys}
    if include_pitch:
        out["platform_pitch"] = np.radians(a["deck_pitch"])
    t = a["time"]
    if rate is not None:
        new_t = np.arange(int(np.floor(t[-1] * rate + 1e-9)) + 1) / rate
        out = {k: resample(t, x, new_t) for k, x in out.items()}
        t = new_t
    return {"time": t, **out}
