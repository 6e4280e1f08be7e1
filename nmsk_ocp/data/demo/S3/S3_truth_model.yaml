# nmsk_ocp model file (consistent); units: m, N, rad, s; see docs/data-formats.md section 4
name: consistent
legs: 2
gravity: 9.81
muscles:
  GLU: {L0: 0.1629, Ls: 0.0574, Fiso: 2345.442354786248, alpha0: 0.0, fFT: 0.45, delay: 0.04,
    g1: -0.5, g2: -0.5, G: -1.0}
  RF: {L0: 0.1329, Ls: 0.2852, Fiso: 1134.284205867, alpha0: 0.0872, fFT: 0.65, delay: 0.04,
    g1: -0.5, g2: -0.5, G: -1.0}
  VAS: {L0: 0.2162, Ls: -0.0028, Fiso: 3470.4302299404576, alpha0: 0.0524, fFT: 0.5,
    delay: 0.04, g1: -0.5, g2: -0.5, G: -1.0}
  BF: {L0: 0.1282, Ls: 0.3261, Fiso: 2391.069973501042, alpha0: 0.0, fFT: 0.35, delay: 0.04,
    g1: -0.5, g2: -0.5, G: -1.0}
  TA: {L0: 0.1101, Ls: 0.1795, Fiso: 1721.2718111084023, alpha0: 0.0873, fFT: 0.25,
    delay: 0.04, g1: -0.5, g2: -0.5, G: -1.0}
  GAS: {L0: 0.1031, Ls: 0.3554, Fiso: 1718.3394831938265, alpha0: 0.2967, fFT: 0.5,
    delay: 0.04, g1: -0.5, g2: -0.5, G: -1.0}
  SOL: {L0: 0.0297, Ls: 0.277, Fiso: 3926.5880065313804, alpha0: 0.4363, fFT: 0.2,
    delay: 0.04, g1: -0.5, g2: -0.5, G: -1.0}
curves: {kPE: 4.0, e0: 0.6, gammaL: 0.6, Sf: 0.3, Flen: 1.8, vmax: 10.0, e0T: 0.033}
activation: {tau_act: 0.01, tau_deact: 0.04}
energetics: {zeta: 1.5}
anthropometry:
  shank: {mass: 0.0465, length: 0.246, com: 0.567, gyration: 0.302}
  thigh: {mass: 0.1, length: 0.245, com: 0.567, gyration: 0.323}
  hat: {mass: 0.678, length: 0.288, com: 0.626, gyration: 0.496}
geometry: {moment_arms: polynomial}
subject: {height: 1.75, mass: 76.0}
