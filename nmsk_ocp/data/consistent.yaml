# The default parameter set (docs/model.md section 9): Table 2.1's L0, Fiso,
# alpha0 and fFT, with every tendon slack length re-set so that the fibre is
# at its optimal length (lM = 1) in the thesis's semi-squat posture
# q* = (ankle 20, knee -40, hip 30) deg:
#   Ls = LMT(q*) - L0 cos(alpha0)
# the construction (and the numbers) of docs/benchmarks.md section 1. Recomputed by
# nmsk_ocp.model.check.derive_consistent_set(); a test checks these numbers.
# VAS's slack length is negative because Menegaldo's VAS path is short: with a
# rigid tendon only LMT - Ls matters (a shift of the length polynomial); the
# compliant tendon keeps tendons shorter than 1 cm rigid (model.py).
name: consistent
base: thesis
muscles:
  GLU: {Ls: 0.0574}
  RF:  {Ls: 0.2852}
  VAS: {Ls: -0.0028}
  BF:  {Ls: 0.3261}
  TA:  {Ls: 0.1795}
  GAS: {Ls: 0.3554}
  SOL: {Ls: 0.2770}
