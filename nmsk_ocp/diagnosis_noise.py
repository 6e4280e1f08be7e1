"""What measurement noise alone does to the diagnosis's errors: each trial's kinematics cut-off
checked by Winter's residual analysis, and the noise floor of the held-out RMSE."""

from __future__ import annotations

import numpy as np

from .residual_analysis import cutoff_check


def cutoff_checks(trials) -> dict:
    """Per prepared trial (:class:`~nmsk_ocp.calibration.CalibrationTrial` with its raw angles),
    :func:`nmsk_ocp.residual_analysis.cutoff_check` of its angles [deg] against the cut-off it was
    filtered with. Trials without raw angles (derivatives given) are left out.

    Example
    -------
    >>> from nmsk_ocp.calibration import load_calibration_trial                       # doctest: +SKIP
    >>> c = cutoff_checks([load_calibration_trial("S1_squat.csv.gz", cutoff_hz=3.0)])  # doctest: +SKIP
    >>> c["S1_squat"]["used_hz"], c["S1_squat"]["winter_hz"]                            # doctest: +SKIP
    (3.0, 4.2)
    """
    out = {}
    for t in trials:
        if getattr(t, "raw_q", None) is None or getattr(t, "cutoff_hz", None) is None:
            continue
        out[t.name] = cutoff_check(np.degrees(t.raw_q), 1.0 / t.dt, t.cutoff_hz)
    return out
