"""Effects: named, switchable model extensions (the diagnosis loop's vocabulary).

An effect is a small class with a ``name``, its ``parameters`` (each with a
default and bounds) and the symbolic change it makes to the model, through
one or more of these hooks (all optional):

* ``tendon = "compliant"``: the fibre lengths become states (docs/model.md section 3);
* ``activation_dynamics = True``: the first-order activation dynamics sit
  between the twitch filter and Lloyd's nonlinearity;
* ``overrides(model) -> {name: SX}``: re-expresses base parameters (e.g. one
  shared delay for all muscles); read base entries with ``model.raw(name)``;
* ``joint_torque(model, q, qdot, a) -> SX (3,)``: a joint moment [N m] added to
  the muscles' (whole-body: joint-level effects are not multiplied by ``legs``;
  muscle-level ones multiply by ``model.legs`` themselves);
* ``segments(model, seg) -> seg``: changes the skeleton's segment properties;
* ``fiso_factor(model) -> SX (7,)``: multiplies each muscle's Fiso;
* ``activation_series(model, A, E, p, dt) -> A``: changes the activations over a
  trial (with ``invert_activation_series`` for the data generator).

``truth_range`` gives, per parameter, the realistic range from which tests and
benchmarks draw a hidden truth; ``signature`` names the residual pattern the
effect explains (used in the diagnosis's evidence).

Parameters are declared as ``(short_name, default, lower, upper, unit, doc)``
and live in the model's vector ``p`` as ``"<effect>.<short_name>"``, read in a
hook with ``model.P("<effect>.<short_name>")``.

Example: a user effect, registered and switched on by name
----------------------------------------------------------
>>> import casadi as ca
>>> from nmsk_ocp.model.effects import Effect, register_effect
>>> class AnkleSpring(Effect):
...     name = "ankle_spring"
...     description = "a linear spring at the ankle"
...     parameters = (("k", 0.0, 0.0, 500.0, "N m/rad", "ankle stiffness"),)
...     def joint_torque(self, model, q, qdot, a):
...         return ca.vertcat(-model.P("ankle_spring.k") * q[0], 0, 0)
>>> register_effect(AnkleSpring)
>>> import nmsk_ocp as nm
>>> model = nm.build_model("consistent", effects=["ankle_spring"])
>>> "ankle_spring.k" in model.names
True
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from nmsk_ocp.base.names import JOINTS, MUSCLES
from nmsk_ocp.base.registry import LIBRARY_EFFECTS, add_effect_name, check_library, unknown_effect_error
from nmsk_ocp.model.parameters import ParameterSpec


class Effect:
    """Base class of model effects; see the module docstring for the hooks."""

    name: str = ""
    description: str = ""
    parameters: tuple = ()
    truth_range: dict = {}
    signature: str = ""
    #: parameters whose default is a base parameter's current value: {short name: base name}
    defaults_from: dict = {}

    def parameter_specs(self) -> list[ParameterSpec]:
        """The effect's parameters as :class:`ParameterSpec` with full names ``<effect>.<name>``."""
        return [ParameterSpec(f"{self.name}.{n}", float(d), float(lo), float(hi), unit, doc)
                for (n, d, lo, hi, unit, doc) in self.parameters]

    def __repr__(self):
        return f"<effect {self.name}>"


class ElectromechanicalDelay(Effect):
    """The EMG-to-force delay as a calibrated parameter, shared by all muscles (base: 40 ms fixed)."""

    name = "electromechanical_delay"
    description = "the electromechanical delay as a calibrated parameter"
    parameters = (("delay", 0.040, 0.0, 0.15, "s", "EMG-to-force delay, all muscles"),)
    truth_range = {"delay": (0.08, 0.12)}
    defaults_from = {"delay": "GLU.delay"}
    signature = "lag"

    def overrides(self, model):
        return {f"{m}.delay": model.P(f"{self.name}.delay") for m in MUSCLES}


class ActivationNonlinearity(Effect):
    """Lloyd's shape factor G (2.5) as a calibrated parameter, shared by all muscles (base: -1 fixed)."""

    name = "activation_nonlinearity"
    description = "Lloyd's activation nonlinearity G as a calibrated parameter"
    parameters = (("G", -1.0, -3.0, -0.01, "1", "shape of the EMG-to-activation nonlinearity"),)
    truth_range = {"G": (-3.0, -2.2)}
    defaults_from = {"G": "GLU.G"}
    signature = "activation"

    def overrides(self, model):
        return {f"{m}.G": model.P(f"{self.name}.G") for m in MUSCLES}


class ActivationDynamics(Effect):
    """First-order activation dynamics (2.3-2.4) between the twitch filter and Lloyd's
    nonlinearity, with calibrated time constants."""

    name = "activation_dynamics"
    description = "first-order activation dynamics (2.3-2.4) between excitation and activation"
    activation_dynamics = True
    parameters = (("tau_act", 0.010, 0.005, 0.05, "s", "activation time constant"),
                  ("tau_deact", 0.040, 0.02, 0.2, "s", "deactivation time constant"))
    truth_range = {"tau_act": (0.03, 0.045), "tau_deact": (0.12, 0.18)}
    defaults_from = {"tau_act": "activation.tau_act", "tau_deact": "activation.tau_deact"}
    signature = "lag"

    def overrides(self, model):
        return {"activation.tau_act": model.P(f"{self.name}.tau_act"),
                "activation.tau_deact": model.P(f"{self.name}.tau_deact")}


class TendonCompliance(Effect):
    """The compliant tendon of docs/model.md section 3 instead of the rigid one (fibre lengths become
    states), with a calibrated tendon strain at Fiso."""

    name = "tendon_compliance"
    description = "compliant tendon (fibre lengths become states), docs/model.md section 3"
    tendon = "compliant"
    parameters = (("e0T", 0.033, 0.01, 0.1, "1", "tendon strain at Fiso"),)
    truth_range = {"e0T": (0.06, 0.08)}
    defaults_from = {"e0T": "curves.e0T"}
    signature = "velocity"

    def overrides(self, model):
        return {"curves.e0T": model.P(f"{self.name}.e0T")}


class Fatigue(Effect):
    """Muscle fatigue after the three-compartment model of Xia and Frey Law (thesis 5.4.2).

    The active compartment is the activation ``a`` the EMG shows; the fatigued
    compartment ``MF`` fills with use and empties by recovery,
    ``dMF/dt = F a - R MF``; the resting one is ``1 - a - MF``. The fatigued
    motor units produce no force, so the force-producing activation is
    ``a (1 - MF)``. Each trial starts rested. (The brain-effort controller of
    the original model is replaced by the measured activation.)
    """

    name = "fatigue"
    description = "three-compartment fatigue (Xia and Frey Law) reducing force capacity with use"
    parameters = (("F", 0.0, 0.0, 0.1, "1/s", "fatigue rate"),
                  ("R", 0.002, 0.0, 0.05, "1/s", "recovery rate"))
    truth_range = {"F": (0.03, 0.05), "R": (0.001, 0.003)}
    signature = "time"

    def _step(self, model, dt):
        mf, a = ca.SX.sym("mf", len(MUSCLES)), ca.SX.sym("a", len(MUSCLES))
        F, R = model.P(f"{self.name}.F"), model.P(f"{self.name}.R")
        return ca.Function("fatigue_step", [mf, a, model.p], [mf + dt * (F * a - R * mf)])

    def activation_series(self, model, A, E, p, dt):
        n = A.shape[1]
        MF = self._step(model, dt).mapaccum("fatigue", n)(ca.DM.zeros(len(MUSCLES)), A, p)
        return A * (1 - MF)

    def invert_activation_series(self, model, A_eff, dt, p):
        """Activations (7, N) whose force-producing part is ``A_eff`` (a quadratic per sample)."""
        v = model.values(p)
        F, R = v[f"{self.name}.F"], v[f"{self.name}.R"]
        A = np.empty_like(A_eff)
        mf = np.zeros(A_eff.shape[0])
        for k in range(A_eff.shape[1]):
            m = mf * (1 - R * dt)
            if F > 0:
                disc = np.maximum((1 - m) ** 2 - 4 * dt * F * A_eff[:, k], 0.0)
                A[:, k] = ((1 - m) - np.sqrt(disc)) / (2 * dt * F)
            else:
                A[:, k] = A_eff[:, k] / (1 - m)
            mf = m + dt * F * A[:, k]
        return A


#: Angles [deg] where each joint's passive moment reaches its lower / upper amplitude (the
#: thresholds ``q1``, ``q2`` of the double exponential), inside the geometry's range: the
#: passive structures take up slack toward plantarflexion / dorsiflexion, deep flexion /
#: full extension, extension / deep flexion (Riener and Edrich 1999, Fig. 3-5).
PASSIVE_THRESHOLDS_DEG = {"ankle": (-20.0, 20.0), "knee": (-100.0, -10.0), "hip": (0.0, 80.0)}


class PassiveJointMoment(Effect):
    """Passive elastic joint moments (ligaments, capsule, passive tissue), the double
    exponential of Audu and Davy (1985) and Riener and Edrich (1999), per joint:

    ``tau_j = k1 exp(-k2 (q_j - q1)) - k3 exp(-k4 (q2 - q_j))``

    with ``q1``, ``q2`` the joint's thresholds (:data:`PASSIVE_THRESHOLDS_DEG`), ``k1``,
    ``k3`` the moments there [N m] and ``k2``, ``k4`` the rates [1/rad] at which they
    grow beyond them, all four free. Riener and Edrich's exponents (0.03-0.2 per degree)
    put the rates between 1.7 and 11 1/rad. Whole-body values. (Their two-joint terms,
    the knee moment's dependence on ankle and hip angle through the biarticular muscles'
    passive tissue, are left out: in this model those muscles' passive force already
    carries them.)
    """

    name = "passive_joint_moment"
    description = "passive elastic joint moments, a double exponential per joint (Audu and Davy; Riener and Edrich)"
    parameters = tuple(p for j in JOINTS for p in (
        (f"{j}_lower_moment", 0.0, 0.0, 60.0, "N m", f"{j} passive moment at the lower threshold"),
        (f"{j}_lower_rate", 5.0, 1.5, 12.0, "1/rad", f"{j} growth rate of the passive moment below it"),
        (f"{j}_upper_moment", 0.0, 0.0, 60.0, "N m", f"{j} passive moment (negative) at the upper threshold"),
        (f"{j}_upper_rate", 5.0, 1.5, 12.0, "1/rad", f"{j} growth rate of the passive moment above it")))
    truth_range = {**{f"{j}_{s}_moment": (8.0, 15.0) for j in JOINTS for s in ("lower", "upper")},
                   **{f"{j}_{s}_rate": (3.0, 6.0) for j in JOINTS for s in ("lower", "upper")}}
    signature = "angle"

    def joint_torque(self, model, q, qdot, a):
        out = []
        for i, j in enumerate(JOINTS):
            q1, q2 = (np.radians(v) for v in PASSIVE_THRESHOLDS_DEG[j])
            P = lambda s: model.P(f"{self.name}.{j}_{s}")   # noqa: E731
            out.append(P("lower_moment") * ca.exp(-P("lower_rate") * (q[i] - q1))
                       - P("upper_moment") * ca.exp(-P("upper_rate") * (q2 - q[i])))
        return ca.vertcat(*out)


class JointDamping(Effect):
    """Viscous joint damping, ``tau_j = -c_j qdot_j``, per joint (whole-body values)."""

    name = "joint_damping"
    description = "viscous joint damping, per joint"
    parameters = tuple((f"{j}", 0.0, 0.0, 30.0, "N m s/rad", f"{j} damping") for j in JOINTS)
    truth_range = {j: (8.0, 14.0) for j in JOINTS}
    signature = "angular_velocity"

    def joint_torque(self, model, q, qdot, a):
        return ca.vertcat(*[-model.P(f"{self.name}.{j}") * qdot[i] for i, j in enumerate(JOINTS)])


class SegmentInertia(Effect):
    """The HAT segment's centre of mass and inertia: its position along the trunk, a forward
    offset (arms held forward, trunk lean), and its radius of gyration."""

    name = "segment_inertia"
    description = "the HAT segment's centre of mass and inertia (arms forward, trunk lean)"
    parameters = (("com", 0.626, 0.5, 0.75, "1", "HAT CoM along the trunk / HAT length"),
                  ("com_forward", 0.0, -0.05, 0.15, "m", "HAT CoM offset forward of the trunk line"),
                  # a narrow band: a free gyration can shrink the HAT's inertia and with it the kinematic
                  # noise inverse dynamics amplifies into the target, a spurious "improvement"
                  ("gyration", 0.496, 0.45, 0.55, "1", "HAT radius of gyration / HAT length"))
    truth_range = {"com": (0.6, 0.65), "com_forward": (0.03, 0.05), "gyration": (0.47, 0.53)}
    defaults_from = {"com": "anthropometry.hat.com", "gyration": "anthropometry.hat.gyration"}
    signature = "acceleration"

    def overrides(self, model):
        return {"anthropometry.hat.com": model.P(f"{self.name}.com"),
                "anthropometry.hat.gyration": model.P(f"{self.name}.gyration")}

    def segments(self, model, seg):
        seg = dict(seg)
        seg["com_forward"] = (0, 0, model.P(f"{self.name}.com_forward"))
        return seg


class MuscleGeometry(Effect):
    """Per-muscle optimal fibre length (a scale) and tendon slack length (a shift), thesis 4.3.3."""

    name = "muscle_geometry"
    description = "per-muscle optimal fibre length and tendon slack length (thesis 4.3.3)"
    parameters = tuple(p for m in MUSCLES for p in (
        (f"{m}_L0_scale", 1.0, 0.7, 1.3, "1", f"{m} optimal fibre length / nominal"),
        (f"{m}_Ls_shift", 0.0, -0.03, 0.03, "m", f"{m} tendon slack length - nominal")))
    truth_range = {**{f"{m}_L0_scale": (0.8, 0.9) for m in MUSCLES},
                   **{f"{m}_Ls_shift": (0.01, 0.02) for m in MUSCLES}}
    signature = "angle"

    def overrides(self, model):
        out = {}
        for m in MUSCLES:
            out[f"{m}.L0"] = model.raw(f"{m}.L0") * model.P(f"{self.name}.{m}_L0_scale")
            out[f"{m}.Ls"] = model.raw(f"{m}.Ls") + model.P(f"{self.name}.{m}_Ls_shift")
        return out


class UnmodelledMuscle(Effect):
    """An extra hip flexor (iliopsoas) with no EMG of its own, driven by RF's activation, its
    moment arm varying with the hip angle:
    ``tau_hip += legs * strength * a_RF * (1 + slope (q_hip - q_ref))`` (per leg).

    ``strength`` is the moment at full activation at the reference angle ``q_ref`` (30 deg, the
    reference semi-squat), ``slope`` [1/rad] its relative change per radian: iliopsoas's
    flexion moment arm shrinks with hip flexion (about -0.4/rad, Blemker and Delp 2005), and a
    constant moment arm (slope 0) is the special case.
    """

    name = "unmodelled_muscle"
    description = "an additional actuator with no EMG (iliopsoas at the hip, driven by RF's channel)"
    parameters = (("strength", 0.0, 0.0, 500.0, "N m", "hip-flexion torque per leg at full RF activation"),
                  ("slope", 0.0, -0.8, 0.8, "1/rad", "relative change of that torque per radian of hip flexion"))
    truth_range = {"strength": (300.0, 400.0)}
    signature = "channel"
    driver = "RF"
    joint = "hip"
    reference_deg = 30.0

    def joint_torque(self, model, q, qdot, a):
        tau = [0, 0, 0]
        i = JOINTS.index(self.joint)
        arm = 1 + model.P(f"{self.name}.slope") * (q[i] - np.radians(self.reference_deg))
        tau[i] = model.legs * model.P(f"{self.name}.strength") * a[MUSCLES.index(self.driver)] * arm
        return ca.vertcat(*tau)


_REGISTRY: dict[str, type] = {}


def register_effect(cls, replace: bool = False):
    """Make an :class:`Effect` subclass available by its ``name`` (in YAML ``effects: [...]``)."""
    if not getattr(cls, "name", ""):
        raise ValueError("an effect needs a non-empty class attribute 'name'")
    if cls.name in _REGISTRY and not replace and _REGISTRY[cls.name] is not cls:
        raise ValueError(f"an effect named '{cls.name}' is already registered (pass replace=True)")
    _REGISTRY[cls.name] = cls
    add_effect_name(cls.name)
    return cls


def available_effects() -> list[str]:
    """Names of the registered effects."""
    return list(_REGISTRY)


def get_effect(name) -> Effect:
    """An instance of the effect ``name``; unknown names are an error naming the nearest one."""
    if isinstance(name, Effect):
        return name
    if isinstance(name, type) and issubclass(name, Effect):
        return name()
    if name not in _REGISTRY:
        raise unknown_effect_error(name)
    return _REGISTRY[name]()


def resolve_effects(effects, from_file=None) -> list[Effect]:
    """Effect instances for the names given and those a model file switches on (no duplicates)."""
    names = list(from_file or {}) + [e for e in (effects or ())]
    out, seen = [], set()
    for e in names:
        inst = get_effect(e)
        if inst.name not in seen:
            seen.add(inst.name)
            out.append(inst)
    return out


#: The effects library, in the order of its table (docs/effects.md section 2); names are an interface.
LIBRARY = (ElectromechanicalDelay, ActivationNonlinearity, ActivationDynamics, TendonCompliance, Fatigue,
           PassiveJointMoment, JointDamping, SegmentInertia, MuscleGeometry, UnmodelledMuscle)

check_library("effect", [c.name for c in LIBRARY], LIBRARY_EFFECTS)    # the config layer's names
for _cls in LIBRARY:
    register_effect(_cls)
