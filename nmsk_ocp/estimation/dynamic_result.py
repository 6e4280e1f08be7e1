"""The result of a dynamic estimation: estimates with standard errors, sensors, noise, likelihood.

``estimation.json`` (the document; its keys):

* ``method`` (``dynamic``), ``success``, ``status``, ``passes`` (one per noise pass: status,
  iterations, objective, seconds), ``wall_time_s``;
* ``parameters``: one row per estimated variable: ``name``, ``kind`` (``model``, ``emg``,
  ``angle_bias``), ``trial`` (None when shared), ``value``, ``lower``, ``upper``, ``sd`` (from the
  KKT matrix, white residuals), ``sd_correlated`` (widened for the residuals' correlation),
  ``on_bound``;
* ``noise``: one row per trial and channel: ``trial``, ``sensor``, ``channel``, ``unit``,
  ``sigma`` (the level the last pass weighted with), ``rms`` (the residual's), ``rho1`` (its lag-1
  autocorrelation), ``n``, ``n_eff``, ``white`` (judged for angles and torques; an envelope is
  low-passed, so its residual is correlated by construction and counts as white here);
* ``loglik`` (Gaussian: angles and torques at their residual RMS, envelopes at their declared
  noise level), ``n_observations``,
  ``n_parameters``, ``bic``, ``variance_inflation`` (the mean ``n / n_eff``);
* ``warnings``: sentences (what, where, what to do); ``settings``, ``free``, ``trials``.

Beside it, per trial, ``estimate_<trial>.sto`` (time; the estimated and measured angles [rad];
the measured envelopes on the control's clock and the sensor's prediction; the excitations)
and ``estimate_<trial>.png`` (:func:`nmsk_ocp.plots.estimation.channels`).

Example
-------
>>> res = DynamicEstimate({"method": "dynamic", "success": True, "status": "Solve_Succeeded",
...                        "parameters": [{"name": "VAS.Fiso", "value": 1.02, "sd": 0.01}], "noise": []})
>>> res.table("parameters")[0]["value"]
1.02
"""

from __future__ import annotations

import os

import numpy as np

from nmsk_ocp.base.errors import SolverError
from nmsk_ocp.base.names import JOINTS, MUSCLES
from nmsk_ocp.base.result import DocumentResult

#: Lag-1 autocorrelation of a channel's residual above which the report calls it not white.
NOT_WHITE_RHO = 0.5
#: An envelope's residual this many times its declared noise is reported as a disagreement.
DISAGREE_FACTOR = 3.0
#: An angle residual above this [deg] is more than motion capture leaves, and is reported.
NOISY_ANGLE_DEG = 0.5
#: A channel's sensor parameter within this share of its bound's span counts as on the bound.
ON_BOUND_SHARE = 1e-4


def lag1(r) -> float:
    """The lag-1 autocorrelation of a residual (0 for a constant one)."""
    r = np.asarray(r, float) - np.mean(r)
    den = float(np.dot(r, r))
    return float(np.dot(r[1:], r[:-1]) / den) if den > 0 else 0.0


def _kind(name):
    base = name.split("@")[0]
    if base.startswith(("emg_", "crosstalk_")):
        return "emg"
    if base.startswith("angle_bias_"):
        return "angle_bias"
    return "model"


UNITS = {"angle_sensor": "rad", "emg_sensor": "1", "torque_sensor": "N m"}


def channel_warnings(trial, sensor, channel, rms, sigma, white, rho) -> list:
    """The sentences a channel's residual calls for (what, where, what to do)."""
    out = []
    if sensor == "emg_sensor" and rms > DISAGREE_FACTOR * sigma:
        out.append(f"{trial}: the {channel} envelope's residual ({rms:.3g} MVC) is {rms / sigma:.1f} times its "
                   f"declared noise ({sigma:.3g}): the EMG and the model disagree there (an electrode off its "
                   "muscle, a wrong MVC, or an effect the model lacks); check the channel in estimate_<trial>.png "
                   "before reading its muscle's estimate")
    if sensor == "angle_sensor" and rms > np.radians(NOISY_ANGLE_DEG):
        out.append(f"{trial}: the {channel} angle's residual is {np.degrees(rms):.2f} deg, more than the "
                   f"{NOISY_ANGLE_DEG:g} deg motion capture leaves: the model cannot follow that joint within the "
                   "noise (a marker set or IK problem, or motion the model lacks)")
    if not white:
        out.append(f"{trial}: the {channel} residual of the {sensor.replace('_', ' ')} is not white (lag-1 "
                   f"autocorrelation {rho:.2f}): the model leaves a slow error there (a missing effect, or a bias "
                   "the sensor model does not allow); the standard errors are widened for it, and the diagnosis "
                   "can name the effect")
    return out


def assemble_estimate(est, W, P, lam_g, lam_x, history, wall_s, covariance):
    """The :class:`DynamicEstimate` of a solved :class:`~nmsk_ocp.estimation.dynamic.DynamicEstimation`."""
    nlp = est.nlp
    res = est.channel_residuals(W)
    noise, loglik, n_obs, ratios, warnings = [], 0.0, 0, [], []
    for pr, got in zip(est.problems, res):
        for g in pr.goals:
            if g.name not in got:
                continue
            R = got[g.name][0]
            for i, ch in enumerate(g.rows):
                r = R[i]
                n = r.size
                rho = lag1(r)
                n_eff = float(n * max(1.0 - rho, 1e-3) / (1.0 + max(rho, 0.0)))
                rms = float(np.sqrt(np.mean(r ** 2)))
                # an envelope is low-passed, so its residual is correlated by construction: its whiteness is
                # not judged (its n_eff still widens the standard errors); angles and torques are
                white = bool(rho <= NOT_WHITE_RHO) or g.name == "emg_sensor"
                noise.append({"trial": pr.name, "sensor": g.name, "channel": ch, "unit": UNITS[g.name],
                              "sigma": float(g.sigma[i]), "rms": rms, "rho1": rho, "n": n, "n_eff": n_eff,
                              "white": white})
                # angles and torques at their fitted level (the maximum-likelihood one); envelopes at their
                # declared one, as the objective weighs them (a level fitted to their residual falls to zero)
                s2 = float(g.sigma[i]) ** 2 if g.name == "emg_sensor" else max(rms, 1e-12) ** 2
                loglik += -0.5 * (n * np.log(2 * np.pi * s2) + float(np.sum(r ** 2)) / s2)
                n_obs += n
                ratios.append(n / n_eff)
                warnings += channel_warnings(pr.name, g.name, ch, rms, float(g.sigma[i]), white, rho)
    kappa = float(np.mean(ratios)) if ratios else 1.0
    cols = np.arange(nlp.theta_slice.start, nlp.theta_slice.stop)
    try:
        cov, on_bound = covariance(nlp, W, P, lam_g, lam_x, cols)
    except SolverError as err:                  # the estimate stands; only its uncertainty is unknown
        cov, on_bound = np.full((cols.size, cols.size), np.nan), np.zeros(cols.size, bool)
        warnings.append(f"no standard errors: {err}")
    lbx, ubx = nlp.bounds()
    rows = []
    for j, name in enumerate(nlp.theta_names):
        c = cols[j]
        v, lo, hi = float(W[c]), float(lbx[c]), float(ubx[c])
        at = bool(on_bound[j]) or min(v - lo, hi - v) <= ON_BOUND_SHARE * (hi - lo)
        sd = float(np.sqrt(cov[j, j])) if np.isfinite(cov[j, j]) and cov[j, j] >= 0 else None
        trial = None
        if "@" in name:
            trial = est.problems[int(name.split("@")[1])].name
        rows.append({"name": name.split("@")[0], "kind": _kind(name), "trial": trial, "value": v, "lower": lo,
                     "upper": hi, "sd": sd, "sd_correlated": None if sd is None else sd * np.sqrt(kappa),
                     "on_bound": at})
        if at and _kind(name) != "angle_bias" and not (name.startswith("crosstalk_") and v <= lo + 1e-6):
            warnings.append(f"{name}: the estimate {v:.4g} sits on its bound [{lo:.4g}, {hi:.4g}]; the data push "
                            "it further: check that channel's normalisation (an EMG gain or baseline) or widen the "
                            "bound (a model parameter), and do not read its value as measured")
    last = history[-1]
    success = last["status"] in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
    if not success:
        warnings.insert(0, f"the last solve ended with '{last['status']}' after {last['iterations']} iterations: "
                           "the estimate is not a converged one; raise max_iter, shorten the trials or start "
                           "from a calibration (method: inverse_dynamics)")
    k = len(nlp.theta_names)
    doc = {"method": "dynamic", "success": success, "status": last["status"], "passes": history,
           "wall_time_s": float(wall_s), "parameters": rows,
           "fiso_scale": {r["name"].split(".")[0]: r["value"] for r in rows
                          if r["kind"] == "model" and r["name"].endswith(".Fiso")},
           "noise": noise, "loglik": float(loglik), "n_observations": int(n_obs), "n_parameters": k,
           "bic": float(-2 * loglik + k * np.log(max(n_obs, 1))), "variance_inflation": kappa,
           "warnings": warnings, "trials_saved": [pr.name for pr in est.problems], **est.describe()}
    out = DynamicEstimate(doc)
    out.trajectories = [_trajectory(est, pr, w, got) for pr, w, got in zip(est.problems, nlp.split(W), res)]
    out.parameter_vector = est.problems[0].estimated.effective_parameters(
        est.problems[0].parameters, est.problems[0].transcript.estimates(nlp.split(W)[0]))
    return out


def _trajectory(est, pr, w, got):
    from nmsk_ocp.trials.trajectory import Trajectory
    tr = pr.transcript
    X, U, _ = tr.unpack(w)
    L, Lu = pr.layout("x"), pr.layout("u")
    cols = {}
    angle = next(g for g in pr.goals if g.name == "angle_sensor")
    emg = next(g for g in pr.goals if g.name == "emg_sensor")
    qm = angle.data(pr, tr.time)
    ra = got["angle_sensor"][0]
    for i, j in enumerate(JOINTS):
        cols[j] = X[L.index(j)]
        cols[f"measured_{j}"] = qm[i]
        cols[f"angle_estimate_{j}"] = qm[i] - ra[i]          # the angle plus its sensor's bias
    em = emg.data(pr, tr.time)
    pred = got["emg_sensor"][1]
    for i, m in enumerate(MUSCLES):
        cols[f"excitation_{m}"] = U[Lu.index(f"excitation_{m}")]
        cols[f"emg_{m}"] = em[i]
        cols[f"emg_estimate_{m}"] = pred[i]
    units = {f"emg_estimate_{m}": "1" for m in MUSCLES}
    units.update({f"{k}_{j}": "rad" for j in JOINTS for k in ("measured", "angle_estimate")})
    return Trajectory(tr.time, cols, units=units, deck=pr.deck.evaluate(tr.time), name=pr.name)


def parameter_rows(document) -> list:
    return list(document.get("parameters", []))


def noise_rows(document) -> list:
    return list(document.get("noise", []))


class DynamicEstimate(DocumentResult):
    """A dynamic estimation's result (see the module docstring): the document, and per trial a
    :class:`~nmsk_ocp.trials.trajectory.Trajectory` of the estimate (``trajectories``)."""

    FILENAME = "estimation.json"
    TABLES = {"parameters": parameter_rows, "noise": noise_rows}

    def __init__(self, document, folder=None):
        super().__init__(document, folder)
        self.trajectories = []
        self.parameter_vector = None

    @property
    def values(self) -> dict:
        """The estimated model parameters by name (scales or values, as freed)."""
        return {r["name"]: r["value"] for r in self.document.get("parameters", []) if r["kind"] == "model"}

    def summary_text(self, figures) -> str:
        lines = [f"dynamic estimation: {figures.get('status')} ({len(figures.get('passes', []))} noise passes, "
                 f"{figures.get('wall_time_s', 0):.1f} s); log-likelihood {figures.get('loglik', 0):.6g}, "
                 f"BIC {figures.get('bic', 0):.6g}"]
        for r in figures.get("parameters", []):
            if r["kind"] == "model" or (r["kind"] == "emg" and r["name"].startswith("emg_gain")):
                sd = "" if r.get("sd_correlated") is None else f" +/- {r['sd_correlated']:.3g}"
                lines.append(f"  {r['name']}: {r['value']:.4g}{sd}{'  (on its bound)' if r['on_bound'] else ''}")
        for r in figures.get("noise", []):
            scale = 180 / np.pi if r["unit"] == "rad" else 1.0
            unit = "deg" if r["unit"] == "rad" else r["unit"]
            lines.append(f"  noise {r['trial']} {r['channel']}: {r['rms'] * scale:.3g} {unit} "
                         f"(rho {r['rho1']:.2f}{'' if r['white'] else ', not white'})")
        lines += [f"  warning: {w}" for w in figures.get("warnings", [])]
        return "\n".join(lines)

    def plot(self, folder) -> list:
        """Per trial, ``estimate_<trial>.png``: angles [deg] and envelopes, measured vs estimated."""
        from nmsk_ocp.plots.estimation import channels
        paths = []
        sig = {(r["trial"], r["channel"], r["sensor"]): r["sigma"] for r in self.document.get("noise", [])}
        for trj in self.trajectories:
            meas = [np.degrees(trj[f"measured_{j}"]) for j in JOINTS] + [trj[f"emg_{m}"] for m in MUSCLES]
            estd = [np.degrees(trj[f"angle_estimate_{j}"]) for j in JOINTS] + \
                   [trj[f"emg_estimate_{m}"] for m in MUSCLES]
            sg = [np.degrees(sig.get((trj.name, j, "angle_sensor"), 0.0)) for j in JOINTS] + \
                 [sig.get((trj.name, m, "emg_sensor"), 0.0) for m in MUSCLES]
            paths.append(channels(trj.time, np.array(meas), np.array(estd), sg, list(JOINTS) + list(MUSCLES),
                                  ["deg"] * 3 + ["MVC"] * 7, os.path.join(folder, f"estimate_{trj.name}.png"),
                                  title=f"{trj.name}: measured and estimated, with the noise band"))
        return paths

    def save(self, folder) -> str:
        path = super().save(folder)
        for trj in self.trajectories:
            trj.write_sto(os.path.join(folder, f"estimate_{trj.name}.sto"))
        return path

    @classmethod
    def load(cls, folder):
        from nmsk_ocp.trials.trajectory import Trajectory
        out = super().load(folder)
        for name in out.document.get("trials_saved", []):
            out.trajectories.append(Trajectory.read_sto(os.path.join(folder, f"estimate_{name}.sto")))
        return out
