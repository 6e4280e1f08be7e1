# Bracing study: the thesis's semi-squatted occupant (ankle 20, knee -40,
# hip 30 deg) on a deck excited in surge, four strategies that differ only in
# their goals. The deck: Table 3.4's surge amplitude (42 mm) swept from 0.3 to
# 1.3 Hz in 5 s (the upper part of the thesis's 200 s chirp, compressed so the
# study runs in a couple of minutes). Every strategy starts at rest in the
# semi-squat with its activations in steady state, and keeps near the
# semi-squat (the same posture term in every strategy) and ends at rest in it.
#
#   nmsk ocp configs/bracing_surge.yaml
#
# Writes results/bracing_surge/<strategy>/ (trajectories, summary.json, figure)
# and results/bracing_surge/comparison.{json,csv,png}: per strategy the
# metabolic energy expended, peak muscle forces, joint excursions,
# co-contraction index and head excursion.
name: bracing_surge
model:
  parameters: consistent
  height: 1.75
  mass: 75.0
  muscle_model: thesis
  activation_smoothing: 0.2       # the activation switch's tanh width, with activation_dynamics (see ocp_hold_posture.yaml)
deck: {profile: chirp, axis: surge, amplitude: 0.042, f0: 0.3, kf: 0.2, duration: 5.0, name: surge_sweep}
horizon: 5.0
transcription: {scheme: hermite-simpson, n_intervals: 100}
initial: {posture_deg: {ankle: 20, knee: -40, hip: 30}, velocity: 0.0, activation: steady}
# ending at rest in the semi-squat keeps a free end from letting the occupant fall in the last interval
final: {posture_deg: {ankle: 20, knee: -40, hip: 30}, velocity: 0.0}
bounds:
  knee: {path_deg: [-90, -5]}
solver:
  tol: 1.0e-6
  max_iter: 1000
  # Umberger's rates switch at u = a, at zero fibre velocity and at lM = 1, all
  # where a braced posture lives: Ipopt then stalls with the dual infeasibility
  # near 1e-3 and the objective settled to 1e-4. Accept that as converged
  # (reported as Solved_To_Acceptable_Level), with the dynamics still to 1e-4.
  extra: {acceptable_tol: 1.0e-3, acceptable_constr_viol_tol: 1.0e-4, acceptable_iter: 5,
          acceptable_obj_change_tol: 1.0e-4,
          # the adaptive barrier: head stability in 30 iterations instead of 177 (monotone), least
          # effort and co-contraction in 18-20 instead of 22-25, each objective equal or lower
          mu_strategy: adaptive}
output: {directory: results/bracing_surge}
strategies:
  min_effort:
    description: least muscle effort (sum of excitations cubed, thesis eq 1.5)
    goals:
      - {type: effort, weight: 1.0, exponent: 3}
      - {type: posture_tracking, weight: 10.0, reference_deg: {ankle: 20, knee: -40, hip: 30}}
  min_metabolic_energy:
    description: least metabolic energy (Umberger's model, J), a small effort term for regularity
    # Umberger's switches stall the adaptive barrier (1000 iterations); the monotone one converges
    solver: {extra: {mu_strategy: monotone}}
    goals:
      - {type: metabolic_energy, weight: 2.0e-5}
      - {type: effort, weight: 0.1, exponent: 3}
      - {type: posture_tracking, weight: 10.0, reference_deg: {ankle: 20, knee: -40, hip: 30}}
  co_contracted:
    description: a stiff posture; the muscles' short-range joint stiffness kept above a floor
    goals:
      - {type: effort, weight: 1.0, exponent: 3}
      - {type: posture_tracking, weight: 10.0, reference_deg: {ankle: 20, knee: -40, hip: 30}}
      - {type: joint_stiffness, weight: 1.0, minimum: {ankle: 4000.0, knee: 1200.0, hip: 1000.0}}
  head_stability:
    description: keep the head (HAT top) still in space; its inertial acceleration penalized
    goals:
      - {type: effort, weight: 1.0, exponent: 3}
      - {type: posture_tracking, weight: 10.0, reference_deg: {ankle: 20, knee: -40, hip: 30}}
      - {type: head_stability, weight: 1.0, quantity: acceleration, axes: xy}
