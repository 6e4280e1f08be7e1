"""Figures of a forward simulation, and the deck-motion axis other figures share."""

from __future__ import annotations

import numpy as np

from nmsk_ocp.base.names import JOINTS, MUSCLES

from .backend import pyplot, save_figure


def simulation(result, path, title="forward simulation"):
    """Joint angles, joint torques, activations (if any) and mechanical energy of a simulation.

    Writes a PNG to ``path`` and returns it.
    """
    plt = pyplot()
    rows = 5 if result.a is not None else 4
    fig, axes = plt.subplots(rows, 1, figsize=(8, 2.1 * rows), sharex=True)
    t = result.time
    deck_axes(axes[0], t, result.deck)
    axes[0].set_ylabel("deck")
    ax = axes[1:]
    for i, j in enumerate(JOINTS):
        ax[0].plot(t, result.q_deg[i], label=j)
        ax[1].plot(t, result.tau[i], label=j)
    ax[0].set_ylabel("joint angle [deg]")
    ax[1].set_ylabel("joint torque [N m]")
    ax[0].legend(loc="upper right", ncol=3, fontsize=8)
    k = 2
    if result.a is not None:
        for i, m in enumerate(MUSCLES):
            ax[k].plot(t, result.a[i], label=m)
        ax[k].set_ylabel("activation")
        ax[k].legend(loc="upper right", ncol=7, fontsize=7)
        k += 1
    ax[k].plot(t, result.kinetic, label="kinetic")
    ax[k].plot(t, result.potential - result.potential[0], label="potential - initial")
    ax[k].set_ylabel("energy [J]")
    ax[k].set_xlabel("time [s]")
    ax[k].legend(loc="upper right", fontsize=8)
    fig.suptitle(title)
    return save_figure(fig, path)


def deck_axes(ax, time, deck):
    """Plot the deck's surge, heave [m] and pitch [deg] on one axis (helper for figures)."""
    ax.plot(time, deck[0], label="surge [m]")
    ax.plot(time, deck[1], label="heave [m]")
    ax.plot(time, np.degrees(deck[2]) / 100, label="pitch [deg/100]")
    ax.legend(loc="upper right", fontsize=8)
