"""The noise benchmarks' trials: those of tests/test_noise_floor.py's lab cases."""


def noise_test_trials(truth, noise, seed=410):
    """A 6 s squat and a 6 s surge-chirp sway to calibrate on, a 6 s squat and a 12 s multisine held
    out, of ``truth`` measured with ``noise``; prepared. Returns ``(calibration, validation)``."""
    from nmsk_ocp.estimation.calibration import prepare_trial
    from nmsk_ocp.synth.generator import TrialSpec, generate_trial
    specs = [TrialSpec("cal_squat", "squat", duration=6.0),
             TrialSpec("cal_sway", "sway", duration=6.0, deck={"profile": "surge_chirp"}, deck_start=60.0),
             TrialSpec("val_squat", "squat", duration=6.0, period=3.0),
             TrialSpec("val_sway", "sway", duration=12.0, deck={"profile": "combined"})]
    trials = [prepare_trial(generate_trial(truth, s, noise=noise, seed=seed + i)[0], truth)
              for i, s in enumerate(specs)]
    return trials[:2], trials[2:]
