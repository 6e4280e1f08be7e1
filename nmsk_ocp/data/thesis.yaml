# The thesis's parameter set, verbatim: Table 2.1 (musculotendon parameters,
# Delp; fibre composition Umberger) and Table 2.3 (Winter's anthropometric
# fractions, per leg). Known inconsistency (docs/model.md section 9): with the
# Table 2.2 geometry, SOL's tendon slack length exceeds its musculotendon
# length over the whole joint range; `nmsk check thesis` reports it.
name: thesis
legs: 2
muscles:
  GLU: {L0: 0.1629, Ls: 0.1407, Fiso: 1944.0, alpha0: 0.0,    fFT: 0.45}
  RF:  {L0: 0.1329, Ls: 0.3613, Fiso: 1169.0, alpha0: 0.0872, fFT: 0.65}
  VAS: {L0: 0.2162, Ls: 0.1368, Fiso: 4530.0, alpha0: 0.0524, fFT: 0.50}
  BF:  {L0: 0.1282, Ls: 0.3835, Fiso: 2594.0, alpha0: 0.0,    fFT: 0.35}
  TA:  {L0: 0.1101, Ls: 0.2504, Fiso: 1759.0, alpha0: 0.0873, fFT: 0.25}
  GAS: {L0: 0.1031, Ls: 0.4125, Fiso: 2241.0, alpha0: 0.2967, fFT: 0.50}
  SOL: {L0: 0.0297, Ls: 0.4125, Fiso: 5137.0, alpha0: 0.4363, fFT: 0.20}
curves: {kPE: 4.0, e0: 0.6, gammaL: 0.6, Sf: 0.3, Flen: 1.8, vmax: 10.0, e0T: 0.033}
activation: {delay: 0.040, g1: -0.5, g2: -0.5, G: -1.0, tau_act: 0.010, tau_deact: 0.040}
energetics: {zeta: 1.5}
anthropometry:
  shank: {mass: 0.0465, length: 0.246, com: 0.567, gyration: 0.302}
  thigh: {mass: 0.100,  length: 0.245, com: 0.567, gyration: 0.323}
  hat:   {mass: 0.678,  length: 0.288, com: 0.626, gyration: 0.496}
