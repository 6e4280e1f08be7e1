"""Muscle contraction: Hill-type curves, rigid and compliant tendon (docs/model.md sections 2-3).

Every function builds a CasADi expression (SX or MX) from its arguments;
numbers come from calling the Functions the model builds from these same
expressions, so there is no numeric twin to drift. Normalized quantities:
``lM = LM / L0`` (fibre length), ``vM = VM / Vmax`` (fibre velocity, negative
when shortening), ``eps`` tendon strain.

Example
-------
>>> import casadi as ca
>>> from nmsk_ocp.physics.contraction import force_velocity
>>> v = ca.SX.sym("v")
>>> fv = ca.Function("fv", [v], [force_velocity(v, Sf=0.3, Flen=1.8)])
>>> float(fv(0.0))
1.0
"""

from __future__ import annotations

import casadi as ca
import numpy as np

#: Pennation is capped so that cos(alpha) >= 0.1 (OpenSim's cap; docs/model.md section 2).
MIN_COS_PENNATION = 0.1
#: Activation floor of the compliant tendon's inverted force-velocity (OpenSim's).
MIN_ACTIVATION = 0.01


def passive_force_length(lM, kPE=4.0, e0=0.6):
    """f_PE, eq (2.13) as printed (no -1 terms), linear beyond 1 + e0; 1 (normalized by Fiso).

    C1-continuous at ``lM = 1 + e0`` where both branches equal 1 with slope kPE/e0.
    """
    expo = ca.exp(kPE * (lM - 1) / e0 - kPE)
    lin = 1 + kPE / e0 * (lM - (1 + e0))
    return ca.if_else(lM <= 1 + e0, expo, lin)


def active_force_length(lM, gammaL=0.6):
    """f_L, eq (2.15): exp(-(lM - 1)^2 / gammaL); 1."""
    return ca.exp(-((lM - 1) ** 2) / gammaL)


def _fv_constants(Sf, Flen):
    c = 1 + 1 / Sf
    vstar = 10 * (Flen - 1) * (0.95 * Flen - 1) / (c * Flen)
    return c, vstar


def force_velocity(v, Sf=0.3, Flen=1.8):
    """f_V, eq (2.35): the inverted Thelen relation after John et al.; 1.

    ``v = VM / Vmax``. Continuous at -1, 0 and v*, C1 at -1 and v*, a kink at 0
    (slopes 1 + 1/Sf shortening and 2 (1 + 1/Sf) lengthening). f_V(0) = 1.
    """
    c, vstar = _fv_constants(Sf, Flen)
    b1 = (v + 1) / c
    b2 = (v + 1) / (1 - v / Sf)
    b3 = (2 * c * v * Flen + Flen - 1) / (2 * c * v + Flen - 1)
    b4 = Flen / (20 * (Flen - 1)) * (c * Flen * v / (10 * (Flen - 1)) + 18.05 * Flen - 18)
    return ca.if_else(v < -1, b1, ca.if_else(v < 0, b2, ca.if_else(v < vstar, b3, b4)))


def force_velocity_rounded(v, Sf=0.3, Flen=1.8, width=1e-3):
    """f_V with its kink at ``v = 0`` rounded over ``|v| ~ width`` (C1; docs/model.md section 3).

    ``|v|`` is replaced by ``v tanh(v / width)`` in the ``(1 + 1/Sf) |v| / 2``
    part of :func:`force_velocity`: ``f_V(0) = 1`` is kept and ``f_V`` changes
    by less than 7e-4 (width 1e-3). The implicit compliant tendon uses it: a
    Newton method cannot settle on the kink, where a held posture sits.
    """
    absv = ca.if_else(v < 0, -v, v)       # its slope at 0 matches fV's branch there (v >= 0)
    return force_velocity(v, Sf, Flen) - 0.5 * (1 + 1 / Sf) * (absv - v * ca.tanh(v / width))


def force_velocity_inverse(f, Sf=0.3, Flen=1.8):
    """The exact inverse of :func:`force_velocity`: the normalized velocity giving ``f``.

    Branch by branch (docs/model.md section 3 Decision: the compliant tendon's
    fibre velocity inverts 2.35 exactly, so it reduces to the rigid model).
    """
    c, _ = _fv_constants(Sf, Flen)
    b1 = c * f - 1
    b2 = (f - 1) / (1 + f / Sf)
    b3 = (Flen - 1) * (f - 1) / (2 * c * (Flen - f))
    b4 = (f * 20 * (Flen - 1) / Flen - 18.05 * Flen + 18) * 10 * (Flen - 1) / (c * Flen)
    return ca.if_else(f < 0, b1, ca.if_else(f < 1, b2, ca.if_else(f < 0.95 * Flen, b3, b4)))


def tendon_force_strain(eps, e0T=0.033):
    """f_T, eqs (2.21-2.28): zero when slack, exponential toe, then linear; 1 (per Fiso).

    Constants as docs/model.md section 3 rounds them: ``etoe = 0.609 e0T``,
    ``klin = 1.712 / e0T``, ``ktoe = 3``, ``Ftoe = 0.33``.
    """
    ktoe, Ftoe, etoe, klin = _tendon_constants(e0T)
    toe = Ftoe / (np.exp(ktoe) - 1) * (ca.exp(ktoe * eps / etoe) - 1)
    lin = klin * (eps - etoe) + Ftoe
    return ca.if_else(eps <= 0, 0, ca.if_else(eps <= etoe, toe, lin))


def _tendon_constants(e0T):
    """``ktoe, Ftoe, etoe, klin`` of the tendon curve (docs/model.md section 3)."""
    return 3.0, 0.33, 0.609 * e0T, 1.712 / e0T


def tendon_strain(fT, e0T=0.033):
    """The inverse of :func:`tendon_force_strain`: the strain at normalized tendon force ``fT``.

    Branch by branch (toe: a logarithm; linear part: a line); 0 for
    ``fT <= 0``, where the slack tendon's strain is not determined by its
    force (any ``eps <= 0``).
    """
    ktoe, Ftoe, etoe, klin = _tendon_constants(e0T)
    toe = etoe / ktoe * ca.log1p(ca.fmax(fT, 0) * (np.exp(ktoe) - 1) / Ftoe)
    lin = (fT - Ftoe) / klin + etoe
    return ca.if_else(fT <= 0, 0, ca.if_else(fT <= Ftoe, toe, lin))


def pennation(LM, h):
    """Pennation angle [rad] at fibre length ``LM`` [m] and muscle height ``h`` [m] (2.19).

    ``min(asin(h/LM), acos(0.1))``, continuous; 0 when h = 0.
    """
    ratio = ca.fmin(h / LM, np.sqrt(1 - MIN_COS_PENNATION**2))
    return ca.asin(ratio)


def tendon_length(LM, LMT, L0, alpha0):
    """Tendon length [m] ``LT = LMT - LM cos(alpha)`` at fibre length ``LM`` (2.19, pennation capped)."""
    return _tendon_length_at(LM, LMT, pennation(LM, L0 * ca.sin(alpha0)))


def _tendon_length_at(LM, LMT, alpha):
    return LMT - LM * ca.cos(alpha)


def fibre_length_from_tendon(LT, LMT, L0, alpha0):
    """The inverse of :func:`tendon_length` in ``LM``: the fibre length [m] at tendon length ``LT``.

    The fibre's projection on the tendon line is ``w = LMT - LT``. Below the
    pennation cap ``LM = sqrt(w^2 + h^2)``; where the cap holds (``cos(alpha)
    = MIN_COS_PENNATION``, ``w < h cos / sin`` of the capped angle)
    ``LM = w / MIN_COS_PENNATION``. Only ``w > 0`` is a fibre; ``LM >= h``
    is the range the model uses (it floors fibre lengths at the height ``h``).
    """
    h = L0 * ca.sin(alpha0)
    w = LMT - LT
    c = MIN_COS_PENNATION
    w_cap = c * h / np.sqrt(1 - c**2)
    return ca.if_else(w >= w_cap, ca.sqrt(w**2 + h**2), w / c)


def rigid_tendon_kinematics(LMT, VMT, L0, Ls, alpha0):
    """Fibre length [m], pennation [rad] and fibre velocity [m/s], rigid tendon (2.29-2.34).

    ``w = LMT - Ls`` is the fibre's projection on the tendon line; when
    ``w <= 0`` the tendon slack length exceeds the musculotendon length and the
    fibre sits at its shortest, ``LM = h`` (docs/model.md section 2 Decision).
    """
    h = L0 * ca.sin(alpha0)
    w = ca.fmax(LMT - Ls, 0)
    # Guard: h = 0 and w = 0 together would divide by zero; a fibre of zero length
    # never arises in the model's range, the tiny floor only keeps the graph finite.
    LM = ca.sqrt(w**2 + h**2 + 1e-12)
    alpha = pennation(LM, h)
    VM = ca.if_else(LMT - Ls > 0, VMT * w / LM, 0)
    return LM, alpha, VM


def _curve_values(lM, vM, curves, kink_width=None):
    fL = active_force_length(lM, curves["gammaL"])
    if kink_width is None:
        fV = force_velocity(vM, curves["Sf"], curves["Flen"])
    else:
        fV = force_velocity_rounded(vM, curves["Sf"], curves["Flen"], kink_width)
    fPE = passive_force_length(lM, curves["kPE"], curves["e0"])
    return fL, fV, fPE


def muscle_force(a, lM, vM, Fiso, curves, kink_width=None):
    """Fibre force [N], eq (2.6): ``Fiso (a fL fV + fPE)``; also the curve values.

    ``curves`` maps kPE, e0, gammaL, Sf, Flen to values or symbols.
    ``kink_width`` (optional) takes fV with its kink at 0 rounded
    (:func:`force_velocity_rounded`). Returns ``FM, fL, fV, fPE``.
    """
    fL, fV, fPE = _curve_values(lM, vM, curves, kink_width)
    return Fiso * (a * fL * fV + fPE), fL, fV, fPE


def muscle_activation(FM, lM, vM, Fiso, curves, kink_width=None):
    """The inverse of :func:`muscle_force` in the activation: ``a = (FM / Fiso - fPE) / (fL fV)``."""
    fL, fV, fPE = _curve_values(lM, vM, curves, kink_width)
    return (FM / Fiso - fPE) / (fL * fV)


def compliant_tendon_state(LM, LMT, L0, Ls, alpha0, Fiso, e0T):
    """Tendon length [m], strain, pennation [rad] and tendon force [N] at fibre length ``LM``.

    ``LT = LMT - LM cos(alpha)``, ``eps = (LT - Ls)/Ls``, ``FT = Fiso fT(eps)``.
    """
    h = L0 * ca.sin(alpha0)
    alpha = pennation(LM, h)
    LT = _tendon_length_at(LM, LMT, alpha)
    eps = (LT - Ls) / Ls
    FT = Fiso * tendon_force_strain(eps, e0T)
    return LT, eps, alpha, FT


def compliant_fibre_length(FT, LMT, L0, Ls, alpha0, Fiso, e0T):
    """The inverse of :func:`compliant_tendon_state`: the fibre length [m] at tendon force ``FT`` [N].

    Tendon strain from the force (:func:`tendon_strain`), tendon length
    ``Ls (1 + eps)``, fibre length from the pennation geometry
    (:func:`fibre_length_from_tendon`). A slack tendon (``FT <= 0``) is
    taken at its slack length.
    """
    eps = tendon_strain(FT / Fiso, e0T)
    return fibre_length_from_tendon(Ls * (1 + eps), LMT, L0, alpha0)


def compliant_fibre_velocity(LM, LMT, a, L0, Ls, alpha0, Fiso, curves, form="inverse"):
    """Fibre velocity [m/s] of the compliant tendon (docs/model.md section 3): dLM/dt.

    From the equilibrium ``Fiso fT = FM cos(alpha)`` the active fibre force is
    ``fA = fT / cos(alpha) - fPE``. ``form="inverse"`` (the default decision)
    inverts 2.35 exactly: ``VM = Vmax fV^-1(fA / (a fL))`` with ``a >= 0.01``;
    ``form="thelen"`` uses Thelen's (2.16-2.17), scaled by ``(0.25 + 0.75 a)``.
    """
    _, _, alpha, FT = compliant_tendon_state(LM, LMT, L0, Ls, alpha0, Fiso, curves["e0T"])
    lM = LM / L0
    fL = active_force_length(lM, curves["gammaL"])
    fPE = passive_force_length(lM, curves["kPE"], curves["e0"])
    fA = FT / (Fiso * ca.cos(alpha)) - fPE
    af = ca.fmax(a, MIN_ACTIVATION)
    Vmax = curves["vmax"] * L0
    Sf, Flen = curves["Sf"], curves["Flen"]
    if form == "inverse":
        return Vmax * force_velocity_inverse(fA / (af * fL), Sf, Flen)
    if form == "thelen":
        afl = af * fL
        b = ca.if_else(fA <= afl, afl + fA / Sf, (2 + 2 / Sf) * (afl * Flen - fA) / (Flen - 1))
        return (0.25 + 0.75 * af) * Vmax * (fA - afl) / b
    raise ValueError(f"compliant fibre-velocity form must be 'inverse' or 'thelen', got {form!r}")


def compliant_activation(LM, VM, LMT, L0, Ls, alpha0, Fiso, curves):
    """The inverse of :func:`compliant_fibre_velocity` (``form="inverse"``) in the activation.

    The activation whose fibre at length ``LM`` [m] moves at ``VM`` [m/s]:
    from the equilibrium the fibre force is ``FT / cos(alpha)``, and
    :func:`muscle_activation` gives ``a``. Exact where ``a >= MIN_ACTIVATION``
    (the forward form floors the activation there).
    """
    _, _, alpha, FT = compliant_tendon_state(LM, LMT, L0, Ls, alpha0, Fiso, curves["e0T"])
    return muscle_activation(FT / ca.cos(alpha), LM / L0, VM / (curves["vmax"] * L0), Fiso, curves)


def newton_inverse(name, residual, x, params, tol=1e-12, max_iter=50):
    """A checked rootfinder: ``(guess, params) -> (x, residual)`` solving ``residual(x, params) = 0``.

    ``residual`` is an SX expression of the symbols ``x`` and ``params``
    (columns). Newton's method (CasADi ``rootfinder``); the Function returns
    the residual at its answer too, so a caller checks it (a failed solve is
    not an exception inside CasADi, it is a residual above the tolerance).
    """
    g = ca.Function(f"{name}_residual", [x, params], [residual])
    rf = ca.rootfinder(name, "newton", g, {"abstol": tol, "max_iter": max_iter, "error_on_fail": False})
    x0, pm = ca.MX.sym("guess", x.sparsity()), ca.MX.sym("params", params.sparsity())
    xs = rf(x0, pm)
    return ca.Function(name, [x0, pm], [xs, g(xs, pm)], ["guess", "params"], ["x", "residual"])


def compliant_equilibrium_residual(LM, LMT, a, L0, Ls, alpha0, Fiso, curves):
    """Static equilibrium residual [N] at zero fibre velocity: tendon force minus fibre force along it.

    Its root in ``LM`` is the initial fibre length (docs/model.md section 3).
    """
    _, _, alpha, FT = compliant_tendon_state(LM, LMT, L0, Ls, alpha0, Fiso, curves["e0T"])
    lM = LM / L0
    FM, _, _, _ = muscle_force(a, lM, 0.0, Fiso, curves)
    return FT - FM * ca.cos(alpha)
