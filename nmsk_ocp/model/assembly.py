"""The model: the physics modules assembled into named, cached CasADi Functions.

A :class:`Model` is built once from a parameter set, a subject and a list of
effects. Every Function takes the named parameter vector ``p`` as its last
input (default: the model's own values ``model.p0``), so calibration and
studies change numbers without rebuilding graphs.

Per-sample Functions (SX, named inputs and outputs; joint angles in rad,
relative, geometry convention; ``deck`` is the 9-vector of ``names.DECK``):

======================  ==========================================  ==========================
name                    inputs                                      outputs
======================  ==========================================  ==========================
``musculotendon``       q, qdot, a [, LM], p                        LMT, VMT, LM, VM, alpha,
                                                                    lM, vM, fL, fV, fPE, FM, FT
``muscle_torques``      q, qdot, a [, LM], p                        tau (muscles only, N m)
``joint_torques``       q, qdot, a [, LM], p                        tau (muscles + joint effects)
``inverse_dynamics``    q, qdot, qddot, deck, p                     tau
``forward_dynamics``    q, qdot, tau, deck, p                       qddot
``ode_torque``          x = [q; qdot], tau, deck, p                 xdot
``ode_activation``      x = [q; qdot (; LM)], a, deck, p            xdot
``ode_excitation``      x = [q; qdot; chain (; LM)], u, deck, p     xdot (the EMG-to-activation
                                                                    chain, docs/model.md 1.5)
``excitation_chain``    x = chain, u, p                             xdot, a, u_neural
``energetics``          q, qdot, a, u [, LM], p                     hAM, hSL, Wdot, Edot, total
``energy``              q, qdot, deck, p                            kinetic, potential
``mass_matrix``         q, deck, p                                  M (absolute coordinates)
``points``              q, deck, p                                  knee, hip, head, com (2x1..)
``joint_power``         tau, qdot, p                                power (rectified, W)
``rigid_fibre_length``  q, p                                        LM (rigid tendon)
``fibre_length_guess``  q, p                                        LM (Newton's start)
``compliant_...``       see :mod:`nmsk_ocp.model.tendon_functions`            equilibrium, implicit tendon,
                                                                    inverses for data generation
======================  ==========================================  ==========================

``[, LM]`` appears when the ``tendon_compliance`` effect is on (the fibre
lengths are then a state). :meth:`Model.mapped` gives the same Functions
vectorized over samples (columns); :meth:`Model.evaluate` calls them on numpy
arrays. :meth:`Model.activation_series` runs the EMG-to-activation chain over
a sampled trial (:mod:`nmsk_ocp.model.activation_series`). :meth:`Model.layout` names
the rows of the ODE states, controls and algebraic variables.

Example
-------
>>> import numpy as np
>>> import nmsk_ocp as nm
>>> model = nm.build_model("consistent", height=1.75, mass=75.0)
>>> q = np.radians([[20.0], [-40.0], [30.0]])
>>> out = model.evaluate("muscle_torques", q=q, qdot=np.zeros((3, 1)), a=np.full((7, 1), 0.1))
>>> out["tau"].shape
(3, 1)
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from nmsk_ocp.base.errors import DataError
from nmsk_ocp.base.layout import DECK_LAYOUT, GROUPS, Layout
from nmsk_ocp.base.names import DECK, MUSCLES, N_JOINTS, N_MUSCLES
from nmsk_ocp.model.activation_series import MAX_DELAY, ActivationSeries
from nmsk_ocp.model.excitation_chain import ExcitationChain
from nmsk_ocp.model.parameters import ModelParameters, ParameterSpec, base_specs, load_parameters
from nmsk_ocp.model.skeleton_functions import SkeletonFunctions
from nmsk_ocp.model.tendon_functions import DEG, TendonFunctions
from nmsk_ocp.physics import contraction as con
from nmsk_ocp.physics import energetics as en
from nmsk_ocp.physics.geometry import Geometry

__all__ = ["Model", "build_model", "DEG", "MAX_DELAY", "MIN_COMPLIANT_LS", "MUSCLE_MODELS"]

#: Shortest tendon slack length [m] that ``tendon_compliance`` makes compliant.
MIN_COMPLIANT_LS = 0.01
#: Selectable muscle-curve families (see ``Model.muscle_model``).
MUSCLE_MODELS = ("thesis", "degroote2016")
#: The ODE Functions whose state vectors :meth:`Model.layout` names, and their controls.
ODE_CONTROLS = {"ode_torque": "torques", "ode_activation": "activations", "ode_excitation": "excitations",
                "excitation_chain": "excitations"}


class Model(SkeletonFunctions, TendonFunctions, ActivationSeries, ExcitationChain):
    """The neuromusculoskeletal model: parameters + structure + cached Functions.

    Build it with :func:`build_model`. Attributes: ``names`` (the parameter
    names, in ``p`` order), ``p0`` (their values), ``specs`` (bounds and units),
    ``effects`` (the effect objects switched on), ``compliant`` (tendon model),
    ``activation_dynamics``.
    """

    def __init__(self, parameters: ModelParameters, effects=(), fibre_velocity="inverse",
                 activation_smoothing=None, muscle_model="thesis"):
        from nmsk_ocp.model import measurement_effects  # noqa: F401  (registers emg_offset and emg_crosstalk by name)
        from nmsk_ocp.model.effects import resolve_effects
        self.parameters = parameters
        self.effects = resolve_effects(effects, parameters.effects)
        self.compliant = any(getattr(e, "tendon", None) == "compliant" for e in self.effects)
        self.activation_dynamics = any(getattr(e, "activation_dynamics", False) for e in self.effects)
        self.fibre_velocity_form = fibre_velocity
        if muscle_model not in MUSCLE_MODELS:
            raise DataError(f"muscle_model must be one of {', '.join(MUSCLE_MODELS)}, got {muscle_model!r}")
        #: "thesis" (the curves of docs/model.md sections 2-3) or "degroote2016" (De Groote et al. 2016, Moco's muscle)
        self.muscle_model = muscle_model
        self.activation_smoothing = activation_smoothing
        #: the EMG rate [Hz] the twitch filter's coefficients belong to, when the model file gives it
        self.emg_rate_hz = parameters.structure.get("emg_rate_hz")
        specs = dict(base_specs())
        values = dict(parameters.values)
        for eff in self.effects:
            for s in eff.parameter_specs():
                specs[s.name] = s
                given = parameters.effects.get(eff.name, {})
                short = s.name.split(".", 1)[1]
                if short in given:
                    values[s.name] = s.check(given[short], f"effects.{eff.name}")
                elif short in getattr(eff, "defaults_from", {}):
                    # an effect that re-expresses a base parameter starts from that parameter's value
                    values[s.name] = float(values[eff.defaults_from[short]])
                else:
                    values[s.name] = s.default
            unknown = set(parameters.effects.get(eff.name, {})) - {s.name.split(".", 1)[1]
                                                                     for s in eff.parameter_specs()}
            if unknown:
                known = [s.name.split(".", 1)[1] for s in eff.parameter_specs()]
                raise DataError(f"effect '{eff.name}' has no parameter(s) {sorted(unknown)}; known: {known}")
        self.specs: dict[str, ParameterSpec] = specs
        self.names: list[str] = list(specs)
        self.index = {n: i for i, n in enumerate(self.names)}
        self.p0 = np.array([values[n] for n in self.names], dtype=float)
        #: Muscles whose tendon is compliant under ``tendon_compliance``: those with a
        #: slack length of at least MIN_COMPLIANT_LS (decided from the model's values when
        #: it is built). Shorter or negative slack lengths (VAS in the default set: a shift
        #: of Menegaldo's short VAS path) have no tendon to stretch and stay rigid; their
        #: LM state then follows the rigid-tendon fibre length.
        self.compliant_muscles = tuple(m for m in MUSCLES if values[f"{m}.Ls"] >= MIN_COMPLIANT_LS) \
            if self.compliant else ()
        self.geometry = Geometry(parameters.options.get("moment_arms", "polynomial"))
        self.p = ca.SX.sym("p", len(self.names))
        self._fcache = {}
        self._layouts = {}
        # effects may re-express base parameters (e.g. one shared delay for all muscles);
        # P(name) returns the override, raw(name) the vector entry itself
        self._overrides = {}
        for eff in self.effects:
            if hasattr(eff, "overrides"):
                self._overrides.update(eff.overrides(self))

    # ------------------------------------------------------------------ parameters
    def P(self, name):
        """The symbolic value of parameter ``name``: its entry of ``self.p``, or the expression
        an effect replaces it with (see :meth:`raw`)."""
        if name in self._overrides:
            return self._overrides[name]
        return self.p[self.index[name]]

    def raw(self, name):
        """The entry ``name`` of ``self.p`` itself, ignoring effects' overrides."""
        return self.p[self.index[name]]

    def effective_values(self, p=None) -> dict:
        """Parameter values by name with effects' overrides applied (what the physics uses)."""
        p = self.p0 if p is None else np.asarray(p, float).ravel()
        out = self.values(p)
        if self._overrides:
            names = list(self._overrides)
            f = ca.Function("overrides", [self.p], [ca.vertcat(*[self._overrides[n] for n in names])])
            for n, v in zip(names, np.array(f(p)).ravel()):
                out[n] = float(v)
        return out

    def muscle_vector(self, key):
        """The 7 symbolic per-muscle values of ``key`` (e.g. ``"Fiso"``) as an SX column."""
        return ca.vertcat(*[self.P(f"{m}.{key}") for m in MUSCLES])

    def fiso_vector(self):
        """The muscles' Fiso [N] as the physics uses them (SX column): with effects' factors applied."""
        Fiso = self.muscle_vector("Fiso")
        for eff in self.effects:
            if hasattr(eff, "fiso_factor"):
                Fiso = Fiso * eff.fiso_factor(self)
        return Fiso

    def values(self, p=None) -> dict:
        """Parameter values by name (of ``p`` or of ``p0``)."""
        p = self.p0 if p is None else np.asarray(p, float).ravel()
        return {n: float(p[i]) for i, n in enumerate(self.names)}

    def pvector(self, **changes) -> np.ndarray:
        """``p0`` with some values changed by name, e.g. ``model.pvector(**{"VAS.Fiso": 4000.0})``."""
        p = self.p0.copy()
        for k, v in changes.items():
            if k not in self.index:
                raise DataError(f"unknown parameter '{k}'")
            p[self.index[k]] = v
        return p

    def to_parameters(self, p=None) -> ModelParameters:
        """A :class:`ModelParameters` holding ``p`` (effect values included), to save as YAML."""
        vals = self.values(p)
        base = {k: vals[k] for k in self.parameters.values}
        effects = {}
        for e in self.effects:
            effects[e.name] = {s.name.split(".", 1)[1]: vals[s.name] for s in e.parameter_specs()}
        structure = {"muscle_model": self.muscle_model, "fibre_velocity": self.fibre_velocity_form,
                     "activation_smoothing": self.activation_smoothing}
        if self.emg_rate_hz is not None:
            structure["emg_rate_hz"] = float(self.emg_rate_hz)
        return ModelParameters(base, dict(self.parameters.options), effects, self.parameters.name,
                               self.parameters.source, structure)

    @property
    def curves(self):
        return {k: self.P(f"curves.{k}") for k in ("kPE", "e0", "gammaL", "Sf", "Flen", "vmax", "e0T")}

    @property
    def legs(self):
        return self.P("legs")

    # ------------------------------------------------------------------ muscles
    def musculotendon_expressions(self, q, qdot, a, LM=None) -> dict:
        """Symbolic musculotendon quantities at one sample: a dict of 7x1 SX by name.

        The outputs of ``musculotendon`` (LMT, VMT, LM, VM, alpha, lM, vM, fL,
        fV, fPE, FM, FT) plus the moment arms ``R`` (7x3), ``Fiso`` and ``a``, the
        activation each fibre uses (``max(a, 0.01)`` for a compliant muscle, as
        its fibre velocity, force and work rate all take it), as expressions of
        the given symbols (``LM`` with the compliant tendon).
        """
        return self._muscles(q, qdot, a, LM)

    def joint_torque_expression(self, mus, q, qdot, a):
        """Joint torques [N m] (3x1 SX): the muscles' (from ``musculotendon_expressions``) plus joint effects'."""
        return self._muscle_torque_expr(mus) + self._joint_effect_torque(q, qdot, a)

    def _muscles(self, q, qdot, a, LM=None):
        """Symbolic musculotendon quantities (dict of 7x1 SX) at one sample."""
        from nmsk_ocp.physics import degroote as dg  # the muscle_model 'degroote2016' curves
        q_deg = q * DEG
        LMT = self.geometry.length(q_deg)
        dLMT = self.geometry.length_gradient(q_deg)           # m/rad
        VMT = ca.mtimes(dLMT, qdot)
        R = self.geometry.moment_arm(q_deg)
        L0, Ls, alpha0 = self.muscle_vector("L0"), self.muscle_vector("Ls"), self.muscle_vector("alpha0")
        Fiso = self.fiso_vector()
        c = self.curves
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
            if self.muscle_model == "degroote2016":
                # the compliant fibre velocity and equilibrium use the thesis's curves (docs/model.md section 3)
                raise DataError("muscle_model 'degroote2016' is available with the rigid tendon only; "
                                "remove the tendon_compliance effect or use muscle_model 'thesis'")
            LMv, alpha, VM, FTc = [], [], [], []
            for i, m in enumerate(MUSCLES):
                if m not in self.compliant_muscles:
                    lm, al, vm = con.rigid_tendon_kinematics(LMT[i], VMT[i], L0[i], Ls[i], alpha0[i])
                    LMv.append(lm), alpha.append(al), VM.append(vm), FTc.append(None)
                    continue
                lm = ca.fmax(LM[i], L0[i] * ca.sin(alpha0[i]))
                _, _, al, ft = con.compliant_tendon_state(lm, LMT[i], L0[i], Ls[i], alpha0[i], Fiso[i], c["e0T"])
                a_used[i] = ca.fmax(a[i], con.MIN_ACTIVATION)
                vm = con.compliant_fibre_velocity(lm, LMT[i], a_used[i], L0[i], Ls[i], alpha0[i], Fiso[i], c,
                                                  self.fibre_velocity_form)
                LMv.append(lm), alpha.append(al), VM.append(vm), FTc.append(ft)
            LM_, alpha, VM = ca.vertcat(*LMv), ca.vertcat(*alpha), ca.vertcat(*VM)
        lM = LM_ / L0
        vM = VM / (c["vmax"] * L0)
        FM, fL, fV, fPE = [], [], [], []
        for i in range(N_MUSCLES):
            if self.muscle_model == "degroote2016":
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

    def _muscle_torque_expr(self, mus):
        return self.legs * ca.mtimes(mus["R"].T, mus["FT"])

    def _joint_effect_torque(self, q, qdot, a):
        tau = ca.SX.zeros(N_JOINTS)
        for eff in self.effects:
            if hasattr(eff, "joint_torque"):
                tau += eff.joint_torque(self, q, qdot, a)
        return tau

    # ------------------------------------------------------------------ Functions
    def _sym(self):
        return {"q": ca.SX.sym("q", N_JOINTS), "qdot": ca.SX.sym("qdot", N_JOINTS),
                "qddot": ca.SX.sym("qddot", N_JOINTS), "a": ca.SX.sym("a", N_MUSCLES),
                "u": ca.SX.sym("u", N_MUSCLES), "LM": ca.SX.sym("LM", N_MUSCLES),
                "tau": ca.SX.sym("tau", N_JOINTS), "deck": ca.SX.sym("deck", len(DECK)),
                **{k: ca.SX.sym(k, N_MUSCLES) for k in ("twitch1", "twitch2", "ad", "MF")}}

    @property
    def muscle_inputs(self) -> list[str]:
        """Input names of the muscle Functions: ``q, qdot, a`` (and ``LM`` when compliant)."""
        return ["q", "qdot", "a", "LM"] if self.compliant else ["q", "qdot", "a"]

    @property
    def state_names(self) -> dict:
        """Row labels of the ODE states ``x`` of ``ode_torque``, ``ode_activation`` and ``ode_excitation``
        (``q_knee``, ``a_VAS``, ...: the labels of :meth:`layout`)."""
        return {k: list(self.layout(k).labels) for k in ODE_CONTROLS}

    def layout(self, kind: str, part: str = "x") -> Layout:
        """The named rows of a vector of ODE Function ``kind`` (a :class:`~nmsk_ocp.base.layout.Layout`).

        ``part``: ``"x"`` the states (``.q``, ``.qdot``, the EMG-to-activation
        chain's ``.twitch1``, ``.twitch2`` (``.activation_dynamics``, ``.fatigue``
        with those effects) of ``ode_excitation`` and ``excitation_chain``, or
        ``.activations`` with De Groote's muscle, and ``.fibre_lengths`` when compliant), ``"u"`` the
        controls (``.torques``, ``.activations`` or ``.excitations``), ``"v"``
        the implicit compliant tendon's algebraic variables (``.fibre_velocities``
        of the compliant muscles; empty without them), ``"z"`` all three
        stacked. ``kind="deck"`` is the deck's 9-vector. Its ``names`` are the
        optimal-control problem's variable names, ``labels`` the model's.

        Example
        -------
        >>> m = build_model("consistent", effects=["tendon_compliance"])
        >>> lay = m.layout("ode_excitation")
        >>> lay.q, lay.twitch1, lay.twitch2, lay.fibre_lengths, lay.size
        (slice(0, 3, None), slice(6, 13, None), slice(13, 20, None), slice(20, 27, None), 27)
        """
        if kind == "deck":
            return DECK_LAYOUT
        if kind not in ODE_CONTROLS:
            raise KeyError(f"no layout '{kind}'; available: deck, {', '.join(ODE_CONTROLS)}")
        key = (kind, part)
        if key not in self._layouts:
            if part == "x" and kind == "excitation_chain":
                lay = Layout.of(kind, *self.chain_groups)
            elif part == "x":
                groups = ["q", "qdot"] + (self.chain_groups if kind == "ode_excitation" else []) \
                    + (["fibre_lengths"] if self.compliant and kind != "ode_torque" else [])
                lay = Layout.of(kind, *groups)
            elif part == "u":
                lay = Layout.of(f"{kind}.u", ODE_CONTROLS[kind])
            elif part == "v":
                implicit = kind == "ode_excitation" and self.compliant
                lay = Layout.of(f"{kind}.v", *([("fibre_velocities", self.compliant_muscles)] if implicit else []))
            elif part == "z":
                lay = self.layout(kind, "x") + self.layout(kind, "u") + self.layout(kind, "v")
            else:
                raise KeyError(f"layout part must be x, u, v or z, got {part!r}")
            self._layouts[key] = lay
        return self._layouts[key]

    def cached(self, key, build):
        """The object cached under ``key`` (hashable) with this model, built by ``build()`` on first use.

        Functions derived from the model (mapped, specialized, compiled) live
        here, so they are built once per model.
        """
        if key not in self._fcache:
            self._fcache[key] = build()
        return self._fcache[key]

    def function(self, name: str) -> ca.Function:
        """The per-sample CasADi Function ``name`` (see the module docstring); built once."""
        if name not in self._fcache:
            builder = getattr(self, f"_build_{name}", None)
            if builder is None:
                raise KeyError(f"no model function '{name}'; available: {', '.join(self.function_names)}")
            self._fcache[name] = builder()
        return self._fcache[name]

    @property
    def function_names(self):
        return [n[len("_build_"):] for n in dir(type(self)) if n.startswith("_build_")]

    def mapped(self, name: str, n: int) -> ca.Function:
        """``function(name)`` vectorized over ``n`` samples (columns); ``p`` is broadcast."""
        return self.cached((name, "map", int(n)), lambda: self.function(name).map(int(n)))

    def evaluate(self, name: str, p=None, **inputs) -> dict:
        """Evaluate ``name`` on numpy arrays with samples as columns; returns numpy arrays by name.

        Missing ``p`` means ``p0``. Example: ``model.evaluate("inverse_dynamics",
        q=Q, qdot=QD, qddot=QDD, deck=D)["tau"]`` with Q (3, N) in rad.
        """
        f = self.function(name)
        ncols = {np.atleast_2d(np.asarray(v, float)).shape[1] if np.ndim(v) > 1 else 1 for v in inputs.values()}
        n = max(ncols) if ncols else 1
        args = {k: np.asarray(v, float) if np.ndim(v) > 1 else np.asarray(v, float).reshape(-1, 1)
                for k, v in inputs.items()}
        args["p"] = self.p0 if p is None else np.asarray(p, float)
        missing = set(f.name_in()) - set(args)
        if missing:
            raise TypeError(f"{name} needs inputs {sorted(missing)}")
        F = self.mapped(name, n) if n > 1 else f
        res = F(**args)
        return {k: np.array(v) for k, v in res.items()}

    def _muscle_args(self, s):
        return [s[k] for k in self.muscle_inputs]

    def _build_musculotendon(self):
        s = self._sym()
        mus = self._muscles(s["q"], s["qdot"], s["a"], s["LM"] if self.compliant else None)
        keys = ["LMT", "VMT", "LM", "VM", "alpha", "lM", "vM", "fL", "fV", "fPE", "FM", "FT"]
        # the compliant model's state input and its (floored) output are both LM: inputs and
        # outputs are separate namespaces in named calls
        return ca.Function("musculotendon", self._muscle_args(s) + [self.p], [mus[k] for k in keys],
                           self.muscle_inputs + ["p"], keys, {"allow_duplicate_io_names": True})

    def _build_muscle_torques(self):
        s = self._sym()
        mus = self._muscles(s["q"], s["qdot"], s["a"], s["LM"] if self.compliant else None)
        return ca.Function("muscle_torques", self._muscle_args(s) + [self.p], [self._muscle_torque_expr(mus)],
                           self.muscle_inputs + ["p"], ["tau"])

    def _build_joint_torques(self):
        s = self._sym()
        mus = self._muscles(s["q"], s["qdot"], s["a"], s["LM"] if self.compliant else None)
        tau = self._muscle_torque_expr(mus) + self._joint_effect_torque(s["q"], s["qdot"], s["a"])
        return ca.Function("joint_torques", self._muscle_args(s) + [self.p], [tau],
                           self.muscle_inputs + ["p"], ["tau"])

    def _ode_function(self, kind, s, rates):
        """The ODE Function ``kind``: x stacked in :meth:`layout` order, ``rates`` its derivatives by group."""
        lay = self.layout(kind)
        x = ca.vertcat(*[s[GROUPS[g].symbol] for g in lay.group_names])
        xdot = ca.vertcat(*[rates[g] for g in lay.group_names])
        u = GROUPS[ODE_CONTROLS[kind]].symbol
        return ca.Function(kind, [x, s[u], s["deck"], self.p], [xdot], ["x", u, "deck", "p"], ["xdot"])

    def _build_ode_torque(self):
        s = self._sym()
        qdd = self.forward_dynamics_expression(s["q"], s["qdot"], s["tau"], s["deck"])
        return self._ode_function("ode_torque", s, {"q": s["qdot"], "qdot": qdd})

    def _muscle_ode_parts(self, s, a):
        """qddot and (compliant) LMdot driven by activations ``a``."""
        mus = self._muscles(s["q"], s["qdot"], a, s["LM"] if self.compliant else None)
        tau = self._muscle_torque_expr(mus) + self._joint_effect_torque(s["q"], s["qdot"], a)
        qdd = self.forward_dynamics_expression(s["q"], s["qdot"], tau, s["deck"])
        return qdd, (mus["VM"] if self.compliant else None)

    def _build_ode_activation(self):
        s = self._sym()
        qdd, LMdot = self._muscle_ode_parts(s, s["a"])
        return self._ode_function("ode_activation", s, {"q": s["qdot"], "qdot": qdd, "fibre_lengths": LMdot})

    def _build_ode_excitation(self):
        """The excitation-driven ODE: the EMG-to-activation chain (:mod:`nmsk_ocp.model.excitation_chain`) driving
        the muscles and the skeleton; De Groote's muscle keeps its own activation dynamics."""
        s = self._sym()
        rates, a, _ = self.chain_expressions({g: s[GROUPS[g].symbol] for g in self.chain_groups}, s["u"])
        qdd, LMdot = self._muscle_ode_parts(s, a)
        return self._ode_function("ode_excitation", s, {"q": s["qdot"], "qdot": qdd, "fibre_lengths": LMdot,
                                                        **rates})

    def _build_energetics(self):
        s = self._sym()
        mus = self._muscles(s["q"], s["qdot"], s["a"], s["LM"] if self.compliant else None)
        L0, fFT = self.muscle_vector("L0"), self.muscle_vector("fFT")
        zeta = self.P("energetics.zeta")
        # the activation the fibre uses (floored with the compliant tendon, as its velocity and force)
        rows = [en.umberger_rates(s["u"][i], mus["a"][i], mus["lM"][i], mus["VM"][i], mus["fL"][i], mus["fV"][i],
                                  L0[i], mus["Fiso"][i], fFT[i], zeta) for i in range(N_MUSCLES)]
        hAM, hSL, Wdot, Edot = (ca.vertcat(*[r[k] for r in rows]) for k in range(4))
        total = self.legs * ca.sum1(Edot)
        ins = [s["q"], s["qdot"], s["a"], s["u"]] + ([s["LM"]] if self.compliant else []) + [self.p]
        names = ["q", "qdot", "a", "u"] + (["LM"] if self.compliant else []) + ["p"]
        return ca.Function("energetics", ins, [hAM, hSL, Wdot, Edot, total], names,
                           ["hAM", "hSL", "Wdot", "Edot", "total"])

    def _build_joint_power(self):
        """``(tau, qdot, p) -> power``: rectified joint power [W], eq (4.3) (docs/model.md section 4)."""
        tau, qdot = ca.SX.sym("tau", N_JOINTS), ca.SX.sym("qdot", N_JOINTS)
        return ca.Function("joint_power", [tau, qdot, self.p], [en.joint_power_rectified(tau, qdot)],
                           ["tau", "qdot", "p"], ["power"])


def build_model(parameters="consistent", subject=None, effects=(), *, height=None, mass=None,
                moment_arms=None, fibre_velocity=None, activation_smoothing=None,
                muscle_model=None) -> Model:
    """Assemble a :class:`Model` from a parameter set or model YAML and a subject.

    Parameters
    ----------
    parameters : str, path or ModelParameters
        ``"consistent"`` (the default set, docs/model.md section 9), ``"thesis"``
        (Table 2.1 verbatim) or a model YAML file.
    subject : Subject, optional
        Supplies height [m] and mass [kg] (or give ``height``/``mass``).
    effects : sequence of str or Effect
        Model extensions (``tendon_compliance``, ``activation_dynamics``, ...);
        added to those the model file switches on.
    moment_arms : {"polynomial", "length_gradient"}, optional
        Overrides the model file's ``geometry.moment_arms``.
    fibre_velocity : {"inverse", "thelen"}, optional
        Compliant-tendon fibre velocity (docs/model.md section 3); default the model
        file's ``structure.fibre_velocity``, else ``inverse``.
    activation_smoothing : float, optional
        tanh width of the activation-dynamics switch; default the model file's
        ``structure.activation_smoothing``, else None (unsmoothed).
    muscle_model : {"thesis", "degroote2016"}, optional
        The muscle curves and activation dynamics: the thesis's or De Groote et
        al. 2016's (OpenSim Moco's DeGrooteFregly2016Muscle); default the model
        file's ``structure.muscle_model``, else ``thesis``.

    Example
    -------
    >>> model = build_model("thesis", height=1.55, mass=46.0)
    >>> round(float(model.p0[model.index["VAS.Fiso"]]), 1)
    4530.0
    """
    P = load_parameters(parameters)
    if subject is not None:
        height = subject.height if height is None else height
        mass = subject.mass if mass is None else mass
    if height is not None or mass is not None:
        P = P.with_subject(height if height is not None else P["subject.height"],
                           mass if mass is not None else P["subject.mass"])
    if moment_arms is not None:
        P = P.copy()
        P.options["moment_arms"] = moment_arms
    fixed = P.structure
    fibre_velocity = fibre_velocity or fixed.get("fibre_velocity", "inverse")
    muscle_model = muscle_model or fixed.get("muscle_model", "thesis")
    if activation_smoothing is None:
        activation_smoothing = fixed.get("activation_smoothing")
    return Model(P, effects, fibre_velocity, activation_smoothing, muscle_model)
