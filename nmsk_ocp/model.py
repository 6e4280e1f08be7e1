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
``ode_excitation``      x = [q; qdot; a (; LM)], u, deck, p         xdot (activation dynamics)
``energetics``          q, qdot, a, u [, LM], p                     hAM, hSL, Wdot, Edot, total
``energy``              q, qdot, deck, p                            kinetic, potential
``mass_matrix``         q, deck, p                                  M (absolute coordinates)
``points``              q, deck, p                                  knee, hip, head, com (2x1..)
======================  ==========================================  ==========================

``[, LM]`` appears when the ``tendon_compliance`` effect is on (the fibre
lengths are then a state). :meth:`Model.mapped` gives the same Functions
vectorized over samples (columns); :meth:`Model.evaluate` calls them on numpy
arrays. :meth:`Model.activation_series` runs the EMG-to-activation chain over
a sampled trial.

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

from functools import cached_property

import casadi as ca
import numpy as np

from . import activation as act
from . import contraction as con
from . import energetics as en
from .errors import DataError
from .geometry import Geometry
from .names import DECK, JOINTS, MUSCLES, N_JOINTS, N_MUSCLES, SEGMENTS
from .parameters import ModelParameters, ParameterSpec, base_specs, load_parameters
from .skeleton import (Skeleton, generalized_forces, joint_to_segment, joint_torques_from_generalized,
                       segment_properties, segment_to_joint_acc)

DEG = 180.0 / np.pi
#: Shortest tendon slack length [m] that ``tendon_compliance`` makes compliant.
MIN_COMPLIANT_LS = 0.01
#: Selectable muscle-curve families (see ``Model.muscle_model``).
MUSCLE_MODELS = ("thesis", "degroote2016")
#: Largest electromechanical delay the sampled chain represents, s.
MAX_DELAY = 0.2


class Model:
    """The neuromusculoskeletal model: parameters + structure + cached Functions.

    Build it with :func:`build_model`. Attributes: ``names`` (the parameter
    names, in ``p`` order), ``p0`` (their values), ``specs`` (bounds and units),
    ``effects`` (the effect objects switched on), ``compliant`` (tendon model),
    ``activation_dynamics``.
    """

    def __init__(self, parameters: ModelParameters, effects=(), fibre_velocity="inverse",
                 activation_smoothing=None, muscle_model="thesis"):
        from .effects import resolve_effects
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
        return ModelParameters(base, dict(self.parameters.options), effects, self.parameters.name,
                               self.parameters.source, structure)

    @property
    def curves(self):
        return {k: self.P(f"curves.{k}") for k in ("kPE", "e0", "gammaL", "Sf", "Flen", "vmax", "e0T")}

    @property
    def legs(self):
        return self.P("legs")

    # ------------------------------------------------------------------ muscles
    def _muscles(self, q, qdot, a, LM=None):
        """Symbolic musculotendon quantities (dict of 7x1 SX) at one sample."""
        from . import degroote as dg     # the muscle_model 'degroote2016' curves
        q_deg = q * DEG
        LMT = self.geometry.length(q_deg)
        dLMT = self.geometry.length_gradient(q_deg)           # m/rad
        VMT = ca.mtimes(dLMT, qdot)
        R = self.geometry.moment_arm(q_deg)
        L0, Ls, alpha0 = self.muscle_vector("L0"), self.muscle_vector("Ls"), self.muscle_vector("alpha0")
        Fiso = self.muscle_vector("Fiso")
        for eff in self.effects:
            if hasattr(eff, "fiso_factor"):
                Fiso = Fiso * eff.fiso_factor(self)
        c = self.curves
        out = {"LMT": LMT, "VMT": VMT}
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
                vm = con.compliant_fibre_velocity(lm, LMT[i], a[i], L0[i], Ls[i], alpha0[i], Fiso[i], c,
                                                  self.fibre_velocity_form)
                LMv.append(lm), alpha.append(al), VM.append(vm), FTc.append(ft)
            LM_, alpha, VM = ca.vertcat(*LMv), ca.vertcat(*alpha), ca.vertcat(*VM)
        lM = LM_ / L0
        vM = VM / (c["vmax"] * L0)
        FM, fL, fV, fPE = [], [], [], []
        for i in range(N_MUSCLES):
            if self.muscle_model == "degroote2016":
                fm, fl, fv, fpe = dg.muscle_force(a[i], lM[i], vM[i], Fiso[i], c["kPE"], c["e0"])
            else:
                fm, fl, fv, fpe = con.muscle_force(a[i], lM[i], vM[i], Fiso[i], c)
            FM.append(fm), fL.append(fl), fV.append(fv), fPE.append(fpe)
        FM = ca.vertcat(*FM)
        FT = FM * ca.cos(alpha)
        if LM is not None:
            FT = ca.vertcat(*[FT[i] if FTc[i] is None else FTc[i] for i in range(N_MUSCLES)])
        out.update(LM=LM_, VM=VM, alpha=alpha, lM=lM, vM=vM, fL=ca.vertcat(*fL), fV=ca.vertcat(*fV),
                   fPE=ca.vertcat(*fPE), FM=FM, FT=FT, R=R, Fiso=Fiso)
        return out

    def _muscle_torque_expr(self, mus):
        return self.legs * ca.mtimes(mus["R"].T, mus["FT"])

    def _joint_effect_torque(self, q, qdot, a):
        tau = ca.SX.zeros(N_JOINTS)
        for eff in self.effects:
            if hasattr(eff, "joint_torque"):
                tau += eff.joint_torque(self, q, qdot, a)
        return tau

    # ------------------------------------------------------------------ skeleton
    @cached_property
    def skeleton(self) -> Skeleton:
        anthro = {f"{s}.{k}": self.P(f"anthropometry.{s}.{k}") for s in SEGMENTS
                  for k in ("mass", "length", "com", "gyration")}
        seg = segment_properties(self.P("subject.height"), self.P("subject.mass"), anthro, self.legs)
        for eff in self.effects:
            if hasattr(eff, "segments"):
                seg = eff.segments(self, seg)
        return Skeleton(seg, self.P("gravity"))

    def _skeleton_subs(self, expr, th, thd, thdd, deck):
        """Substitute the skeleton's own symbols by expressions of q and the deck."""
        sk = self.skeleton
        old = [sk.th, sk.thd, sk.base, sk.based, sk.basedd]
        new = [th, thd, deck[0:2], deck[3:5], deck[6:8]]
        if thdd is not None:
            old.append(sk.thdd)
            new.append(thdd)
        return ca.substitute([expr], old, new)[0] if not isinstance(expr, list) else ca.substitute(expr, old, new)

    def _inverse_dynamics_expr(self, q, qdot, qddot, deck):
        th, thd, thdd = joint_to_segment(q, qdot, qddot, deck[2], deck[5], deck[8])
        Q = self._skeleton_subs(self.skeleton.generalized_residual(), th, thd, thdd, deck)
        return joint_torques_from_generalized(Q)

    def _forward_dynamics_expr(self, q, qdot, tau, deck):
        th, thd = joint_to_segment(q, qdot, None, deck[2], deck[5], deck[8])
        M = self._skeleton_subs(self.skeleton.mass_matrix, th, thd, None, deck)
        b = self._skeleton_subs(self.skeleton.bias, th, thd, None, deck)
        thdd = ca.solve(M, generalized_forces(tau) - b)
        return segment_to_joint_acc(thdd, deck[8])

    # ------------------------------------------------------------------ Functions
    def _sym(self):
        return {"q": ca.SX.sym("q", N_JOINTS), "qdot": ca.SX.sym("qdot", N_JOINTS),
                "qddot": ca.SX.sym("qddot", N_JOINTS), "a": ca.SX.sym("a", N_MUSCLES),
                "u": ca.SX.sym("u", N_MUSCLES), "LM": ca.SX.sym("LM", N_MUSCLES),
                "tau": ca.SX.sym("tau", N_JOINTS), "deck": ca.SX.sym("deck", len(DECK))}

    @property
    def muscle_inputs(self) -> list[str]:
        """Input names of the muscle Functions: ``q, qdot, a`` (and ``LM`` when compliant)."""
        return ["q", "qdot", "a", "LM"] if self.compliant else ["q", "qdot", "a"]

    @property
    def state_names(self) -> dict:
        """Row labels of the ODE states ``x`` of ``ode_activation`` and ``ode_excitation``."""
        qn = [f"q_{j}" for j in JOINTS] + [f"qdot_{j}" for j in JOINTS]
        lm = [f"LM_{m}" for m in MUSCLES] if self.compliant else []
        return {"ode_torque": qn, "ode_activation": qn + lm,
                "ode_excitation": qn + [f"a_{m}" for m in MUSCLES] + lm}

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
        key = (name, "map", int(n))
        if key not in self._fcache:
            self._fcache[key] = self.function(name).map(int(n))
        return self._fcache[key]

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

    def _build_inverse_dynamics(self):
        s = self._sym()
        tau = self._inverse_dynamics_expr(s["q"], s["qdot"], s["qddot"], s["deck"])
        return ca.Function("inverse_dynamics", [s["q"], s["qdot"], s["qddot"], s["deck"], self.p], [tau],
                           ["q", "qdot", "qddot", "deck", "p"], ["tau"])

    def _build_forward_dynamics(self):
        s = self._sym()
        qdd = self._forward_dynamics_expr(s["q"], s["qdot"], s["tau"], s["deck"])
        return ca.Function("forward_dynamics", [s["q"], s["qdot"], s["tau"], s["deck"], self.p], [qdd],
                           ["q", "qdot", "tau", "deck", "p"], ["qddot"])

    def _build_ode_torque(self):
        s = self._sym()
        x = ca.vertcat(s["q"], s["qdot"])
        qdd = self._forward_dynamics_expr(s["q"], s["qdot"], s["tau"], s["deck"])
        return ca.Function("ode_torque", [x, s["tau"], s["deck"], self.p], [ca.vertcat(s["qdot"], qdd)],
                           ["x", "tau", "deck", "p"], ["xdot"])

    def _muscle_ode_parts(self, s, a):
        """qddot and (compliant) LMdot driven by activations ``a``."""
        mus = self._muscles(s["q"], s["qdot"], a, s["LM"] if self.compliant else None)
        tau = self._muscle_torque_expr(mus) + self._joint_effect_torque(s["q"], s["qdot"], s["a"])
        qdd = self._forward_dynamics_expr(s["q"], s["qdot"], tau, s["deck"])
        return qdd, (mus["VM"] if self.compliant else None)

    def _build_ode_activation(self):
        s = self._sym()
        qdd, LMdot = self._muscle_ode_parts(s, s["a"])
        x = [s["q"], s["qdot"]] + ([s["LM"]] if self.compliant else [])
        xdot = [s["qdot"], qdd] + ([LMdot] if self.compliant else [])
        return ca.Function("ode_activation", [ca.vertcat(*x), s["a"], s["deck"], self.p], [ca.vertcat(*xdot)],
                           ["x", "a", "deck", "p"], ["xdot"])

    def _build_ode_excitation(self):
        s = self._sym()
        from . import degroote as dg
        qdd, LMdot = self._muscle_ode_parts(s, s["a"])
        if self.muscle_model == "degroote2016":
            # De Groote 2016 blends the rates with tanh(b (u - a)); a given smoothing width w is b = 1/w
            b = dg.SMOOTHING if self.activation_smoothing is None else 1.0 / self.activation_smoothing
            adot = dg.activation_derivative(s["a"], s["u"], self.P("activation.tau_act"),
                                            self.P("activation.tau_deact"), b)
        else:
            adot = act.activation_derivative(s["a"], s["u"], self.P("activation.tau_act"),
                                             self.P("activation.tau_deact"), self.activation_smoothing)
        x = [s["q"], s["qdot"], s["a"]] + ([s["LM"]] if self.compliant else [])
        xdot = [s["qdot"], qdd, adot] + ([LMdot] if self.compliant else [])
        return ca.Function("ode_excitation", [ca.vertcat(*x), s["u"], s["deck"], self.p], [ca.vertcat(*xdot)],
                           ["x", "u", "deck", "p"], ["xdot"])

    def _build_energetics(self):
        s = self._sym()
        mus = self._muscles(s["q"], s["qdot"], s["a"], s["LM"] if self.compliant else None)
        L0, fFT = self.muscle_vector("L0"), self.muscle_vector("fFT")
        zeta = self.P("energetics.zeta")
        rows = [en.umberger_rates(s["u"][i], s["a"][i], mus["lM"][i], mus["VM"][i], mus["fL"][i], mus["fV"][i],
                                  L0[i], mus["Fiso"][i], fFT[i], zeta) for i in range(N_MUSCLES)]
        hAM, hSL, Wdot, Edot = (ca.vertcat(*[r[k] for r in rows]) for k in range(4))
        total = self.legs * ca.sum1(Edot)
        ins = self._muscle_args(s)[:3] + [s["u"]] + ([s["LM"]] if self.compliant else []) + [self.p]
        names = ["q", "qdot", "a", "u"] + (["LM"] if self.compliant else []) + ["p"]
        return ca.Function("energetics", ins, [hAM, hSL, Wdot, Edot, total], names,
                           ["hAM", "hSL", "Wdot", "Edot", "total"])

    def _build_energy(self):
        s = self._sym()
        th, thd = joint_to_segment(s["q"], s["qdot"], None, s["deck"][2], s["deck"][5], s["deck"][8])
        T, V = self._skeleton_subs([self.skeleton.kinetic, self.skeleton.potential], th, thd, None, s["deck"])
        return ca.Function("energy", [s["q"], s["qdot"], s["deck"], self.p], [T, V],
                           ["q", "qdot", "deck", "p"], ["kinetic", "potential"])

    def _build_mass_matrix(self):
        s = self._sym()
        th, thd = joint_to_segment(s["q"], s["qdot"], None, s["deck"][2], s["deck"][5], s["deck"][8])
        M = self._skeleton_subs(self.skeleton.mass_matrix, th, thd, None, s["deck"])
        return ca.Function("mass_matrix", [s["q"], s["deck"], self.p], [M], ["q", "deck", "p"], ["M"])

    def _build_points(self):
        s = self._sym()
        th, thd = joint_to_segment(s["q"], s["qdot"], None, s["deck"][2], s["deck"][5], s["deck"][8])
        pts = self.skeleton.points_expr
        exprs = [pts["knee"], pts["hip"], pts["head"], ca.horzcat(*pts["com"])]
        exprs = self._skeleton_subs(exprs, th, thd, None, s["deck"])
        return ca.Function("points", [s["q"], s["deck"], self.p], exprs, ["q", "deck", "p"],
                           ["knee", "hip", "head", "com"])

    def _build_compliant_equilibrium(self):
        """Fibre lengths [m] in static equilibrium (zero fibre velocity) at q, a: a rootfinder."""
        s = self._sym()
        LMT = self.geometry.length(s["q"] * DEG)
        L0, Ls, alpha0, Fiso = (self.muscle_vector(k) for k in ("L0", "Ls", "alpha0", "Fiso"))
        res = []
        for i, m in enumerate(MUSCLES):
            if m in self.compliant_muscles:
                res.append(con.compliant_equilibrium_residual(s["LM"][i], LMT[i], s["a"][i], L0[i], Ls[i],
                                                              alpha0[i], Fiso[i], self.curves) / Fiso[i])
            else:   # a rigid tendon: the fibre length follows the path
                lm, _, _ = con.rigid_tendon_kinematics(LMT[i], 0, L0[i], Ls[i], alpha0[i])
                res.append((s["LM"][i] - lm) / L0[i])
        res = ca.vertcat(*res)
        g = ca.Function("g", [s["LM"], s["q"], s["a"], self.p], [res])
        rf = ca.rootfinder("rf", "newton", g, {"abstol": 1e-12, "max_iter": 100, "error_on_fail": False})
        LM0 = ca.MX.sym("LM0", N_MUSCLES)
        q, a, p = ca.MX.sym("q", 3), ca.MX.sym("a", 7), ca.MX.sym("p", self.p.numel())
        return ca.Function("compliant_equilibrium", [q, a, LM0, p], [rf(LM0, q, a, p)],
                           ["q", "a", "LM_guess", "p"], ["LM"])

    def _build_compliant_implicit(self):
        """The implicit compliant tendon at one sample (optimal control, docs/model.md section 3).

        ``(q, qdot, a, LM, vM, p) -> (residual, tau)``. ``vM`` (7,) is the
        normalized fibre velocity ``VM / Vmax`` of every muscle, an input instead
        of the explicit ``fV^-1(fA / (a fL))``. ``residual`` (7,) is the
        tendon-fibre equilibrium ``Fiso fT(eps) - FM(a, lM, vM) cos(alpha)``
        divided by Fiso, ``FM = Fiso (a fL fV(vM) + fPE)``, for the compliant
        muscles, 0 for the rigid ones; ``tau`` (3,) the joint torques (muscles +
        joint effects, as ``joint_torques``). No activation floor: for ``a >=
        0.01`` (the explicit form's floor) a zero residual is exactly the
        explicit fibre velocity. fV's kink at ``vM = 0`` (slope ``1 + 1/Sf``
        shortening, twice that lengthening) is rounded over ``|vM| ~ 1e-3``,
        ``|vM|`` replaced by ``vM tanh(vM / 1e-3)`` in its ``(1 + 1/Sf) |vM| / 2``
        part: C1, ``fV(0) = 1`` kept, ``fV`` changed by less than 7e-4; a
        Newton method cannot settle on the kink, where a held posture sits.
        """
        s = self._sym()
        vM = ca.SX.sym("vM", N_MUSCLES)
        mus = self._muscles(s["q"], s["qdot"], s["a"], s["LM"] if self.compliant else None)
        tau = self._muscle_torque_expr(mus) + self._joint_effect_torque(s["q"], s["qdot"], s["a"])
        c = self.curves
        res = []
        for i, m in enumerate(MUSCLES):
            if m not in self.compliant_muscles:
                res.append(ca.SX(0))
                continue
            v = vM[i]
            absv = ca.if_else(v < 0, -v, v)       # its slope at 0 matches fV's branch there (v >= 0)
            fV = con.force_velocity(v, c["Sf"], c["Flen"]) \
                - 0.5 * (1 + 1 / c["Sf"]) * (absv - v * ca.tanh(v / 1e-3))
            fM = s["a"][i] * mus["fL"][i] * fV + mus["fPE"][i]
            res.append(mus["FT"][i] / mus["Fiso"][i] - fM * ca.cos(mus["alpha"][i]))
        return ca.Function("compliant_implicit", [s["q"], s["qdot"], s["a"], s["LM"], vM, self.p],
                           [ca.vertcat(*res), tau], ["q", "qdot", "a", "LM", "vM", "p"], ["residual", "tau"])

    def equilibrium_fibre_length(self, q, a, p=None):
        """Static-equilibrium fibre lengths [m] (7,) at joint angles q [rad] and activations a.

        Start of a compliant-tendon simulation (docs/model.md section 3). The guess is
        the rigid-tendon fibre length.
        """
        p = self.p0 if p is None else p
        q = np.asarray(q, float).reshape(3, 1)
        a = np.asarray(a, float).reshape(7, 1)
        guess = self._rigid_fibre_length(q, p)
        return np.array(self.function("compliant_equilibrium")(q, a, guess, p)).ravel()

    @cached_property
    def _rigid_guess_fn(self):
        q = ca.SX.sym("q", 3)
        LMT = self.geometry.length(q * DEG)
        L0, Ls, alpha0 = (self.muscle_vector(k) for k in ("L0", "Ls", "alpha0"))
        # Newton's start for the compliant equilibrium: the rigid-tendon fibre length with the tendon
        # stretched 2% (about its strain under load), kept within [max(h, 0.3 L0), 1.6 L0]
        LM = ca.fmax(ca.fmin(ca.sqrt(ca.fmax(LMT - Ls * 1.02, 0) ** 2 + (L0 * ca.sin(alpha0)) ** 2), 1.6 * L0),
                     L0 * ca.fmax(ca.sin(alpha0), 0.3))
        return ca.Function("rigid_guess", [q, self.p], [LM])

    def _rigid_fibre_length(self, q, p):
        return np.array(self._rigid_guess_fn(q, p))

    # ------------------------------------------------------------------ series
    @cached_property
    def activation_parameter_names(self) -> frozenset:
        """Names of the parameters the EMG-to-activation chain depends on (exact, from the SX
        step expressions: delay, twitch, activation dynamics, Lloyd, and effects that change
        activations). Calibration uses it to evaluate the chain once when none is free."""
        e, st, uu, ap = (ca.SX.sym(k, d) for k, d in (("e", 7), ("st", 14), ("uu", 7), ("ap", 7)))
        exprs = [ca.vertcat(*[ca.vertcat(*act.delay_weights(self.P(f"{m}.delay"), 0.01, 4)) for m in MUSCLES]),
                 act.twitch_step(e, st[:7], st[7:], self.muscle_vector("g1"), self.muscle_vector("g2")),
                 act.lloyd_nonlinearity(uu, self.muscle_vector("G"))]
        if self.activation_dynamics:
            exprs.append(act.activation_exact_step(ap, uu, 0.01, self.P("activation.tau_act"),
                                                   self.P("activation.tau_deact")))
        allx = ca.vertcat(*exprs)
        names = {n for i, n in enumerate(self.names) if ca.depends_on(allx, self.p[i])}
        for eff in self.effects:
            if hasattr(eff, "activation_series"):
                names |= {s.name for s in eff.parameter_specs()}
        return frozenset(names)

    def activation_series(self, n: int, dt: float) -> ca.Function:
        """The EMG-to-activation chain over ``n`` samples at step ``dt`` [s] (MX Function).

        ``(E [7 x n], p) -> (E_delayed, U, A)``: the envelope delayed by each
        muscle's ``delay`` (linear interpolation between samples), the twitch
        filter (2.2) giving the neural excitation ``U``, Lloyd's nonlinearity
        (2.5) giving ``A``; with ``activation_dynamics`` the exact exponential
        step of (2.3-2.4) between them (docs/model.md section 1).
        """
        key = ("activation_series", int(n), round(float(dt), 12))
        if key in self._fcache:
            return self._fcache[key]
        n = int(n)
        taps = act.n_delay_taps(MAX_DELAY, dt)
        E = ca.MX.sym("E", N_MUSCLES, n)
        p = ca.MX.sym("p", self.p.numel())
        # per-muscle delay weights (SX function of p, evaluated on the MX p)
        wexpr = ca.horzcat(*[ca.vertcat(*w) for w in zip(*[act.delay_weights(self.P(f"{m}.delay"), dt, taps)
                                                              for m in MUSCLES])])
        W = ca.Function("delay_w", [self.p], [wexpr])(p)          # 7 x taps
        Epad = ca.horzcat(ca.repmat(E[:, 0], 1, taps - 1), E)
        Ed = 0
        for m in range(taps):
            Ed += ca.repmat(W[:, m], 1, n) * Epad[:, taps - 1 - m: taps - 1 - m + n]
        # twitch filter as a mapaccum over samples; state (u[k-1], u[k-2])
        st, e = ca.SX.sym("st", 2 * N_MUSCLES), ca.SX.sym("e", N_MUSCLES)
        g1, g2 = self.muscle_vector("g1"), self.muscle_vector("g2")
        unew = act.twitch_step(e, st[:N_MUSCLES], st[N_MUSCLES:], g1, g2)
        step = ca.Function("twitch_step", [st, e, self.p], [ca.vertcat(unew, st[:N_MUSCLES])])
        S = step.mapaccum("twitch", n)(ca.vertcat(E[:, 0], E[:, 0]), Ed, p)
        U = S[:N_MUSCLES, :]
        drive = U
        if self.activation_dynamics:
            ap, uu = ca.SX.sym("ap", N_MUSCLES), ca.SX.sym("uu", N_MUSCLES)
            anew = act.activation_exact_step(ap, uu, dt, self.P("activation.tau_act"),
                                             self.P("activation.tau_deact"))
            dstep = ca.Function("activation_step", [ap, uu, self.p], [anew])
            # starting from a = u[0], column k is step(a[k-1], u[k]); column 0 is a[0] = u[0]
            drive = dstep.mapaccum("activation_dyn", n)(U[:, 0], U, p)
        uu = ca.SX.sym("uu", N_MUSCLES)
        lloyd = ca.Function("lloyd", [uu, self.p], [act.lloyd_nonlinearity(uu, self.muscle_vector("G"))])
        A = lloyd.map(n)(drive, p)
        for eff in self.effects:
            if hasattr(eff, "activation_series"):
                A = eff.activation_series(self, A, E, p, dt)
        F = ca.Function("activation_series", [E, p], [Ed, U, A], ["E", "p"], ["E_delayed", "U", "A"])
        self._fcache[key] = F
        return F

    def activations(self, emg, dt, p=None) -> np.ndarray:
        """Activations (7, N) from MVC-normalized envelopes ``emg`` (7, N) sampled at ``dt`` [s]."""
        emg = np.asarray(emg, float)
        F = self.activation_series(emg.shape[1], dt)
        return np.array(F(emg, self.p0 if p is None else p)[2])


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
