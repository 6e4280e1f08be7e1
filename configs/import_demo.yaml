# Import the shipped lab recording of demo subject S3 (nmsk_ocp/data/demo/lab): markers
# and raw EMG in one C3D, the MVC contractions in another, and a channel map from the
# lab's labels to the model's names. The recording is synthetic, with a known truth
# (S3_lab_truth.json): a 10 s squat on the deck's combined 3-DOF motion, with marker
# gaps, a DC offset and 50 Hz hum on the EMG, and one dead channel.
#   nmsk import configs/import_demo.yaml
# writes the trial, import_report.md and its figures in ../results/import_demo.
c3d: ../nmsk_ocp/data/demo/lab/S3_lab.c3d
mvc: [../nmsk_ocp/data/demo/lab/S3_mvc.c3d]
map: ../nmsk_ocp/data/demo/lab/S3_map.yaml
markerset: default
subject: ../nmsk_ocp/data/demo/S3/S3.yaml
out: ../results/import_demo/S3_lab.csv.gz
emg:
  notch_hz: 50          # the recording carries 50 Hz hum; the report's mains check shows it
  mvc_window_s: 1.5     # the MVC contractions are held 2.2 s: a window inside them
markers:
  max_gap_s: 0.1
  axes: {forward: +x, up: +z}
deck:
  source: markers
  static: ../nmsk_ocp/data/demo/lab/S3_deck_static.c3d   # the deck markers at the neutral pose
sync: {method: none}
