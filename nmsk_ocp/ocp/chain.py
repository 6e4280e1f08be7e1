"""The EMG-to-activation chain in an optimal-control problem (docs/optimal-control.md section 2).

With the thesis's muscle the excitation-driven problem's activation rows are the chain's states
(``twitch1_<M>``, ``twitch2_<M>``, and ``activation_dynamics_<M>``, ``fatigue_<M>`` with those effects;
``Model.chain_groups``), and the activation ``activation_<M>`` is a function of them (Lloyd's
nonlinearity, fatigue). The problem still takes the activation by name:

* by default the state Lloyd's nonlinearity reads (``twitch2``, or ``activation_dynamics``) is
  bounded to the activations' range mapped (so ``a`` is in [0, 1], [0.01, 1] with the implicit tendon,
  at every grid point), the states before it not at all (the excitation's bound keeps them in range);
* a bound on ``activation`` (or ``activation_<M>``), in activation units, bounds the chain's states
  (but ``fatigue``) through Lloyd's nonlinearity inverted: exact for the state it reads (``twitch2``, or
  ``activation_dynamics``), the same range for the states before it;
* ``set_periodic(["activation"])``, ``start_steady()`` and a guess of ``activation`` act on those states;
* the fatigued fraction starts at 0 (rested) unless bounded otherwise.

De Groote's muscle keeps ``activation_<M>`` as its state. The helpers here are what the problem, the
transcription and the initial guess call.
"""

from __future__ import annotations

import numpy as np

from nmsk_ocp.base.layout import GROUPS
from nmsk_ocp.base.names import MUSCLES
from nmsk_ocp.physics.contraction import MIN_ACTIVATION

#: Chain state groups that follow the excitation (not the fatigued fraction).
_FOLLOWING = ("twitch1", "twitch2", "activation_dynamics")


def chain_states(problem) -> dict:
    """The chain's states per muscle that an ``activation_<M>`` name stands for (empty when the
    activation is itself a state: De Groote's muscle, torque actuation)."""
    X = problem.layout("x")
    groups = [g for g in _FOLLOWING if X.get(g) is not None]
    if problem.actuation != "muscle" or not groups:
        return {}
    return {f"activation_{m}": [GROUPS[g].pattern.format(m) for g in groups] for m in MUSCLES}


def _muscle_of(name):
    for g in _FOLLOWING + ("fatigue",):
        prefix = GROUPS[g].pattern.format("")
        if name.startswith(prefix) and name[len(prefix):] in MUSCLES:
            return g, name[len(prefix):]
    return None, None


def activation_floor(problem) -> float:
    """The activations' default lower bound: 0.01 with the implicit compliant tendon, else 0."""
    return MIN_ACTIVATION if problem.implicit_tendon else 0.0


def to_chain(problem, values) -> np.ndarray:
    """Activations (7,) -> the chain's state at rest holding them (Lloyd's nonlinearity inverted at
    the problem's parameters)."""
    return problem.model.chain_at_rest(np.asarray(values, float), problem.parameters)["excitation"]


def state_bounds(problem, name, own) -> dict | None:
    """The bounds of a chain state (None for another variable): its own where given, else the
    ``activation_<M>`` bound mapped onto the chain. By default only the state Lloyd's nonlinearity
    reads (``twitch2``, or ``activation_dynamics``) has one, the activation's range, so the
    activations stay in [0, 1] at every grid point; the states before it have none (the
    excitation's bound keeps them in range, and bounds of their own would only catch the
    collocation's small overshoots and slow Ipopt down). The fatigued fraction starts at 0."""
    group, m = _muscle_of(name)
    if group is None or f"activation_{m}" not in problem.chain_states:
        return None
    free = (-np.inf, np.inf)
    if group == "fatigue":
        path = own["path"] if own["path"] is not None else free
        return {"path": path, "initial": own["initial"] if own["initial"] is not None else (0.0, 0.0),
                "final": own["final"] if own["final"] is not None else path}
    i = MUSCLES.index(m)
    names = problem.chain_states[f"activation_{m}"]
    given = problem._alias_bounds[f"activation_{m}"]
    mapped = name == names[-1] or any(v is not None for v in given.values())
    alias = problem.activation_bounds(f"activation_{m}")
    out = {}
    for key in ("path", "initial", "final"):
        if own[key] is not None:
            out[key] = own[key]
        elif not mapped:
            out[key] = own["path"] if own["path"] is not None else free
        else:
            lo, hi = alias[key]
            out[key] = (float(to_chain(problem, np.full(len(MUSCLES), lo))[i]),
                        float(to_chain(problem, np.full(len(MUSCLES), hi))[i]))
    return out


def steady_pairs(problem) -> list:
    """``(state, control)`` pairs a steady start ties at the initial time: the chain at rest under
    its initial excitation (every state but the fatigued fraction equals it), or ``a(t0) = u(t0)``."""
    pairs = []
    states = problem.chain_states
    for m in MUSCLES:
        names = states.get(f"activation_{m}", [f"activation_{m}"])
        pairs += [(n, f"excitation_{m}") for n in names if n in problem.state_names]
    return pairs


def static_values(problem, activation=0.1) -> dict:
    """The static guess's values of the muscle variables: the chain at rest with activations
    ``activation`` (its excitation the one holding it), or activations and excitations equal."""
    a = np.broadcast_to(np.asarray(activation, float), (len(MUSCLES),))
    vals = {}
    if not problem.chain_states:
        for i, m in enumerate(MUSCLES):
            vals[f"activation_{m}"] = vals[f"excitation_{m}"] = float(a[i])
        return vals
    rest = problem.model.chain_at_rest(a, problem.parameters)
    for g, v in rest.items():
        pattern = GROUPS[g].pattern if g in GROUPS else "excitation_{}"
        for i, m in enumerate(MUSCLES):
            vals[pattern.format(m)] = float(v[i])
    return vals


def guess_aliases(problem, values: dict) -> dict:
    """A guess's ``activation_<M>`` values written onto the chain's states (at rest)."""
    out = dict(values)
    for alias, names in problem.chain_states.items():
        if alias in values:
            i = MUSCLES.index(alias[len("activation_"):])
            v = np.zeros(len(MUSCLES))
            v[i] = values[alias]
            drive = float(to_chain(problem, v)[i])
            out.update({n: drive for n in names})
    return out


def chain_rows(problem) -> slice:
    """The rows of the problem's state vector that are the chain (``Model.chain_groups``)."""
    X, groups = problem.layout("x"), problem.model.chain_groups
    return X.span(groups[0], groups[-1])


def outputs(problem, x, u, p, n: int = 1):
    """``(a, u_neural)`` of the problem's state column(s) ``x`` and controls ``u``: the activations the
    muscles use and the neural excitations (CasADi, symbolic or numeric; ``n`` samples as columns)."""
    f = problem.model.function("excitation_chain")
    _, a, un = (f.map(int(n)) if n > 1 else f)(x[chain_rows(problem)], u, p)
    return a, un


def start_from_emg(problem, time, emg):
    """Fix the chain's initial states to its response to measured envelopes ``emg`` (7, N) at
    ``time`` (N,) [s] up to the problem's start: the excitation's history before ``t0`` is then
    the measured one (``Model.chain_response``, from rest at the data's first sample), not free
    (the optimizer would buy cheap transients with it) nor steady (``start_steady``).

    Example
    -------
    >>> start_from_emg(ocp, trial.time, trial.emg)           # doctest: +SKIP
    """
    time = np.asarray(time, float)
    keep = time <= problem.start + 1e-12
    if keep.sum() < 2:
        from nmsk_ocp.base.errors import DataError
        raise DataError(f"start_from_emg: the envelopes start at {time[0]:g} s, not before the horizon's start "
                        f"{problem.start:g} s")
    t = np.append(time[keep], problem.start) if time[keep][-1] < problem.start else time[keep]
    E = np.array([np.interp(t, time, e) for e in np.asarray(emg, float)])
    x = problem.model.chain_response(t, E, problem.parameters)["x"]
    for g, v in x.items():
        pattern = GROUPS[g].pattern
        for i, m in enumerate(MUSCLES):
            problem.bound(pattern.format(m), initial=float(v[i, -1]))
