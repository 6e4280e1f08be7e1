# The tutorial's data ("Finding a missing effect" in the README): subject S3
# whose EMG-to-force delay is 100 ms, where the base model assumes 40 ms. The
# answer is recorded in nmsk_ocp/data/demo/hidden/S3/*.truth.json: look after
# you have run the diagnosis.
#   nmsk synth configs/synth_hidden.yaml
out: ../nmsk_ocp/data/demo/hidden
rate: 100
seed: 4242
cocontraction_floor: 0.02
noise: {emg: 0.04, angle_deg: 0.015, metabolic: 0.05}
subjects:
  - subject: S3
    fiso_scale: random
    effects: {electromechanical_delay: {delay: 0.100}}
trials:
  - {name: squat, kind: squat, duration: 10.0}
  - {name: sway, kind: sway, duration: 10.0, deck: {profile: surge_chirp}, deck_start: 60.0}
  - {name: squat_slow, kind: squat, duration: 10.0, period: 3.0}
  - {name: combined, kind: sway, duration: 20.0, deck: {profile: combined}}
