"""The figure of any trajectory: its columns over time, one panel per unit."""

from __future__ import annotations

import numpy as np

from .backend import pyplot, save_figure

#: Units drawn in a more readable unit: the angular ones in degrees.
_SHOWN = {"rad": ("deg", np.degrees(1.0)), "rad/s": ("deg/s", np.degrees(1.0)),
          "rad/s^2": ("deg/s^2", np.degrees(1.0))}


def columns(trajectory, path, title=None, max_lines: int = 12):
    """Every column of ``trajectory`` (a :class:`~nmsk_ocp.trials.trajectory.Trajectory`) over time,
    one panel per unit (angles in deg, rates in deg/s); at most ``max_lines`` curves per panel.
    Writes a PNG to ``path`` and returns it.

    Example
    -------
    >>> columns(Trajectory.read_sto("motion.sto"), "motion.png")     # doctest: +SKIP
    'motion.png'
    """
    plt = pyplot()
    panels: dict = {}
    for name in trajectory.names:
        panels.setdefault(trajectory.unit(name), []).append(name)
    n = max(len(panels), 1)
    fig, axes = plt.subplots(n, 1, figsize=(8, 1.9 * n + 0.6), sharex=True, squeeze=False)
    for ax, (unit, names) in zip(axes[:, 0], panels.items()):
        shown, scale = _SHOWN.get(unit, (unit, 1.0))
        for name in names[:max_lines]:
            ax.plot(trajectory.time, scale * trajectory[name], lw=0.9, label=name)
        ax.set_ylabel(f"[{shown}]" if shown else "[-]")
        ax.legend(loc="upper right", fontsize=6, ncol=min(len(names[:max_lines]), 4))
    axes[-1, 0].set_xlabel("time [s]")
    if title:
        fig.suptitle(title)
    return save_figure(fig, path)
