"""Animations of the body on the moving deck: GIF (Pillow), MP4 (imageio-ffmpeg) or one PNG frame.

Each panel shows one motion in the world frame: the three-link body (shank,
thigh, HAT) on its foot and the deck slab, in the deck's motion; the seven
muscles as straight lines from origin to insertion coloured by their
activation (a colour bar beside); the head (HAT top) as a magenta dot with
its path as a fading trail. Under the panels, one time axis: the deck's
surge and heave [mm] and pitch [deg], with a cursor at the frame's time. A
bracing study gets one panel per strategy, side by side, on that one time
axis. The points come from :mod:`nmsk_ocp.plots.scenes` (the model's ``points``
Function and the attachments table); nothing here computes kinematics.

Example
-------
>>> from nmsk_ocp.plots.animation import animate
>>> animate(model, [motion], "trial.gif", fps=30)            # doctest: +SKIP
"""

from __future__ import annotations

import os
import sys
import time as _time

import numpy as np

from nmsk_ocp.base.errors import DataError
from nmsk_ocp.base.names import MUSCLES

from .backend import pyplot

#: The head marker's colour (no colour map or other artist uses it: tests find the head by it).
HEAD_COLOUR = "#ff00ff"
TRAIL_COLOUR = "#ff7f0e"
SEGMENT_COLOUR = "#404040"
COLOUR_MAP = "viridis"
#: Frames above which a render shows its progress line by default.
PROGRESS_MIN_FRAMES = 90
FORMATS = (".gif", ".mp4", ".png")
#: Muscles on the front of the body (their labels are drawn ahead of the line), and the gap [m].
FRONT_MUSCLES = ("RF", "VAS", "TA")
LABEL_GAP = 0.025


class _Progress:
    """One line on stderr, rewritten in place: ``rendering 42/150 frames [#####-----]``."""

    def __init__(self, total, enabled, stream=None, label="rendering"):
        self.total, self.enabled, self.stream, self.label = total, enabled, stream or sys.stderr, label
        self._last = 0.0

    def __call__(self, k):
        if not self.enabled:
            return
        now = _time.monotonic()
        if k + 1 < self.total and now - self._last < 0.2:
            return
        self._last = now
        width = 30
        done = int(width * (k + 1) / self.total)
        self.stream.write(f"\r{self.label} {k + 1}/{self.total} frames [{'#' * done}{'-' * (width - done)}]")
        if k + 1 == self.total:
            self.stream.write("\n")
        self.stream.flush()


class Animation:
    """The figure of one or more scenes and the artists updated frame by frame.

    Parameters
    ----------
    scenes : list of nmsk_ocp.plots.scenes.Scene
        One panel each, all sampled at the same frame times.
    title : str
    trail : {"head", "none"}
        Draw the head's path over the last ``trail_seconds``.
    dpi : float
        Pixels per inch of the frames (the figure is about 3.4 in wide per panel).
    """

    def __init__(self, scenes, title="", trail="head", trail_seconds=1.5, dpi=100):
        if not scenes:
            raise DataError("nothing to animate: no scene")
        if trail not in ("head", "none"):
            raise DataError(f"trail must be 'head' or 'none', got {trail!r}")
        self.scenes, self.trail, self.trail_seconds = scenes, trail, trail_seconds
        self.time = scenes[0].time
        if any(s.time.size != self.time.size for s in scenes):
            raise DataError("every panel of an animation must have the same frame times")
        plt = pyplot()
        from matplotlib.collections import LineCollection
        from matplotlib.colors import Normalize
        n = len(scenes)
        width, height = 3.2 * n + 1.9, 6.4
        # pixel sizes that video encoders take (multiples of 16)
        w_px, h_px = (int(16 * round(v * dpi / 16)) for v in (width, height))
        self.fig = fig = plt.figure(figsize=(w_px / dpi, h_px / dpi), dpi=dpi)
        self.dpi = dpi
        left, right = 0.75 / (w_px / dpi), 1.0 - 1.05 / (w_px / dpi)
        gs = fig.add_gridspec(2, n, height_ratios=[4.2, 1.3], left=left, right=right, top=0.9, bottom=0.09,
                              hspace=0.28, wspace=0.12)
        self.axes = [fig.add_subplot(gs[0, i]) for i in range(n)]
        self.deck_ax = fig.add_subplot(gs[1, :])
        cax = self.axes[-1].inset_axes([1.06, 0.08, 0.06, 0.84])
        self.cmap = plt.get_cmap(COLOUR_MAP)
        has_act = any(s.activation is not None for s in scenes)
        # the colour scale spans 0 to the largest activation shown (rounded up to a tenth), so that
        # the low activations of quiet standing are told apart; the colour bar gives the numbers
        peak = max((float(np.max(s.activation)) for s in scenes if s.activation is not None), default=1.0)
        self.norm = Normalize(0.0, min(1.0, max(0.1, np.ceil(10 * peak - 1e-9) / 10)))
        if has_act:
            from matplotlib.cm import ScalarMappable
            cb = fig.colorbar(ScalarMappable(self.norm, self.cmap), cax=cax)
            cb.set_label("activation", fontsize=8)
            cb.ax.tick_params(labelsize=7)
        else:
            cax.set_axis_off()
            cax.text(0.5, 0.5, "no activations\nin this input", rotation=90, ha="center", va="center", fontsize=7)
        x0 = min(s.extent[0] for s in scenes) - 0.12
        x1 = max(s.extent[1] for s in scenes) + 0.12
        y0 = min(s.extent[2] for s in scenes) - 0.04
        y1 = max(s.extent[3] for s in scenes) + 0.08
        self.artists = []
        for ax, s in zip(self.axes, scenes):
            ax.set_xlim(x0, x1)
            ax.set_ylim(y0, y1)
            ax.set_aspect("equal", adjustable="box")
            ax.set_title(s.name, fontsize=9)
            ax.tick_params(labelsize=7)
            ax.grid(True, lw=0.3, alpha=0.5)
            a = {}
            a["deck"] = ax.fill([], [], color="#9aa5b1", ec="#5b6670", lw=0.8, zorder=1)[0]
            a["foot"] = ax.fill([], [], color="#c9b79c", ec=SEGMENT_COLOUR, lw=1.0, zorder=2)[0]
            a["body"] = ax.plot([], [], "-o", color=SEGMENT_COLOUR, lw=4, ms=5, mfc="white", zorder=3)[0]
            a["muscles"] = LineCollection([], linewidths=2.6, zorder=4, capstyle="round")
            ax.add_collection(a["muscles"])
            # labels beside each line's middle: front muscles ahead of it, back muscles behind
            a["labels"] = [ax.text(0, 0, m, fontsize=5.5, color="#202020", zorder=6, va="center",
                                   ha="left" if m in FRONT_MUSCLES else "right") for m in MUSCLES]
            a["trail"] = LineCollection([], linewidths=2.4, zorder=5, colors=TRAIL_COLOUR)
            ax.add_collection(a["trail"])
            a["head"] = ax.plot([], [], "o", color=HEAD_COLOUR, ms=7, mec=HEAD_COLOUR, zorder=7)[0]
            self.artists.append(a)
        s0 = scenes[0]
        dax = self.deck_ax
        tt = s0.series_time
        dax.plot(tt, 1e3 * s0.series[0], lw=1.0, label="surge [mm]")
        dax.plot(tt, 1e3 * s0.series[1], lw=1.0, label="heave [mm]")
        pax = dax.twinx()
        pax.plot(tt, np.degrees(s0.series[2]), lw=1.0, color="tab:green", label="pitch [deg]")
        pax.set_ylabel("pitch [deg]", fontsize=7)
        pax.tick_params(labelsize=7)
        lo, hi = np.degrees(s0.series[2]).min(), np.degrees(s0.series[2]).max()
        pax.set_ylim(lo - 1.0, hi + 1.0) if hi - lo < 1e-9 else None
        dax.set_xlim(min(self.time[0], tt[0]), max(self.time[-1], tt[-1]))
        dax.set_xlabel("time [s]", fontsize=8)
        dax.set_ylabel("deck [mm]", fontsize=7)
        dax.tick_params(labelsize=7)
        handles = dax.get_legend_handles_labels()[0] + pax.get_legend_handles_labels()[0]
        dax.legend(handles, [h.get_label() for h in handles], fontsize=6.5, loc="lower left", ncol=3,
                   bbox_to_anchor=(0.0, 1.0), frameon=False, borderaxespad=0.1)
        self.cursor = dax.axvline(self.time[0], color="k", lw=1.0)
        self.clock = fig.text(0.06, 0.955, "", fontsize=9, ha="left", va="center")
        fig.suptitle(title, fontsize=10, x=0.5, y=0.975)
        self.frame_index = None
        # blitting: the axes, ticks and deck curves are drawn once; each frame redraws only these
        moving = ("deck", "foot", "body", "muscles", "trail", "head")
        self._moving = [(ax, [a[k] for k in moving] + a["labels"]) for ax, a in zip(self.axes, self.artists)]
        self._moving += [(self.deck_ax, [self.cursor]), (fig, [self.clock])]
        for _, arts in self._moving:
            for art in arts:
                art.set_animated(True)
        self._background = None

    # ------------------------------------------------------------------ frames
    def draw(self, k: int):
        """Set every artist to frame ``k`` (no rendering)."""
        t = self.time
        for s, a in zip(self.scenes, self.artists):
            P = s.points
            a["deck"].set_xy(s.deck_outline[:, :, k])
            a["foot"].set_xy(np.array([P["ankle"][:, k], P["heel"][:, k], P["toe"][:, k]]))
            body = np.array([P["ankle"][:, k], P["knee"][:, k], P["hip"][:, k], P["head"][:, k]])
            a["body"].set_data(body[:, 0], body[:, 1])
            segs = [np.array([s.muscles[m][0][:, k], s.muscles[m][1][:, k]]) for m in MUSCLES]
            a["muscles"].set_segments(segs)
            if s.activation is not None:
                a["muscles"].set_color(self.cmap(self.norm(s.activation[:, k])))
            else:
                a["muscles"].set_color("#b0b0b0")
            for lab, m, seg in zip(a["labels"], MUSCLES, segs):
                mid = seg.mean(axis=0)
                lab.set_position((mid[0] + (LABEL_GAP if m in FRONT_MUSCLES else -LABEL_GAP), mid[1]))
            a["head"].set_data([P["head"][0, k]], [P["head"][1, k]])
            if self.trail == "head":
                first = int(np.searchsorted(t, t[k] - self.trail_seconds))
                pts = P["head"][:, first:k + 1].T
                if len(pts) > 1:
                    trail_segs = np.stack([pts[:-1], pts[1:]], axis=1)
                    alpha = np.linspace(0.05, 1.0, len(trail_segs))
                    rgba = np.tile(np.array([1.0, 0.498, 0.055, 1.0]), (len(trail_segs), 1))
                    rgba[:, 3] = alpha
                    a["trail"].set_segments(trail_segs)
                    a["trail"].set_color(rgba)
                else:
                    a["trail"].set_segments([])
        self.cursor.set_xdata([t[k], t[k]])
        self.clock.set_text(f"t = {t[k]:.2f} s")
        self.frame_index = k

    def frame(self, k: int) -> np.ndarray:
        """Frame ``k`` rendered: an (H, W, 3) uint8 RGB array."""
        canvas = self.fig.canvas
        if self._background is None:
            canvas.draw()
            self._background = canvas.copy_from_bbox(self.fig.bbox)
        self.draw(k)
        canvas.restore_region(self._background)
        for owner, arts in self._moving:
            for art in arts:
                owner.draw_artist(art)
        return np.asarray(canvas.buffer_rgba())[..., :3].copy()

    def pixel(self, panel: int, xy) -> tuple:
        """Where the world point ``xy`` [m] of panel ``panel`` is in the rendered frame:
        ``(column, row)`` in pixels, row 0 at the top (render a frame first)."""
        x, y = self.axes[panel].transData.transform(np.asarray(xy, float).reshape(1, 2))[0]
        height = self.fig.canvas.get_width_height()[1]
        return float(x - 0.5), float(height - y - 0.5)

    # ------------------------------------------------------------------ files
    def save(self, path, fps=30.0, progress=None, at=None) -> str:
        """Write ``path``: ``.gif`` (Pillow), ``.mp4`` (imageio-ffmpeg, the ``video`` extra) or
        ``.png`` (the frame nearest ``at`` seconds, default the middle)."""
        path = os.fspath(path)
        ext = os.path.splitext(path)[1].lower()
        if ext not in FORMATS:
            raise DataError(f"{path}: write a .gif, an .mp4 or a .png (one frame)")
        os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
        n = self.time.size
        from PIL import Image
        if ext == ".png":
            k = n // 2 if at is None else int(np.argmin(np.abs(self.time - at)))
            Image.fromarray(self.frame(k)).save(path)
            return path
        show = n > PROGRESS_MIN_FRAMES if progress is None else bool(progress)
        bar = _Progress(n, show)
        if ext == ".mp4":
            try:
                import imageio_ffmpeg
            except ImportError:
                raise DataError("writing an .mp4 needs imageio-ffmpeg: pip install 'nmsk_ocp[video]' "
                                "(or write a .gif)") from None
            w, h = self.fig.canvas.get_width_height()
            writer = imageio_ffmpeg.write_frames(path, (w, h), fps=float(fps), codec="libx264",
                                                 pix_fmt_in="rgb24", macro_block_size=16, quality=7)
            writer.send(None)
            try:
                for k in range(n):
                    writer.send(np.ascontiguousarray(self.frame(k)).tobytes())
                    bar(k)
            finally:
                writer.close()
            return path
        palette = self._palette()
        frames = []
        for k in range(n):
            frames.append(Image.fromarray(self.frame(k)).quantize(palette=palette, dither=Image.Dither.NONE))
            bar(k)
        frames[0].save(path, save_all=True, append_images=frames[1:], duration=1000.0 / fps, loop=0,
                       optimize=False)
        return path

    def _palette(self):
        """One GIF palette for every frame: from the first, middle and last frames and the colour
        map's colours (one palette keeps the colours steady and the file small)."""
        from PIL import Image
        n = self.time.size
        rows = [self.frame(k) for k in sorted({0, n // 2, n - 1})]
        width = rows[0].shape[1]
        ramp = (255 * np.asarray(self.cmap(np.linspace(0, 1, width)))[:, :3]).astype(np.uint8)
        rows.append(np.repeat(ramp[None], 8, axis=0))
        return Image.fromarray(np.vstack(rows)).quantize(colors=255, method=Image.Quantize.MEDIANCUT,
                                                         dither=Image.Dither.NONE)

    def close(self):
        pyplot().close(self.fig)


def animate(model, motions, path, fps=30.0, speed=1.0, trail="head", title=None, dpi=100, progress=None,
            at=None, attachments=None) -> str:
    """Render ``motions`` (one panel each, on one time axis) to ``path`` (.gif, .mp4 or .png).

    Parameters
    ----------
    model : Model
        The body: its ``points`` Function places the joints.
    motions : list of nmsk_ocp.plots.scenes.Motion
    path : str
    fps : float
        Frames per second of the file.
    speed : float
        Playback speed (2: twice as fast as real time); the file has
        ``round(duration fps / speed)`` frames.
    trail : {"head", "none"}
    progress : bool, optional
        A progress line on stderr (default: above 90 frames).
    at : float, optional
        For a .png, the time [s] of the frame.
    """
    from nmsk_ocp.plots.scenes import build_scene, frame_times
    motions = list(motions)
    start = min(float(m.time[0]) for m in motions)
    duration = max(float(m.time[0]) + m.duration for m in motions) - start
    times = frame_times(duration, start, fps, speed)
    scenes = [build_scene(model, m, times, attachments) for m in motions]
    anim = Animation(scenes, title if title is not None else ", ".join(m.name for m in motions), trail, dpi=dpi)
    try:
        return anim.save(path, fps, progress, at)
    finally:
        anim.close()
