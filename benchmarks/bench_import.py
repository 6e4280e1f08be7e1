"""Import speed of a long lab recording (``nmsk import``).

A 200 s recording is generated in a temporary folder by the synthetic lab
writer (nmsk_ocp.synth.lab_demo): 16 EMG channels at 2 kHz (seven mapped to
the model's muscles, nine more live channels that are only quality-checked),
12 body markers and 4 deck markers at 100 Hz, with marker gaps, DC offsets and
50 Hz hum, plus an MVC recording. The whole import is timed: reading the C3D
files, every channel's checks, the envelopes, gap filling, the deck fit, the
trial, the report and its four figures (target: under 5 s on this machine).

    python benchmarks/bench_import.py [--duration 200] [--no-figures]

Last line: {"seconds": ..., "emg_channels": 16, "duration_s": 200}
"""

import argparse
import json
import os
import sys
import tempfile
import time

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from _machine import print_machine  # noqa: E402

import nmsk_ocp as nm  # noqa: E402
from nmsk_ocp.recording import import_recording  # noqa: E402
from nmsk_ocp.synth import lab_demo as demo

EXTRA_EMG = 9          # live channels beside the seven mapped ones: 16 EMG channels
EXTRA_MARKERS = 4      # left-side markers beside the eight of the default set: 12 body markers


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--duration", type=float, default=200.0, help="recording length [s]")
    ap.add_argument("--no-figures", action="store_true", help="time the import without its figures")
    args = ap.parse_args()
    print_machine()
    model = nm.build_model("consistent", height=1.75, mass=75.0)
    with tempfile.TemporaryDirectory() as folder:
        t0 = time.perf_counter()
        s = demo.analytic_session(args.duration, seed=5)
        gaps = {"RKNE": [(12.0, 0.06), (80.0, 0.08)], "DECK3": [(150.0, 0.05)], "RACR": [(33.3, 0.04)]}
        lab = os.path.join(folder, "long.c3d")
        truth = demo.write_lab_recording(lab, s["time"], s["angles_deg"], s["deck"], s["envelopes"], model, gaps=gaps,
                                         dead_channels=(), extra_emg=EXTRA_EMG, extra_markers=EXTRA_MARKERS, seed=5)
        tm, e = demo.mvc_envelopes()
        mvc = os.path.join(folder, "mvc.c3d")
        demo.write_lab_recording(mvc, tm, np.tile([[5.0], [-10.0], [10.0]], (1, tm.size)), np.zeros((3, tm.size)), e,
                                 model, gains_v=truth["gains_v"], dead_channels=(), markers=False, seed=6)
        cmap = os.path.join(folder, "map.yaml")
        with open(cmap, "w") as f:
            f.write(demo.channel_map_text())
        size = os.path.getsize(lab) / 1e6
        print(f"generated {args.duration:g} s: 16 EMG channels at 2000 Hz, 12 body + 4 deck markers at 100 Hz "
              f"({size:.1f} MB C3D) in {time.perf_counter() - t0:.1f} s")
        cfg = {"c3d": lab, "mvc": [mvc], "map": cmap, "out": os.path.join(folder, "out", "long.csv.gz"),
               "emg": {"notch_hz": 50, "mvc_window_s": 4.0}, "figures": not args.no_figures}
        t0 = time.perf_counter()
        res = import_recording(cfg, progress=None)
        seconds = time.perf_counter() - t0
        n_emg = sum(1 for q in res.quality.values() if not q.dead)
        idx = np.round(res.trial.time * 100).astype(int)
        rms = np.sqrt(np.mean((res.trial.angles_deg - s["angles_deg"][:, idx]) ** 2, axis=1))
        print("stages [s]: " + ", ".join(f"{k} {v:.2f}" for k, v in res.seconds.items()))
        print(f"imported {res.trial.n_samples} samples from {n_emg} live channels in {seconds:.2f} s "
              f"(target 5 s); joint-angle RMS error " + ", ".join(f"{v:.3f}" for v in rms) + " deg")
    print(json.dumps({"seconds": round(seconds, 3), "emg_channels": n_emg, "duration_s": args.duration}))


if __name__ == "__main__":
    main()
