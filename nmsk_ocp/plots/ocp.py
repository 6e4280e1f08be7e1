"""Figures of an optimal-control solve (the :class:`~nmsk_ocp.ocp.Result`'s ``trajectories.png``)."""

from __future__ import annotations

import numpy as np

from nmsk_ocp.base.names import JOINTS, MUSCLES

from .backend import pyplot, save_figure


def trajectories(result, path, title=None):
    """An optimal-control result's trajectories (``trajectories.png``): joint angles, excitations
    and activations, muscle forces, joint torques and metabolic power over time (the muscle
    rows only for a muscle-driven result). Writes a PNG to ``path`` and returns it.

    Example
    -------
    >>> trajectories(Result.load("results/ocp_hold_posture"), "trajectories.png")   # doctest: +SKIP
    'trajectories.png'
    """
    plt = pyplot()
    muscles = "activation_GLU" in result.trajectories
    rows = 5 if muscles else 2
    fig, ax = plt.subplots(rows, 1, figsize=(8.5, 2.2 * rows), sharex=True)
    t = result.time
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i, j in enumerate(JOINTS):
        ax[0].plot(t, np.degrees(result.trajectories[j]), label=j)
    ax[0].set_ylabel("joint angle [deg]")
    ax[0].legend(loc="upper right", ncol=3, fontsize=7)
    k = 1
    if muscles:
        for i, m in enumerate(MUSCLES):
            c = colors[i % len(colors)]
            ax[k].plot(t, result.trajectories[f"excitation_{m}"], "--", color=c, lw=0.8)
            ax[k].plot(t, result.trajectories[f"activation_{m}"], color=c, label=m)
        ax[k].set_ylabel("excitation (--),\nactivation")
        ax[k].legend(loc="upper right", ncol=7, fontsize=6)
        for i, m in enumerate(MUSCLES):
            ax[k + 1].plot(t, result.trajectories[f"muscle_force_{m}"], color=colors[i % len(colors)], label=m)
        ax[k + 1].set_ylabel("muscle force\n(one leg) [N]")
        k += 2
    for i, j in enumerate(JOINTS):
        ax[k].plot(t, result.trajectories[f"joint_torque_{j}"], label=j)
    ax[k].set_ylabel("joint torque [N m]")
    ax[k].legend(loc="upper right", ncol=3, fontsize=7)
    if muscles:
        ax[k + 1].plot(t, result.trajectories["metabolic_power"], color="k")
        ax[k + 1].set_ylabel("metabolic\npower [W]")
    ax[-1].set_xlabel("time [s]")
    s = result.summary
    fig.suptitle(title or f"{s.get('problem', {}).get('name', 'ocp')}: {result.status}, "
                          f"objective {s.get('objective', float('nan')):.6g}", fontsize=10)
    return save_figure(fig, path)
