"""The deck's pose: surge x, heave y (m) of the ankle's deck point, and pitch (rad).

Three sources:

* :func:`deck_from_markers` -- three or more markers on the deck, a
  least-squares rigid-body fit per frame (Kabsch / SVD, :func:`rigid_fit`),
  measured from the deck's neutral pose: a static recording of the deck at
  neutral, or else the first frame, taken as level and at the origin. The
  fit residual (RMS distance of the markers from the fitted rigid body) is
  returned per frame: it is the markers' noise plus anything that is not a
  rigid motion (a marker knocked loose).
* :func:`deck_from_log` -- a motion-base log (time, x, y, pitch), moved from
  the platform's reference point to the ankle's deck point.
* :func:`deck_from_imu` -- an accelerometer and a gyro on the deck:
  pitch is the integrated pitch rate, surge and heave the twice-integrated
  gravity-free acceleration, each integration followed by a zero-lag
  high-pass filter that removes the drift. **An IMU gives no DC
  displacement**: a constant offset, or motion slower than the high-pass
  cut-off, is not seen; the deck's mean position and pitch are zero.

Conventions (docs/model.md section 0): x forward (surge), y up (heave), pitch
toe-down positive, i.e. the deck's forward axis turns from ``(1, 0)`` to
``(cos p, -sin p)``.

Example
-------
>>> import numpy as np
>>> ref = np.array([[0.3, 0, 0.2], [0.3, 0, -0.2], [-0.3, 0, 0.2], [-0.3, 0, -0.2]])
>>> p = np.radians(5.0)
>>> R = np.array([[np.cos(p), np.sin(p), 0], [-np.sin(p), np.cos(p), 0], [0, 0, 1]])
>>> cur = (ref @ R.T + [0.01, 0.02, 0.0])[None]
>>> pose = deck_from_markers(np.array([0.0]), {f"D{i}": cur[:, i] for i in range(4)},
...                          neutral_points=ref)
>>> round(float(np.degrees(pose.pitch[0])), 6), round(float(pose.x[0]), 6)
(5.0, 0.01)
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import cumulative_trapezoid
from scipy.signal import butter, sosfiltfilt

from nmsk_ocp.base.errors import DataError
from nmsk_ocp.signals.processing import butter_lowpass, resample

from .config import DECK_DEFAULTS, DECK_KEYS, SOURCES  # noqa: F401  (defined in .config)


@dataclass
class DeckPose:
    """The deck's motion at a sequence of times.

    Attributes
    ----------
    time : ndarray (n,)
        s.
    x, y : ndarray (n,)
        Surge and heave displacement of the ankle's deck point, m.
    pitch : ndarray (n,)
        rad, toe-down positive.
    residual : ndarray (n,) or None
        Rigid-fit residual, m (markers only).
    source : str
        How it was obtained (for the report).
    notes : list of str
    """

    time: np.ndarray
    x: np.ndarray
    y: np.ndarray
    pitch: np.ndarray
    residual: np.ndarray | None = None
    source: str = ""
    notes: list = field(default_factory=list)

    def as_rows(self) -> np.ndarray:
        """(3, n): x [m], y [m], pitch [rad] (the trial's platform columns).

        Examples
        --------
        >>> still_deck([0.0, 0.01]).as_rows().shape
        (3, 2)
        """
        return np.vstack([self.x, self.y, self.pitch])

    def to_deck_motion(self, name: str | None = None):
        """The pose as the package's one deck motion, a :class:`~nmsk_ocp.deck.DeckMotion` over
        ``[time[0], time[-1]]`` s: quintic splines through x, y [m] and pitch [rad] (through
        :meth:`~nmsk_ocp.deck.DeckMotion.from_trajectory`), or ``DeckMotion.still`` when the deck
        does not move (every sample zero). Needs two samples (a still deck) or six (a moving one).

        Examples
        --------
        >>> still_deck(np.arange(3) * 0.01).to_deck_motion().duration
        0.02
        """
        from nmsk_ocp.deck.motion import DeckMotion
        from nmsk_ocp.trials.trajectory import Trajectory
        rows = self.as_rows()
        n = self.time.size
        label = name or self.source or "deck pose"
        if n >= 2 and not np.any(rows):
            return DeckMotion.still(float(self.time[-1] - self.time[0]), name=label, start=float(self.time[0]))
        if n < 6:
            raise DataError(f"deck pose '{label}': {n} sample(s); a moving deck's splines need six or more "
                            "(bring the pose onto the trial's time base first: pose_at)")
        cols = dict(zip(("platform_x", "platform_y", "platform_pitch"), rows))
        return DeckMotion.from_trajectory(Trajectory(self.time, cols, name=label), name=label)


def still_deck(time) -> DeckPose:
    """A deck that does not move: zeros.

    Examples
    --------
    >>> still_deck(np.arange(3) * 0.01).pitch
    array([0., 0., 0.])
    """
    z = np.zeros(len(time))
    return DeckPose(np.asarray(time, float), z, z.copy(), z.copy(), None, "none (a still deck: zeros)")


def rigid_fit(ref, cur):
    """Least-squares rigid motions taking ``ref`` onto each frame of ``cur`` (Kabsch, SVD).

    Parameters
    ----------
    ref : array (k, 3)
        Marker positions in the reference frame, m (k >= 3, not collinear).
    cur : array (n, k, 3)
        The same markers in n frames, m.

    Returns
    -------
    R : ndarray (n, 3, 3)
        Rotations (det +1): ``cur ~ ref @ R.T + t``.
    t : ndarray (n, 3)
        Translations, m.
    residual : ndarray (n,)
        RMS over the markers of the distance to the fitted positions, m.

    Examples
    --------
    >>> ref = np.eye(3)
    >>> R, t, res = rigid_fit(ref, (ref + [1.0, 2.0, 3.0])[None])
    >>> t.round(12), float(res[0]) < 1e-12
    (array([[1., 2., 3.]]), True)
    """
    ref = np.asarray(ref, float)
    cur = np.asarray(cur, float)
    cr = ref.mean(axis=0)
    cc = cur.mean(axis=1)
    A = ref - cr
    B = cur - cc[:, None, :]
    H = np.einsum("ki,nkj->nij", A, B)               # sum_k a_k b_k^T
    U, _, Vt = np.linalg.svd(H)
    V = np.transpose(Vt, (0, 2, 1))
    d = np.sign(np.linalg.det(V @ np.transpose(U, (0, 2, 1))))
    D = np.tile(np.eye(3), (cur.shape[0], 1, 1))
    D[:, 2, 2] = d
    R = V @ D @ np.transpose(U, (0, 2, 1))
    t = cc - np.einsum("nij,j->ni", R, cr)
    fit = np.einsum("nij,kj->nki", R, ref) + t[:, None, :]
    residual = np.sqrt(np.mean(np.sum((cur - fit) ** 2, axis=2), axis=1))
    return R, t, residual


def deck_from_markers(time, deck_points: dict, carried_point=None, reference: int = 0,
                      reference_pitch: float = 0.0, neutral_points=None, where: str = "") -> DeckPose:
    """The deck's pose from its markers by a rigid-body fit per frame.

    The rigid body is the markers' mean shape over the recording (a first fit
    against one configuration brings every frame into common coordinates), so
    no single noisy frame becomes the body. The pose is measured from the
    deck's *neutral* pose (level, at its origin): the markers' positions
    ``neutral_points`` in a static recording of the deck at neutral, or, without
    one, their configuration in frame ``reference`` of this recording (which is
    then taken as neutral, tilted by ``reference_pitch``).

    Parameters
    ----------
    time : array (n,)
        s.
    deck_points : dict[str, array (n, 3)]
        Three or more deck markers in model axes (x forward, y up, z lateral), m,
        complete (gaps filled).
    carried_point : array (3,), optional
        The ankle's position at frame ``reference`` (model axes), m: the deck
        point under it is the one whose displacement becomes ``x, y``. Default:
        the deck markers' centroid.
    reference : int
        The frame of ``carried_point`` (and the neutral frame without ``neutral_points``).
    reference_pitch : float
        The deck's pitch at the neutral configuration, rad (0: level).
    neutral_points : array (k, 3), optional
        The markers at the deck's neutral pose, same order as ``deck_points``, m.
    where : str
        File, for messages.

    Returns
    -------
    DeckPose
        x, y [m], pitch [rad], and the per-frame fit residual [m].

    Raises
    ------
    DataError
        Fewer than three markers, or markers on one line.

    Examples
    --------
    >>> pose = deck_from_markers(t, md.deck, carried_point=md.points["RANK"][0])   # doctest: +SKIP
    >>> 1e3 * pose.residual.mean()                                                 # doctest: +SKIP
    0.21
    """
    labels = list(deck_points)
    if len(labels) < 3:
        raise DataError(f"{where}: {len(labels)} deck marker(s) ({', '.join(labels) or 'none'}); the rigid-body "
                        "fit needs three or more")
    cur = np.stack([np.asarray(deck_points[k], float) for k in labels], axis=1)      # (n, k, 3)
    if not np.all(np.isfinite(cur)):
        i = int(np.flatnonzero(~np.all(np.isfinite(cur), axis=(1, 2)))[0])
        raise DataError(f"{where}: a deck marker is missing at frame index {i}; fill its gaps first")
    body0 = cur[reference] if neutral_points is None else np.asarray(neutral_points, float)
    sv = np.linalg.svd(body0 - body0.mean(axis=0), compute_uv=False)
    if sv[1] < 1e-3:
        raise DataError(f"{where}: the deck markers {', '.join(labels)} lie on one line (spread "
                        f"{sv[1] * 1e3:.2g} mm across it); the pitch is then undetermined: add a marker off the line")
    R, t, _ = rigid_fit(body0, cur)
    shape = np.einsum("nji,nkj->nki", R, cur - t[:, None, :]).mean(axis=0)        # in body0's coordinates
    R, t, res = rigid_fit(shape, cur)
    if neutral_points is None:
        R0, t0 = R[reference], t[reference]
    else:
        R0, t0 = np.eye(3), np.zeros(3)
    a_ref = cur[reference].mean(axis=0) if carried_point is None else np.asarray(carried_point, float)
    body = R[reference].T @ (a_ref - t[reference])       # the carried point in body coordinates
    a = np.einsum("nij,j->ni", R, body) + t
    a_neutral = R0 @ body + t0
    f = np.einsum("nij,j->ni", R, R0.T[:, 0])            # the neutral forward axis, now
    pitch = np.unwrap(np.arctan2(-f[:, 1], f[:, 0])) + reference_pitch
    what = "the ankle marker's" if carried_point is not None else "the deck markers' centroid's"
    neutral = ("the static recording's (neutral) pose" if neutral_points is not None else
               f"frame index {reference}, taken as neutral (level"
               + (f" at {np.degrees(reference_pitch):g} deg" if reference_pitch else "") + ", at the origin)")
    return DeckPose(np.asarray(time, float), a[:, 0] - a_neutral[0], a[:, 1] - a_neutral[1], pitch, res,
                    f"markers ({len(labels)}: {', '.join(labels)}), rigid-body fit",
                    [f"deck displacement: {what} deck point, from {neutral}"])


def deck_from_log(log, ankle_offset=(0.0, 0.0), time_offset: float = 0.0) -> DeckPose:
    """The deck's pose from a motion-base log, at the ankle's deck point.

    Parameters
    ----------
    log : DeckLog
        From :func:`~nmsk_ocp.recording.deck_logs.read_deck_log`.
    ankle_offset : (float, float)
        The ankle's deck point relative to the log's reference point on the
        level deck (forward, up), m; it turns with the pitch.
    time_offset : float
        Added to the log's time (to the kinematics clock), s.

    Examples
    --------
    >>> from nmsk_ocp.recording.deck_logs import DeckLog
    >>> log = DeckLog(np.array([0.0, 1.0]), np.zeros(2), np.zeros(2), np.array([0.0, 0.1]), "m.csv")
    >>> pose = deck_from_log(log, ankle_offset=(0.5, 0.0))
    >>> round(float(pose.y[1]), 5)                        # the ankle 0.5 m forward dips as the deck pitches
    -0.04992
    """
    dx, dy = (float(v) for v in ankle_offset)
    c, s = np.cos(log.pitch), np.sin(log.pitch)
    x = log.x + dx * c + dy * s - dx
    y = log.y - dx * s + dy * c - dy
    notes = [f"deck from the motion-base log {log.path}"]
    if dx or dy:
        notes.append(f"moved to the ankle's deck point ({dx:g}, {dy:g}) m from the log's reference point")
    return DeckPose(log.time + time_offset, x, y, log.pitch.copy(), None, f"motion-base log {log.path}", notes)


def _highpass(x, fs, cutoff, order=2):
    sos = butter(order, cutoff, btype="high", fs=fs, output="sos")
    return sosfiltfilt(sos, x)


def deck_from_imu(time, acc_x, acc_y, gyro, highpass_hz: float = 0.2, gravity: float = 9.80665,
                  where: str = "IMU") -> DeckPose:
    """The deck's pose from an IMU on it: integration with drift removal by high-pass filtering.

    Pitch is the integral of the pitch rate; the accelerometer's specific
    force is turned into the inertial frame by that pitch and gravity is
    added back (``a = R(p) f + (0, -g)``); velocity and displacement are
    integrated, each integral high-passed (zero-lag 2nd-order Butterworth at
    ``highpass_hz``) to remove the drift of the sensors' bias. The result has
    **no DC displacement**: its mean is zero and motion slower than about
    ``highpass_hz`` is lost, so it suits oscillating decks, not a slow
    drift or a held tilt. The first and last ``2 / highpass_hz`` seconds,
    where the filters' edge transients are, are left out of the result.

    Parameters
    ----------
    time : array (n,)
        s, uniform.
    acc_x, acc_y : array (n,)
        Specific force along the deck's forward and up axes, m/s^2 (reads
        ``+g`` on ``acc_y`` at rest).
    gyro : array (n,)
        Pitch rate, rad/s, toe-down positive.
    highpass_hz : float
        Hz.

    Examples
    --------
    >>> t = np.arange(0, 30, 0.01)
    >>> w = 2 * np.pi * 1.0                                  # 50 mm of surge at 1 Hz
    >>> pose = deck_from_imu(t, -0.05 * w**2 * np.sin(w * t), np.full(t.size, 9.80665), 0 * t)
    >>> float(pose.time[0]), bool(np.abs(pose.x - 0.05 * np.sin(w * pose.time)).max() < 1e-3)
    (10.0, True)
    """
    t = np.asarray(time, float)
    fs = (t.size - 1) / (t[-1] - t[0])
    if not 0 < highpass_hz < fs / 2:
        raise DataError(f"{where}: highpass_hz {highpass_hz} must lie in (0, {fs / 2}) Hz")
    g = np.asarray(gyro, float)
    pitch = _highpass(cumulative_trapezoid(g - g.mean(), t, initial=0.0), fs, highpass_hz)
    c, s = np.cos(pitch), np.sin(pitch)
    fx, fy = np.asarray(acc_x, float), np.asarray(acc_y, float)
    ax = fx * c + fy * s
    ay = -fx * s + fy * c - gravity
    out = []
    for a in (ax, ay):
        v = _highpass(cumulative_trapezoid(a - a.mean(), t, initial=0.0), fs, highpass_hz)
        out.append(_highpass(cumulative_trapezoid(v, t, initial=0.0), fs, highpass_hz))
    edge = 2.0 / highpass_hz
    keep = (t >= t[0] + edge) & (t <= t[-1] - edge)
    if keep.sum() < 2:
        raise DataError(f"{where}: the IMU recording ({t[-1] - t[0]:.3g} s) is shorter than the drift filters' "
                        f"edge transients ({edge:g} s at each end for highpass_hz {highpass_hz:g}); record longer "
                        "or raise highpass_hz")
    return DeckPose(t[keep], out[0][keep], out[1][keep], pitch[keep], None,
                    f"IMU ({where}), integrated, high-pass {highpass_hz:g} Hz",
                    [f"IMU deck pose: high-pass at {highpass_hz:g} Hz after each integration, so it has no DC "
                     "displacement (a held offset or tilt, or motion slower than the cut-off, is not seen)",
                     f"IMU deck pose: the first and last {edge:g} s (2 / highpass_hz) are left out, where the drift "
                     "filters' edge transients are"])


def pose_at(pose: DeckPose, target_time, rate: float) -> DeckPose:
    """The pose on the trial's time base (a cubic spline; first an anti-aliasing zero-lag
    low-pass at 0.4 x ``rate`` when the pose is sampled faster). Never extrapolated.

    Examples
    --------
    >>> p = still_deck(np.arange(11) * 0.1)
    >>> pose_at(p, [0.25, 0.5], 10.0).x
    array([0., 0.])
    """
    target_time = np.asarray(target_time, float)
    t = pose.time
    if t.size == target_time.size and np.allclose(t, target_time, rtol=0, atol=1e-9):
        return pose
    fs = (t.size - 1) / (t[-1] - t[0])
    rows = pose.as_rows()
    if fs > 1.25 * rate:
        rows = butter_lowpass(rows, fs, 0.4 * rate)
    x, y, p = resample(t, rows, target_time)
    res = None if pose.residual is None else np.interp(target_time, t, pose.residual)
    return DeckPose(target_time, x, y, p, res, pose.source, list(pose.notes))
