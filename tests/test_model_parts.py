"""The Model is assembled by composition: part modules of plain functions ``f(model, ...)``, each with a
``FUNCTIONS`` table, whose union is the Model's builder table; a part reaches the model only through
the public members declared in :mod:`nmsk_ocp.model.interface`."""

from __future__ import annotations

import ast
import inspect

import numpy as np
import pytest

import nmsk_ocp as nm
from nmsk_ocp.model import assembly, effects, measurement_effects
from nmsk_ocp.model.interface import ModelInterface, interface_members

#: The name every part gives the model it is handed.
MODEL_ARG = "model"


def model_members_used(source: str) -> dict:
    """``{member: [line, ...]}``: the attributes of ``model`` a module's source uses.

    Counted: ``model.X`` anywhere (read, call, assignment), and ``getattr``/``hasattr``/``setattr``
    on ``model`` (a constant name is that member; any other is the placeholder ``<dynamic>``).
    A parameter annotated ``ModelInterface`` under another name counts as ``<renamed>``, so that a
    part cannot hide its use of the model behind a second name.
    """
    used = {}

    def add(name, node):
        used.setdefault(name, []).append(node.lineno)

    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id == MODEL_ARG:
            add(node.attr, node)
        elif (isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
              and node.func.id in ("getattr", "hasattr", "setattr", "delattr") and node.args
              and isinstance(node.args[0], ast.Name) and node.args[0].id == MODEL_ARG):
            key = node.args[1] if len(node.args) > 1 else None
            add(key.value if isinstance(key, ast.Constant) and isinstance(key.value, str) else "<dynamic>", node)
        elif isinstance(node, ast.arg) and node.arg != MODEL_ARG and node.annotation is not None \
                and "ModelInterface" in ast.unparse(node.annotation):
            add("<renamed>", node)
    return used


def undeclared_uses(source: str, allowed) -> list:
    """``["member (line N)", ...]``: the uses of ``model`` in ``source`` outside ``allowed``."""
    return [f"{name} (line {lines[0]})" for name, lines in sorted(model_members_used(source).items())
            if name not in allowed]


#: The modules handed a model: the parts, and the effects' hooks.
USERS = assembly.PARTS + (effects, measurement_effects)


@pytest.mark.parametrize("part", USERS, ids=lambda m: m.__name__.rsplit(".", 1)[1])
def test_parts_use_only_the_declared_interface(part):
    bad = undeclared_uses(inspect.getsource(part), set(interface_members()))
    assert not bad, (f"{part.__name__} uses members of the model that nmsk_ocp/model/interface.py does not "
                     f"declare: {', '.join(bad)}")


def test_every_declared_member_is_used():
    """The interface is what the parts use, no more: a member no part or hook uses is dropped from it."""
    used = set()
    for module in USERS:
        used |= set(model_members_used(inspect.getsource(module)))
    assert sorted(set(interface_members()) - used) == []


def test_the_interface_check_finds_a_planted_violation():
    allowed = set(interface_members())
    planted = '''
def build_thing(model: ModelInterface):
    s = model._sym()                    # a private helper
    cache = model._fcache               # the assembly's internals
    other: ModelInterface = None
    return getattr(model, "_build_" + "energy"), hasattr(model, "P"), model.P("legs"), s, cache, other

def helper(m: ModelInterface):          # the model under another name
    return m.p
'''
    assert undeclared_uses(planted, allowed) == ["<dynamic> (line 6)", "<renamed> (line 8)", "_fcache (line 4)",
                                                 "_sym (line 3)"]
    # declared members pass
    assert undeclared_uses("def f(model):\n    return model.P('legs') * model.p[0]\n", allowed) == []


def test_every_declared_member_is_public_and_on_the_model():
    model = nm.build_model("consistent")
    names = interface_members()
    assert not [n for n in names if n.startswith("_")]
    assert [n for n in names if not hasattr(model, n)] == []
    # the parts' public expressions are the model's members, not copies
    assert {"musculotendon_expressions", "forward_dynamics_expression", "chain_expressions", "symbols"} <= set(names)
    assert set(ModelInterface.__annotations__) <= set(vars(model)) | {n for n in dir(type(model))}


def test_the_builder_table_is_the_union_of_the_parts_tables():
    union = {}
    for part in assembly.PARTS:
        assert isinstance(part.FUNCTIONS, dict)
        assert not set(part.FUNCTIONS) & set(union), f"{part.__name__} repeats a name"
        union.update(part.FUNCTIONS)
    assert assembly.FUNCTIONS == union
    model = nm.build_model("consistent")
    assert model.function_names == sorted(union)
    # every builder builds the Function of its own name
    for name in ("inverse_dynamics", "muscle_torques", "ode_excitation", "excitation_chain", "rigid_fibre_length"):
        assert model.function(name).name() == name
    assert model.function("energy") is model.function("energy")            # built once


def test_each_part_is_its_package_name():
    """``nmsk_ocp.model.<part>`` is the part module itself (no function of the same name shadows it)."""
    import importlib

    import nmsk_ocp.model as package
    for part in assembly.PARTS:
        short = part.__name__.rsplit(".", 1)[1]
        assert getattr(package, short) is importlib.import_module(part.__name__), short


def test_two_parts_offering_one_name_are_refused():
    from types import SimpleNamespace

    from nmsk_ocp.model import skeleton_functions
    other = SimpleNamespace(__name__="user_part", FUNCTIONS={"energy": skeleton_functions.build_energy})
    with pytest.raises(ValueError, match="'energy' is offered by both nmsk_ocp.model.skeleton_functions and user_part"):
        assembly.builder_table([skeleton_functions, other])
    # a part with new names only joins the table
    extra = SimpleNamespace(__name__="user_part", FUNCTIONS={"energy_again": skeleton_functions.build_energy})
    assert set(assembly.builder_table([skeleton_functions, extra])) == set(skeleton_functions.FUNCTIONS) | {
        "energy_again"}


def test_an_unknown_function_lists_the_known_names():
    model = nm.build_model("consistent")
    with pytest.raises(KeyError) as err:
        model.function("inverse_dynamic")
    msg = str(err.value)
    assert "no model function 'inverse_dynamic'" in msg
    assert all(n in msg for n in assembly.FUNCTIONS)


def test_a_part_is_usable_without_the_model_class():
    """A part needs only the interface: a stand-in that forwards to a model (and records what it was
    asked for) builds the same Function, with the same numbers."""
    from nmsk_ocp.model import skeleton_functions

    model = nm.build_model("consistent")
    asked = set()

    class Forward:
        def __getattr__(self, name):
            asked.add(name)
            return getattr(model, name)

    f = skeleton_functions.build_inverse_dynamics(Forward())
    q, qd, qdd, deck = np.radians([[20.0], [-40.0], [30.0]]), np.zeros((3, 1)), np.ones((3, 1)), np.zeros((9, 1))
    np.testing.assert_array_equal(np.array(f(q, qd, qdd, deck, model.p0)),
                                  np.array(model.function("inverse_dynamics")(q, qd, qdd, deck, model.p0)))
    assert asked and asked <= set(interface_members())
