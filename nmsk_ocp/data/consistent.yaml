# The default parameter set (model.md section 9): Table 2.1's L0, Fiso,
# alpha0 and fFT, with every tendon slack length re-set so that the fibre is
# at its optimal length (lM = 1) in the middle of the muscle's musculotendon-
# length range over the joint ranges (Table 2.2 geometry):
#   Ls = LMT_mid - L0 cos(alpha0)
# Recomputed by nmsk_ocp.check.derive_consistent_set() (a test checks these
# numbers against it). VAS's slack length is small because Menegaldo's VAS
# path is short: with a rigid tendon only LMT - Ls matters.
name: consistent
base: thesis
muscles:
  GLU: {Ls: 0.0575}
  RF:  {Ls: 0.2819}
  VAS: {Ls: 0.0041}
  BF:  {Ls: 0.3082}
  TA:  {Ls: 0.1930}
  GAS: {Ls: 0.3358}
  SOL: {Ls: 0.2619}
