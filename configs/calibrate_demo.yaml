# Calibrate the default model to demo subject S1 (thesis Table 3.2): seven Fiso
# scales in [0.5, 1.5] on the 10 s squat trial, validated on the surge-chirp
# and combined-3DOF trials the fit never sees. The data were generated with
# known Fiso scales (nmsk_ocp/data/demo/S1/*.truth.json).
#   nmsk calibrate configs/calibrate_demo.yaml
subject: ../nmsk_ocp/data/demo/S1/S1.yaml
model: consistent
trials: [../nmsk_ocp/data/demo/S1/S1_squat.csv.gz]
validation:
  - ../nmsk_ocp/data/demo/S1/S1_surge_chirp.csv.gz
  - ../nmsk_ocp/data/demo/S1/S1_combined.csv.gz
calibrate:
  - {parameter: Fiso, bounds: [0.5, 1.5]}
kinematics: {cutoff_hz: 6.0}
solver: {hessian: gauss-newton, max_iter: 100, tol: 1.0e-8}
out: ../results/calibrate_demo
