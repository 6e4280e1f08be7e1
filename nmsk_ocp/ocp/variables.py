"""The variables of an optimal-control problem: their layouts and names (docs/optimal-control.md section 1).

A problem's states, controls and algebraic variables are the model's ODE
layouts (``Model.layout``), named by the one naming table of
:mod:`nmsk_ocp.base.layout`; :func:`variable_names` and :func:`algebraic_names`
read the names off them, :func:`variable_groups` the groups (``angle``,
``activation``, ...) that bounds and guesses take.
"""

from __future__ import annotations

from nmsk_ocp.base.layout import Layout


def ode_name(actuation="muscle") -> str:
    """The model ODE Function of an actuation: ``ode_excitation`` (muscles) or ``ode_torque``."""
    return "ode_torque" if actuation == "torque" else "ode_excitation"


def variable_layouts(model, actuation="muscle", tendon_dynamics="implicit") -> dict:
    """The named layouts of a problem's vectors: ``{"x": states, "u": controls, "v": algebraics}``.

    The model's (``Model.layout``) for the actuation's ODE; the algebraic
    variables (the implicit compliant tendon's fibre velocities) only with
    muscles, a compliant tendon and ``tendon_dynamics="implicit"``.
    """
    ode = ode_name(actuation)
    implicit = actuation == "muscle" and model.compliant and tendon_dynamics == "implicit"
    return {"x": model.layout(ode, "x"), "u": model.layout(ode, "u"),
            "v": model.layout(ode, "v") if implicit else Layout.of(f"{ode}.v")}


def variable_names(model, actuation="muscle"):
    """State and control names of a problem, in the order of the model's ODE (its layout's names).

    Returns ``(states, controls)``, lists of str (see the module table).

    Example
    -------
    >>> import nmsk_ocp as nm
    >>> states, controls = variable_names(nm.build_model("consistent"))
    >>> states[:4], controls[0]
    (['ankle', 'knee', 'hip', 'ankle_vel'], 'excitation_GLU')
    """
    lay = variable_layouts(model, actuation)
    return list(lay["x"].names), list(lay["u"].names)


def algebraic_names(model, actuation="muscle", tendon_dynamics="implicit"):
    """Names of a problem's algebraic variables (values at every grid point, no dynamics).

    The normalized fibre velocities ``fibre_velocity_<M>`` of the compliant
    muscles when the compliant tendon is transcribed implicitly; else none.

    Example
    -------
    >>> import nmsk_ocp as nm
    >>> algebraic_names(nm.build_model("consistent", effects=["tendon_compliance"]))[:2]
    ['fibre_velocity_GLU', 'fibre_velocity_RF']
    """
    return list(variable_layouts(model, actuation, tendon_dynamics)["v"].names)


def variable_groups(layouts) -> dict:
    """The problem's groups of variables by name (``angle``, ``activation``, ...), from its layouts."""
    g = {}
    for lay in layouts.values():
        g.update(lay.problem_groups())
    return g
