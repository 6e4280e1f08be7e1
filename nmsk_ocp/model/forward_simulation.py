"""Forward simulation of the skeleton under a prescribed deck motion.

The right-hand side is the model's ``ode_torque`` or ``ode_activation``
Function; CasADi's CVODES integrates it over the output grid, with the
inputs (joint torques or activations) held constant over each sample
interval and the deck motion a symbolic function of time (exact, not
sampled). A posture controller (joint-space PD about a posture, plus the
static torque that holds it) is available for torque-driven runs.

Example
-------
>>> import nmsk_ocp as nm
>>> from nmsk_ocp.model.forward_simulation import simulate, PostureController
>>> model = nm.build_model("consistent", height=1.75, mass=75.0)
>>> res = simulate(model, duration=0.5, rate=100, controller=PostureController(model))
>>> bool(abs(res.q_deg[1, -1] - (-40.0)) < 0.5)      # the knee holds its posture on a still deck
True
"""

from __future__ import annotations

import csv
import os
from dataclasses import dataclass

import casadi as ca
import numpy as np

from nmsk_ocp.base.errors import DataError, SolverError
from nmsk_ocp.base.names import DECK, JOINTS, MUSCLES, REFERENCE_POSTURE_DEG
from nmsk_ocp.deck.motion import still_if_none
from nmsk_ocp.physics.geometry import out_of_range
from nmsk_ocp.trials.trajectory import Trajectory


def deck_expression(deck, t, duration=None):
    """The 9-vector of deck motion (names.DECK order) as a CasADi expression of time ``t`` [s].

    ``deck`` is a :class:`~nmsk_ocp.deck.DeckMotion` (its own expression: chirps and multisines
    exact, a sampled axis a cubic B-spline at 1 kHz; it must last ``duration`` [s] from its
    start), an object with ``symbolic(t)``, or a callable returning the 9-vector. A still deck is
    ``DeckMotion.still`` (:func:`~nmsk_ocp.deck.motion.still_if_none` turns ``None`` into one).

    Example
    -------
    >>> import casadi as ca
    >>> from nmsk_ocp.deck.motion import DeckMotion
    >>> deck_expression(DeckMotion.still(1.0), ca.SX.sym("t")).shape
    (9, 1)
    """
    if hasattr(deck, "symbolic"):
        return deck.symbolic(t)
    if hasattr(deck, "expression"):
        if duration is not None and deck.start + duration > deck.end + 1e-9:
            raise DataError(f"deck motion '{deck.name}' lasts {deck.duration:g} s; "
                            f"the simulation asks for {duration:g} s")
        return deck.expression(t)
    return deck(t)


@dataclass
class PostureController:
    """Joint-space PD control about a posture, plus the static torque holding it.

    ``tau = tau_static(q_ref) + kp (q_ref - q) - kd qdot``; ``kp`` [N m/rad],
    ``kd`` [N m s/rad] per joint (ankle, knee, hip), ``q_ref_deg`` the posture.
    """

    model: object
    q_ref_deg: tuple = tuple(REFERENCE_POSTURE_DEG[j] for j in JOINTS)
    kp: tuple = (1500.0, 1000.0, 800.0)
    kd: tuple = (150.0, 100.0, 80.0)

    def torque(self, q, qdot, p):
        q_ref = np.radians(np.asarray(self.q_ref_deg, float))
        z = np.zeros(3)
        static = self.model.function("inverse_dynamics")(q_ref, z, z, np.zeros(len(DECK)), p)
        return static + ca.DM(self.kp) * (q_ref - q) - ca.DM(self.kd) * qdot


class SimulationResult(Trajectory):
    """Time series of a forward simulation: a :class:`~nmsk_ocp.trials.trajectory.Trajectory`.

    ``time`` (N,) s; ``q``, ``qdot``, ``qddot`` (3, N) rad, rad/s, rad/s^2 (the columns ``knee``,
    ``knee_vel``, ``knee_acc``, ...; ``qddot`` is the ODE's right-hand side at the samples);
    ``tau`` (3, N) N m, the joint torques applied (``joint_torque_<joint>``); ``a`` (7, N) or None
    (``activation_<M>``); ``LM`` (7, N) m or None (``fibre_length_<M>``); ``deck`` (9, N) (the
    names.DECK columns); ``kinetic``, ``potential`` (N,) J (``kinetic_energy``,
    ``potential_energy``); ``warnings`` (list of str).

    Example
    -------
    >>> res.write_sto("simulation.sto")                                     # doctest: +SKIP
    >>> res["knee"] is res.q[1]                                             # doctest: +SKIP
    False
    """

    def __init__(self, time, q, qdot, tau, deck, kinetic, potential, a=None, LM=None, warnings=None, qddot=None,
                 name: str = "simulation"):
        cols = {}
        for i, j in enumerate(JOINTS):
            cols[j], cols[f"{j}_vel"] = q[i], qdot[i]
        if qddot is not None:
            cols.update({f"{j}_acc": qddot[i] for i, j in enumerate(JOINTS)})
        cols.update({f"joint_torque_{j}": tau[i] for i, j in enumerate(JOINTS)})
        if a is not None:
            cols.update({f"activation_{m}": a[i] for i, m in enumerate(MUSCLES)})
        if LM is not None:
            cols.update({f"fibre_length_{m}": LM[i] for i, m in enumerate(MUSCLES)})
        cols["kinetic_energy"], cols["potential_energy"] = kinetic, potential
        super().__init__(time, cols, deck=np.asarray(deck, float), name=name)
        self.warnings = list(warnings or [])

    @property
    def qddot(self):
        """Joint angular accelerations (3, N) [rad/s^2], or None when not recorded."""
        keys = [f"{j}_acc" for j in JOINTS]
        return self.rows(keys) if self.has(keys) else None

    @property
    def tau(self):
        """Applied joint torques (3, N) [N m]."""
        return self.rows([f"joint_torque_{j}" for j in JOINTS])

    @property
    def a(self):
        """Muscle activations (7, N), or None for a torque-driven run."""
        return self.muscle_rows("activation")

    @property
    def LM(self):
        """Fibre lengths (7, N) [m], or None for rigid tendons."""
        return self.muscle_rows("fibre_length")

    @property
    def kinetic(self):
        """Kinetic energy (N,) [J] of the skeleton."""
        return self["kinetic_energy"]

    @property
    def potential(self):
        """Potential energy (N,) [J] of the skeleton."""
        return self["potential_energy"]

    @property
    def q_deg(self):
        """Joint angles (3, N) [deg]."""
        return np.degrees(self.q)

    @property
    def energy(self):
        """Total mechanical energy [J] of the skeleton."""
        return self.kinetic + self.potential

    def plot(self, path, title="forward simulation"):
        """Deck, joint angles and torques, activations and energy; a PNG (drawn by
        :func:`nmsk_ocp.plots.simulation.simulation`)."""
        from nmsk_ocp.plots.simulation import simulation
        return simulation(self, path, title)

    def to_csv(self, path):
        """Write a trial-format CSV (angles in degrees, SI otherwise) plus torques and activations."""
        cols = {"time": self.time, "platform_x": self.deck[0], "platform_y": self.deck[1],
                "platform_pitch": self.deck[2]}
        for i, j in enumerate(JOINTS):
            cols[j] = self.q_deg[i]
        for i, j in enumerate(JOINTS):
            cols[f"{j}_vel"] = np.degrees(self.qdot[i])
        if self.a is not None:
            for i, m in enumerate(MUSCLES):
                cols[f"activation_{m}"] = self.a[i]
        for i, j in enumerate(JOINTS):
            cols[f"torque_{j}"] = self.tau[i]
        cols["kinetic_energy"], cols["potential_energy"] = self.kinetic, self.potential
        os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
        with open(path, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(list(cols))
            for k in range(len(self.time)):
                w.writerow([repr(float(v[k])) for v in cols.values()])


def simulate(model, duration: float, rate: float = 100.0, q0_deg=None, qdot0=None, torques=None,
             activations=None, controller=None, deck=None, rtol: float = 1e-8, atol: float = 1e-8,
             p=None) -> SimulationResult:
    """Integrate the skeleton forward under a deck motion.

    Parameters
    ----------
    model : Model
    duration : float
        Simulated time [s]; outputs every ``1/rate`` s.
    q0_deg : sequence of 3, optional
        Initial relative joint angles [deg] (default: the reference semi-squat).
    qdot0 : sequence of 3, optional
        Initial joint velocities [rad/s] (default zero).
    torques : array (3, N) or (3,), optional
        Joint torques [N m] held over each sample interval (torque drive).
    activations : array (7, N) or (7,), optional
        Muscle activations held over each interval (muscle drive).
    controller : PostureController, optional
        A torque law of the state, added to ``torques``.
    deck : DeckMotion or callable, optional
        Prescribed deck motion; ``None`` (default) is ``DeckMotion.still(duration)``.

    Returns
    -------
    SimulationResult
    """
    if activations is not None and torques is not None:
        raise DataError("give either torques or activations, not both")
    n = int(round(duration * rate)) + 1
    time = np.arange(n) / rate
    q0 = np.radians(np.asarray(q0_deg if q0_deg is not None else
                               [REFERENCE_POSTURE_DEG[j] for j in JOINTS], float))
    qd0 = np.zeros(3) if qdot0 is None else np.asarray(qdot0, float)
    p = model.p0 if p is None else np.asarray(p, float)
    t = ca.SX.sym("t")
    dk = deck_expression(still_if_none(deck, duration), t, duration)
    muscle_drive = activations is not None
    kind = "ode_activation" if muscle_drive else "ode_torque"
    L = model.layout(kind)
    u = ca.SX.sym("u", model.layout(kind, "u").size)
    x = ca.SX.sym("x", L.size)
    if muscle_drive:
        rhs = model.function("ode_activation")(x, u, dk, p)
        start = {"q": q0, "qdot": qd0}
        if model.compliant:
            a0 = np.broadcast_to(np.asarray(activations, float).reshape(7, -1)[:, 0], (7,))
            start["fibre_lengths"] = model.equilibrium_fibre_length(q0, a0, p)
        x0 = np.concatenate([start[g] for g in L.group_names])
        U = np.broadcast_to(np.asarray(activations, float).reshape(7, -1), (7, n)) \
            if np.size(activations) in (7, 7 * n) else None
    else:
        tau = u
        if controller is not None:
            tau = tau + controller.torque(x[L.q], x[L.qdot], p)
        rhs = model.function("ode_torque")(x, tau, dk, p)
        x0 = np.concatenate([q0, qd0])
        tq = np.zeros(3) if torques is None else np.asarray(torques, float)
        U = np.broadcast_to(tq.reshape(3, -1), (3, n)) if tq.size in (3, 3 * n) else None
    if U is None:
        raise DataError(f"inputs must have one value per muscle/joint, or one column per output sample ({n})")
    dae = {"x": x, "u": u, "t": t, "ode": rhs}
    F = ca.integrator("sim", "cvodes", dae, 0.0, time[1:],
                      {"reltol": rtol, "abstol": atol, "max_num_steps": 200000})
    try:                                  # an integrator's failure is a SolverError with its time
        sol = F(x0=x0, u=U[:, :-1])
    except RuntimeError as e:
        raise SolverError(f"simulation: CVODES failed over [0, {duration:g}] s: "
                          f"{str(e).strip().splitlines()[-1][:200]}") from None
    X = np.hstack([x0.reshape(-1, 1), np.array(sol["xf"])])
    if not np.all(np.isfinite(X)):
        k = int(np.argmax(~np.all(np.isfinite(X), axis=0)))
        raise SolverError(f"simulation: the state is not finite from t = {time[k]:g} s")
    dfun = ca.Function("deck", [t], [dk])
    D = np.array(dfun.map(n)(time.reshape(1, -1)))
    # the accelerations the integrator saw at the samples: the ODE's right-hand side there
    xdot = ca.Function("xdot", [t, x, u], [rhs]).map(n)(time.reshape(1, -1), X, np.array(U, float))
    qddot = np.array(xdot)[L.qdot]
    q, qdot = X[L.q], X[L.qdot]
    LM = X[L.fibre_lengths] if L.fibre_lengths is not None else None
    if muscle_drive:
        args = {"q": q, "qdot": qdot, "a": np.array(U)}
        if LM is not None:
            args["LM"] = LM
        TAU = model.evaluate("joint_torques", p=p, **args)["tau"]
    else:
        TAU = np.array(U, float).copy()
        if controller is not None:
            qs, qds = ca.SX.sym("q", 3), ca.SX.sym("qd", 3)
            cf = ca.Function("ctrl", [qs, qds], [controller.torque(qs, qds, p)])
            TAU = TAU + np.array(cf.map(n)(q, qdot))
    en = model.evaluate("energy", p=p, q=q, qdot=qdot, deck=D)
    warnings = out_of_range(np.degrees(q)) if muscle_drive else []
    return SimulationResult(time, q, qdot, TAU, D, en["kinetic"].ravel(), en["potential"].ravel(),
                            np.array(U, float) if muscle_drive else None,
                            LM, warnings, qddot=qddot)
