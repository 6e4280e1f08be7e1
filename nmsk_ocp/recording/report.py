"""The import report: ``import_report.md`` and the figures beside the trial.

:func:`write_report` writes what :func:`.pipeline.import_recording` found and
did (sources, time base, synchronisation, the EMG and marker checks, joint
angle and deck ranges, subject, notes and warnings); :func:`draw_figures`
draws the raw EMG and envelopes, the marker gaps, the joint angles and the
deck pose (:mod:`nmsk_ocp.plots.recording`).

Example
-------
>>> from nmsk_ocp.recording import import_recording, load_import_config
>>> res = import_recording(load_import_config("configs/import_demo.yaml"))   # doctest: +SKIP
>>> print(open(res.report_path).read().splitlines()[0])                     # doctest: +SKIP
# Import report: S3_lab.csv.gz
"""

from __future__ import annotations

import os
import time

import numpy as np

from nmsk_ocp.base.names import JOINT_RANGES_DEG, JOINTS, MUSCLES

from . import emg as em
from . import markers as mk


def draw_figures(folder, stem, rec, cmap, env_fs, peaks, T, E, sync, md, md_deck, angles, deck_T) -> list:
    """The import's figures in ``folder``, named ``<stem>_*.png``; returns their paths.

    Raw EMG with its envelope (on the kinematics clock), the marker gaps and
    their fill (when there are markers), the joint angles and the deck pose,
    all drawn by :mod:`nmsk_ocp.plots.recording`. The arguments are the
    pipeline's intermediate results (:func:`.pipeline.import_recording`).
    """
    from ..plots import recording as pr
    figs = []
    t_raw = rec.analog_time + sync.lag
    figs.append(pr.emg_channels(t_raw, {m: rec.analogs[cmap.emg[m]] for m in MUSCLES}, T,
                                {m: E[i] for i, m in enumerate(MUSCLES)}, {m: cmap.emg[m] for m in MUSCLES},
                                {m: peaks[m]["value_v"] for m in MUSCLES}, os.path.join(folder, f"{stem}_emg.png"),
                                f"{stem}: raw EMG and envelope"))
    gap_src = md if md is not None else md_deck
    if gap_src is not None:
        figs.append(pr.marker_gaps(gap_src.time, gap_src.gaps, gap_src.raw,
                                   {**gap_src.points, **gap_src.deck}, os.path.join(folder, f"{stem}_marker_gaps.png"),
                                   f"{stem}: marker gaps and how they were filled"))
    figs.append(pr.joint_angles(T, angles, os.path.join(folder, f"{stem}_joint_angles.png"), f"{stem}: joint angles"))
    figs.append(pr.deck_pose(T, deck_T.x, deck_T.y, deck_T.pitch, deck_T.residual,
                             os.path.join(folder, f"{stem}_deck.png"), f"{stem}: deck pose ({deck_T.source})"))
    return figs


def format_range(x, scale=1.0, unit="") -> str:
    """``"min to max"`` of ``x`` times ``scale``, two decimals, followed by ``unit``.

    Examples
    --------
    >>> format_range(np.array([0.0125, -0.004]), 1e3, " mm")
    '-4.00 to 12.50 mm'
    """
    return f"{np.min(x) * scale:.2f} to {np.max(x) * scale:.2f}{unit}"


def write_report(path, cfg, rec, rec_k, ja, cmap, markerset, md, md_deck, quality, mapped, peaks, pose, deck_T, sync,
                 spans, limits, T, angles, E, negative, notes, warnings, subject_path, subject_lines, figures, out,
                 kin_path, q) -> str:
    """Write the import report (Markdown) to ``path`` and return its text.

    Sections: sources, time base and synchronisation, EMG (pipeline, per-muscle
    table, every analog channel), markers (gaps, skin motion, foot on the deck),
    joint angles, deck, subject, notes, warnings and the figures. The arguments
    are the pipeline's intermediate results (:func:`.pipeline.import_recording`);
    ``out`` is the trial file, ``q`` the EMG decimation factor.
    """
    L = [f"# Import report: {os.path.basename(out)}", ""]
    L += ["## Sources", "",
          f"- recording: `{rec.path}`: {len(rec.points)} markers"
          + (f" at {rec.point_rate:g} Hz ({rec.n_frames} frames from C3D frame {rec.first_frame + 1}, marker unit "
             f"{rec.point_unit})" if rec.points else "")
          + f"; {len(rec.analogs)} analog channels at {rec.analog_rate:g} Hz ({rec.n_analog_samples} samples)",
          f"- kinematics: `{kin_path}`" + (" (markers, marker set "
                                          f"'{markerset.name}', axes forward {cfg['markers']['axes']['forward']}, up "
                                          f"{cfg['markers']['axes']['up']})" if md is not None else " (joint angles)"),
          "- MVC recordings: " + (", ".join(f"`{p}`" for p in cfg["mvc"]) or "none"),
          f"- channel map: `{cmap.source}`", f"- deck: {pose.source}", ""]
    L += ["## Time base", "",
          f"{T.size} samples at the kinematics rate {1.0 / np.median(np.diff(T)):.6g} Hz, t = {T[0]:.3f} to "
          f"{T[-1]:.3f} s (kinematics clock). Spans: " + "; ".join(
              f"{k} {a:.3f}-{b:.3f} s" for k, (a, b) in spans.items())
          + f". The start is set by {', '.join(limits['start'])}, the end by {', '.join(limits['end'])}; nothing is "
          "extrapolated.", "",
          f"Synchronisation: {sync.detail}.", "",
          f"EMG to the kinematics rate: scipy resample_poly by {q} (zero-phase FIR anti-aliasing), then a cubic "
          "spline onto the time base.", ""]
    ecfg = cfg["emg"]
    notch = (", ".join(f"{f:g}" for f in ecfg["notch_hz"]) + f" Hz (Q {ecfg['notch_q']:g})") if ecfg["notch_hz"] \
        else "none"
    L += ["## EMG", "",
          f"Pipeline (docs/recording.md): DC removal {'on' if ecfg['dc_removal'] else 'off'}; notch {notch}; "
          f"band-pass {ecfg['band_hz'][0]:g}-{ecfg['band_hz'][1]:g} Hz (zero-lag Butterworth, order "
          f"{ecfg['band_order']}); full-wave rectification; low-pass {ecfg['lowpass_hz']:g} Hz (zero-lag); "
          + ("normalized by the MVC peak (highest " f"{ecfg['mvc_window_s']:g} s moving average of the MVC envelope)"
             if ecfg["normalize"] == "mvc" else "normalized by the trial's own peak (see Warnings)") + ".", "",
          "| muscle | channel | peak [mV] | from | envelope range | SNR [dB] | mains | clipped |",
          "|---|---|---|---|---|---|---|---|"]
    for i, m in enumerate(MUSCLES):
        lab = cmap.emg[m]
        qq = quality[lab]
        p = peaks[m]
        mains = ", ".join(f"{f:g} Hz x{r:.1f}" for f, r in (qq.mains_ratio or {}).items())
        flag = " **interference**" if qq.mains else ""
        L.append(f"| {m} | `{lab}` | {p['value_v'] * 1e3:.4g} | {os.path.basename(p['file'])} at {p['time_s']:.2f} s "
                 f"| {E[i].min():.3f}-{E[i].max():.3f} | {qq.snr_db:.1f} | {mains}{flag} "
                 f"| {'**yes**' if qq.clipped else 'no'} |")
    L += ["", f"SNR: envelope mean against {quality[cmap.emg[MUSCLES[0]]].snr_how}.", ""]
    if negative:
        L += [f"{negative} envelope samples slightly below zero after the anti-aliasing filter were set to 0 "
              "(an excitation cannot be negative).", ""]
    L += ["### Every analog channel", ""]
    for lab, qq in quality.items():
        L.append(f"- {em.quality_line(qq, mapped.get(lab), ecfg)}")
    other = [lab for lab in rec.analogs if lab not in quality]
    if other:
        L.append(f"- not EMG (unit not V), not checked: {', '.join(other)}")
    dead = [lab for lab, qq in quality.items() if qq.dead]
    L += ["", f"Dead channels (not mapped, so only reported): {', '.join(dead) if dead else 'none'}.", ""]
    src = md if md is not None else md_deck
    if src is not None:
        L += ["## Markers", "", f"Gaps up to markers.max_gap_s = {cfg['markers']['max_gap_s']:g} s inside the "
              "recording are filled by a cubic spline through the samples around them; gaps at the ends shorten the "
              "span.", "", "| marker | gaps filled | longest filled [s] | at the ends [s] |", "|---|---|---|---|"]
        for name in list(src.points) + list(src.deck):
            g = [x for x in src.gaps if x.marker == name]
            fi = [x for x in g if x.kind == "interior"]
            ends = [x for x in g if x.kind != "interior"]
            L.append(f"| {name} | {len(fi)} | {max((x.duration for x in fi), default=0):.3f} | "
                     f"{sum(x.duration for x in ends):.3f} |")
        if src.points:
            d = mk.segment_distances(src.points, markerset.distances)
            L += ["", "Skin motion: distance of marker pairs on one bone (3-D).", "",
                  "| pair | mean [mm] | SD [mm] | range [mm] |", "|---|---|---|---|"]
            for (a, b), (mean, sd, rng) in d.items():
                L.append(f"| {a}-{b} | {mean * 1e3:.1f} | {sd * 1e3:.2f} | {rng * 1e3:.2f} |")
        if md is not None and markerset.foot and all(f in md.points for f in markerset.foot):
            idx = np.clip(np.searchsorted(md.time, T - 1e-9), 0, md.time.size - 1)
            heel, toe = (md.points[f][idx] for f in markerset.foot)
            foot = mk.foot_angle(heel, toe)
            rel = np.degrees((foot - foot[0]) - (deck_T.pitch - deck_T.pitch[0]))
            L += ["", f"Foot on the deck: the foot line ({'->'.join(markerset.foot)}) turns relative to the deck by "
                  f"{np.sqrt(np.mean(rel ** 2)):.2f} deg RMS (largest {np.abs(rel).max():.2f} deg)."]
        L.append("")
    L += ["## Joint angles", "", "| joint | range [deg] | model range [deg] |", "|---|---|---|"]
    for i, j in enumerate(JOINTS):
        L.append(f"| {j} | {format_range(angles[i])} | {JOINT_RANGES_DEG[j][0]:g} to {JOINT_RANGES_DEG[j][1]:g} |")
    L += ["", "## Deck", "", f"Source: {deck_T.source}.", "",
          f"- surge x: {format_range(deck_T.x, 1e3, ' mm')}", f"- heave y: {format_range(deck_T.y, 1e3, ' mm')}",
          f"- pitch: {format_range(np.degrees(deck_T.pitch), 1, ' deg')}"]
    if deck_T.residual is not None:
        L.append(f"- rigid-body fit residual: mean {deck_T.residual.mean() * 1e3:.3f} mm, largest "
                 f"{deck_T.residual.max() * 1e3:.3f} mm")
    for n in pose.notes:
        L.append(f"- {n}")
    L += ["", "## Subject", ""] + [f"- {s}" for s in subject_lines]
    L += ["", "## Notes", ""] + ([f"- {n}" for n in notes] or ["- none"])
    if src is not None:
        L += [f"- {n}" for n in src.notes]
    L += ["", "## Warnings", ""] + ([f"- {w}" for w in warnings] or ["- none"])
    if figures:
        L += ["", "## Figures", ""] + [f"![{os.path.basename(p)}]({os.path.basename(p)})\n" for p in figures]
    text = "\n".join(L) + "\n"
    with open(path, "w", encoding="utf-8") as f:
        f.write(text)
    return text


class StageClock:
    """The seconds of each import stage [s], with one progress line per stage.

    ``stage(k, name, text)`` records the time since the previous stage under ``name`` (in
    ``seconds``) and says ``import [k/n_stages] text (t s)``.

    Example
    -------
    >>> lines = []
    >>> stage = StageClock(2, lines.append)
    >>> stage(1, "read", "read x.c3d")
    >>> lines[0].startswith("import [1/2] read x.c3d (") and list(stage.seconds)
    ['read']
    """

    def __init__(self, n_stages: int, say):
        self.n_stages, self.say, self.seconds = n_stages, say, {}
        self.last = time.perf_counter()

    def __call__(self, k: int, name: str, text: str) -> None:
        now = time.perf_counter()
        self.seconds[name] = now - self.last
        self.last = now
        self.say(f"import [{k}/{self.n_stages}] {text} ({self.seconds[name]:.2f} s)")
