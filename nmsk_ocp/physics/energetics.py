"""Muscle energetics: Umberger's model as docs/model.md section 4 states it (thesis 2.36-2.48).

Per muscle, in watts: activation-maintenance heat ``hAM``, shortening /
lengthening heat ``hSL``, contractile work rate ``Wdot`` and their sum
``Edot``. And the joint-side comparison (4.3): rectified joint power.

Example
-------
>>> from nmsk_ocp.physics.energetics import muscle_mass
>>> round(muscle_mass(L0=0.1, Fiso=1000.0), 5)   # kg
0.42388
"""

from __future__ import annotations

import casadi as ca

RHO = 1059.7      # muscle density, kg/m^3
SIGMA = 0.25e6    # specific tension, Pa
A_ST = 100.0 / 10.0   # slow-twitch shortening heat coefficient, W/kg per (L0/s)
A_FT = 153.0 / 25.0   # fast-twitch shortening heat coefficient
A_L = 4 * A_ST        # lengthening heat coefficient


def muscle_mass(L0, Fiso, rho=RHO, sigma=SIGMA):
    """Muscle mass [kg] = rho L0 Fiso / sigma (L0 [m], Fiso [N])."""
    return rho * L0 * Fiso / sigma


def umberger_rates(u, a, lM, VM, fL, fV, L0, Fiso, fFT, zeta=1.5):
    """Umberger heat and work rates [W] of one muscle (docs/model.md section 4).

    Parameters: excitation ``u`` and activation ``a`` [1], normalized fibre
    length ``lM``, fibre velocity ``VM`` [m/s] (negative shortening), the curve
    values ``fL``, ``fV``, and the muscle's ``L0`` [m], ``Fiso`` [N], ``fFT``.

    Returns ``hAM, hSL, Wdot, Edot``. ``vbar = VM / L0`` is in optimal lengths
    per second; the work rate uses the contractile force only (Decisions).
    """
    m = muscle_mass(L0, Fiso)
    hAM_coef = 128 * fFT + 25
    xi = ca.if_else(u > a, u, (u + a) / 2)
    vbar = VM / L0
    fAM = ca.if_else(lM <= 1, 1, 0.4 + 0.6 * fL)
    fSL = ca.if_else(lM <= 1, 1, fL)
    # xi^0.6 has an infinite slope at 0: fmax keeps derivatives finite at xi = 0
    # (a change of < 1e-5 W for xi below 1e-9).
    xi_pos = ca.fmax(xi, 1e-9)
    hAM = m * xi_pos**0.6 * zeta * fAM * hAM_coef
    h_short = m * xi**2 * zeta * fSL * (-A_ST * vbar * (1 - fFT) - A_FT * vbar * fFT)
    h_long = m * xi * zeta * fSL * A_L * vbar
    hSL = ca.if_else(vbar <= 0, h_short, h_long)
    Wdot = -Fiso * a * fL * fV * VM
    return hAM, hSL, Wdot, hAM + hSL + Wdot


def joint_power_rectified(tau, qdot):
    """W3IP [W], eq (4.3): ``sum_j |T_j dtheta_j/dt|`` (tau [N m], qdot [rad/s])."""
    return ca.sum1(ca.fabs(tau * qdot))
