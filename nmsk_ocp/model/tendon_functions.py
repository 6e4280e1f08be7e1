"""The model's compliant-tendon Functions (docs/model.md section 3): a part of :class:`~nmsk_ocp.model.Model`.

``compliant_equilibrium`` (the static fibre length, a checked Newton
rootfinder), ``compliant_implicit`` (the implicit tendon of optimal control),
the fibre-length guess and the rigid-tendon fibre length, and the inverses
the data generator needs: ``compliant_fibre_length`` (tendon force -> strain
-> fibre length) and ``compliant_activation`` (fibre length and velocity ->
activation). Every one is built from the expressions of
:mod:`nmsk_ocp.physics.contraction`; the inverses are closed forms or a rootfinder
whose residual is an output, so the caller checks it. Functions:
:data:`FUNCTIONS`. Every function here takes the model first and uses only
its :class:`~nmsk_ocp.model.interface.ModelInterface`.

Example
-------
>>> import numpy as np
>>> import nmsk_ocp as nm
>>> model = nm.build_model("consistent", effects=["tendon_compliance"])
>>> LM = model.equilibrium_fibre_length(np.radians([20.0, -40.0, 30.0]), np.full(7, 0.1))
>>> LM.shape
(7,)
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from nmsk_ocp.base.errors import DataError, SolverError
from nmsk_ocp.base.names import JOINTS, MUSCLES, N_JOINTS, N_MUSCLES
from nmsk_ocp.model.interface import ModelInterface
from nmsk_ocp.model.muscle_functions import DEG
from nmsk_ocp.physics import contraction as con

#: Largest static-equilibrium residual (per Fiso, or per L0 for rigid muscles) accepted as converged.
EQUILIBRIUM_TOL = 1e-8
#: Newton's steps for the compliant equilibrium.
EQUILIBRIUM_MAX_ITER = 100


def _path_vectors(model: ModelInterface, q):
    """LMT [m] (7,) at joint angles q [rad] and the muscles' L0, Ls, alpha0 (SX columns)."""
    return (model.geometry.length(q * DEG),) + tuple(model.muscle_vector(k) for k in ("L0", "Ls", "alpha0"))


def _need_thesis_compliant(model: ModelInterface, what):
    if not model.compliant:
        raise DataError(f"{what} needs a model with the tendon_compliance effect")
    if model.muscle_model == "degroote2016":
        raise DataError(f"{what}: muscle_model 'degroote2016' is available with the rigid tendon only")


# ------------------------------------------------------------------ equilibrium
def _equilibrium_solver(model: ModelInterface):
    """``(guess, [q; a; p]) -> (LM, residual)``: Newton's static equilibrium, residual per Fiso (per L0)."""
    def build():
        q, a, LM = ca.SX.sym("q", N_JOINTS), ca.SX.sym("a", N_MUSCLES), ca.SX.sym("LM", N_MUSCLES)
        LMT, L0, Ls, alpha0 = _path_vectors(model, q)
        Fiso = model.fiso_vector()
        res = []
        for i, m in enumerate(MUSCLES):
            if m in model.compliant_muscles:
                # the activation floored as the fibre's velocity and force floor it (model.py), so the
                # equilibrium is the model's rest at every activation
                af = ca.fmax(a[i], con.MIN_ACTIVATION)
                res.append(con.compliant_equilibrium_residual(LM[i], LMT[i], af, L0[i], Ls[i], alpha0[i],
                                                              Fiso[i], model.curves) / Fiso[i])
            else:   # a rigid tendon: the fibre length follows the path
                lm, _, _ = con.rigid_tendon_kinematics(LMT[i], 0, L0[i], Ls[i], alpha0[i])
                res.append((LM[i] - lm) / L0[i])
        return con.newton_inverse("compliant_equilibrium_newton", ca.vertcat(*res), LM,
                                  ca.vertcat(q, a, model.p), max_iter=EQUILIBRIUM_MAX_ITER)
    return model.cached(("compliant_equilibrium_newton",), build)


def build_compliant_equilibrium(model: ModelInterface):
    """Fibre lengths [m] in static equilibrium (zero fibre velocity) at q, a: a rootfinder, with
    its residual (per Fiso, per L0 for rigid muscles) for the caller to check against
    ``EQUILIBRIUM_TOL`` (:meth:`equilibrium_fibre_length` does)."""
    q, a, p = ca.MX.sym("q", N_JOINTS), ca.MX.sym("a", N_MUSCLES), ca.MX.sym("p", model.p.numel())
    LM0 = ca.MX.sym("LM0", N_MUSCLES)
    LM, r = _equilibrium_solver(model)(LM0, ca.vertcat(q, a, p))
    return ca.Function("compliant_equilibrium", [q, a, LM0, p], [LM, r], ["q", "a", "LM_guess", "p"],
                       ["LM", "residual"])


def equilibrium_fibre_length(model: ModelInterface, q, a, p=None):
    """Static-equilibrium fibre lengths [m] (7,) at joint angles q [rad] and activations a.

    Start of a compliant-tendon simulation (docs/model.md section 3). The
    guess is ``fibre_length_guess``. Newton's residual is checked: one
    above ``EQUILIBRIUM_TOL`` is a :class:`~nmsk_ocp.base.errors.SolverError`.
    """
    p = model.p0 if p is None else np.asarray(p, float)
    q = np.asarray(q, float).reshape(N_JOINTS, 1)
    a = np.asarray(a, float).reshape(N_MUSCLES, 1)
    guess = model.function("fibre_length_guess")(q, p)
    LM, r = (np.array(v).ravel() for v in _equilibrium_solver(model)(guess, np.concatenate([q.ravel(),
                                                                                             a.ravel(), p])))
    if not np.all(np.abs(r) <= EQUILIBRIUM_TOL):
        worst = int(np.nanargmax(np.where(np.isfinite(r), np.abs(r), np.inf)))
        raise SolverError(f"compliant equilibrium not found for {MUSCLES[worst]} (Newton's residual "
                          f"{r[worst]:.3g} after {EQUILIBRIUM_MAX_ITER} steps) at q = "
                          f"{dict(zip(JOINTS, np.degrees(q.ravel()).round(2)))} deg, "
                          f"a = {a.ravel().round(3).tolist()}")
    return LM


def build_fibre_length_guess(model: ModelInterface):
    """``(q, p) -> LM`` [m]: Newton's start for the compliant equilibrium.

    The rigid-tendon fibre length with the tendon stretched 2% (about its
    strain under load), kept within ``[max(h, 0.3 L0), 1.6 L0]``.
    """
    q = ca.SX.sym("q", N_JOINTS)
    LMT, L0, Ls, alpha0 = _path_vectors(model, q)
    LM = ca.vertcat(*[con.rigid_tendon_kinematics(LMT[i], 0, L0[i], 1.02 * Ls[i], alpha0[i])[0]
                      for i in range(N_MUSCLES)])
    LM = ca.fmax(ca.fmin(LM, 1.6 * L0), L0 * ca.fmax(ca.sin(alpha0), 0.3))
    return ca.Function("fibre_length_guess", [q, model.p], [LM], ["q", "p"], ["LM"])


def build_rigid_fibre_length(model: ModelInterface):
    """``(q, p) -> LM`` [m]: the rigid-tendon fibre lengths at joint angles q (docs/model.md section 2)."""
    q = ca.SX.sym("q", N_JOINTS)
    LMT, L0, Ls, alpha0 = _path_vectors(model, q)
    LM = ca.vertcat(*[con.rigid_tendon_kinematics(LMT[i], 0, L0[i], Ls[i], alpha0[i])[0]
                      for i in range(N_MUSCLES)])
    return ca.Function("rigid_fibre_length", [q, model.p], [LM], ["q", "p"], ["LM"])


# ------------------------------------------------------------------ implicit tendon
def build_compliant_implicit(model: ModelInterface):
    """The implicit compliant tendon at one sample (optimal control, docs/model.md section 3).

    ``(q, qdot, a, LM, vM, p) -> (residual, tau)``. ``vM`` (7,) is the
    normalized fibre velocity ``VM / Vmax`` of every muscle, an input instead
    of the explicit ``fV^-1(fA / (a fL))``. ``residual`` (7,) is the
    tendon-fibre equilibrium ``Fiso fT(eps) - FM(a, lM, vM) cos(alpha)``
    divided by Fiso, ``FM = Fiso (a fL fV(vM) + fPE)``, for the compliant
    muscles, 0 for the rigid ones; ``tau`` (3,) the joint torques (muscles +
    joint effects, as ``joint_torques``). The activation is floored at 0.01
    as in the explicit form (its fibre velocity, force and work rate), so a
    zero residual is exactly the explicit fibre velocity. fV's kink at ``vM = 0`` (slope ``1 + 1/Sf``
    shortening, twice that lengthening) is rounded over ``|vM| ~ 1e-3``
    (:func:`~nmsk_ocp.physics.contraction.force_velocity_rounded`): C1, ``fV(0) = 1``
    kept, ``fV`` changed by less than 7e-4; a Newton method cannot settle
    on the kink, where a held posture sits.
    """
    q, qdot = ca.SX.sym("q", N_JOINTS), ca.SX.sym("qdot", N_JOINTS)
    a, LM, vM = (ca.SX.sym(k, N_MUSCLES) for k in ("a", "LM", "vM"))
    mus = model.musculotendon_expressions(q, qdot, a, LM if model.compliant else None)
    tau = model.joint_torque_expression(mus, q, qdot, a)
    res = []
    for i, m in enumerate(MUSCLES):
        if m not in model.compliant_muscles:
            res.append(ca.SX(0))
            continue
        fM, _, _, _ = con.muscle_force(mus["a"][i], mus["lM"][i], vM[i], 1.0, model.curves, kink_width=1e-3)
        res.append(mus["FT"][i] / mus["Fiso"][i] - fM * ca.cos(mus["alpha"][i]))
    return ca.Function("compliant_implicit", [q, qdot, a, LM, vM, model.p], [ca.vertcat(*res), tau],
                       ["q", "qdot", "a", "LM", "vM", "p"], ["residual", "tau"])


# ------------------------------------------------------------------ inverses (data generation)
def build_compliant_fibre_length(model: ModelInterface):
    """``(q, FT, p) -> (LM, floored)``: the fibre lengths [m] at tendon forces FT [N].

    The inverse of the tendon state (docs/model.md section 3) for the
    compliant muscles (:func:`~nmsk_ocp.physics.contraction.compliant_fibre_length`),
    the rigid fibre length for the others. ``LM`` is floored at the fibre's
    height ``h`` as the forward model floors it; ``floored`` is 1 where that
    floor was needed (a tendon force the fibre cannot balance), else 0.
    """
    _need_thesis_compliant(model, "compliant_fibre_length")
    q, FT = ca.SX.sym("q", N_JOINTS), ca.SX.sym("FT", N_MUSCLES)
    LMT, L0, Ls, alpha0 = _path_vectors(model, q)
    Fiso = model.fiso_vector()
    LM, floored = [], []
    for i, m in enumerate(MUSCLES):
        if m in model.compliant_muscles:
            lm = con.compliant_fibre_length(FT[i], LMT[i], L0[i], Ls[i], alpha0[i], Fiso[i], model.curves["e0T"])
            h = L0[i] * ca.sin(alpha0[i])
            LM.append(ca.fmax(lm, h))
            floored.append(ca.if_else(lm < h, 1, 0))
        else:
            LM.append(con.rigid_tendon_kinematics(LMT[i], 0, L0[i], Ls[i], alpha0[i])[0])
            floored.append(ca.SX(0))
    return ca.Function("compliant_fibre_length", [q, FT, model.p], [ca.vertcat(*LM), ca.vertcat(*floored)],
                       ["q", "FT", "p"], ["LM", "floored"])


def build_compliant_activation(model: ModelInterface):
    """``(q, qdot, LM, VM, FT, p) -> (a, residual)``: activations giving fibre velocities VM [m/s].

    For a compliant muscle the activation whose fibre at ``LM`` moves at
    ``VM`` (the inverse of the model's fibre velocity: closed form,
    :func:`~nmsk_ocp.physics.contraction.compliant_activation`, for the ``inverse``
    form; a Newton rootfinder from that start for ``thelen``); for a rigid
    one the activation whose tendon force is ``FT`` at the rigid fibre
    velocity (:func:`~nmsk_ocp.physics.contraction.muscle_activation`).
    ``residual`` is the forward model's mismatch at ``a``: fibre velocity
    minus ``VM`` per Vmax (compliant; nonzero where ``a`` falls below the
    forward form's activation floor), tendon force minus ``FT`` per Fiso
    (rigid). The caller checks it.
    """
    _need_thesis_compliant(model, "compliant_activation")
    q, qdot = ca.SX.sym("q", N_JOINTS), ca.SX.sym("qdot", N_JOINTS)
    LM, VM, FT, a = (ca.SX.sym(k, N_MUSCLES) for k in ("LM", "VM", "FT", "a"))
    LMT, L0, Ls, alpha0 = _path_vectors(model, q)
    VMT = ca.mtimes(model.geometry.length_gradient(q * DEG), qdot)
    Fiso, c = model.fiso_vector(), model.curves
    guess, res = [], []
    for i, m in enumerate(MUSCLES):
        Vmax = c["vmax"] * L0[i]
        if m in model.compliant_muscles:
            guess.append(con.compliant_activation(LM[i], VM[i], LMT[i], L0[i], Ls[i], alpha0[i], Fiso[i], c))
            v = con.compliant_fibre_velocity(LM[i], LMT[i], a[i], L0[i], Ls[i], alpha0[i], Fiso[i], c,
                                             model.fibre_velocity_form)
            res.append((v - VM[i]) / Vmax)
        else:
            lm, alpha, vm = con.rigid_tendon_kinematics(LMT[i], VMT[i], L0[i], Ls[i], alpha0[i])
            guess.append(con.muscle_activation(FT[i] / ca.cos(alpha), lm / L0[i], vm / Vmax, Fiso[i], c))
            fm, _, _, _ = con.muscle_force(a[i], lm / L0[i], vm / Vmax, Fiso[i], c)
            res.append((fm * ca.cos(alpha) - FT[i]) / Fiso[i])
    guess, res = ca.vertcat(*guess), ca.vertcat(*res)
    ins, names = [q, qdot, LM, VM, FT, model.p], ["q", "qdot", "LM", "VM", "FT", "p"]
    if model.fibre_velocity_form == "inverse":
        return ca.Function("compliant_activation", ins, [guess, ca.substitute(res, a, guess)], names,
                           ["a", "residual"])
    # Thelen's fibre velocity is not inverted in closed form: per muscle, Newton from the 'inverse'
    # form's activation (clipped to [MIN_ACTIVATION, 1]); a muscle that fails leaves the others alone
    prm = ca.vertcat(q, qdot, LM, VM, FT, model.p)
    start = ca.Function("start", [prm], [ca.fmin(ca.fmax(guess, con.MIN_ACTIVATION), 1)])
    mx = [ca.MX.sym(n, s.numel()) for n, s in zip(names, ins)]
    P = ca.vertcat(*mx)
    A0, A, R = start(P), [], []
    for i, m in enumerate(MUSCLES):
        if m not in model.compliant_muscles:
            A.append(A0[i])
            R.append(ca.Function("r", [a, prm], [res[i]])(A0, P))
            continue
        ai = ca.SX.sym("a_i")
        ri = ca.substitute(res[i], a[i], ai)
        solver = con.newton_inverse(f"compliant_activation_newton_{m}", ri, ai, prm)
        x, r = solver(A0[i], P)
        A.append(x)
        R.append(r)
    return ca.Function("compliant_activation", mx, [ca.vertcat(*A), ca.vertcat(*R)], names, ["a", "residual"])


#: This part's per-sample Functions: name -> ``build(model)``.
FUNCTIONS = {
    "compliant_equilibrium": build_compliant_equilibrium,
    "fibre_length_guess": build_fibre_length_guess,
    "rigid_fibre_length": build_rigid_fibre_length,
    "compliant_implicit": build_compliant_implicit,
    "compliant_fibre_length": build_compliant_fibre_length,
    "compliant_activation": build_compliant_activation,
}
