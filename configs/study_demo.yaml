# 21 calibrations: each of the seven demo subjects (thesis Table 3.2) calibrated
# on each of its three trials alone (the 10 s squat, the 30 s surge chirp, the
# 30 s combined 3DOF multisine): seven Fiso scales in [0.5, 1.5] each time, as
# in calibrate_demo.yaml. Does the fit depend on the trial it is made on?
#
#   nmsk study configs/study_demo.yaml                 # local Dask cluster, one worker per core
#   nmsk study configs/study_demo.yaml --sequential    # one by one, in-process
#
# Writes results/study_demo/: cases/<subject>_<trial>/ (each calibration's
# outputs and done.json), study.csv, study.json and study.png (the pooled
# training RMSE per case, grouped by subject).
command: calibrate
base: calibrate_demo.yaml            # relative paths below are relative to the base's folder (configs/)
sweep:
  subject: [S1, S2, S3, S4, S5, S6, S7]
  trial: [squat, surge_chirp, combined]
set:
  subject: ../nmsk_ocp/data/demo/{subject}/{subject}.yaml
  trials: ["../nmsk_ocp/data/demo/{subject}/{subject}_{trial}.csv.gz"]
  validation: []                     # each case is judged on its own trial
out: ../results/study_demo
plot: {metric: rmse_training_norm, group: subject}
