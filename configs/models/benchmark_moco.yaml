# The model of docs/benchmarks.md section 1 (problems P1 and P2, solved by OpenSim Moco):
# Table 2.1's L0, Fiso, alpha0 with legs = 2, tendon slack lengths set so every
# fibre is at its optimal length in the semi-squat q* = (20, -40, 30) deg,
#   Ls = LMT(q*) - L0 cos(alpha0),
# moment arms as -dLMT/dq of the length polynomials (Moco has no separate
# moment-arm fits), and De Groote 2016's activation time constants (Moco's
# DeGrooteFregly2016Muscle defaults). Use it with muscle_model: degroote2016
# for the identical-physics comparison; benchmark_thesis.yaml is the same
# model with the thesis's activation time constants.
name: benchmark_moco
base: thesis
legs: 2
gravity: 9.81
subject: {height: 1.75, mass: 75.0}
geometry: {moment_arms: length_gradient}
activation: {tau_act: 0.015, tau_deact: 0.060}
muscles:
  GLU: {Ls: 0.0574}
  RF:  {Ls: 0.2852}
  VAS: {Ls: -0.0028}
  BF:  {Ls: 0.3261}
  TA:  {Ls: 0.1795}
  GAS: {Ls: 0.3554}
  SOL: {Ls: 0.2770}
