"""EMG to activation (docs/model.md section 1; thesis eqs 2.2-2.5).

The chain on sampled data is: the envelope ``e`` delayed by the
electromechanical delay, the recursive twitch filter (2.2) giving the neural
excitation ``u``, Lloyd's nonlinearity (2.5) giving the activation ``a``.
The recursive parts are written as one-step expressions; the model runs them
over a trial with CasADi's ``mapaccum``, so the same expression serves
simulation, calibration Jacobians and generated C.

Example
-------
>>> import casadi as ca
>>> from nmsk_ocp.physics.activation import lloyd_nonlinearity
>>> u = ca.SX.sym("u")
>>> f = ca.Function("a", [u], [lloyd_nonlinearity(u, -1.0)])
>>> round(float(f(0.5)), 4)
0.6225
"""

from __future__ import annotations

import casadi as ca
import numpy as np

#: Below this |G| Lloyd's nonlinearity is evaluated by its Taylor series (a -> u as G -> 0).
_G_SMALL = 1e-4


def twitch_coefficients(g1, g2):
    """alpha, beta1, beta2 of the twitch filter (2.2) from its pole coefficients.

    ``beta1 = g1 + g2``, ``beta2 = g1 g2``, ``alpha = 1 + beta1 + beta2`` (unit DC gain).
    """
    beta1 = g1 + g2
    beta2 = g1 * g2
    return 1 + beta1 + beta2, beta1, beta2


def twitch_step(e, u1, u2, g1, g2):
    """One step of the twitch filter (2.2): ``u[k] = alpha e[k-d] - beta1 u[k-1] - beta2 u[k-2]``.

    ``e`` is the already delayed envelope sample, ``u1 = u[k-1]``, ``u2 = u[k-2]``.
    """
    alpha, beta1, beta2 = twitch_coefficients(g1, g2)
    return alpha * e - beta1 * u1 - beta2 * u2


def twitch_step_inverse(u, u1, u2, g1, g2):
    """The inverse of :func:`twitch_step`: the delayed envelope sample giving ``u[k] = u``.

    ``e = (u + beta1 u1 + beta2 u2) / alpha`` (closed form; ``u1 = u[k-1]``, ``u2 = u[k-2]``).
    """
    alpha, beta1, beta2 = twitch_coefficients(g1, g2)
    return (u + beta1 * u1 + beta2 * u2) / alpha


def lloyd_nonlinearity(u, G):
    """Activation from excitation, eq (2.5): ``(exp(G u) - 1) / (exp(G) - 1)``; ``a = u`` at G = 0.

    ``G`` in [-3, 0). Near G = 0 a second-order Taylor expansion in G keeps the
    expression finite and smooth, so G can be a calibrated parameter.
    """
    exact = (ca.exp(G * u) - 1) / (ca.exp(G) - 1 + ca.if_else(ca.fabs(G) < _G_SMALL, 1, 0))
    # (e^{Gu}-1)/(e^G-1) = u (1 + G(u-1)/2 + G^2 (u-1)(2u-1)/12 + O(G^3))
    series = u * (1 + G * (u - 1) / 2 + G**2 * (u - 1) * (2 * u - 1) / 12)
    return ca.if_else(ca.fabs(G) < _G_SMALL, series, exact)


def lloyd_inverse(a, G):
    """The inverse of :func:`lloyd_nonlinearity`: ``u = log(1 + a (exp(G) - 1)) / G``; ``u = a`` at G = 0.

    Near G = 0 (``|G| < _G_SMALL``, as the forward form) the second-order
    inverse series ``u = a (1 - G (a - 1)/2 + G^2 (a - 1)(2a - 1)/6)``.
    """
    small = ca.fabs(G) < _G_SMALL
    exact = ca.log1p(a * ca.expm1(G)) / (G + ca.if_else(small, 1, 0))
    series = a * (1 - G * (a - 1) / 2 + G**2 * (a - 1) * (2 * a - 1) / 6)
    return ca.if_else(small, series, exact)


def activation_time_constant(a, u, tau_act=0.010, tau_deact=0.040):
    """tau [s] of the activation dynamics (2.3-2.4), unsmoothed (the simulation reference)."""
    return ca.if_else(u > a, tau_act * (0.5 + 1.5 * a), tau_deact / (0.5 + 1.5 * a))


def activation_time_constant_smooth(a, u, tau_act=0.010, tau_deact=0.040, width=0.01):
    """tau [s] with the branch switch blended by ``0.5 (1 + tanh((u - a)/width))``.

    docs/model.md section 1 Decision: a smoothed switch for gradient-based
    optimization; ``width`` (excitation units) is the blend's half-width.
    """
    s = 0.5 * (1 + ca.tanh((u - a) / width))
    return s * tau_act * (0.5 + 1.5 * a) + (1 - s) * tau_deact / (0.5 + 1.5 * a)


def activation_derivative(a, u, tau_act=0.010, tau_deact=0.040, smooth_width=None):
    """da/dt [1/s] = (u - a) / tau(a, u), eqs (2.3-2.4)."""
    if smooth_width is None:
        tau = activation_time_constant(a, u, tau_act, tau_deact)
    else:
        tau = activation_time_constant_smooth(a, u, tau_act, tau_deact, smooth_width)
    return (u - a) / tau


def activation_exact_step(a_prev, u, dt, tau_act=0.010, tau_deact=0.040):
    """Activation after one sample step ``dt`` [s], docs/model.md section 1 Decision.

    The exact exponential step with the new input held over the step and tau
    (branch and value) taken at the step's start:
    ``a[k] = u[k] + (a[k-1] - u[k]) exp(-dt / tau(a[k-1], u[k]))``.
    """
    tau = activation_time_constant(a_prev, u, tau_act, tau_deact)
    return u + (a_prev - u) * ca.exp(-dt / tau)


def activation_exact_step_inverse(a_prev, a, dt, tau_act=0.010, tau_deact=0.040):
    """The inverse of :func:`activation_exact_step`: the excitation taking ``a_prev`` to ``a`` in ``dt``.

    ``u = (a - a_prev E) / (1 - E)``, ``E = exp(-dt / tau)``. The branch of tau
    is the forward step's: ``u > a_prev`` exactly when ``a > a_prev`` (``a``
    lies between ``a_prev`` and ``u``), so tau is taken at ``(a_prev, a)``.
    """
    E = ca.exp(-dt / activation_time_constant(a_prev, a, tau_act, tau_deact))
    return (a - a_prev * E) / (1 - E)


def delay_weights(delay, dt, n_taps):
    """Weights of a fractional delay by linear interpolation between samples.

    ``e_d[k] = sum_m w_m e[k - m]`` with ``w_m = max(0, 1 - |m - delay/dt|)``,
    m = 0..n_taps-1: exactly ``e[k - d]`` when the delay is a whole number of
    samples, linear between samples otherwise, and differentiable in
    ``delay`` between whole samples (so the delay can be calibrated).
    """
    s = ca.fmin(ca.fmax(delay / dt, 0), n_taps - 1)
    return [ca.fmax(0, 1 - ca.fabs(m - s)) for m in range(n_taps)]


def n_delay_taps(max_delay, dt):
    """Taps needed to represent delays up to ``max_delay`` [s] at step ``dt`` [s]."""
    return int(np.ceil(max_delay / dt - 1e-9)) + 2
