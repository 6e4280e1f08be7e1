"""Figures of a calibration: torques, muscle states and energetics per trial."""

from __future__ import annotations

import numpy as np

from nmsk_ocp.base.names import JOINTS, MUSCLES

from .backend import pyplot, save_figure


def torque_comparison(time, target, uncalibrated, calibrated, path, title="", target_label="inverse dynamics"):
    """Joint torques: the target (inverse dynamics, or ``target_label="measured"`` for a
    recording's moments) vs the muscle model before and after calibration (thesis Figures 4.1,
    4.4, 4.6). Arrays (3, N) [N m]."""
    plt = pyplot()
    fig, ax = plt.subplots(3, 1, figsize=(9, 7), sharex=True)
    for i, j in enumerate(JOINTS):
        ax[i].plot(time, target[i], color="k", lw=1.4, label=target_label)
        ax[i].plot(time, uncalibrated[i], color="tab:orange", lw=1.0, label="muscle model, nominal")
        ax[i].plot(time, calibrated[i], color="tab:blue", lw=1.0, label="muscle model, calibrated")
        r0 = np.sqrt(np.mean((target[i] - uncalibrated[i]) ** 2))
        r1 = np.sqrt(np.mean((target[i] - calibrated[i]) ** 2))
        ax[i].set_ylabel(f"{j} torque [N m]")
        ax[i].set_title(f"{j}: RMSE {r0:.1f} -> {r1:.1f} N m", fontsize=9, loc="left")
    ax[0].legend(loc="upper right", fontsize=8, ncol=3)
    ax[-1].set_xlabel("time [s]")
    fig.suptitle(title)
    return save_figure(fig, path)


def muscle_states(time, activation, force, path, title=""):
    """Activations and musculotendon forces of the seven muscles (thesis Figure 4.2)."""
    plt = pyplot()
    fig, ax = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    for i, m in enumerate(MUSCLES):
        ax[0].plot(time, activation[i], lw=1.0, label=m)
        ax[1].plot(time, force[i], lw=1.0, label=m)
    ax[0].set_ylabel("activation")
    ax[1].set_ylabel("musculotendon force [N]\n(one leg)")
    ax[0].legend(loc="upper right", ncol=7, fontsize=7)
    ax[-1].set_xlabel("time [s]")
    fig.suptitle(title)
    return save_figure(fig, path)


def energetics(time, muscle_rate, joint_power, path, respirometry=None, title=""):
    """Energy rates [W]: the muscle model (Umberger) vs rectified joint power (4.3) vs
    respirometry where present (thesis Figures 4.5, 4.7)."""
    plt = pyplot()
    fig, ax = plt.subplots(1, 1, figsize=(9, 3.8))
    ax.plot(time, muscle_rate, lw=1.0, label=f"muscle model (mean {np.mean(muscle_rate):.0f} W)")
    ax.plot(time, joint_power, lw=1.0, label=f"joint power |T w| (mean {np.mean(joint_power):.0f} W)")
    if respirometry is not None and np.any(np.isfinite(respirometry)):
        ok = np.isfinite(respirometry)
        ax.plot(time[ok], respirometry[ok], "o", ms=4, color="k",
                label=f"respirometry (mean {np.nanmean(respirometry):.0f} W)")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("energy rate [W]")
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(title, fontsize=10)
    return save_figure(fig, path)
