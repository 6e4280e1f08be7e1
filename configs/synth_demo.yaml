# The shipped demo data set (nmsk_ocp/data/demo): the seven subjects of thesis
# Table 3.2, each with a 10 s body-weight squat (calibration) and two 30 s
# validation trials (surge chirp from 60 s into Table 3.4's profile; the
# combined 3DOF multisine), at 100 Hz. The truth is the default model with a
# random Fiso scale per muscle (recorded in each trial's .truth.json), so a
# calibration has something real to find.
#   nmsk synth configs/synth_demo.yaml --out nmsk_ocp/data/demo
out: ../nmsk_ocp/data/demo
rate: 100
seed: 2016
cocontraction_floor: 0.02
noise: {emg: 0.05, angle_deg: 0.02, metabolic: 0.05}
subjects:
  - {subject: S1, fiso_scale: random}
  - {subject: S2, fiso_scale: random}
  - {subject: S3, fiso_scale: random}
  - {subject: S4, fiso_scale: random}
  - {subject: S5, fiso_scale: random}
  - {subject: S6, fiso_scale: random}
  - {subject: S7, fiso_scale: random}
trials:
  - {name: squat, kind: squat, duration: 10.0}
  - {name: surge_chirp, kind: sway, duration: 30.0, deck: {profile: surge_chirp}, deck_start: 60.0}
  - {name: combined, kind: sway, duration: 30.0, deck: {profile: combined}}
