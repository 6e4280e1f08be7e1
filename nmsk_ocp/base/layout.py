"""Named layouts of the model's and the optimal-control problem's vectors.

A :class:`Layout` says which rows of a vector are what: the ODE states
``x = [q; qdot; a (; LM)]`` of ``ode_excitation``, its controls, the implicit
compliant tendon's algebraic variables, the deck's 9-vector, or any stack of
named blocks. (With the thesis's muscle, ``ode_excitation``'s activation rows
are the EMG-to-activation chain's states instead: ``x = [q; qdot; twitch1;
twitch2 (; activation_dynamics) (; fatigue) (; LM)]``.) Code cuts vectors through it (``x[lay.q]``, ``lay.split(x)``)
instead of by bare positions, so a change of a state vector changes one
place (docs/model.md section 0).

:data:`GROUPS` is the one naming table of the variables: for each group its
symbol in the model Functions (``q``, ``qdot``, ``a``, ``LM``, ...), its
group name in an optimal-control problem (``angle``, ``velocity``,
``activation``, ...) and the name of each member (``knee``, ``knee_vel``,
``activation_VAS``, ...). ``Model.state_names`` (labels ``q_knee``,
``a_VAS``) and the problem's variable names both come from it.

Example
-------
>>> import numpy as np
>>> lay = Layout.of("ode_excitation", "q", "qdot", "activations")
>>> lay.size, lay.q, lay.activations
(13, slice(0, 3, None), slice(6, 13, None))
>>> lay.fibre_lengths is None                # a known group this layout lacks
True
>>> lay.names[3], lay.labels[3]
('ankle_vel', 'qdot_ankle')
>>> sorted(lay.split(np.arange(13.0)))
['activations', 'q', 'qdot']
"""

from __future__ import annotations

from dataclasses import dataclass, field

from nmsk_ocp.base.names import DECK, JOINTS, MUSCLES


@dataclass(frozen=True)
class GroupSpec:
    """One row of the naming table: a group of variables of the same kind.

    ``symbol`` names the group in the model Functions (and starts the
    ``Model.state_names`` labels), ``problem_group`` in an optimal-control
    problem; ``pattern`` makes a member's variable name (``{}`` the member).
    """

    symbol: str
    problem_group: str
    pattern: str
    members: tuple


#: The naming table: group -> (model symbol, problem group, variable-name pattern, default members).
GROUPS = {
    "q": GroupSpec("q", "angle", "{}", JOINTS),
    "qdot": GroupSpec("qdot", "velocity", "{}_vel", JOINTS),
    "activations": GroupSpec("a", "activation", "activation_{}", MUSCLES),
    "fibre_lengths": GroupSpec("LM", "fibre_length", "fibre_length_{}", MUSCLES),
    # the twitch filter's state of the sampled EMG-to-activation chain: u[k-1], u[k-2]
    "twitch": GroupSpec("twitch", "twitch", "twitch_{}", MUSCLES),
    "twitch_lag": GroupSpec("twitch_lag", "twitch_lag", "twitch_lag_{}", MUSCLES),
    # the EMG-to-activation chain in continuous time (optimal control, docs/model.md section 1.5):
    # the twitch filter's two first-order lags, the activation dynamics' state, the fatigued fraction
    "twitch1": GroupSpec("twitch1", "twitch1", "twitch1_{}", MUSCLES),
    "twitch2": GroupSpec("twitch2", "twitch2", "twitch2_{}", MUSCLES),
    "activation_dynamics": GroupSpec("ad", "activation_dynamics", "activation_dynamics_{}", MUSCLES),
    "fatigue": GroupSpec("MF", "fatigue", "fatigue_{}", MUSCLES),
    "excitations": GroupSpec("u", "excitation", "excitation_{}", MUSCLES),
    "torques": GroupSpec("tau", "torque", "torque_{}", JOINTS),
    "fibre_velocities": GroupSpec("vM", "fibre_velocity", "fibre_velocity_{}", MUSCLES),
    # the deck's 9-vector (names.DECK): positions, velocities, accelerations
    "deck_position": GroupSpec("deck", "deck_position", "{}", DECK[0:3]),
    "deck_velocity": GroupSpec("deck", "deck_velocity", "{}", DECK[3:6]),
    "deck_acceleration": GroupSpec("deck", "deck_acceleration", "{}", DECK[6:9]),
}


@dataclass(frozen=True)
class Group:
    """A block of a :class:`Layout`: its name, length, members and row names."""

    name: str
    members: tuple
    names: tuple
    labels: tuple

    @property
    def size(self) -> int:
        return len(self.names)


def group(name: str, members=None) -> Group:
    """A :class:`Group` of the naming table (``members`` defaults to the table's)."""
    spec = GROUPS[name]
    members = tuple(spec.members if members is None else members)
    return Group(name, members, tuple(spec.pattern.format(m) for m in members),
                 tuple(f"{spec.symbol}_{m}" for m in members))


@dataclass(frozen=True)
class Layout:
    """Which rows of a vector are what: named, contiguous blocks in order.

    ``layout.q`` (or ``layout["q"]``, ``layout.slice("q")``) is the slice of
    a group; a group of the naming table that this layout lacks gives None
    as an attribute (``layout.fibre_lengths`` of a rigid-tendon model).
    ``layout.slice("knee")`` is a one-row slice of one variable,
    ``layout.index("knee")`` its row. ``names`` are the variable names of
    the rows (the problem's), ``labels`` the model's (``q_knee``), ``size``
    the length, ``split(v)`` a dict of the blocks of ``v`` (rows of a numpy
    array or a CasADi column).
    """

    kind: str
    groups: tuple
    _start: dict = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        start, k = {}, 0
        for g in self.groups:
            if g.name in start:
                raise ValueError(f"layout '{self.kind}': group '{g.name}' twice")
            start[g.name] = k
            k += g.size
        object.__setattr__(self, "_start", start)

    # ------------------------------------------------------------------ construction
    @classmethod
    def of(cls, kind: str, *groups) -> "Layout":
        """A layout of groups of the naming table, each a name or a (name, members) pair."""
        gs = [group(g) if isinstance(g, str) else (g if isinstance(g, Group) else group(*g)) for g in groups]
        return cls(kind, tuple(gs))

    @classmethod
    def sized(cls, kind: str, **sizes) -> "Layout":
        """A layout of unnamed blocks of given lengths, in order (``Layout.sized("p", a=3, b=1)``)."""
        gs = []
        for name, n in sizes.items():
            names = (name,) if n == 1 else tuple(f"{name}_{i}" for i in range(n))
            gs.append(Group(name, tuple(range(n)), names, names))
        return cls(kind, tuple(gs))

    def __add__(self, other: "Layout") -> "Layout":
        return Layout(f"{self.kind}+{other.kind}", self.groups + other.groups)

    # ------------------------------------------------------------------ queries
    @property
    def size(self) -> int:
        return sum(g.size for g in self.groups)

    @property
    def names(self) -> tuple:
        return tuple(n for g in self.groups for n in g.names)

    @property
    def labels(self) -> tuple:
        return tuple(n for g in self.groups for n in g.labels)

    @property
    def group_names(self) -> tuple:
        return tuple(g.name for g in self.groups)

    def get(self, name: str) -> Group | None:
        """The :class:`Group` ``name``, or None when the layout has no such group."""
        for g in self.groups:
            if g.name == name:
                return g
        return None

    def __contains__(self, name) -> bool:
        return name in self._start or name in self.names

    def index(self, name: str) -> int:
        """The row of the variable ``name`` (e.g. ``"knee"``, ``"activation_VAS"``)."""
        names = self.names
        if name not in names:
            raise KeyError(f"no variable '{name}' in layout '{self.kind}' ({', '.join(names)})")
        return names.index(name)

    def slice(self, name: str) -> slice:
        """The rows of a group (``"q"``, ``"activations"``) or of one variable (``"knee"``)."""
        if name in self._start:
            k = self._start[name]
            return slice(k, k + self.get(name).size)
        i = self.index(name) if name in self.names else None
        if i is None:
            raise KeyError(f"no group or variable '{name}' in layout '{self.kind}' "
                           f"(groups: {', '.join(self.group_names)})")
        return slice(i, i + 1)

    __getitem__ = slice

    def span(self, first: str, last: str) -> slice:
        """The rows from group or variable ``first`` to ``last``, both included."""
        a, b = self.slice(first), self.slice(last)
        return slice(a.start, b.stop)

    def __getattr__(self, name):
        if name.startswith("_") or name in ("kind", "groups"):
            raise AttributeError(name)
        start = self.__dict__.get("_start", {})
        if name in start:
            return self.slice(name)
        if name in GROUPS:
            return None
        raise AttributeError(f"layout '{self.kind}' has no group '{name}'")

    def split(self, vector) -> dict:
        """The blocks of ``vector`` (its rows) by group name."""
        return {g.name: vector[self.slice(g.name)] for g in self.groups}

    def problem_groups(self) -> dict:
        """The optimal-control problem's groups of this layout: ``{"angle": ["ankle", ...], ...}``."""
        return {GROUPS[g.name].problem_group: list(g.names) for g in self.groups if g.name in GROUPS}


#: The deck's 9-vector (names.DECK order).
DECK_LAYOUT = Layout.of("deck", "deck_position", "deck_velocity", "deck_acceleration")
#: The twitch filter's state ``(u[k-1], u[k-2])`` in the sampled EMG-to-activation chain.
TWITCH_LAYOUT = Layout.of("twitch_state", "twitch", "twitch_lag")
