# Inverse optimal control of bracing: which mix of goals explains a measured trial.
#
#   nmsk identify-strategy configs/identify_strategy_demo.yaml          (about a minute)
#
# The trial is the toolkit's own: the occupant of the bracing study in the semi-squat on a deck swept
# in surge (42 mm, 0.4 to 1.6 Hz in 4 s), predicted by the OCP at known weights (effort 1, head
# stability 0.05, posture 10; nmsk_ocp.ocp.inverse.data.write_demo, the truth in
# identify_demo.truth.json) and sampled at 100 Hz with 0.02 deg angle noise and 5 % EMG noise.
# Writes results/identify_strategy_demo/: strategy.json (the weights, each goal divided by its value
# at its own pure optimum, summing to 1), report.md, angles.png, emg.png, head.png and prediction/.
# See docs/inverse-optimal-control.md.
name: identify_strategy_demo
trial: ../nmsk_ocp/data/demo/identify/identify_demo.csv.gz
model:                          # or the model YAML nmsk calibrate writes (model_calibrated.yaml)
  parameters: consistent
  height: 1.75
  mass: 75.0
  activation_smoothing: 0.2
transcription: {scheme: hermite-simpson, n_intervals: 40}
goals:                          # the candidates: the bracing study's goal types, without weights
  - {type: effort, exponent: 2}
  - {type: head_stability, quantity: acceleration, axes: xy}
  - {type: posture_tracking, reference_deg: {ankle: 20, knee: -40, hip: 30}, label: posture}
bounds:
  knee: {path_deg: [-90, -5]}
initial: {activation: steady}   # from the measured angles and speeds, activations at rest
final: measured                 # to the measured angles and speeds
measurement: {reconstruct: true, angle_sd_deg: 0.2, emg_sd: 0.05}
refine: false                   # true: the bilevel refinement after the inverse KKT (a minute more)
output: {directory: results/identify_strategy_demo, plots: true}
