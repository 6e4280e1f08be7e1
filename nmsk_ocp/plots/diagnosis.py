"""Figures of a diagnosis: residual in time, spectrum, against state, the ranking, before/after."""

from __future__ import annotations

import numpy as np

from nmsk_ocp.base.names import JOINTS

from .backend import pyplot, save_figure


def residual_time(res, windows, path):
    """Residual (inverse dynamics minus model) per joint over time, worst windows shaded."""
    plt = pyplot()
    names = list(res)
    fig, ax = plt.subplots(3, len(names), figsize=(5 * len(names), 6.5), sharex="col", squeeze=False)
    for c, name in enumerate(names):
        r = res[name]
        for i, j in enumerate(JOINTS):
            ax[i, c].plot(r["time"], r["residual"][i], lw=0.8, color="tab:red")
            ax[i, c].axhline(0, color="k", lw=0.5)
            for w in windows:
                if w["trial"] == name:
                    ax[i, c].axvspan(w["start_s"], w["end_s"], color="tab:orange", alpha=0.2)
            ax[i, c].set_ylabel(f"{j} residual [N m]")
        ax[0, c].set_title(f"{name}: residual of the calibrated base model\n(shaded: worst windows)", fontsize=9)
        ax[-1, c].set_xlabel("time [s]")
    return save_figure(fig, path, dpi=100)


def residual_spectrum(spec, path):
    """Residual power spectral density per joint, with the deck's excitation band."""
    plt = pyplot()
    fig, ax = plt.subplots(1, 1, figsize=(8, 4))
    f = np.asarray(spec["frequency_hz"])
    for j in JOINTS:
        ax.semilogy(f[1:], np.asarray(spec["psd"][j])[1:], lw=1.0, label=j)
    lo, hi = spec["deck_band_hz"]
    if hi > 0:
        ax.axvspan(lo, hi, color="tab:gray", alpha=0.25, label=f"deck band {lo:.2f}-{hi:.2f} Hz")
    ax.set_xlim(0, min(10.0, f[-1]))
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("residual PSD [(N m)^2/Hz]")
    ax.legend(fontsize=8)
    ax.set_title("where in frequency the model fails", fontsize=10)
    return save_figure(fig, path, dpi=100)


#: The state regressors drawn by :func:`residual_state` (then the EMG channel with the largest R^2).
STATE_KEYS = ("joint_angle", "angular_velocity", "time_into_trial", "activation_level", "musculotendon_velocity",
              "deck_acceleration", "deck_velocity", "RF_activation")


def residual_state(residual, regressors, regression, path, title="residual against state (binned means)"):
    """Binned mean residual against each state variable, per joint (with the quadratic-fit R^2).

    ``residual`` (3, N) [N m], all validation samples; ``regressors``: per joint, the
    regressor name -> values (N,) (the diagnosis's ``state_regressors``); ``regression``:
    per joint, regressor -> R^2. The data are passed in: this module computes nothing.
    """
    plt = pyplot()
    R = np.asarray(residual, float)
    emg = sorted({k for j in JOINTS for k in regressors[j] if k.startswith("EMG_")},
                 key=lambda k: -max(regression[j].get(k, 0.0) for j in JOINTS))
    keys = [k for k in STATE_KEYS if k in regressors[JOINTS[0]]] + emg[:1]
    fig, ax = plt.subplots(3, len(keys), figsize=(2.6 * len(keys), 6.5), squeeze=False)
    for i, j in enumerate(JOINTS):
        xs = dict(regressors[j], joint_angle=np.degrees(regressors[j]["joint_angle"]))
        for c, k in enumerate(keys):
            x = np.asarray(xs[k], float)
            a = ax[i, c]
            if np.ptp(x) > 1e-12:
                edges = np.quantile(x, np.linspace(0, 1, 13))
                mid, mean = [], []
                for lo, hi in zip(edges[:-1], edges[1:]):
                    sel = (x >= lo) & (x <= hi)
                    if sel.any():
                        mid.append(0.5 * (lo + hi))
                        mean.append(R[i, sel].mean())
                a.plot(mid, mean, "o-", ms=3, lw=1)
            a.axhline(0, color="k", lw=0.5)
            a.set_title(f"R^2 {regression[j].get(k, 0.0):.2f}", fontsize=8)
            if c == 0:
                a.set_ylabel(f"{j} residual [N m]")
            if i == 2:
                a.set_xlabel(k.replace("_", " "), fontsize=8)
            a.tick_params(labelsize=7)
    fig.suptitle(title, fontsize=10)
    return save_figure(fig, path, dpi=100)


def ranking(d, path):
    """Held-out improvement of each candidate hypothesis (significant ones highlighted)."""
    plt = pyplot()
    rows = [e for e in d["ranking"] if e.get("improvement") is not None]
    fig, ax = plt.subplots(1, 1, figsize=(8, 0.45 * len(rows) + 1.5))
    names = [e["effect"] for e in rows][::-1]
    vals = [100 * e["improvement"] for e in rows][::-1]
    colors = ["tab:green" if e["significant"] else "tab:gray" for e in rows][::-1]
    ax.barh(names, vals, color=colors)
    ax.axvline(100 * d["criterion"]["min_improvement"], color="k", lw=0.8, ls="--")
    ax.set_xlabel("fall of the held-out error norm [%] (green: significant)")
    ax.set_title(f"what is the model missing? verdict: {d['verdict']}", fontsize=10)
    return save_figure(fig, path, dpi=100)


def before_after(time, target, before, after, label, path, target_label="inverse dynamics"):
    """A validation trial's torques: the target (inverse dynamics, or ``target_label="measured"``
    for a recording's moments) vs the base model vs base + the verdict."""
    plt = pyplot()
    fig, ax = plt.subplots(3, 1, figsize=(9, 7), sharex=True)
    for i, j in enumerate(JOINTS):
        r0 = np.sqrt(np.mean((target[i] - before[i]) ** 2))
        r1 = np.sqrt(np.mean((target[i] - after[i]) ** 2))
        ax[i].plot(time, target[i], color="k", lw=1.3, label=target_label)
        ax[i].plot(time, before[i], color="tab:orange", lw=1.0, label="base model")
        ax[i].plot(time, after[i], color="tab:blue", lw=1.0, label=f"base + {label}")
        ax[i].set_ylabel(f"{j} [N m]")
        ax[i].set_title(f"{j}: RMSE {r0:.2f} -> {r1:.2f} N m", fontsize=9, loc="left")
    ax[0].legend(fontsize=8, ncol=3, loc="upper right")
    ax[-1].set_xlabel("time [s]")
    return save_figure(fig, path, dpi=100)
