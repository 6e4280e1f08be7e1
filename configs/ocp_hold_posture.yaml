# Hold the thesis's semi-squat (ankle 20, knee -40, hip 30 deg) for 2 s on a
# still deck with the least muscle effort (thesis eq 1.5, p = 3), starting and
# ending at rest in that posture.
#
#   nmsk ocp configs/ocp_hold_posture.yaml
#
# Writes results/ocp_hold_posture/: trajectories.csv, states/controls/outputs
# .sto, summary.json (status, iterations, times, constraint violation,
# re-simulation error) and trajectories.png.
name: ocp_hold_posture
model:
  parameters: consistent          # the default set, docs/model.md section 9
  height: 1.75
  mass: 75.0
  muscle_model: thesis
  # tanh width of the activation/deactivation switch (docs/model.md section 1
  # Decision); it acts where the activation_dynamics effect is on (the excitation
  # drives the calibration's EMG-to-activation chain, docs/model.md section 1.5)
  activation_smoothing: 0.2
deck: {profile: still, duration: 2.0}
horizon: 2.0
transcription: {scheme: hermite-simpson, n_intervals: 40}
goals:
  - {type: effort, weight: 1.0, exponent: 3, target: excitation}
  - {type: posture_tracking, weight: 1.0, reference_deg: {ankle: 20, knee: -40, hip: 30}}
initial: {posture_deg: {ankle: 20, knee: -40, hip: 30}, velocity: 0.0, activation: steady}
final: {posture_deg: {ankle: 20, knee: -40, hip: 30}, velocity: 0.0}
solver: {tol: 1.0e-6, max_iter: 500}
output: {directory: results/ocp_hold_posture}
