"""The figure of a bracing study: several strategies solved on one problem, compared side by side."""

from __future__ import annotations

import numpy as np

from nmsk_ocp.base.names import JOINTS, MUSCLES

from .backend import pyplot, save_figure


def comparison(results, table, path):
    """Bracing strategies compared (``comparison.png``): bars of metabolic energy, peak muscle
    forces, joint excursions and co-contraction per strategy; head surge (with the deck's)
    and knee angle over time.

    Parameters
    ----------
    results : dict
        Strategy name -> :class:`~nmsk_ocp.ocp.Result` (the first gives the deck trace).
    table : dict
        Strategy name -> the result's metrics (:func:`nmsk_ocp.ocp.strategies.comparison`).
    path : str
        The PNG written; returned.

    Example
    -------
    >>> comparison(results, strategies.comparison(results), "comparison.png")     # doctest: +SKIP
    'comparison.png'
    """
    plt = pyplot()
    names = list(results)
    fig, ax = plt.subplots(2, 3, figsize=(13, 7))
    ax = ax.ravel()
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    x = np.arange(len(names))
    ax[0].bar(x, [table[n].get("energy_J", np.nan) for n in names], color=colors[:len(names)])
    ax[0].set_xticks(x, names, rotation=20, fontsize=8)
    ax[0].set_ylabel("metabolic energy [J]")
    width = 0.8 / max(len(names), 1)
    for k, n in enumerate(names):
        pk = table[n].get("peak_muscle_force_N", {})
        ax[1].bar(np.arange(len(MUSCLES)) + k * width, [pk.get(m, np.nan) for m in MUSCLES], width,
                  label=n, color=colors[k % len(colors)])
        ex = table[n].get("joint_excursion_deg", {})
        ax[2].bar(np.arange(3) + k * width, [ex.get(j, np.nan) for j in JOINTS], width, color=colors[k % len(colors)])
        cc = table[n].get("co_contraction_index", {})
        ax[3].bar(np.arange(3) + k * width, [cc.get(j, np.nan) for j in JOINTS], width, color=colors[k % len(colors)])
    ax[1].set_xticks(np.arange(len(MUSCLES)) + 0.4 - width / 2, MUSCLES, fontsize=8)
    ax[1].set_ylabel("peak muscle force, one leg [N]")
    ax[1].legend(fontsize=7)
    for a, lab in ((ax[2], "joint excursion [deg]"), (ax[3], "co-contraction index")):
        a.set_xticks(np.arange(3) + 0.4 - width / 2, JOINTS)
        a.set_ylabel(lab)
    for k, n in enumerate(names):
        r = results[n]
        c = colors[k % len(colors)]
        ax[4].plot(r.time, 1e3 * (r.trajectories["head_x"] - r.trajectories["head_x"][0]), color=c, label=n)
        ax[5].plot(r.time, np.degrees(r.trajectories["knee"]), color=c, label=n)
    r0 = results[names[0]]
    ax[4].plot(r0.time, 1e3 * (r0.trajectories["platform_x"] - r0.trajectories["platform_x"][0]), "k:", lw=0.8,
               label="deck")
    ax[4].set_ylabel("head surge from start [mm]")
    ax[4].legend(fontsize=7)
    ax[5].set_ylabel("knee angle [deg]")
    for a in ax[4:]:
        a.set_xlabel("time [s]")
    fig.suptitle("bracing strategies compared")
    return save_figure(fig, path)
