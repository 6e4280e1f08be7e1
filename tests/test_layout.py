"""Named layouts: the model's ODE vectors, the problem's variables and the deck's 9-vector are
cut by name, and both naming schemes (model labels, problem names) come from one table."""

import dataclasses

import casadi as ca
import numpy as np
import pytest

import nmsk_ocp as nm
from nmsk_ocp.base.layout import DECK_LAYOUT, GROUPS, Layout
from nmsk_ocp.base.names import DECK, JOINTS, MUSCLES
from nmsk_ocp.ocp import OptimalControlProblem, goals, variable_names


@pytest.fixture(scope="module")
def compliant():
    return nm.build_model("consistent", effects=["tendon_compliance"])


def test_ode_excitation_layout(compliant):
    lay = compliant.layout("ode_excitation")
    assert (lay.q, lay.qdot, lay.twitch1, lay.twitch2, lay.fibre_lengths) == (
        slice(0, 3), slice(3, 6), slice(6, 13), slice(13, 20), slice(20, 27))
    assert lay.size == 27 and lay.twitch is None and lay.activations is None
    assert lay["twitch2"] == lay.slice("twitch2") == lay.twitch2
    assert lay.slice("knee") == slice(1, 2) and lay.index("fibre_length_SOL") == 26
    assert lay.index("twitch1_GLU") == 6 and lay.index("twitch2_SOL") == 19
    x = np.arange(27.0)
    parts = lay.split(x)
    assert list(parts) == ["q", "qdot", "twitch1", "twitch2", "fibre_lengths"]
    np.testing.assert_array_equal(parts["fibre_lengths"], x[20:27])
    # the chain alone, and its states with the effects that add some; De Groote's muscle keeps a
    chain = nm.build_model("consistent", effects=["activation_dynamics", "fatigue"]).layout("excitation_chain")
    assert chain.group_names == ("twitch1", "twitch2", "activation_dynamics", "fatigue")
    assert chain.names[14] == "activation_dynamics_GLU" and chain.labels[21] == "MF_GLU"
    dg = nm.build_model("consistent", muscle_model="degroote2016").layout("ode_excitation")
    assert dg.activations == slice(6, 13) and dg.twitch1 is None
    with pytest.raises(dataclasses.FrozenInstanceError):
        lay.kind = "other"
    with pytest.raises(AttributeError):
        lay.no_such_group


def test_rigid_layouts_and_controls():
    m = nm.build_model("consistent")
    assert m.layout("ode_excitation").fibre_lengths is None
    assert m.layout("ode_activation").size == 6
    assert m.layout("ode_torque", "u").names == tuple(f"torque_{j}" for j in JOINTS)
    assert m.layout("ode_excitation", "v").size == 0


def test_state_names_and_problem_names_come_from_the_layout(compliant):
    lay = compliant.layout("ode_excitation")
    assert compliant.state_names["ode_excitation"] == list(lay.labels)
    assert compliant.state_names["ode_excitation"][6] == "twitch1_GLU"
    states, controls = variable_names(compliant)
    assert states == list(lay.names) and controls == list(compliant.layout("ode_excitation", "u").names)
    ocp = OptimalControlProblem(compliant, duration=0.2, goals=[goals.Effort()])
    assert ocp.algebraic_names == [f"fibre_velocity_{m}" for m in compliant.compliant_muscles]
    assert ocp.layout("z").size == ocp.point_layout.size == len(states) + len(controls) + len(ocp.algebraic_names)
    assert ocp.groups["fibre_length"] == [GROUPS["fibre_lengths"].pattern.format(m) for m in MUSCLES]


def test_layouts_cut_casadi_columns(compliant):
    x = ca.SX.sym("x", 27)
    lay = compliant.layout("ode_excitation")
    assert ca.is_equal(x[lay.twitch1][0], x[6])
    d = ca.SX.sym("d", 9)
    assert ca.is_equal(d[DECK_LAYOUT.span("platform_x_vel", "platform_y_vel")][1], d[4])
    assert DECK_LAYOUT.names == DECK


def test_sized_layout_and_concatenation():
    L = Layout.sized("prm", ua=2, t0=1)
    assert L.ua == slice(0, 2) and L.t0 == slice(2, 3) and L.names == ("ua_0", "ua_1", "t0")
    both = Layout.of("x", "q") + Layout.of("u", "torques")
    assert both.torques == slice(3, 6) and both.kind == "x+u"
