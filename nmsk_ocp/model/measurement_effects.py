"""Measurement corrections as effects: what the recording, not the body, adds to the EMG envelopes.

Each is an :class:`~nmsk_ocp.model.effects.Effect` with an ``envelope(model, E, p) -> E`` hook,
applied to the envelopes as measured before the EMG-to-activation chain
(:meth:`nmsk_ocp.model.Model.activation_series`). The diagnosis fits them as
**measurement hypotheses**, apart from the physical ones (docs/calibration.md section 9).

* ``emg_offset``: a baseline per channel, ``e_k' = e_k - b_k`` [fraction of MVC] (an
  electrode's DC, a normalisation error);
* ``emg_crosstalk``: neighbour mixing undone, ``e' = (I + c A)^-1 e`` with ``A`` the anatomical
  adjacency of :data:`nmsk_ocp.base.names.EMG_NEIGHBOURS` and ``c`` the fraction each
  neighbour adds.

They are registered by name (``effects: [emg_offset]`` in a model section), not in the
effects library.

Example
-------
>>> import nmsk_ocp as nm
>>> model = nm.build_model("consistent", effects=["emg_offset"])
>>> "emg_offset.SOL" in model.names
True
"""

from __future__ import annotations

import casadi as ca

from nmsk_ocp.base.names import MUSCLES, crosstalk_matrix
from nmsk_ocp.base.registry import MEASUREMENT_NAMES, check_library
from nmsk_ocp.model.effects import Effect, register_effect


class EmgOffset(Effect):
    """A baseline on each EMG channel, subtracted from its envelope (fraction of MVC)."""

    name = "emg_offset"
    description = "a baseline offset on each EMG envelope (measurement)"
    parameters = tuple((m, 0.0, -0.05, 0.05, "(MVC)", f"{m} envelope baseline") for m in MUSCLES)
    truth_range = {m: (0.0, 0.02) for m in MUSCLES}
    signature = "activation"

    def envelope(self, model, E, p):
        """``E - b`` (7, n), ``b`` the channels' baselines."""
        b = ca.vertcat(*[model.P(f"{self.name}.{m}") for m in MUSCLES])
        f = ca.Function("emg_offset", [model.p], [b])
        return E - ca.repmat(f(p), 1, E.shape[1])


class EmgCrosstalk(Effect):
    """Crosstalk between anatomical neighbours, undone: ``e' = (I + c A)^-1 e``."""

    name = "emg_crosstalk"
    description = "crosstalk from neighbouring EMG channels, undone (measurement)"
    parameters = (("c", 0.0, 0.0, 0.15, "1", "fraction of each neighbour's envelope in a channel"),)
    truth_range = {"c": (0.01, 0.05)}
    signature = "activation"

    def envelope(self, model, E, p):
        """``(I + c A)^-1 E`` (7, n)."""
        c = model.P(f"{self.name}.c")
        A = ca.DM(crosstalk_matrix(1.0)) - ca.DM.eye(len(MUSCLES))
        Minv = ca.Function("emg_unmix", [model.p], [ca.inv(ca.SX.eye(len(MUSCLES)) + c * A)])
        return ca.mtimes(Minv(p), E)


#: The measurement hypotheses, in the order the diagnosis fits them.
MEASUREMENT_EFFECTS = (EmgOffset, EmgCrosstalk)

check_library("measurement effect", [c.name for c in MEASUREMENT_EFFECTS], MEASUREMENT_NAMES)
for _cls in MEASUREMENT_EFFECTS:
    register_effect(_cls)
