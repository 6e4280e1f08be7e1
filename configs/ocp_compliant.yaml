# Hold the thesis's semi-squat (ankle 20, knee -40, hip 30 deg) for 2 s on a
# still deck with the least muscle effort, as configs/ocp_hold_posture.yaml,
# but with compliant tendons (the tendon_compliance effect, docs/model.md
# section 3): the fibre lengths are states and, in the implicit form used here, the
# normalized fibre velocities of the compliant muscles are algebraic
# variables with the tendon-fibre equilibrium a path constraint. The fibres
# start in static equilibrium at the initial posture and activations;
# activations and excitations are bounded to [0.01, 1] (the explicit form's
# activation floor).
#
#   nmsk ocp configs/ocp_compliant.yaml
#
# Writes results/ocp_compliant/ (as ocp_hold_posture; the trajectories add
# fibre_length_<M> [m] and fibre_velocity_<M> [VM/Vmax], and summary.json's
# dynamics_error the largest equilibrium residual along the solution).
name: ocp_compliant
model:
  parameters: consistent
  height: 1.75
  mass: 75.0
  muscle_model: thesis            # the compliant tendon needs the thesis curves
  effects: [tendon_compliance]    # tendon strain at Fiso: the parameter e0T (0.033)
  activation_smoothing: 0.2
tendon_dynamics: implicit         # or explicit (the ODE's inverted force-velocity; converges poorly)
deck: {profile: still, duration: 2.0}
horizon: 2.0
transcription: {scheme: hermite-simpson, n_intervals: 40}
goals:
  - {type: effort, weight: 1.0, exponent: 3, target: excitation}
  - {type: posture_tracking, weight: 1.0, reference_deg: {ankle: 20, knee: -40, hip: 30}}
initial: {posture_deg: {ankle: 20, knee: -40, hip: 30}, velocity: 0.0, activation: steady}
final: {posture_deg: {ankle: 20, knee: -40, hip: 30}, velocity: 0.0}
solver: {tol: 1.0e-6, max_iter: 500}
output: {directory: results/ocp_compliant}
