# Calibrate the default model to demo subject S1 (thesis Table 3.2): seven Fiso
# scales in [0.5, 1.5], fitted jointly on the 10 s squat and the 30 s surge chirp
# (two kinds of motion, so hip and knee muscles are told apart), and validated on
# the combined-3DOF trial the fit never sees. The data were generated with known
# Fiso scales (nmsk_ocp/data/demo/S1/*.truth.json).
#   nmsk calibrate configs/calibrate_demo.yaml
subject: ../nmsk_ocp/data/demo/S1/S1.yaml
model: consistent
trials:
  - ../nmsk_ocp/data/demo/S1/S1_squat.csv.gz
  - ../nmsk_ocp/data/demo/S1/S1_surge_chirp.csv.gz
validation:
  - ../nmsk_ocp/data/demo/S1/S1_combined.csv.gz
calibrate:
  - {parameter: Fiso, bounds: [0.5, 1.5]}
  # a Gaussian prior on any entry makes the fit a posterior mode (MAP), e.g.
  # - {parameter: Fiso, muscles: [RF], bounds: [0.5, 1.5], prior: {mean: 1.0, sd: 0.2}}
kinematics: {cutoff_hz: auto}       # per trial: Winter's residual analysis (summary.json: cutoff_reason)
solver: {hessian: gauss-newton, max_iter: 100, tol: 1.0e-8}
out: ../results/calibrate_demo
