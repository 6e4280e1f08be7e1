"""The model's EMG-to-activation chain over sampled trials (docs/model.md section 1): a part of
:class:`~nmsk_ocp.model.Model`.

``activation_series`` (:func:`activation_series_of`) runs the chain (delay,
twitch filter, activation dynamics, Lloyd's nonlinearity) over ``n`` samples as
one MX Function of the envelopes and ``p``; ``activation_series_inverse``
(:func:`activation_series_inverse_of`) runs the inverse of each
step (the closed forms of :mod:`nmsk_ocp.physics.activation`) from activations back
to the delayed envelope, for the data generator.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from nmsk_ocp.base.layout import TWITCH_LAYOUT
from nmsk_ocp.base.names import MUSCLES, N_MUSCLES
from nmsk_ocp.model.interface import ModelInterface
from nmsk_ocp.physics import activation as act

#: Largest electromechanical delay the sampled chain represents, s.
MAX_DELAY = 0.2


def _twitch_step_expr(model: ModelInterface, e, st):
    """The twitch filter's new state ``(u[k], u[k-1])`` from the delayed envelope and ``(u[k-1], u[k-2])``."""
    T = TWITCH_LAYOUT
    u1, u2 = st[T.twitch], st[T.twitch_lag]
    return ca.vertcat(act.twitch_step(e, u1, u2, model.muscle_vector("g1"), model.muscle_vector("g2")), u1)


def activation_parameter_names(model: ModelInterface) -> frozenset:
    """Names of the parameters the EMG-to-activation chain depends on (exact, from the SX
    step expressions: delay, twitch, activation dynamics, Lloyd, and effects that change
    activations). Calibration uses it to evaluate the chain once when none is free."""
    e, st, uu, ap = (ca.SX.sym(k, d) for k, d in (("e", N_MUSCLES), ("st", TWITCH_LAYOUT.size),
                                                   ("uu", N_MUSCLES), ("ap", N_MUSCLES)))
    exprs = [ca.vertcat(*[ca.vertcat(*act.delay_weights(model.P(f"{m}.delay"), 0.01, 4)) for m in MUSCLES]),
             _twitch_step_expr(model, e, st),
             act.lloyd_nonlinearity(uu, model.muscle_vector("G"))]
    if model.activation_dynamics:
        exprs.append(act.activation_exact_step(ap, uu, 0.01, model.P("activation.tau_act"),
                                               model.P("activation.tau_deact")))
    allx = ca.vertcat(*exprs)
    names = {n for i, n in enumerate(model.names) if ca.depends_on(allx, model.p[i])}
    for eff in model.effects:
        if hasattr(eff, "activation_series") or hasattr(eff, "envelope"):
            names |= {s.name for s in eff.parameter_specs()}
    return frozenset(names)


def activation_series_of(model: ModelInterface, n: int, dt: float) -> ca.Function:
    """The EMG-to-activation chain over ``n`` samples at step ``dt`` [s] (MX Function).

    ``(E [7 x n], p) -> (E_delayed, U, A)``: the envelope delayed by each
    muscle's ``delay`` (linear interpolation between samples), the twitch
    filter (2.2) giving the neural excitation ``U``, Lloyd's nonlinearity
    (2.5) giving ``A``; with ``activation_dynamics`` the exact exponential
    step of (2.3-2.4) between them (docs/model.md section 1).
    """
    return model.cached(("activation_series", int(n), round(float(dt), 12)),
                       lambda: _make_activation_series(model, int(n), dt))


def _make_activation_series(model: ModelInterface, n, dt):
    taps = act.n_delay_taps(MAX_DELAY, dt)
    E_in = E = ca.MX.sym("E", N_MUSCLES, n)
    p = ca.MX.sym("p", model.p.numel())
    # corrections of the envelopes as measured (an effect's ``envelope`` hook), before the chain
    for eff in model.effects:
        if hasattr(eff, "envelope"):
            E = eff.envelope(model, E, p)
    # per-muscle delay weights (SX function of p, evaluated on the MX p)
    wexpr = ca.horzcat(*[ca.vertcat(*w) for w in zip(*[act.delay_weights(model.P(f"{m}.delay"), dt, taps)
                                                          for m in MUSCLES])])
    W = ca.Function("delay_w", [model.p], [wexpr])(p)          # 7 x taps
    Epad = ca.horzcat(ca.repmat(E[:, 0], 1, taps - 1), E)
    Ed = 0
    for m in range(taps):
        Ed += ca.repmat(W[:, m], 1, n) * Epad[:, taps - 1 - m: taps - 1 - m + n]
    # twitch filter as a mapaccum over samples; state (u[k-1], u[k-2])
    st, e = ca.SX.sym("st", TWITCH_LAYOUT.size), ca.SX.sym("e", N_MUSCLES)
    step = ca.Function("twitch_step", [st, e, model.p], [_twitch_step_expr(model, e, st)])
    S = step.mapaccum("twitch", n)(ca.vertcat(E[:, 0], E[:, 0]), Ed, p)
    U = S[TWITCH_LAYOUT.twitch, :]
    drive = U
    if model.activation_dynamics:
        ap, uu = ca.SX.sym("ap", N_MUSCLES), ca.SX.sym("uu", N_MUSCLES)
        anew = act.activation_exact_step(ap, uu, dt, model.P("activation.tau_act"),
                                         model.P("activation.tau_deact"))
        dstep = ca.Function("activation_step", [ap, uu, model.p], [anew])
        # starting from a = u[0], column k is step(a[k-1], u[k]); column 0 is a[0] = u[0]
        drive = dstep.mapaccum("activation_dyn", n)(U[:, 0], U, p)
    uu = ca.SX.sym("uu", N_MUSCLES)
    lloyd = ca.Function("lloyd", [uu, model.p], [act.lloyd_nonlinearity(uu, model.muscle_vector("G"))])
    A = lloyd.map(n)(drive, p)
    for eff in model.effects:
        if hasattr(eff, "activation_series"):
            A = eff.activation_series(model, A, E, p, dt)
    return ca.Function("activation_series", [E_in, p], [Ed, U, A], ["E", "p"], ["E_delayed", "U", "A"])


def activations(model: ModelInterface, emg, dt, p=None) -> np.ndarray:
    """Activations (7, N) from MVC-normalized envelopes ``emg`` (7, N) sampled at ``dt`` [s]."""
    emg = np.asarray(emg, float)
    F = activation_series_of(model, emg.shape[1], dt)
    return np.array(F(emg, model.p0 if p is None else p)[2])


def activation_series_inverse_of(model: ModelInterface, n: int, dt: float) -> ca.Function:
    """The inverse of :func:`activation_series_of` up to its delay, over ``n`` samples (MX Function).

    ``(A [7 x n], p) -> (E_delayed, U)``: Lloyd's nonlinearity inverted
    (:func:`~nmsk_ocp.physics.activation.lloyd_inverse`), the activation
    dynamics' exact step inverted sample by sample
    (:func:`~nmsk_ocp.physics.activation.activation_exact_step_inverse`, when the
    model has them; ``U[:, 0]`` is the first drive, as the forward chain
    starts at rest) and the twitch filter inverted
    (:func:`~nmsk_ocp.physics.activation.twitch_step_inverse`, starting at rest).
    Effects that change activations over a trial are not inverted here
    (their ``invert_activation_series``). The delay is left to the caller.
    """
    return model.cached(("activation_series_inverse", int(n), round(float(dt), 12)),
                       lambda: _make_activation_series_inverse(model, int(n), dt))


def _make_activation_series_inverse(model: ModelInterface, n, dt):
    A = ca.MX.sym("A", N_MUSCLES, n)
    p = ca.MX.sym("p", model.p.numel())
    a, u, u1, u2 = (ca.SX.sym(k, N_MUSCLES) for k in ("a", "u", "u1", "u2"))
    lloyd_inv = ca.Function("lloyd_inverse", [a, model.p], [act.lloyd_inverse(a, model.muscle_vector("G"))])
    drive = lloyd_inv.map(n)(A, p)
    U = drive
    if model.activation_dynamics and n > 1:
        step_inv = ca.Function("activation_step_inverse", [u1, a, model.p], [act.activation_exact_step_inverse(
            u1, a, dt, model.P("activation.tau_act"), model.P("activation.tau_deact"))])
        U = ca.horzcat(drive[:, 0], step_inv.map(n - 1)(drive[:, :-1], drive[:, 1:], p))
    twitch_inv = ca.Function("twitch_step_inverse", [u, u1, u2, model.p], [act.twitch_step_inverse(
        u, u1, u2, model.muscle_vector("g1"), model.muscle_vector("g2"))])
    Upad = ca.horzcat(U[:, 0], U[:, 0], U)             # u[k-1] = u[k-2] = u[0] before the start
    Ed = twitch_inv.map(n)(U, Upad[:, 1:n + 1], Upad[:, 0:n], p)
    return ca.Function("activation_series_inverse", [A, p], [Ed, U], ["A", "p"], ["E_delayed", "U"])


#: This part's per-sample Functions: none (its Functions run over ``n`` samples: ``Model.activation_series``
#: and ``Model.activation_series_inverse``, cached per ``(n, dt)``).
FUNCTIONS: dict = {}
