"""The model's muscle Functions (docs/model.md sections 2-4): a part of :class:`~nmsk_ocp.model.Model`.

The seven musculotendon units at one sample: path length and velocity from
the joint angles, the fibre's kinematics (rigid tendon, or the compliant
tendon's fibre length as a state), the Hill-type force (the thesis's curves
or De Groote et al. 2016's), the muscles' joint torques and the joint
effects' torques, and the Umberger energetics. Functions (:data:`FUNCTIONS`):
``musculotendon``, ``muscle_torques``, ``joint_torques``, ``energetics`` and
``joint_power``. Every function here takes the model first and uses only its
:class:`~nmsk_ocp.model.interface.ModelInterface`.

Example
-------
>>> import numpy as np
>>> import nmsk_ocp as nm
>>> model = nm.build_model("consistent")
>>> out = model.evaluate("joint_torques", q=np.radians([[20.0], [-40.0], [30.0]]),
...                      qdot=np.zeros((3, 1)), a=np.full((7, 1), 0.1))
>>> out["tau"].shape
(3, 1)
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from nmsk_ocp.base.errors import DataError
from nmsk_ocp.base.names import MUSCLES, N_JOINTS, N_MUSCLES
from nmsk_ocp.model.interface import ModelInterface
from nmsk_ocp.physics import contraction as con
from nmsk_ocp.physics import energetics as en

#: Degrees per radian: the muscle paths' polynomials take joint angles in degrees.
DEG = 180.0 / np.pi
#: The outputs of ``musculotendon``, in order.
MUSCULOTENDON_OUTPUTS = ["LMT", "VMT", "LM", "VM", "alpha", "lM", "vM", "fL", "fV", "fPE", "FM", "FT"]


def musculotendon_expressions(model: ModelInterface, q, qdot, a, LM=None) -> dict:
    """Symbolic musculotendon quantities at one sample: a dict of 7x1 SX by name.

    The outputs of ``musculotendon`` (LMT, VMT [m, m/s], LM, VM [m, m/s],
    alpha [rad], lM, vM [1], fL, fV, fPE [1], FM, FT [N]) plus the moment arms
    ``R`` (7x3, m), ``Fiso`` [N] and ``a``, the activation each fibre uses
    (``max(a, 0.01)`` for a compliant muscle, as its fibre velocity, force and
    work rate all take it), as expressions of the given symbols: joint angles
    ``q`` [rad], rates ``qdot`` [rad/s], activations ``a`` [1] and, with the
    compliant tendon, the fibre lengths ``LM`` [m].

    Example
    -------
    >>> import casadi as ca, nmsk_ocp as nm
    >>> m = nm.build_model("consistent")
    >>> s = m.symbols()
    >>> mus = m.musculotendon_expressions(s["q"], s["qdot"], s["a"])
    >>> mus["FT"].shape, mus["R"].shape
    ((7, 1), (7, 3))
    """
    from nmsk_ocp.physics import degroote as dg  # the muscle_model 'degroote2016' curves
    q_deg = q * DEG
    LMT = model.geometry.length(q_deg)
    dLMT = model.geometry.length_gradient(q_deg)           # m/rad
    VMT = ca.mtimes(dLMT, qdot)
    R = model.geometry.moment_arm(q_deg)
    L0, Ls, alpha0 = model.muscle_vector("L0"), model.muscle_vector("Ls"), model.muscle_vector("alpha0")
    Fiso = model.fiso_vector()
    c = model.curves
    out = {"LMT": LMT, "VMT": VMT}
    # the activation each fibre uses: a, floored at MIN_ACTIVATION for the compliant muscles, whose
    # fibre velocity divides by it; velocity, force and work rate all use the same one, so that
    # FM cos(alpha) = FT holds at every activation
    a_used = [a[i] for i in range(N_MUSCLES)]
    if LM is None:
        LMv, alpha, VM = [], [], []
        for i in range(N_MUSCLES):
            lm, al, vm = con.rigid_tendon_kinematics(LMT[i], VMT[i], L0[i], Ls[i], alpha0[i])
            LMv.append(lm), alpha.append(al), VM.append(vm)
        LM_, alpha, VM = ca.vertcat(*LMv), ca.vertcat(*alpha), ca.vertcat(*VM)
    else:
        if model.muscle_model == "degroote2016":
            # the compliant fibre velocity and equilibrium use the thesis's curves (docs/model.md section 3)
            raise DataError("muscle_model 'degroote2016' is available with the rigid tendon only; "
                            "remove the tendon_compliance effect or use muscle_model 'thesis'")
        LMv, alpha, VM, FTc = [], [], [], []
        for i, m in enumerate(MUSCLES):
            if m not in model.compliant_muscles:
                lm, al, vm = con.rigid_tendon_kinematics(LMT[i], VMT[i], L0[i], Ls[i], alpha0[i])
                LMv.append(lm), alpha.append(al), VM.append(vm), FTc.append(None)
                continue
            lm = ca.fmax(LM[i], L0[i] * ca.sin(alpha0[i]))
            _, _, al, ft = con.compliant_tendon_state(lm, LMT[i], L0[i], Ls[i], alpha0[i], Fiso[i], c["e0T"])
            a_used[i] = ca.fmax(a[i], con.MIN_ACTIVATION)
            vm = con.compliant_fibre_velocity(lm, LMT[i], a_used[i], L0[i], Ls[i], alpha0[i], Fiso[i], c,
                                              model.fibre_velocity_form)
            LMv.append(lm), alpha.append(al), VM.append(vm), FTc.append(ft)
        LM_, alpha, VM = ca.vertcat(*LMv), ca.vertcat(*alpha), ca.vertcat(*VM)
    lM = LM_ / L0
    vM = VM / (c["vmax"] * L0)
    FM, fL, fV, fPE = [], [], [], []
    for i in range(N_MUSCLES):
        if model.muscle_model == "degroote2016":
            fm, fl, fv, fpe = dg.muscle_force(a_used[i], lM[i], vM[i], Fiso[i], c["kPE"], c["e0"])
        else:
            fm, fl, fv, fpe = con.muscle_force(a_used[i], lM[i], vM[i], Fiso[i], c)
        FM.append(fm), fL.append(fl), fV.append(fv), fPE.append(fpe)
    FM = ca.vertcat(*FM)
    FT = FM * ca.cos(alpha)
    if LM is not None:
        FT = ca.vertcat(*[FT[i] if FTc[i] is None else FTc[i] for i in range(N_MUSCLES)])
    out.update(LM=LM_, VM=VM, alpha=alpha, lM=lM, vM=vM, fL=ca.vertcat(*fL), fV=ca.vertcat(*fV),
               fPE=ca.vertcat(*fPE), FM=FM, FT=FT, R=R, Fiso=Fiso, a=ca.vertcat(*a_used))
    return out


def muscle_torque_expression(model: ModelInterface, mus: dict):
    """The muscles' joint torques [N m] (3x1 SX), eq (2.54): ``legs * R^T FT``.

    ``mus`` is a dict of :func:`musculotendon_expressions` (its ``R`` [m] and
    ``FT`` [N]). Joint effects are not included (:func:`joint_torque_expression`).

    Example
    -------
    >>> import nmsk_ocp as nm
    >>> m = nm.build_model("consistent")
    >>> s = m.symbols()
    >>> m.muscle_torque_expression(m.musculotendon_expressions(s["q"], s["qdot"], s["a"])).shape
    (3, 1)
    """
    return model.legs * ca.mtimes(mus["R"].T, mus["FT"])


def joint_effect_torque(model: ModelInterface, q, qdot, a):
    """The joint effects' torques [N m] (3x1 SX) at joint angles ``q`` [rad], rates ``qdot``
    [rad/s] and activations ``a``: the sum of every effect's ``joint_torque`` hook (zero without one).

    Example
    -------
    >>> import nmsk_ocp as nm
    >>> m = nm.build_model("consistent", effects=["joint_damping"])
    >>> s = m.symbols()
    >>> m.joint_effect_torque(s["q"], s["qdot"], s["a"]).shape
    (3, 1)
    """
    tau = ca.SX.zeros(N_JOINTS)
    for eff in model.effects:
        if hasattr(eff, "joint_torque"):
            tau += eff.joint_torque(model, q, qdot, a)
    return tau


def joint_torque_expression(model: ModelInterface, mus: dict, q, qdot, a):
    """Joint torques [N m] (3x1 SX): the muscles' (from ``musculotendon_expressions``) plus joint effects'.

    Example
    -------
    >>> import nmsk_ocp as nm
    >>> m = nm.build_model("consistent")
    >>> s = m.symbols()
    >>> mus = m.musculotendon_expressions(s["q"], s["qdot"], s["a"])
    >>> m.joint_torque_expression(mus, s["q"], s["qdot"], s["a"]).shape
    (3, 1)
    """
    return muscle_torque_expression(model, mus) + joint_effect_torque(model, q, qdot, a)


def _sample_muscles(model: ModelInterface, s: dict) -> dict:
    """The musculotendon expressions of symbols ``s`` (``model.symbols()``; ``LM`` with the compliant tendon)."""
    return musculotendon_expressions(model, s["q"], s["qdot"], s["a"], s["LM"] if model.compliant else None)


# ---------------------------------------------------------------------- Functions
def build_musculotendon(model: ModelInterface) -> ca.Function:
    """``musculotendon``: ``(q, qdot, a [, LM], p) ->`` the :data:`MUSCULOTENDON_OUTPUTS`."""
    s = model.symbols()
    mus = _sample_muscles(model, s)
    keys = MUSCULOTENDON_OUTPUTS
    # the compliant model's state input and its (floored) output are both LM: inputs and
    # outputs are separate namespaces in named calls
    return ca.Function("musculotendon", [s[k] for k in model.muscle_inputs] + [model.p], [mus[k] for k in keys],
                       model.muscle_inputs + ["p"], keys, {"allow_duplicate_io_names": True})


def build_muscle_torques(model: ModelInterface) -> ca.Function:
    """``muscle_torques``: ``(q, qdot, a [, LM], p) -> tau`` [N m], the muscles only."""
    s = model.symbols()
    mus = _sample_muscles(model, s)
    return ca.Function("muscle_torques", [s[k] for k in model.muscle_inputs] + [model.p],
                       [muscle_torque_expression(model, mus)], model.muscle_inputs + ["p"], ["tau"])


def build_joint_torques(model: ModelInterface) -> ca.Function:
    """``joint_torques``: ``(q, qdot, a [, LM], p) -> tau`` [N m], the muscles and the joint effects."""
    s = model.symbols()
    mus = _sample_muscles(model, s)
    tau = muscle_torque_expression(model, mus) + joint_effect_torque(model, s["q"], s["qdot"], s["a"])
    return ca.Function("joint_torques", [s[k] for k in model.muscle_inputs] + [model.p], [tau],
                       model.muscle_inputs + ["p"], ["tau"])


def build_energetics(model: ModelInterface) -> ca.Function:
    """``energetics``: ``(q, qdot, a, u [, LM], p) -> (hAM, hSL, Wdot, Edot, total)`` [W], Umberger's
    rates per muscle (docs/model.md section 4) and their sum over both legs."""
    s = model.symbols()
    mus = _sample_muscles(model, s)
    L0, fFT = model.muscle_vector("L0"), model.muscle_vector("fFT")
    zeta = model.P("energetics.zeta")
    # the activation the fibre uses (floored with the compliant tendon, as its velocity and force)
    rows = [en.umberger_rates(s["u"][i], mus["a"][i], mus["lM"][i], mus["VM"][i], mus["fL"][i], mus["fV"][i],
                              L0[i], mus["Fiso"][i], fFT[i], zeta) for i in range(N_MUSCLES)]
    hAM, hSL, Wdot, Edot = (ca.vertcat(*[r[k] for r in rows]) for k in range(4))
    total = model.legs * ca.sum1(Edot)
    ins = [s["q"], s["qdot"], s["a"], s["u"]] + ([s["LM"]] if model.compliant else []) + [model.p]
    names = ["q", "qdot", "a", "u"] + (["LM"] if model.compliant else []) + ["p"]
    return ca.Function("energetics", ins, [hAM, hSL, Wdot, Edot, total], names,
                       ["hAM", "hSL", "Wdot", "Edot", "total"])


def build_joint_power(model: ModelInterface) -> ca.Function:
    """``joint_power``: ``(tau, qdot, p) -> power``: rectified joint power [W], eq (4.3) (docs/model.md section 4)."""
    tau, qdot = ca.SX.sym("tau", N_JOINTS), ca.SX.sym("qdot", N_JOINTS)
    return ca.Function("joint_power", [tau, qdot, model.p], [en.joint_power_rectified(tau, qdot)],
                       ["tau", "qdot", "p"], ["power"])


#: This part's per-sample Functions: name -> ``build(model)``, in :attr:`Model.function_names` order.
FUNCTIONS = {
    "musculotendon": build_musculotendon,
    "muscle_torques": build_muscle_torques,
    "joint_torques": build_joint_torques,
    "energetics": build_energetics,
    "joint_power": build_joint_power,
}
