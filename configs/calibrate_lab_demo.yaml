# Calibrate the default model to the trial imported from the lab demo recording
# (run `nmsk import configs/import_demo.yaml` first): seven Fiso scales in
# [0.5, 1.5] on the imported squat, validated on two synthetic trials of the same
# subject that the fit never sees. The truth's scales are in
# nmsk_ocp/data/demo/lab/S3_lab_truth.json.
#   nmsk calibrate configs/calibrate_lab_demo.yaml
subject: ../nmsk_ocp/data/demo/S3/S3.yaml
model: consistent
trials: [../results/import_demo/S3_lab.csv.gz]
validation:
  - ../nmsk_ocp/data/demo/S3/S3_surge_chirp.csv.gz
  - ../nmsk_ocp/data/demo/S3/S3_combined.csv.gz
calibrate:
  - {parameter: Fiso, bounds: [0.5, 1.5]}
kinematics: {cutoff_hz: 6.0}
solver: {hessian: gauss-newton, max_iter: 100, tol: 1.0e-8}
out: ../results/calibrate_lab_demo
