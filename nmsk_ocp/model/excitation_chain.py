"""The EMG-to-activation chain in continuous time, for optimal control (docs/model.md section 1.5): a part
of :class:`~nmsk_ocp.model.Model`.

Where the excitation is a decision variable, the control is the normalized excitation ``e`` (the quantity
a calibrated model reads from an EMG envelope) and the dynamics are the calibration's chain
(:mod:`nmsk_ocp.model.activation_series`) in continuous time, per muscle:

* the **delay** is a shift of the control's clock, exact: the control at time ``t`` is the envelope of
  ``t - delay_c`` (``Model.excitation_delay``), so no state carries it;
* the **twitch filter** (2.2) is the continuous second-order low-pass with the discrete filter's poles:
  ``z_i = -g_i`` maps to ``s_i = fs ln(z_i) = -lambda_i`` (``fs = Model.emg_rate``), as two first-order
  lags in series with DC gain 1, ``d twitch1/dt = lambda_1 (e - twitch1)``, ``d twitch2/dt = lambda_2
  (twitch1 - twitch2)``; ``twitch2`` is the neural excitation ``u``. A pole with ``g_i >= 0`` (``z_i <= 0``)
  has no continuous counterpart: :func:`check_excitation_chain` (``Model.check_excitation_chain``)
  refuses it, naming the parameter;
* **activation dynamics** (2.3-2.4), with the ``activation_dynamics`` effect: ``d ad/dt = (u - ad) / tau``;
* **Lloyd's nonlinearity** (2.5) on ``twitch2`` (or ``ad``) gives the activation;
* **fatigue**, with the ``fatigue`` effect: ``dMF/dt = F a - R MF``, the force-producing activation
  ``a (1 - MF)``.

The discrete chain answers a sample at once (the twitch filter's direct feedthrough, the activation
dynamics' step holding its new input over the step before it); the continuous one, driven by the
envelope linear between samples, answers ``lead`` later (the difference of their first moments, at most
half a sample per pole, plus half a sample with activation dynamics). The clock shift takes it out:
``delay_c = delay - lead``, so that the calibrated sample ``k`` is the continuous chain at ``t_k``.

De Groote's muscle (``muscle_model: degroote2016``) keeps its own activation dynamics (docs/model.md
section 10) as its chain, with no delay, twitch filter or Lloyd's nonlinearity; effects acting on those
are refused for it.

Example
-------
>>> import numpy as np, nmsk_ocp as nm
>>> m = nm.build_model("consistent")
>>> m.layout("excitation_chain").names[:2], m.layout("excitation_chain").size
(('twitch1_GLU', 'twitch1_RF'), 14)
>>> round(float(m.excitation_delay()[0]), 5)           # 40 ms less the discrete chain's lead
0.03115
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from nmsk_ocp.base.errors import DataError, SolverError
from nmsk_ocp.base.layout import GROUPS
from nmsk_ocp.base.names import MUSCLES, N_MUSCLES
from nmsk_ocp.model.interface import ModelInterface
from nmsk_ocp.physics import activation as act

#: The EMG rate [Hz] the twitch filter's coefficients belong to when a model file does not say
#: (``structure.emg_rate_hz``): the thesis's common rate (docs/model.md section 7).
DEFAULT_EMG_RATE_HZ = 100.0
#: Effects that change activations over a trial (an ``activation_series`` hook) and have a continuous
#: form here: effect name -> its state group (docs/model.md section 1.5).
CONTINUOUS_EFFECTS = {"fatigue": "fatigue"}
#: Per-muscle parameters of the EMG-to-activation chain (De Groote's muscle has no use for them).
CHAIN_KEYS = ("delay", "g1", "g2", "G")


def emg_rate(model: ModelInterface) -> float:
    """The EMG sampling rate [Hz] of the twitch filter's coefficients (``structure.emg_rate_hz``, else
    :data:`DEFAULT_EMG_RATE_HZ`); ``Model.emg_rate``."""
    return float(model.emg_rate_hz or DEFAULT_EMG_RATE_HZ)


def chain_groups(model: ModelInterface) -> list:
    """The state groups of the chain (``Model.layout``): ``twitch1``, ``twitch2`` (and
    ``activation_dynamics``, ``fatigue`` with those effects); ``activations`` for De Groote's muscle."""
    if model.muscle_model == "degroote2016":
        return ["activations"]
    return ["twitch1", "twitch2"] + (["activation_dynamics"] if model.activation_dynamics else []) \
        + [CONTINUOUS_EFFECTS[e.name] for e in model.effects if e.name in CONTINUOUS_EFFECTS]


def _check_chain_effects(model: ModelInterface):
    """Every effect on the chain is carried, or a DataError names it (never a silent drop)."""
    for eff in model.effects:
        overridden = set(eff.overrides(model)) if hasattr(eff, "overrides") else set()
        on_chain = {n for n in overridden if n.split(".", 1)[-1] in CHAIN_KEYS}
        if model.muscle_model == "degroote2016" and (on_chain or hasattr(eff, "activation_series")):
            raise DataError(f"effect '{eff.name}' acts on the EMG-to-activation chain (delay, twitch filter, "
                            f"Lloyd's nonlinearity or activations over a trial), which muscle_model "
                            f"'degroote2016' does not have in optimal control (it keeps De Groote's own "
                            f"activation dynamics); use muscle_model 'thesis' or remove the effect")
        if hasattr(eff, "activation_series") and eff.name not in CONTINUOUS_EFFECTS:
            raise DataError(f"effect '{eff.name}' changes activations over a trial and has no "
                            f"continuous-time form for optimal control (known: "
                            f"{', '.join(CONTINUOUS_EFFECTS)}); remove it from the model")


def check_excitation_chain(model: ModelInterface, p=None):
    """Refuse a model optimal control cannot carry: an effect without a continuous form, or a
    twitch-filter pole ``z = -g >= 0`` missing (``g >= 0``: no continuous counterpart). DataError naming it."""
    _check_chain_effects(model)
    if model.muscle_model == "degroote2016":
        return
    v = model.effective_values(p)
    for m in MUSCLES:
        for k in ("g1", "g2"):
            g = v[f"{m}.{k}"]
            if not g < 0:
                raise DataError(f"{m}.{k} = {g:g}: the twitch filter's pole z = -{k} = {-g:g} has no "
                                f"continuous-time counterpart (s = fs ln z needs 0 < z < 1, i.e. "
                                f"-1 < {k} < 0), so optimal control refuses this model; recalibrate "
                                f"{m}.{k} within (-0.999, 0)")


# ------------------------------------------------------------------ expressions
def twitch_rates(model: ModelInterface):
    """``(lambda_1, lambda_2)`` [1/s], SX columns (7,): ``lambda_i = -fs ln(-g_i)``, the poles
    ``s_i = -lambda_i`` of the continuous twitch filter."""
    fs = model.emg_rate
    return tuple(-fs * ca.log(-model.muscle_vector(k)) for k in ("g1", "g2"))


def chain_lead(model: ModelInterface):
    """How much earlier [s] the sampled chain answers than the continuous one (SX column (7,)).

    Per pole ``z = -g``: the discrete lag's first moment is ``z / (1 - z)`` samples, the continuous
    one's ``-1 / ln z`` samples; with activation dynamics half a sample more (its exact step holds
    the new input over the step before it). 8.85 ms at 100 Hz with the default ``g1 = g2 = -0.5``.
    """
    dt = 1.0 / model.emg_rate
    lead = ca.SX.zeros(N_MUSCLES)
    for k in ("g1", "g2"):
        z = -model.muscle_vector(k)
        lead += dt * (-1 / ca.log(z) - z / (1 - z))
    if model.activation_dynamics:
        lead += dt / 2
    return lead


def chain_expressions(model: ModelInterface, xs: dict, e):
    """The chain at one time: ``(rates by group, a, u)`` from its states ``xs`` (by group) and the
    control ``e`` (the delayed excitation, 7x1): ``a`` the muscles' activation, ``u`` the neural
    excitation (the energetics' excitation)."""
    if model.muscle_model == "degroote2016":
        from nmsk_ocp.physics import degroote as dg
        # De Groote 2016 blends the rates with tanh(b (u - a)); a given smoothing width w is b = 1/w
        b = dg.SMOOTHING if model.activation_smoothing is None else 1.0 / model.activation_smoothing
        a = xs["activations"]
        return {"activations": dg.activation_derivative(a, e, model.P("activation.tau_act"),
                                                        model.P("activation.tau_deact"), b)}, a, e
    _check_chain_effects(model)
    lam1, lam2 = twitch_rates(model)
    rates = {"twitch1": lam1 * (e - xs["twitch1"]), "twitch2": lam2 * (xs["twitch1"] - xs["twitch2"])}
    u = drive = xs["twitch2"]
    if model.activation_dynamics:
        drive = xs["activation_dynamics"]
        rates["activation_dynamics"] = act.activation_derivative(
            drive, u, model.P("activation.tau_act"), model.P("activation.tau_deact"), model.activation_smoothing)
    a = act.lloyd_nonlinearity(drive, model.muscle_vector("G"))
    if "fatigue" in model.chain_groups:
        MF = xs["fatigue"]
        rates["fatigue"] = model.P("fatigue.F") * a - model.P("fatigue.R") * MF
        a = a * (1 - MF)
    return rates, a, u


def build_excitation_chain(model: ModelInterface):
    """``(x, u, p) -> (xdot, a, u_neural)``: the chain alone (``layout("excitation_chain")``)."""
    s = model.symbols()
    rates, a, u = chain_expressions(model, {g: s[GROUPS[g].symbol] for g in model.chain_groups}, s["u"])
    x = ca.vertcat(*[s[GROUPS[g].symbol] for g in model.chain_groups])
    xdot = ca.vertcat(*[rates[g] for g in model.chain_groups])
    return ca.Function("excitation_chain", [x, s["u"], model.p], [xdot, a, u], ["x", "u", "p"],
                       ["xdot", "a", "u_neural"])


# ------------------------------------------------------------------ numbers
def excitation_delay(model: ModelInterface, p=None) -> np.ndarray:
    """The control's clock shift [s] per muscle (7,): ``delay - chain_lead`` (0 for De Groote's muscle).

    The control at time ``t`` is the excitation (the EMG envelope) of time ``t - excitation_delay``.
    """
    if model.muscle_model == "degroote2016":
        return np.zeros(N_MUSCLES)
    f = model.cached(("excitation_delay",), lambda: ca.Function(
        "excitation_delay", [model.p], [model.muscle_vector("delay") - chain_lead(model)]))
    return np.array(f(model.p0 if p is None else np.asarray(p, float))).ravel()


def chain_at_rest(model: ModelInterface, a, p=None) -> dict:
    """The chain's states at rest with activations ``a`` (7,) [1], by group, and the excitation
    holding them (``"excitation"``): Lloyd's nonlinearity inverted, no fatigue."""
    a = np.broadcast_to(np.asarray(a, float), (N_MUSCLES,))
    if model.muscle_model == "degroote2016":
        return {"activations": a.copy(), "excitation": a.copy()}
    f = model.cached(("lloyd_inverse",), lambda: _lloyd_inverse_fn(model))
    drive = np.array(f(a, model.p0 if p is None else np.asarray(p, float))).ravel()
    out = {g: drive.copy() for g in model.chain_groups}
    if "fatigue" in out:
        out["fatigue"] = np.zeros(N_MUSCLES)
    out["excitation"] = drive.copy()
    return out


def _lloyd_inverse_fn(model: ModelInterface):
    a = ca.SX.sym("a", N_MUSCLES)
    return ca.Function("lloyd_inverse", [a, model.p], [act.lloyd_inverse(a, model.muscle_vector("G"))])


def chain_response(model: ModelInterface, time, emg, p=None, rtol: float = 1e-8, atol: float = 1e-10) -> dict:
    """The continuous chain driven by envelopes ``emg`` (7, N) sampled at ``time`` (N,) [s].

    The envelopes are linear between samples and held before the first and after the last (the
    calibration's rule); the control is each envelope on the shifted clock, ``e(t -
    excitation_delay)``, and the chain starts at rest under it. CVODES; a failed integration is a
    :class:`~nmsk_ocp.base.errors.SolverError`. Returns ``{"time", "excitation" (the control, 7xN),
    "x" (the states by group), "a" (activations, 7xN), "u" (neural excitations, 7xN)}``: the
    ``a`` the calibration's ``activation_series`` gives on the same samples (docs/model.md section 1.5).
    """
    check_excitation_chain(model, p)
    p = model.p0 if p is None else np.asarray(p, float)
    time, emg = np.asarray(time, float).ravel(), np.asarray(emg, float)
    d = excitation_delay(model, p)
    T = ca.MX.sym("t")
    lut = [ca.interpolant(f"emg_{m}", "linear", [time], emg[i]) for i, m in enumerate(MUSCLES)]
    e = ca.vertcat(*[lut[i](ca.fmin(ca.fmax(T - d[i], time[0]), time[-1])) for i in range(N_MUSCLES)])
    F = model.function("excitation_chain")
    nx = model.layout("excitation_chain").size
    x = ca.MX.sym("x", nx)
    dae = {"x": x, "t": T, "ode": F(x, e, p)[0]}
    integ = ca.integrator("chain_response", "cvodes", dae, float(time[0]), time[1:],
                          {"reltol": rtol, "abstol": atol, "max_num_steps": 10 ** 6})
    e_ctrl = np.array([np.interp(time - d[i], time, emg[i]) for i in range(N_MUSCLES)])
    rest = {g: e_ctrl[:, 0] for g in model.chain_groups}
    if "fatigue" in rest:
        rest["fatigue"] = np.zeros(N_MUSCLES)
    x0 = np.concatenate([rest[g] for g in model.chain_groups])
    try:
        X = np.hstack([x0[:, None], np.array(integ(x0=x0)["xf"])])
    except RuntimeError as err:
        raise SolverError(f"the EMG-to-activation chain could not be integrated over [{time[0]:g}, "
                          f"{time[-1]:g}] s: {str(err).strip().splitlines()[-1][:200]}") from None
    if not np.all(np.isfinite(X)):
        k = int(np.argmax(~np.all(np.isfinite(X), axis=0)))
        raise SolverError(f"the EMG-to-activation chain left finite values at t = {time[k]:g} s")
    _, A, U = (np.array(v) for v in F.map(time.size)(X, e_ctrl, p))
    return {"time": time, "excitation": e_ctrl, "x": model.layout("excitation_chain").split(X), "a": A, "u": U}


#: This part's per-sample Functions: name -> ``build(model)``.
FUNCTIONS = {"excitation_chain": build_excitation_chain}
