"""Figures of an imported lab recording (``nmsk import``): EMG, marker gaps, joint angles, deck."""

from __future__ import annotations

import numpy as np

from nmsk_ocp.base.names import JOINTS

from .backend import pyplot, save_figure


def _bands(t, x, n_bins=1500):
    """Min/max of x in n_bins time bins (all samples kept): a long signal at screen resolution."""
    n = x.size
    if n <= 2 * n_bins:
        return t, x, x
    edges = np.linspace(0, n, n_bins + 1).astype(int)[:-1]
    return t[edges], np.minimum.reduceat(x, edges), np.maximum.reduceat(x, edges)


def _adjust(fig, left=0.09, hspace=0.35, top_in=0.45):
    """Margins in inches turned into figure fractions (cheaper than tight_layout, which draws twice)."""
    h = fig.get_figheight()
    fig.subplots_adjust(left=left, right=0.98, top=1 - top_in / h, bottom=0.5 / h, hspace=hspace)


def emg_channels(t_raw, raw, t_env, env, labels, peaks, path, title=""):
    """Each mapped EMG channel raw (DC removed, grey band) with its envelope overlaid.

    ``raw``: muscle -> (m,) V at times ``t_raw`` [s]; ``env``: muscle -> (N,) normalized
    envelope at ``t_env``; ``peaks``: muscle -> the normalizing peak [V], so the envelope is
    drawn in mV (``env * peak``) over the raw signal. A long raw signal is drawn as its
    min-max band at screen resolution.

    Example: ``emg_channels(rec.analog_time, {"VAS": rec.analogs["EMG3"]}, trial.time,
    {"VAS": trial.emg[2]}, {"VAS": "EMG3"}, {"VAS": 2.1e-4}, "emg.png")``."""
    plt = pyplot()
    muscles = list(raw)
    fig, axes = plt.subplots(len(muscles), 1, figsize=(10, 1.3 * len(muscles) + 0.9), sharex=True)
    axes = np.atleast_1d(axes)
    for ax, m in zip(axes, muscles):
        x = (raw[m] - raw[m].mean()) * 1e3
        tb, lo, hi = _bands(np.asarray(t_raw), x)
        ax.fill_between(tb, lo, hi, color="0.72", lw=0, label="raw, DC removed [mV]")
        ax.plot(t_env, env[m] * peaks[m] * 1e3, color="tab:red", lw=1.2, label="envelope x peak [mV]")
        ax.set_ylabel(f"{m} [mV]", fontsize=8)
        ax.set_title(f"{m} <- '{labels[m]}': normalizing peak {peaks[m] * 1e3:.3g} mV, e(t) from "
                     f"{env[m].min():.2f} to {env[m].max():.2f}", fontsize=8, loc="left", pad=2)
        ax.tick_params(labelsize=7)
    axes[0].legend(loc="upper right", fontsize=7, ncol=2)
    axes[-1].set_xlabel("time [s] (kinematics clock)")
    fig.suptitle(title, fontsize=10)
    _adjust(fig, left=0.08, hspace=0.45)
    return save_figure(fig, path, dpi=90, tight=False)


def marker_gaps(time, gaps, raw, filled, path, title=""):
    """Where each marker was missing (filled inside the recording, cut at its ends), and the
    longest filled gap drawn with the samples around it and the spline through them.

    ``raw``/``filled``: marker -> (n, 3) model-frame positions [m] before/after filling; ``time``
    (n,) [s]; ``gaps``: :class:`nmsk_ocp.recording.markers.Gap` list.

    Example: ``marker_gaps(md.time, md.gaps, md.raw, md.points, "gaps.png")`` with ``md`` from
    :func:`nmsk_ocp.recording.markers.prepare_markers`."""
    plt = pyplot()
    names = list(filled)
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(10, 2.2 + 0.28 * len(names) + 2.6),
                                 gridspec_kw={"height_ratios": [0.5 + 0.28 * len(names), 2.6]})
    dt = (time[-1] - time[0]) / max(time.size - 1, 1)
    for i, n in enumerate(names):
        a1.plot([time[0], time[-1]], [i, i], color="0.85", lw=6, solid_capstyle="butt")
        for g in gaps:
            if g.marker != n:
                continue
            color = "tab:orange" if g.kind == "interior" else "tab:red"
            a1.plot([time[g.start], time[g.start] + (g.stop - g.start) * dt], [i, i], color=color, lw=6,
                    solid_capstyle="butt")
    a1.set_yticks(range(len(names)))
    a1.set_yticklabels(names, fontsize=7)
    a1.set_xlim(time[0], time[-1])
    a1.set_xlabel("time [s]", fontsize=8)
    n_in = sum(g.kind == "interior" for g in gaps)
    a1.set_title(f"gaps: {n_in} filled by a spline (orange), {len(gaps) - n_in} at the ends, cut (red)",
                 fontsize=9, loc="left")
    interior = [g for g in gaps if g.kind == "interior"]
    if interior:
        g = max(interior, key=lambda x: x.duration)
        w = max(20, 3 * (g.stop - g.start))
        lo, hi = max(0, g.start - w), min(time.size, g.stop + w)
        for k, (axis, color) in enumerate((("forward x", "tab:blue"), ("up y", "tab:green"))):
            base = filled[g.marker][g.start - 1, k]
            r = (raw[g.marker][lo:hi, k] - base) * 1e3
            f = (filled[g.marker][g.start - 1:g.stop + 1, k] - base) * 1e3
            a2.plot(time[lo:hi], r, ".", color=color, ms=4, label=f"{g.marker} {axis}, measured")
            a2.plot(time[g.start - 1:g.stop + 1], f, "-", color="tab:orange", lw=1.8,
                    label="spline fill" if k == 0 else None)
        a2.axvspan(time[g.start] - 0.5 * dt, time[g.start] + (g.stop - g.start - 0.5) * dt, color="tab:orange",
                   alpha=0.12, lw=0)
        a2.set_title(f"longest filled gap: {g.marker}, {g.duration * 1e3:.0f} ms from {g.time:.3f} s",
                     fontsize=9, loc="left")
        a2.set_ylabel("position from the gap's start [mm]", fontsize=8)
        a2.set_xlabel("time [s]", fontsize=8)
        a2.legend(fontsize=7, loc="best")
    else:
        a2.text(0.5, 0.5, "no gap inside the recording", ha="center", va="center", transform=a2.transAxes)
        a2.set_axis_off()
    fig.suptitle(title, fontsize=10)
    _adjust(fig, hspace=0.3, top_in=0.7)
    return save_figure(fig, path, dpi=90, tight=False)


def joint_angles(time, angles_deg, path, title=""):
    """The trial's relative joint angles (3, N) [deg] (docs/model.md section 0) against time [s].

    Example: ``joint_angles(trial.time, trial.angles_deg, "angles.png")``."""
    plt = pyplot()
    fig, ax = plt.subplots(3, 1, figsize=(10, 6), sharex=True)
    for i, j in enumerate(JOINTS):
        ax[i].plot(time, angles_deg[i], color="k", lw=1.0)
        ax[i].set_ylabel(f"{j} [deg]", fontsize=8)
    ax[-1].set_xlabel("time [s]")
    fig.suptitle(title, fontsize=10)
    _adjust(fig)
    return save_figure(fig, path, dpi=90, tight=False)


def deck_pose(time, x, y, pitch, residual, path, title=""):
    """Deck surge and heave (given in m, drawn in mm), pitch (rad, drawn in deg) and, for a marker
    fit, its residual (m, drawn in mm; None to leave it out), against time [s].

    Example: ``deck_pose(t, pose.x, pose.y, pose.pitch, pose.residual, "deck.png")``."""
    plt = pyplot()
    n = 4 if residual is not None else 3
    fig, ax = plt.subplots(n, 1, figsize=(10, 1.7 * n + 0.6), sharex=True)
    ax[0].plot(time, np.asarray(x) * 1e3, lw=1.0)
    ax[0].set_ylabel("surge x [mm]", fontsize=8)
    ax[1].plot(time, np.asarray(y) * 1e3, lw=1.0)
    ax[1].set_ylabel("heave y [mm]", fontsize=8)
    ax[2].plot(time, np.degrees(pitch), lw=1.0)
    ax[2].set_ylabel("pitch [deg]", fontsize=8)
    if residual is not None:
        r = np.asarray(residual) * 1e3
        ax[3].plot(time, r, lw=1.0, color="tab:red")
        ax[3].set_ylabel("fit residual [mm]", fontsize=8)
        ax[3].set_title(f"rigid-body fit residual: mean {r.mean():.3f} mm, largest {r.max():.3f} mm",
                        fontsize=8, loc="left")
    ax[-1].set_xlabel("time [s]")
    fig.suptitle(title, fontsize=10)
    _adjust(fig)
    return save_figure(fig, path, dpi=90, tight=False)
