"""De Groote et al. (2016) muscle curves and activation dynamics (OpenSim Moco's muscle).

The ``degroote2016`` muscle model of :func:`nmsk_ocp.build_model`: the smooth
curves of De Groote, Kinney, Rao & Fregly (2016), "Evaluation of direct
collocation optimal control problem formulations for solving the muscle
redundancy problem", Ann Biomed Eng 44(10), supplement, with the corrections
OpenSim Moco makes in ``DeGrooteFregly2016Muscle`` (OpenSim 4.x,
``OpenSim/Actuators/DeGrooteFregly2016Muscle.h``):

* active force-length: a sum of three Gaussian-like curves, the constants of
  simtk.org/projects/optcntrlmuscle with ``b11`` set so that ``fL(1) = 1``
  (the supplement's denominator is squared, as Moco notes);
* passive force-length: Thelen's exponential shifted to zero at ``lM = 0.2``
  and scaled to 1 at ``lM = 1 + e0`` (so ``fPE(1) = 0.0182`` at kPE = 4,
  e0 = 0.6, docs/benchmarks.md section 1);
* force-velocity: ``d1 log(d2 v + d3 + sqrt((d2 v + d3)^2 + 1)) + d4`` with
  ``d1``, ``d4`` re-solved so the curve passes through (-1, 0) and (0, 1);
  its inverse is ``(sinh((f - d4)/d1) - d3)/d2`` (the supplement omits the
  ``-d3``);
* tendon force-length: ``c1 exp(kT (lT - c2)) - c3`` with ``c2 = 1``,
  ``c3 = 0.2`` so the force is 0 at zero strain, ``kT`` set from the strain at
  one normalized force (Moco's default 0.049);
* activation dynamics: the two time constants blended as rates by
  ``0.5 tanh(b (u - a))``, ``b = 0.1`` (Moco's default
  ``activation_dynamics_smoothing``).

Normalized quantities as in :mod:`nmsk_ocp.physics.contraction`: ``lM = LM / L0``,
``v = VM / Vmax`` (negative when shortening), all forces per ``Fiso``. Every
function builds a CasADi expression (SX or MX; numbers work too).

Example
-------
>>> import casadi as ca
>>> from nmsk_ocp import degroote as dg
>>> lm = ca.SX.sym("lm")
>>> f = ca.Function("fpe", [lm], [dg.passive_force_length(lm)])
>>> round(float(f(1.0)), 4)
0.0182
"""

from __future__ import annotations

import casadi as ca
import numpy as np

#: Active force-length constants (b1i, b2i, b3i, b4i) of the three Gaussian-like
#: terms, Moco's values (b11 adjusted so that fL(1) = 1).
FL_TERMS = (
    (0.8150671134243542, 1.055033428970575, 0.162384573599574, 0.063303448465465),
    (0.433004984392647, 0.716775413397760, -0.029947116970696, 0.200356847296188),
    (0.1, 1.0, 0.353553390593274, 0.0),
)
#: Force-velocity constants d1..d4 (Moco's, through (-1, 0) and (0, 1)).
D1, D2, D3, D4 = -0.3211346127989808, -8.149, -0.374, 0.8825327733249912
#: Tendon curve constants (Moco's: force 0 at zero strain, asymptote -c3).
C1, C2, C3 = 0.200, 1.0, 0.200
#: Normalized fibre length where the passive curve crosses zero.
MIN_NORM_FIBRE_LENGTH = 0.2
#: Activation and deactivation time constants [s] of De Groote et al. 2016.
TAU_ACT, TAU_DEACT = 0.015, 0.060
#: tanh steepness of the activation/deactivation blend (Moco's default) [1].
SMOOTHING = 0.1


def _gaussian_like(x, b1, b2, b3, b4):
    """``b1 exp(-0.5 (x - b2)^2 / (b3 + b4 x)^2)``: one term of the active curve."""
    return b1 * ca.exp(-0.5 * (x - b2) ** 2 / (b3 + b4 * x) ** 2)


def active_force_length(lM, width_scale=1.0):
    """Active force-length multiplier fL [1] (De Groote 2016 supplement; Moco).

    ``fL = sum_i b1i exp(-0.5 (x - b2i)^2 / (b3i + b4i x)^2)``, three terms
    (:data:`FL_TERMS`), with ``x = (lM - 1)/width_scale + 1`` (Moco's
    ``active_force_width_scale``, 1 in the published model). ``fL(1) = 1``
    to 1e-9; the peak is 1.0011 near ``lM = 1.014``.

    Parameters
    ----------
    lM : SX, MX or float
        Normalized fibre length ``LM / L0``.
    width_scale : float
        Horizontal stretch of the curve about ``lM = 1`` (>= 1).

    Example
    -------
    >>> round(float(active_force_length(1.0)), 6)
    1.0
    """
    x = (lM - 1.0) / width_scale + 1.0
    return sum(_gaussian_like(x, *b) for b in FL_TERMS)


def passive_force_length(lM, kPE=4.0, e0=0.6):
    """Passive force-length multiplier fPE [1] (Moco's ``calcPassiveForceMultiplier``).

    ``fPE = (exp(kPE (lM - 1)/e0) - c) / (exp(kPE) - c)``,
    ``c = exp(kPE (0.2 - 1)/e0)``: zero at ``lM = 0.2``, one at ``lM = 1 + e0``,
    ``fPE(1) = 0.0182`` at the defaults (the supplement's curve, Thelen's,
    is zero at ``lM = 1`` and negative below; Moco shifts it).

    Parameters
    ----------
    lM : SX, MX or float
        Normalized fibre length.
    kPE : float or SX
        Exponential shape factor (4).
    e0 : float or SX
        Passive strain at one normalized force (0.6).

    Example
    -------
    >>> round(float(passive_force_length(1.6)), 12)
    1.0
    """
    offset = ca.exp(kPE * (MIN_NORM_FIBRE_LENGTH - 1.0) / e0)
    return (ca.exp(kPE * (lM - 1.0) / e0) - offset) / (ca.exp(kPE) - offset)


def force_velocity(v):
    """Force-velocity multiplier fV [1] (De Groote 2016; Moco's constants).

    ``fV = d1 log(d2 v + d3 + sqrt((d2 v + d3)^2 + 1)) + d4`` (an asinh), with
    ``v = VM / Vmax``: ``fV(-1) = 0``, ``fV(0) = 1``, about 1.794 at ``v = 1``.
    Smooth everywhere (no branch, unlike the thesis's 2.35).

    Parameters
    ----------
    v : SX, MX or float
        Normalized fibre velocity, negative when shortening.

    Example
    -------
    >>> round(float(force_velocity(0.0)), 12), round(float(force_velocity(-1.0)), 12)
    (1.0, 0.0)
    """
    t = D2 * v + D3
    return D1 * ca.log(t + ca.sqrt(t**2 + 1.0)) + D4


def force_velocity_inverse(f):
    """Normalized fibre velocity giving the multiplier ``f``: the exact inverse of :func:`force_velocity`.

    ``v = (sinh((f - d4)/d1) - d3)/d2`` (Moco's ``calcForceVelocityInverseCurve``;
    the supplement omits the ``-d3``).

    Example
    -------
    >>> round(float(force_velocity_inverse(1.0)), 12)
    0.0
    """
    return (ca.sinh((f - D4) / D1) - D3) / D2


def tendon_stiffness(strain_at_one=0.049):
    """Tendon curve exponent kT [1] from the tendon strain at one normalized force.

    ``kT = log((1 + c3)/c1) / (1 + strain_at_one - c2)`` (Moco's
    ``tendon_strain_at_one_norm_force``, default 0.049; 36.57 at that value).

    Example
    -------
    >>> round(tendon_stiffness(0.049), 4)
    36.5665
    """
    return float(np.log((1.0 + C3) / C1) / (1.0 + strain_at_one - C2))


def tendon_force_length(lT, strain_at_one=0.049):
    """Normalized tendon force fT [1] at normalized tendon length ``lT = LT / Ls``.

    ``fT = c1 exp(kT (lT - c2)) - c3``: 0 at ``lT = 1``, 1 at
    ``lT = 1 + strain_at_one``, slightly negative below slack (Moco's curve).

    Example
    -------
    >>> round(float(tendon_force_length(1.049)), 12)
    1.0
    """
    return C1 * ca.exp(tendon_stiffness(strain_at_one) * (lT - C2)) - C3


def tendon_force_length_inverse(fT, strain_at_one=0.049):
    """Normalized tendon length at normalized tendon force ``fT``: the inverse of :func:`tendon_force_length`.

    Example
    -------
    >>> round(float(tendon_force_length_inverse(0.0)), 12)
    1.0
    """
    return ca.log((fT + C3) / C1) / tendon_stiffness(strain_at_one) + C2


def muscle_force(a, lM, vM, Fiso, kPE=4.0, e0=0.6):
    """Fibre force [N] ``Fiso (a fL fV + fPE)`` with the De Groote curves, and the curve values.

    Moco's ``calcFiberForce`` with zero fibre damping. Same return order as
    :func:`nmsk_ocp.physics.contraction.muscle_force`: ``FM, fL, fV, fPE``.

    Parameters
    ----------
    a : activation [1]; lM : normalized fibre length; vM : normalized fibre
        velocity; Fiso : maximum isometric force [N]; kPE, e0 : passive curve.

    Example
    -------
    >>> FM, fL, fV, fPE = muscle_force(0.5, 1.0, 0.0, 1000.0)
    >>> round(float(FM), 1)
    518.2
    """
    fL = active_force_length(lM)
    fV = force_velocity(vM)
    fPE = passive_force_length(lM, kPE, e0)
    return Fiso * (a * fL * fV + fPE), fL, fV, fPE


def activation_derivative(a, u, tau_act=TAU_ACT, tau_deact=TAU_DEACT, smoothing=SMOOTHING):
    """da/dt [1/s] of De Groote et al. 2016 (Moco's ``computeStateVariableDerivatives``).

    ``f = 0.5 tanh(b (u - a))``, ``z = 0.5 + 1.5 a``,
    ``da/dt = [(f + 0.5)/(tau_act z) + (0.5 - f) z / tau_deact] (u - a)``.

    The branch switch of Thelen's dynamics is blended on the *rates*; with
    Moco's default ``b = 0.1`` the blend is nearly even over [0, 1], so the
    effective time constant lies between the two (Moco recommends b = 10
    for the intended speeds; the benchmarks use its default, 0.1).

    Parameters
    ----------
    a, u : activation and excitation [1].
    tau_act, tau_deact : time constants [s] (0.015, 0.060).
    smoothing : tanh steepness b [1] (0.1).

    Example
    -------
    >>> round(float(activation_derivative(0.0, 1.0)), 3)
    77.063
    """
    z = 0.5 + 1.5 * a
    f = 0.5 * ca.tanh(smoothing * (u - a))
    return ((f + 0.5) / (tau_act * z) + (0.5 - f) * z / tau_deact) * (u - a)
