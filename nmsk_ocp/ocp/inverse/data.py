"""Measurements with a known answer: trials sampled from optimal-control solutions at known goal weights.

:func:`simulate_measurement` solves a bracing problem (the occupant in a posture at rest at both
ends, activations steady at the start, under a deck motion) for goals with known weights, and
:func:`trial_from_result` samples the solution as a trial CSV would hold it (angles in deg, the
excitations as the EMG envelopes, the commanded deck with its derivatives), with the noise of
:class:`nmsk_ocp.synth.NoiseSpec` (white angle noise [deg]; relative EMG noise low-passed at 6 Hz).
:func:`write_demo` writes the shipped demo trial of ``configs/identify_strategy_demo.yaml``.

Example
-------
>>> import nmsk_ocp as nm
>>> from nmsk_ocp.deck import DeckMotion
>>> from nmsk_ocp.ocp import goals
>>> model = nm.build_model("consistent", height=1.75, mass=75.0, activation_smoothing=0.2)
>>> deck = DeckMotion.chirp("surge", 0.042, f0=0.6, kf=0.3, duration=2.0)
>>> trial, result = simulate_measurement(model, deck, [goals.Effort(exponent=2)], 2.0, 20)   # doctest: +SKIP
"""

from __future__ import annotations

import json
import os

import numpy as np

from nmsk_ocp.base.errors import SolverError
from nmsk_ocp.base.names import DECK, JOINTS, MUSCLES

#: The semi-squat the generated trials hold [deg] (ankle, knee, hip).
POSTURE_DEG = (20.0, -40.0, 30.0)
#: The demo trial: deck, horizon, grid and the goals' raw weights (the truth the demo recovers).
DEMO = {"duration": 4.0, "n_intervals": 40, "deck": {"axis": "surge", "amplitude": 0.042, "f0": 0.4, "kf": 0.3},
        "weights": {"effort": 1.0, "head_stability": 0.05, "posture": 10.0}, "seed": 7}


def bracing_problem(model, deck, goals, duration, n_intervals, posture_deg=POSTURE_DEG, scheme="hermite-simpson"):
    """The generating problem: ``goals`` from ``posture_deg`` at rest (activations steady) to it at rest,
    knee within [-90, -5] deg, under ``deck`` over ``[deck.start, deck.start + duration]``."""
    from nmsk_ocp.ocp.problem import OptimalControlProblem
    from nmsk_ocp.ocp.transcription import DirectCollocation
    q0 = np.radians(np.asarray(posture_deg, float))
    pr = OptimalControlProblem(model, deck, duration=duration, goals=list(goals),
                               transcription=DirectCollocation(scheme, n_intervals), name="measurement")
    pr.initial_posture(q0)
    pr.start_steady()
    pr.final_posture(q0)
    pr.bound("knee", path=np.radians([-90.0, -5.0]))
    return pr


def excitation_delay(model, parameters=None) -> np.ndarray:
    """The excitation control's clock shift [s] per muscle (7,): the control at ``t`` is the EMG envelope
    of ``t - delay`` (docs/model.md section 1.5); 0 for a model without one."""
    f = getattr(model, "excitation_delay", None)
    if f is None:
        return np.zeros(len(MUSCLES))
    return np.asarray(f(model.p0 if parameters is None else parameters), float).ravel()


def trial_from_result(result, deck=None, rate: float = 100.0, noise=None, seed: int = 0, name: str = "ocp_trial",
                      delay=None):
    """A trial sampled from an optimal-control Result at ``rate`` [Hz].

    Angles: a cubic spline through the grid points [deg]; EMG: the excitations (linear between the
    grid points, as the transcription has them) on the EMG's clock, ``e(t) = u(t + delay)`` per muscle
    (``delay`` [s], :func:`excitation_delay`; held after the horizon's end); the deck: ``deck``
    evaluated exactly (with its velocity and acceleration columns), else the deck motion of the
    Result's deck columns (:meth:`~nmsk_ocp.deck.DeckMotion.from_trajectory`). ``noise`` (a
    :class:`~nmsk_ocp.synth.NoiseSpec`, default none) adds white angle noise [deg] and relative
    EMG noise low-passed at 6 Hz, seeded by ``seed``.
    """
    from scipy.interpolate import make_interp_spline

    from nmsk_ocp.deck.motion import DeckMotion
    from nmsk_ocp.signals.processing import butter_lowpass
    from nmsk_ocp.trials.trial import Trial
    n = int(np.floor((result.time[-1] - result.time[0]) * rate + 1e-9)) + 1
    t = result.time[0] + np.arange(n) / rate
    ang = np.array([make_interp_spline(result.time, np.degrees(result.trajectory(j)), k=3)(t) for j in JOINTS])
    d = np.zeros(len(MUSCLES)) if delay is None else np.broadcast_to(np.asarray(delay, float), (len(MUSCLES),))
    emg = np.array([np.interp(t + d[i], result.time, result.trajectory(f"excitation_{m}"))
                    for i, m in enumerate(MUSCLES)])
    deck = deck if deck is not None else DeckMotion.from_trajectory(result, name=f"{name} deck")
    D = deck.evaluate(np.clip(t, deck.start, deck.end))
    derivatives = {c: D[DECK.index(c)] for c in DECK[3:]}
    if noise is not None:
        rng = np.random.default_rng(seed)
        white = rng.standard_normal((len(MUSCLES), n))
        en = butter_lowpass(white, rate, 6.0)
        en /= en.std(axis=1, keepdims=True)
        emg = emg * (1.0 + noise.emg * en)
        ang = ang + noise.angle_deg * rng.standard_normal(ang.shape)
    return Trial.from_arrays(t, D[:3], ang, np.clip(emg, 0.0, 1.5), derivatives=derivatives, name=name)


def simulate_measurement(model, deck, goals, duration, n_intervals, rate=100.0, noise=None, seed=0,
                         posture_deg=POSTURE_DEG, options=None, name="ocp_trial"):
    """Solve :func:`bracing_problem` for ``goals`` (tolerance 1e-8) and sample it (:func:`trial_from_result`).
    Returns ``(trial, result)``; raises SolverError when the solve fails."""
    from nmsk_ocp.ocp.solver import IpoptOptions, solve
    pr = bracing_problem(model, deck, goals, duration, n_intervals, posture_deg)
    res = solve(pr, options or IpoptOptions(tol=1e-8, constr_viol_tol=1e-8), resimulate=False)
    if not res.success:
        raise SolverError(f"the generating solve did not converge ({res.status})")
    return trial_from_result(res, deck, rate, noise, seed, name, delay=excitation_delay(model, pr.parameters)), res


def write_demo(folder) -> dict:
    """Write the demo trial (``identify_demo.csv.gz``, noisy as :class:`~nmsk_ocp.synth.NoiseSpec`'s
    defaults) and its truth (``identify_demo.truth.json``: the generating goals and raw weights)."""
    from nmsk_ocp.deck.motion import DeckMotion
    from nmsk_ocp.model.assembly import build_model
    from nmsk_ocp.ocp.goals import Effort, HeadStability, PostureTracking
    from nmsk_ocp.synth.generator import NoiseSpec
    from nmsk_ocp.trials.trial import Trial, save_trial
    model = build_model("consistent", height=1.75, mass=75.0, activation_smoothing=0.2)
    d = DEMO
    deck = DeckMotion.chirp(duration=d["duration"], name="surge_demo", **d["deck"])
    w = d["weights"]
    goals = [Effort(weight=w["effort"], exponent=2), HeadStability(weight=w["head_stability"]),
             PostureTracking(weight=w["posture"], reference=np.radians(POSTURE_DEG))]
    trial, res = simulate_measurement(model, deck, goals, d["duration"], d["n_intervals"], noise=NoiseSpec(),
                                      seed=d["seed"], name="identify_demo")
    os.makedirs(folder, exist_ok=True)
    # quantized far below the noise (angles 1e-4 deg against 0.02 deg), so the file stays small
    trial = Trial.from_arrays(trial.time, np.round(trial.platform, 7), np.round(trial.angles_deg, 4),
                              np.round(trial.emg, 5), name=trial.name,
                              derivatives={k: np.round(v, 6) for k, v in trial.derivatives.items()})
    save_trial(trial, os.path.join(folder, "identify_demo.csv.gz"))
    truth = {"generator": "nmsk_ocp.ocp.inverse.data.write_demo", "raw_weights": w,
             "goals": [g.describe() for g in goals], "noise": {"emg": NoiseSpec().emg,
                                                               "angle_deg": NoiseSpec().angle_deg},
             "model": {"parameters": "consistent", "height": 1.75, "mass": 75.0, "activation_smoothing": 0.2},
             **{k: v for k, v in d.items() if k != "weights"}, "status": res.status}
    with open(os.path.join(folder, "identify_demo.truth.json"), "w") as f:
        json.dump(truth, f, indent=2)
    return truth
