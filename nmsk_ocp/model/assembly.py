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

The Functions are built by the part modules (:data:`PARTS`: muscles,
skeleton, ODEs, the EMG-to-activation chain, the compliant tendon, the
sampled chain), plain functions ``build(model)`` collected in :data:`FUNCTIONS`;
a part uses the model only through the members declared in
:class:`~nmsk_ocp.model.interface.ModelInterface`. A new model Function is a
``build_<name>(model)`` in its part and an entry of that part's ``FUNCTIONS``.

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

from nmsk_ocp.base.errors import DataError
from nmsk_ocp.base.layout import DECK_LAYOUT, Layout
from nmsk_ocp.base.names import DECK, MUSCLES, N_JOINTS, N_MUSCLES
from nmsk_ocp.model import activation_series as _series
from nmsk_ocp.model import excitation_chain as _chain
from nmsk_ocp.model import muscle_functions as _muscles
from nmsk_ocp.model import ode_functions as _odes
from nmsk_ocp.model import skeleton_functions as _skeleton
from nmsk_ocp.model import tendon_functions as _tendon
from nmsk_ocp.model.activation_series import MAX_DELAY
from nmsk_ocp.model.ode_functions import ODE_CONTROLS
from nmsk_ocp.model.parameters import ModelParameters, ParameterSpec, base_specs, load_parameters
from nmsk_ocp.model.tendon_functions import DEG
from nmsk_ocp.physics.geometry import Geometry

__all__ = ["Model", "build_model", "DEG", "MAX_DELAY", "MIN_COMPLIANT_LS", "MUSCLE_MODELS"]

#: Shortest tendon slack length [m] that ``tendon_compliance`` makes compliant.
MIN_COMPLIANT_LS = 0.01
#: Selectable muscle-curve families (see ``Model.muscle_model``).
MUSCLE_MODELS = ("thesis", "degroote2016")
#: The part modules the Model is assembled from, each a set of plain functions ``f(model, ...)`` with a
#: ``FUNCTIONS`` table (Function name -> ``build(model)``).
PARTS = (_muscles, _skeleton, _odes, _chain, _tendon, _series)


def builder_table(parts) -> dict:
    """The union of the parts' ``FUNCTIONS`` tables: Function name -> ``build(model)``.

    A name offered by two parts is a ValueError naming both, never a silent override.

    Example
    -------
    >>> from nmsk_ocp.model import muscle_functions, skeleton_functions
    >>> sorted(builder_table([muscle_functions, skeleton_functions]))[:3]
    ['centre_of_mass', 'energetics', 'energy']
    """
    table, owner = {}, {}
    for part in parts:
        for name, build in part.FUNCTIONS.items():
            if name in table:
                raise ValueError(f"model function '{name}' is offered by both {owner[name]} and {part.__name__}")
            table[name], owner[name] = build, part.__name__
    return table


#: The Model's builder table: every per-sample Function by name -> ``build(model)`` (the union of
#: :data:`PARTS`' tables); ``Model.function`` looks names up here.
FUNCTIONS = builder_table(PARTS)


class Model:
    """The neuromusculoskeletal model: parameters + structure + cached Functions.

    Build it with :func:`build_model`. Attributes: ``names`` (the parameter
    names, in ``p`` order), ``p0`` (their values), ``specs`` (bounds and units),
    ``effects`` (the effect objects switched on), ``compliant`` (tendon model),
    ``activation_dynamics``.

    Its Functions come from the builder table :data:`FUNCTIONS`; the
    expressions and numbers the parts offer are members here, each the part's
    function with the model as its first argument.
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
    def curves(self) -> dict:
        """The symbolic curve parameters by name (``kPE``, ``e0``, ``gammaL``, ``Sf``, ``Flen``, ``vmax``,
        ``e0T``; docs/model.md section 2), effects' overrides applied."""
        return {k: self.P(f"curves.{k}") for k in ("kPE", "e0", "gammaL", "Sf", "Flen", "vmax", "e0T")}

    @property
    def legs(self):
        """How many legs the seven muscles and the segments stand for (symbolic, the parameter ``legs``)."""
        return self.P("legs")

    # ------------------------------------------------------------------ symbols, layouts, Functions
    def symbols(self) -> dict:
        """Fresh SX symbols of one sample by name: ``q``, ``qdot``, ``qddot`` (3,) [rad, rad/s, rad/s^2],
        ``tau`` (3,) [N m], ``a``, ``u``, ``LM`` [m], the chain's ``twitch1``, ``twitch2``, ``ad``,
        ``MF`` (7,) and ``deck`` (9,). Each call makes new symbols (the parts build Functions of them).

        Example
        -------
        >>> s = build_model("consistent").symbols()
        >>> s["q"].shape, s["deck"].shape
        ((3, 1), (9, 1))
        """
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
        """The per-sample CasADi Function ``name`` (see the module docstring); built once.

        ``name`` is looked up in the builder table :data:`FUNCTIONS`; an unknown
        one is a KeyError listing the known names.

        Example
        -------
        >>> m = build_model("consistent")
        >>> m.function("inverse_dynamics").name_in()
        ['q', 'qdot', 'qddot', 'deck', 'p']
        """
        if name not in self._fcache:
            build = FUNCTIONS.get(name)
            if build is None:
                raise KeyError(f"no model function '{name}'; available: {', '.join(self.function_names)}")
            self._fcache[name] = build(self)
        return self._fcache[name]

    @property
    def function_names(self) -> list:
        """The names of the per-sample Functions :meth:`function` builds (the keys of :data:`FUNCTIONS`), sorted."""
        return sorted(FUNCTIONS)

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

    # ------------------------------------------------------------------ what the parts offer
    # each member is the part's function, the model its first argument (docstrings there)
    musculotendon_expressions = _muscles.musculotendon_expressions
    muscle_torque_expression = _muscles.muscle_torque_expression
    joint_effect_torque = _muscles.joint_effect_torque
    joint_torque_expression = _muscles.joint_torque_expression
    skeleton = cached_property(_skeleton.skeleton_of)
    inverse_dynamics_expression = _skeleton.inverse_dynamics_expression
    forward_dynamics_expression = _skeleton.forward_dynamics_expression
    equilibrium_fibre_length = _tendon.equilibrium_fibre_length
    emg_rate = property(_chain.emg_rate)
    chain_groups = property(_chain.chain_groups)
    check_excitation_chain = _chain.check_excitation_chain
    twitch_rates = _chain.twitch_rates
    chain_lead = _chain.chain_lead
    chain_expressions = _chain.chain_expressions
    excitation_delay = _chain.excitation_delay
    chain_at_rest = _chain.chain_at_rest
    chain_response = _chain.chain_response
    activation_parameter_names = cached_property(_series.activation_parameter_names)
    activation_series = _series.activation_series_of
    activations = _series.activations
    activation_series_inverse = _series.activation_series_inverse_of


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
