"""Synthetic lab recordings with a known truth: for tests, benchmarks and the shipped demo.

:func:`write_lab_recording` turns a known motion into what a lab would have
recorded, as a C3D file:

* markers from the skeleton's forward kinematics (the model's ``points``
  Function): ``RANK`` at the ankle, ``RKNE`` at the knee, ``RGTR`` at the hip,
  ``RACR`` on the HAT line, ``RASI``/``RPSI`` fixed to the HAT, ``RHEE``/``RMT5``
  and four ``DECK`` markers fixed to the deck, which moves in surge, heave
  and pitch; plus white marker noise and optional gaps;
* raw EMG at 2 kHz: white noise modulated by each muscle's known envelope
  (1 = its MVC level), times a channel gain, plus a DC offset and mains hum;
  optionally dead (all-zero) and extra live channels.

An MVC recording is written the same way from an envelope that holds 1 in
sustained contractions (:func:`mvc_envelopes`). :func:`make_demo` writes the
shipped demo (``nmsk_ocp/data/demo/lab``) from a synthetic squat of demo
subject S3's truth model on a moving deck; run it as a script to rebuild it::

    python -m nmsk_ocp.synth.lab_demo nmsk_ocp/data/demo/lab

Example
-------
>>> import nmsk_ocp as nm
>>> model = nm.build_model("consistent", height=1.75, mass=75.0)
>>> s = analytic_session(duration=4.0)
>>> truth = write_lab_recording("/tmp/lab.c3d", s["time"], s["angles_deg"], s["deck"],
...                             s["envelopes"], model)                    # doctest: +SKIP
"""

from __future__ import annotations

import json
import os

import numpy as np
from scipy.interpolate import make_interp_spline

from nmsk_ocp.base.names import MUSCLES

#: Channel labels of the synthetic EMG, lab style (the map turns them into muscle names).
EMG_LABELS = {"GLU": "Glut_max.EMG1", "RF": "Rect_fem.EMG2", "VAS": "Vast_lat.EMG3", "BF": "Biceps_fem.EMG4",
              "TA": "Tib_ant.EMG5", "GAS": "Gastroc_med.EMG6", "SOL": "Soleus.EMG7"}
#: Deck-frame positions of the deck markers relative to the ankle's deck point (forward, up, lateral), m.
DECK_OFFSETS = {"DECK1": (0.45, -0.08, 0.35), "DECK2": (0.45, -0.08, -0.35),
                "DECK3": (-0.35, -0.08, -0.35), "DECK4": (-0.35, -0.08, 0.35)}
#: Deck-frame positions of the foot markers (the foot stands on the deck), m.
FOOT_OFFSETS = {"RHEE": (-0.06, -0.05, 0.10), "RMT5": (0.14, -0.06, 0.13)}


def _pitch_rotate(d, pitch):
    """Deck-frame offsets (k, 3) turned by pitch (n,) toe-down: (n, k, 3) in model axes."""
    d = np.asarray(d, float)
    c, s = np.cos(pitch)[:, None], np.sin(pitch)[:, None]
    x = d[None, :, 0] * c + d[None, :, 1] * s
    y = -d[None, :, 0] * s + d[None, :, 1] * c
    z = np.broadcast_to(d[None, :, 2], x.shape)
    return np.stack([x, y, z], axis=2)


def body_markers(model, angles_deg, deck, p=None) -> dict:
    """Model-frame marker positions (x forward, y up, z lateral), m, from the ``points`` Function.

    Parameters
    ----------
    model : Model
    angles_deg : array (3, n)
        ankle, knee, hip, degrees.
    deck : array (3, n)
        x [m], y [m], pitch [rad].

    Returns
    -------
    dict[str, ndarray (n, 3)]
        The default marker set and ``DECK1..DECK4``.

    Examples
    --------
    >>> pts = body_markers(model, np.array([[10.0], [-30.0], [20.0]]), np.zeros((3, 1)))  # doctest: +SKIP
    >>> sorted(pts)[:3]                                                                    # doctest: +SKIP
    ['DECK1', 'DECK2', 'DECK3']
    """
    angles_deg = np.asarray(angles_deg, float)
    deck = np.asarray(deck, float)
    n = angles_deg.shape[1]
    deck9 = np.zeros((9, n))
    deck9[:3] = deck
    out = model.evaluate("points", p=p, q=np.radians(angles_deg), deck=deck9)
    knee, hip, head = (np.asarray(out[k]).reshape(2, n).T for k in ("knee", "hip", "head"))
    ankle = deck[:2].T

    def lat(xy, z):
        return np.column_stack([xy, np.full(n, z)])

    e3 = (head - hip) / np.linalg.norm(head - hip, axis=1, keepdims=True)
    n3 = np.column_stack([e3[:, 1], -e3[:, 0]])          # forward normal of the HAT
    pts = {"RANK": lat(ankle, 0.10), "RKNE": lat(knee, 0.10), "RGTR": lat(hip, 0.12),
           "RACR": lat(hip + 0.8 * (head - hip), 0.18),
           "RASI": lat(hip + 0.06 * e3 + 0.10 * n3, 0.12), "RPSI": lat(hip + 0.12 * e3 - 0.10 * n3, 0.05)}
    base = np.column_stack([ankle, np.zeros(n)])[:, None, :]
    for group in (FOOT_OFFSETS, DECK_OFFSETS):
        rot = _pitch_rotate(list(group.values()), deck[2]) + base
        for i, k in enumerate(group):
            pts[k] = rot[:, i, :]
    return pts


def model_to_lab(p) -> np.ndarray:
    """Model axes (x forward, y up, z lateral right) -> a C3D lab frame (X forward, Y left, Z up).

    Examples
    --------
    >>> model_to_lab(np.array([[1.0, 2.0, 3.0]]))
    array([[ 1., -3.,  2.]])
    """
    p = np.asarray(p, float)
    return np.column_stack([p[:, 0], -p[:, 2], p[:, 1]])


def analytic_session(duration: float = 20.0, rate: float = 100.0, seed: int = 0, deck_phase: float = 0.0) -> dict:
    """A known motion: slow squats with sway on a deck moving in surge, heave and pitch
    (level and at its origin at t = 0 when ``deck_phase`` is 0), and envelopes swinging
    between 0.05 and 0.6 of MVC.

    Returns
    -------
    dict
        ``time`` (n,) s; ``angles_deg`` (3, n); ``deck`` (3, n) x [m], y [m], pitch [rad];
        ``envelopes`` (7, n) fraction of MVC.

    Examples
    --------
    >>> s = analytic_session(2.0)
    >>> s["angles_deg"].shape, bool(s["envelopes"].min() >= 0.05)
    ((3, 201), True)
    """
    rng = np.random.default_rng(seed)
    t = np.arange(int(round(duration * rate)) + 1) / rate
    w = 2 * np.pi
    knee = -35.0 - 15.0 * np.sin(w * 0.25 * t) + 2.0 * np.sin(w * 0.9 * t + 1.0)
    ankle = 14.0 - 0.35 * (knee + 35.0) + 1.5 * np.sin(w * 0.6 * t)
    hip = 30.0 - 0.45 * (knee + 35.0) + 2.0 * np.sin(w * 0.45 * t + 0.5)
    # with deck_phase 0 the deck starts level and at its origin, as every thesis profile does
    ph = deck_phase
    deck = np.vstack([0.04 * np.sin(w * 0.35 * t + ph) + 0.01 * np.sin(w * 1.1 * t + ph),
                      0.025 * np.sin(w * 0.5 * t + ph),
                      np.radians(3.0) * np.sin(w * 0.3 * t + ph)])
    env = np.empty((len(MUSCLES), t.size))
    for i in range(len(MUSCLES)):
        f1, f2 = rng.uniform(0.15, 0.6), rng.uniform(0.6, 1.5)
        ph1, ph2 = rng.uniform(0, 2 * np.pi, 2)
        s = 0.75 * np.sin(w * f1 * t + ph1) + 0.25 * np.sin(w * f2 * t + ph2)
        env[i] = 0.325 + 0.275 * s
    return {"time": t, "angles_deg": np.vstack([ankle, knee, hip]), "deck": deck, "envelopes": env}


def mvc_envelopes(duration: float = 19.0, rate: float = 100.0, contractions=((1.0, 5.0), (7.0, 5.0), (13.0, 5.0)),
                  rest: float = 0.03, ramp_s: float = 0.1) -> tuple:
    """Envelopes (7, n) of an MVC recording: ``rest`` between sustained contractions at 1.

    ``contractions``: (start [s], length [s]) pairs. Returns ``(time, envelopes)``.

    Examples
    --------
    >>> t, e = mvc_envelopes()
    >>> round(float(e[0, 300]), 3)                       # at 3 s, inside the first contraction
    1.0
    """
    t = np.arange(int(round(duration * rate)) + 1) / rate
    on = sum(0.5 * (np.tanh((t - a) / ramp_s) - np.tanh((t - a - d) / ramp_s)) for a, d in contractions)
    e = rest + (1.0 - rest) * np.clip(on, 0, 1)
    return t, np.tile(e, (len(MUSCLES), 1))


def write_lab_recording(path, time, angles_deg, deck, envelopes, model, *, p=None, emg_rate: float = 2000.0,
                        gains_v=None, dc_v: float = 0.012, hum_v: float = 4e-5, hum_hz: float = 50.0,
                        marker_noise_m: float = 2e-4, gaps=None, dead_channels=("Sensor 8.EMG8",),
                        extra_emg: int = 0, extra_markers: int = 0, extra_analogs=None, labels=None,
                        marker_prefix: str = "", markers: bool = True, seed: int = 0) -> dict:
    """Write what a lab would record of a known motion to a C3D file (see the module docstring).

    Parameters
    ----------
    path : str
        The .c3d file.
    time : array (n,)
        Marker frame times, s, uniform (its rate is the point rate).
    angles_deg : array (3, n)
        ankle, knee, hip, degrees.
    deck : array (3, n)
        x [m], y [m], pitch [rad].
    envelopes : array (7, n)
        Each muscle's envelope as a fraction of its MVC level.
    model : Model
        Its ``points`` Function places the markers.
    emg_rate : float
        Hz, a whole multiple of the point rate.
    gains_v : array (7,), optional
        Raw RMS at the MVC level, V (default 0.2-0.5 mV).
    dc_v, hum_v, hum_hz : float
        DC offset [V], mains hum amplitude [V] and frequency [Hz] on every EMG channel.
    marker_noise_m : float
        White noise on each marker coordinate, m.
    gaps : dict[str, list of (t0, duration)], optional
        Marker name -> gaps (s) written as missing.
    dead_channels : sequence of str
        Labels of extra all-zero analog channels.
    extra_emg, extra_markers : int
        Extra live EMG channels (unmapped) and extra markers (left-side copies).
    extra_analogs : dict[str, array (n * emg_rate / rate,)], optional
        More analog channels written as they are (e.g. a trigger), V.
    labels : dict, optional
        Muscle -> channel label (default :data:`EMG_LABELS`).
    marker_prefix : str
        Prepended to body-marker labels (e.g. ``"S3:"``, as Vicon writes them).
    markers : bool
        False writes the analog channels only (an MVC recording without motion capture).
    seed : int

    Returns
    -------
    dict
        ``markers`` (lab frame, m, before noise and gaps), ``labels``, ``gains_v``,
        ``emg_time``, ``envelope_at_emg`` (7, m).

    Examples
    --------
    >>> truth = write_lab_recording("/tmp/t.c3d", s["time"], s["angles_deg"], s["deck"],
    ...                             s["envelopes"], model)            # doctest: +SKIP
    """
    from nmsk_ocp.recording.writers import write_c3d
    rng = np.random.default_rng(seed)
    time = np.asarray(time, float)
    n = time.size
    rate = (n - 1) / (time[-1] - time[0])
    q = int(round(emg_rate / rate))
    labels = dict(EMG_LABELS if labels is None else labels)
    pts_model = body_markers(model, angles_deg, deck, p)
    for k in range(extra_markers):
        src = ("RASI", "RPSI", "RGTR", "RKNE", "RANK", "RHEE", "RMT5", "RACR")[k % 8]
        mirror = pts_model[src].copy()
        mirror[:, 2] = -mirror[:, 2] - 0.02 * (k // 8)
        pts_model["L" + src[1:] + ("" if k < 8 else str(k // 8))] = mirror
    lab = {name: model_to_lab(v) for name, v in pts_model.items()}
    points = {}
    for name, v in lab.items():
        noisy = v + marker_noise_m * rng.standard_normal(v.shape)
        for t0, dur in (gaps or {}).get(name, ()):
            i0 = int(round((t0 - time[0]) * rate))
            noisy[i0:i0 + int(round(dur * rate))] = np.nan
        label = name if name.startswith("DECK") else marker_prefix + name
        points[label] = noisy
    m = n * q
    te = time[0] + np.arange(m) / emg_rate
    spl = make_interp_spline(time, np.asarray(envelopes, float), k=3, axis=1)
    env = np.clip(spl(np.clip(te, time[0], time[-1])), 0.0, None)
    gains = rng.uniform(2e-4, 5e-4, len(MUSCLES)) if gains_v is None else np.asarray(gains_v, float)
    analogs = {}
    for i, mus in enumerate(MUSCLES):
        hum = hum_v * np.sin(2 * np.pi * hum_hz * te + rng.uniform(0, 2 * np.pi))
        analogs[labels[mus]] = gains[i] * env[i] * rng.standard_normal(m) + dc_v * rng.uniform(0.5, 1.5) + hum
    for k in range(extra_emg):
        f = rng.uniform(0.2, 1.0)
        e = 0.3 + 0.2 * np.sin(2 * np.pi * f * te + rng.uniform(0, 2 * np.pi))
        analogs[f"Extra{k + 1}.EMG{8 + k + len(dead_channels)}"] = 3e-4 * e * rng.standard_normal(m) + dc_v
    for d in dead_channels:
        analogs[d] = np.zeros(m)
    for k, v in (extra_analogs or {}).items():
        analogs[k] = np.asarray(v, float)
    write_c3d(path, points if markers else {}, rate, analogs, emg_rate, point_unit="mm", analog_unit="V",
              first_frame=int(round(time[0] * rate)))
    return {"markers": lab, "labels": labels, "gains_v": gains, "emg_time": te, "envelope_at_emg": env}


def write_deck_static(path, model, duration: float = 1.0, rate: float = 100.0, marker_noise_m: float = 2e-4,
                      seed: int = 0) -> None:
    """A static recording of the deck markers at the deck's neutral pose (level, at its origin).

    Examples
    --------
    >>> write_deck_static("/tmp/deck_static.c3d", model)        # doctest: +SKIP
    """
    from nmsk_ocp.recording.writers import write_c3d
    rng = np.random.default_rng(seed)
    n = int(round(duration * rate)) + 1
    pts = body_markers(model, np.tile([[5.0], [-10.0], [10.0]], (1, n)), np.zeros((3, n)))
    deck = {k: model_to_lab(v) + marker_noise_m * rng.standard_normal((n, 3)) for k, v in pts.items()
            if k.startswith("DECK")}
    write_c3d(path, deck, rate, point_unit="mm")


def channel_map_text(labels=None, marker_prefix: str = "") -> str:
    """A channel-map YAML for a recording of :func:`write_lab_recording`.

    Examples
    --------
    >>> print(channel_map_text()[:40])
    # Channel map of the synthetic lab recor
    """
    labels = dict(EMG_LABELS if labels is None else labels)
    lines = ["# Channel map of the synthetic lab recording: the model's muscles -> analog labels,",
             "# marker-set names -> point labels (docs/recording.md).", "emg:"]
    lines += [f'  {m}: "{labels[m]}"' for m in MUSCLES]
    if marker_prefix:
        lines.append("markers:")
        lines += [f'  {k}: "{marker_prefix}{k}"' for k in ("RASI", "RPSI", "RGTR", "RKNE", "RANK", "RHEE", "RMT5",
                                                            "RACR")]
    lines.append("deck_markers: [DECK1, DECK2, DECK3, DECK4]")
    return "\n".join(lines) + "\n"


def make_demo(folder, seed: int = 3, duration: float = 10.0) -> dict:
    """Write the shipped lab demo: ``S3_lab.c3d``, ``S3_mvc.c3d`` (analogs only), ``S3_deck_static.c3d``
    (the deck markers at the deck's neutral pose), ``S3_map.yaml``, ``S3_lab_truth.json``.

    The motion is a synthetic 10 s squat (:func:`nmsk_ocp.synth.generate_trial`)
    of demo subject S3's truth model (``nmsk_ocp/data/demo/S3``, the same
    Fiso scales as its synthetic trials) on the deck's combined 3-DOF profile,
    so the imported trial calibrates to those scales. The deck profile starts
    1 s into the combined motion, away from its neutral pose, hence the static
    deck recording. EMG has a DC offset and 50 Hz hum; one channel is dead;
    three markers have short gaps.

    Examples
    --------
    >>> make_demo("/tmp/lab")                                   # doctest: +SKIP
    """
    from nmsk_ocp.model.assembly import build_model
    from nmsk_ocp.synth.generator import NoiseSpec, TrialSpec, generate_trial
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    s3 = os.path.join(here, "data", "demo", "S3")
    truth = build_model(os.path.join(s3, "S3_truth_model.yaml"))
    spec = TrialSpec("S3_lab", "squat", duration=duration, deck={"profile": "combined"})
    trial, record = generate_trial(truth, spec, noise=NoiseSpec(emg=0.0, angle_deg=0.0, metabolic=0.0), seed=seed)
    os.makedirs(folder, exist_ok=True)
    prefix = "S3:"
    gaps = {"RKNE": [(3.20, 0.05)], "DECK2": [(6.41, 0.07)], "RACR": [(8.0, 0.03)]}
    lab = write_lab_recording(os.path.join(folder, "S3_lab.c3d"), trial.time, trial.angles_deg, trial.platform,
                              trial.emg, truth, gaps=gaps, marker_prefix=prefix, seed=seed)
    t_mvc, e_mvc = mvc_envelopes(8.6, contractions=((0.6, 2.2), (3.3, 2.2), (6.0, 2.2)))
    ref = np.array([[2.0], [-5.0], [5.0]])               # standing, deg
    write_lab_recording(os.path.join(folder, "S3_mvc.c3d"), t_mvc, np.tile(ref, (1, t_mvc.size)),
                        np.zeros((3, t_mvc.size)), e_mvc, truth, gains_v=lab["gains_v"], dead_channels=(),
                        markers=False, seed=seed + 1)          # the same electrodes: the same gains
    write_deck_static(os.path.join(folder, "S3_deck_static.c3d"), truth, seed=seed + 2)
    with open(os.path.join(folder, "S3_map.yaml"), "w", encoding="utf-8") as f:
        f.write(channel_map_text(marker_prefix=prefix))
    with open(os.path.join(s3, "S3_squat.truth.json")) as f:
        fiso = json.load(f).get("fiso_scale")
    info = {"what": "synthetic lab recording of demo subject S3 (nmsk_ocp.synth.lab_demo.make_demo)",
            "seed": seed, "trial": record["spec"], "truth_model": "../S3/S3_truth_model.yaml", "fiso_scale": fiso,
            "gaps_s": gaps, "emg": {"rate_hz": 2000.0, "dc_v": "0.006-0.018", "hum_hz": 50.0, "hum_v": 4e-5,
                                    "dead_channel": "Sensor 8.EMG8"},
            "marker_noise_m": 2e-4, "subject": "../S3/S3.yaml"}
    with open(os.path.join(folder, "S3_lab_truth.json"), "w", encoding="utf-8") as f:
        json.dump(info, f, indent=1)
    return info


if __name__ == "__main__":                                    # pragma: no cover - the demo builder
    import sys
    out = sys.argv[1] if len(sys.argv) > 1 else os.path.join("nmsk_ocp", "data", "demo", "lab")
    print(json.dumps(make_demo(out), indent=1))
