"""Figures of an inverse optimal control: measured against predicted joint angles, EMG and head path.

Each takes the measurement (:class:`~nmsk_ocp.ocp.inverse.identify.Measurement`) and the predictions by
name (Results: the identified weights first, then the pure strategies) and writes one PNG.

Example
-------
>>> angles(setup.measurement, {"identified": result}, "angles.png")        # doctest: +SKIP
'angles.png'
"""

from __future__ import annotations

import numpy as np

from nmsk_ocp.base.names import JOINTS, MUSCLES

from .backend import pyplot, save_figure


def _styles(n):
    plt = pyplot()
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    return [(colors[(i + 1) % len(colors)], "-" if i == 0 else "--", 2.0 if i == 0 else 1.0) for i in range(n)]


def angles(measurement, predictions, path):
    """Joint angles [deg] over time: the measurement (black) and each prediction."""
    plt = pyplot()
    fig, ax = plt.subplots(len(JOINTS), 1, figsize=(9, 7), sharex=True)
    for i, j in enumerate(JOINTS):
        ax[i].plot(measurement.time, measurement.angles_deg[i], "k", lw=1.5, label="measured")
        for (name, r), (c, ls, lw) in zip(predictions.items(), _styles(len(predictions))):
            ax[i].plot(r.time, np.degrees(r.trajectory(j)), color=c, ls=ls, lw=lw, label=name)
        ax[i].set_ylabel(f"{j} [deg]")
    ax[0].legend(fontsize=7, ncol=min(len(predictions) + 1, 4))
    ax[-1].set_xlabel("time [s]")
    fig.suptitle("joint angles: measured and predicted")
    return save_figure(fig, path, dpi=110)


def emg(measurement, predictions, path):
    """Normalized EMG (measured, black) against the predicted excitations on the EMG's clock (shifted by
    the measurement's ``delay``), one panel per muscle."""
    plt = pyplot()
    fig, ax = plt.subplots(4, 2, figsize=(10, 8), sharex=True)
    ax = ax.ravel()
    for i, m in enumerate(MUSCLES):
        ax[i].plot(measurement.time, measurement.emg[i], "k", lw=1.2, label="measured EMG")
        for (name, r), (c, ls, lw) in zip(predictions.items(), _styles(len(predictions))):
            ax[i].plot(r.time - measurement.delay[i], r.trajectory(f"excitation_{m}"), color=c, ls=ls, lw=lw,
                       label=name)
        ax[i].set_ylabel(m)
    ax[-1].axis("off")
    handles, labels = ax[0].get_legend_handles_labels()
    ax[-1].legend(handles, labels, fontsize=8, loc="center")
    for a in ax[-3:-1]:
        a.set_xlabel("time [s]")
    fig.suptitle("EMG and predicted excitations [1]")
    return save_figure(fig, path, dpi=110)


def head(measurement, predictions, path):
    """The head (HAT top) path in the sagittal plane [mm] (inertial x forward, y up; the axes scaled
    apart, since the head moves mostly in surge), and its surge over time."""
    plt = pyplot()
    fig, ax = plt.subplots(1, 2, figsize=(11, 4.5))
    mx, my = 1e3 * measurement.head[0], 1e3 * measurement.head[1]
    ax[0].plot(mx, my, "k", lw=1.5, label="measured")
    ax[1].plot(measurement.time, mx, "k", lw=1.5, label="measured")
    for (name, r), (c, ls, lw) in zip(predictions.items(), _styles(len(predictions))):
        ax[0].plot(1e3 * r.trajectory("head_x"), 1e3 * r.trajectory("head_y"), color=c, ls=ls, lw=lw, label=name)
        ax[1].plot(r.time, 1e3 * r.trajectory("head_x"), color=c, ls=ls, lw=lw, label=name)
    ax[0].set_xlabel("head x [mm]")
    ax[0].set_ylabel("head y [mm]")
    ax[1].set_xlabel("time [s]")
    ax[1].set_ylabel("head x [mm]")
    ax[0].legend(fontsize=7)
    fig.suptitle("head path: measured and predicted")
    return save_figure(fig, path, dpi=110)
