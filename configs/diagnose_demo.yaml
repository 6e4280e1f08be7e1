# Which physical effect is the model missing? Calibrate the base model and
# the base model plus each effect of the library on two trials of subject S3
# (a squat and a surge-chirp sway), rank the effects by the error on two
# trials the fits never see.
#   nmsk diagnose configs/diagnose_demo.yaml
subject: ../nmsk_ocp/data/demo/hidden/S3/S3.yaml
model: consistent
calibration:
  - ../nmsk_ocp/data/demo/hidden/S3/S3_squat.csv.gz
  - ../nmsk_ocp/data/demo/hidden/S3/S3_sway.csv.gz
validation:
  - ../nmsk_ocp/data/demo/hidden/S3/S3_squat_slow.csv.gz
  - ../nmsk_ocp/data/demo/hidden/S3/S3_combined.csv.gz
criterion: {min_improvement: 0.03, bic_margin: 10.0}
out: ../results/diagnose_demo
# What these recordings could not have shown (docs/calibration.md section 9):
# uncomment to estimate the smallest delay and baseline they reveal (two fits per
# magnitude tried, a few minutes), and to count the motion capture's slow drift,
# which no analysis of the data can measure, in the noise floor.
# detect: [electromechanical_delay, joint_damping, emg_offset]
# noise_floor: {angle_drift_deg: 0.3}
