# Which effect is the model missing, for the trial imported from the lab demo
# recording (run `nmsk import configs/import_demo.yaml` first)? The base model and
# the base model plus each effect of the library are calibrated on the imported
# squat and ranked by their error on two synthetic trials of the same subject.
# The demo's truth has no hidden effect, so the expected verdict is "none".
#   nmsk diagnose configs/diagnose_lab_demo.yaml
subject: ../nmsk_ocp/data/demo/S3/S3.yaml
model: consistent
calibration: [../results/import_demo/S3_lab.csv.gz]
validation:
  - ../nmsk_ocp/data/demo/S3/S3_surge_chirp.csv.gz
  - ../nmsk_ocp/data/demo/S3/S3_combined.csv.gz
out: ../results/diagnose_lab_demo
