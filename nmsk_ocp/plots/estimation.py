"""Figures of a dynamic estimation: per channel, the measurement, the estimate and the noise band."""

from __future__ import annotations

import numpy as np

from .backend import pyplot, save_figure


def channels(time, measured, estimated, sigma, labels, units, path, title=""):
    """One panel per channel: the measurement (grey), the model's estimate of what the sensor
    recorded (blue) and the band of two noise levels around it; the residual's RMS in the title.

    Arrays (c, N) in each channel's unit (``units``, one per channel); ``sigma`` (c,).

    Example
    -------
    >>> import numpy as np
    >>> t = np.linspace(0, 1, 50)
    >>> channels(t, np.ones((2, 50)), np.ones((2, 50)), [0.1, 0.1], ["a", "b"], ["deg", "1"],
    ...          "/tmp/est.png")                                                # doctest: +SKIP
    """
    plt = pyplot()
    n = len(labels)
    cols = 2 if n > 4 else 1
    rows = int(np.ceil(n / cols))
    fig, ax = plt.subplots(rows, cols, figsize=(6.5 * cols, 1.6 * rows + 0.8), sharex=True, squeeze=False)
    for i, (lab, unit) in enumerate(zip(labels, units)):
        a = ax[i % rows, i // rows]
        s = float(sigma[i])
        a.fill_between(time, estimated[i] - 2 * s, estimated[i] + 2 * s, color="tab:blue", alpha=0.2, lw=0,
                       label="estimate +/- 2 sigma")
        a.plot(time, measured[i], color="0.35", lw=0.8, label="measured")
        a.plot(time, estimated[i], color="tab:blue", lw=1.0, label="estimate")
        rms = float(np.sqrt(np.mean((measured[i] - estimated[i]) ** 2)))
        a.set_title(f"{lab}: residual RMS {rms:.3g} {unit}, sigma {s:.3g}", fontsize=8, loc="left")
        a.set_ylabel(unit, fontsize=8)
    for j in range(n, rows * cols):
        ax[j % rows, j // rows].axis("off")
    ax[0, 0].legend(loc="upper right", fontsize=7, ncol=3)
    for a in ax[-1]:
        a.set_xlabel("time [s]")
    fig.suptitle(title)
    return save_figure(fig, path)
