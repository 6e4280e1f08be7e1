"""Trajectories: a time base and named columns in SI units (docs/data-formats.md section 9).

A :class:`Trajectory` is what every part of the package that produces or reads a motion over
time holds: a forward simulation (:class:`~nmsk_ocp.model.forward_simulation.SimulationResult`),
an optimal-control solution (:class:`~nmsk_ocp.ocp.result.Result`), a trial
(:meth:`~nmsk_ocp.trials.trial.Trial.to_trajectory`) and a trial prepared for calibration
(:meth:`~nmsk_ocp.estimation.calibration_setup.CalibrationTrial.to_trajectory`). One name means one
quantity in one unit everywhere:

=====================================  =========  ==============================================
column                                 unit       meaning
=====================================  =========  ==============================================
``time``                               s          the time base (not a column)
``ankle``, ``knee``, ``hip``           rad        relative joint angles (docs/model.md section 0)
``<joint>_vel``, ``<joint>_acc``       rad/s,     joint angular velocities, accelerations
                                       rad/s^2
``platform_x``, ``platform_y``         m          deck surge, heave (names.DECK)
``platform_pitch``                     rad        deck pitch
``platform_*_vel``, ``platform_*_acc`` m/s, ...   the deck's velocities and accelerations
``activation_<M>``, ``excitation_<M>``  1         muscle activation, excitation
``emg_<M>``                            1          MVC-normalized EMG envelope
``fibre_length_<M>``                   m          fibre length
``joint_torque_<joint>``               N m        net joint torque (applied, or measured)
``torque_<joint>``                     N m        the joint-torque control of a torque-driven OCP
``muscle_force_<M>``                   N          tendon force of one leg's muscle
``metabolic_power``, ``energy_rate_``  W          metabolic power (whole body, one muscle)
``kinetic_energy``, ``potential_...``  J          mechanical energy of the skeleton
=====================================  =========  ==============================================

(:func:`unit_of` gives the unit of any name; other names are extras with the unit they were given.)
The deck is the nine ``names.DECK`` columns; a deck motion (an object with ``evaluate(t)``, i.e. a
:class:`~nmsk_ocp.deck.DeckMotion`) may be given instead and is then sampled on the time base.

Files: :meth:`Trajectory.write_sto` writes an OpenSim Storage file (radians and SI, ``inDegrees=no``,
as OpenSim Moco writes its trajectories; or degrees for the angular columns with
``in_degrees=True``) and :meth:`Trajectory.read_sto` reads one back, both through
:mod:`nmsk_ocp.trials.storage`; every value is written with Python's float repr, so radians read
back bit for bit.

Example
-------
>>> import numpy as np
>>> tr = Trajectory(np.linspace(0.0, 1.0, 11), {"knee": np.full(11, -0.7)})
>>> float(tr["knee"][0]), tr.unit("knee")
(-0.7, 'rad')
>>> round(float(tr.column("knee", "deg")[0]), 6)
-40.107046
"""

from __future__ import annotations

import os
from collections.abc import Mapping

import numpy as np

from nmsk_ocp.base.errors import DataError
from nmsk_ocp.base.names import DECK, JOINTS, MUSCLES

#: Unit of a name by its prefix (longest first) when it is not an exact name below.
_PREFIX_UNITS = (("joint_torque_", "N m"), ("torque_", "N m"), ("muscle_force_", "N"), ("energy_rate_", "W"),
                 ("fibre_length_", "m"), ("fibre_velocity_", "1"), ("activation_dynamics_", "1"),
                 ("activation_", "1"), ("excitation_", "1"), ("emg_", "1"), ("twitch1_", "1"),
                 ("twitch2_", "1"), ("fatigue_", "1"))
#: Units of exact names: the joints and the deck (with their derivatives), energies, the head.
UNITS = {"time": "s", "metabolic_power": "W", "kinetic_energy": "J", "potential_energy": "J",
         "head_x": "m", "head_y": "m", "head_vx": "m/s", "head_vy": "m/s", "head_ax": "m/s^2", "head_ay": "m/s^2"}
for _name, _base in [(j, "rad") for j in JOINTS + ("platform_pitch",)] + [("platform_x", "m"), ("platform_y", "m")]:
    UNITS.update({_name: _base, f"{_name}_vel": f"{_base}/s", f"{_name}_acc": f"{_base}/s^2"})
del _name, _base
#: Conversion factors from the SI unit of a column to the other units it can be read in.
CONVERSIONS = {("rad", "deg"): np.degrees(1.0), ("rad/s", "deg/s"): np.degrees(1.0),
               ("rad/s^2", "deg/s^2"): np.degrees(1.0), ("m", "mm"): 1e3, ("s", "ms"): 1e3}
#: Units written in degrees by ``write_sto(in_degrees=True)``.
ANGULAR_UNITS = ("rad", "rad/s", "rad/s^2")


def unit_of(name: str, default: str = "") -> str:
    """The SI unit of a trajectory column by its name (``default`` for a name the table does not know).

    Example
    -------
    >>> unit_of("knee_vel"), unit_of("platform_y_acc"), unit_of("muscle_force_VAS"), unit_of("x", "1")
    ('rad/s', 'm/s^2', 'N', '1')
    """
    if name in UNITS:
        return UNITS[name]
    return next((u for p, u in _PREFIX_UNITS if name.startswith(p)), default)


class Trajectory:
    """A time base and named columns (SI units, angles in rad), with the deck as its names.DECK columns.

    Parameters
    ----------
    time : array (N,)
        s, strictly increasing.
    columns : mapping name -> array (N,)
        The states, controls and outputs by name (see the module's table), SI.
    units : mapping name -> str, optional
        Units of columns the table does not know (extras), or to state a known one (it must agree).
    deck : DeckMotion or array (9, N), optional
        The deck: a motion (sampled at ``time``) or its samples in names.DECK order; added as the
        nine deck columns (columns already given win).
    name : str
        Label for reports and the .sto header.

    Example
    -------
    >>> t = np.arange(3) * 0.5
    >>> tr = Trajectory(t, {"knee": np.radians([-40.0, -41.0, -42.0])}, deck=np.zeros((9, 3)))
    >>> tr.names[:2], tr.deck.shape
    (('knee', 'platform_x'), (9, 3))
    """

    def __init__(self, time, columns: Mapping | None = None, units: Mapping | None = None, deck=None,
                 name: str = "trajectory"):
        self.time = np.asarray(time, dtype=float)
        self.name = name
        where = f"trajectory '{name}'"
        if self.time.ndim != 1 or self.time.size < 1:
            raise DataError(f"{where}: time must be a 1-D array of at least one sample, got shape {self.time.shape}")
        if self.time.size > 1 and not np.all(np.diff(self.time) > 0):
            i = int(np.flatnonzero(np.diff(self.time) <= 0)[0]) + 1
            raise DataError(f"{where}: time does not increase at sample {i} ({self.time[i]:g} s)")
        self._columns: dict = {}
        self._units: dict = {}
        for key, values in dict(columns or {}).items():
            self.set(key, values, (units or {}).get(key))
        if deck is not None:
            samples = deck.evaluate(self.time) if hasattr(deck, "evaluate") else np.asarray(deck, float)
            if samples.shape != (len(DECK), self.time.size):
                raise DataError(f"{where}: the deck samples must have shape ({len(DECK)}, {self.time.size}) in "
                                f"names.DECK order, got {samples.shape}")
            for key, values in zip(DECK, samples):
                if key not in self._columns:
                    self.set(key, values)
        #: the deck motion the deck columns were sampled from (None when given as samples)
        self.deck_motion = deck if hasattr(deck, "evaluate") else None

    # ------------------------------------------------------------------ columns
    def set(self, key: str, values, unit: str | None = None) -> None:
        """Add or replace the column ``key`` (N values, SI; ``unit`` for a name the table does not know).

        Example
        -------
        >>> tr.set("hip", np.radians([30.0, 31.0, 32.0]))         # doctest: +SKIP
        """
        where = f"trajectory '{self.name}'"
        if not isinstance(key, str) or not key or key == "time" or any(c.isspace() for c in key):
            raise DataError(f"{where}: column name {key!r} must be a non-empty name without spaces, not 'time'")
        v = np.asarray(values, dtype=float)
        if v.shape != self.time.shape:
            raise DataError(f"{where}: column '{key}' has shape {v.shape}, time has {self.time.shape}")
        known = unit_of(key)
        if unit is not None and known and unit != known:
            raise DataError(f"{where}: column '{key}' is in {known}; got unit {unit!r} (give SI values)")
        self._columns[key] = v
        self._units[key] = known or (unit or "")

    @property
    def names(self) -> tuple:
        """The column names, in order (``time`` not included)."""
        return tuple(self._columns)

    def __contains__(self, key) -> bool:
        return key in self._columns

    def __getitem__(self, key: str) -> np.ndarray:
        """The column ``key`` (SI), e.g. ``trajectory["knee"]`` [rad]."""
        if key == "time":
            return self.time
        if key not in self._columns:
            from nmsk_ocp.config.keys import nearest_hint
            raise DataError(f"no column '{key}' in trajectory '{self.name}'{nearest_hint(key, list(self._columns))}")
        return self._columns[key]

    def unit(self, key: str) -> str:
        """The unit of column ``key`` (SI; '' for an extra given without one)."""
        if key == "time":
            return "s"
        self[key]                      # an unknown name is a DataError naming the nearest one
        return self._units.get(key) or unit_of(key)

    def column(self, key: str, unit: str | None = None) -> np.ndarray:
        """The column ``key`` in its SI unit, or converted to ``unit`` (``deg``, ``deg/s``, ``deg/s^2``, ``mm``).

        Example
        -------
        >>> tr.column("knee", "deg")                               # doctest: +SKIP
        array([-40., -41., -42.])
        """
        v, own = self[key], self.unit(key)
        if unit is None or unit == own:
            return v
        if (own, unit) not in CONVERSIONS:
            raise DataError(f"column '{key}' is in {own or 'no unit'}; it cannot be read in {unit!r}")
        return v * CONVERSIONS[own, unit]

    def as_dict(self) -> dict:
        """The columns as a new dict name -> array (SI); the arrays are the trajectory's own."""
        return dict(self._columns)

    @property
    def trajectories(self) -> dict:
        """The columns by name (SI), the trajectory's own dict (an optimal-control Result's
        ``trajectories``; add columns with :meth:`set`, which checks their length)."""
        return self._columns

    def rows(self, keys) -> np.ndarray:
        """The columns ``keys`` stacked as rows, shape (len(keys), N).

        Example
        -------
        >>> tr.rows(["ankle", "knee", "hip"]).shape                # doctest: +SKIP
        (3, 3)
        """
        return np.array([self[k] for k in keys], dtype=float).reshape(len(keys), self.time.size)

    def has(self, keys) -> bool:
        """Whether every column of ``keys`` is present."""
        return all(k in self._columns for k in keys)

    @property
    def q(self) -> np.ndarray:
        """Joint angles (3, N) [rad], names.JOINTS order."""
        return self.rows(JOINTS)

    @property
    def qdot(self) -> np.ndarray:
        """Joint angular velocities (3, N) [rad/s]."""
        return self.rows([f"{j}_vel" for j in JOINTS])

    @property
    def deck(self) -> np.ndarray:
        """The deck's nine columns (9, N) in names.DECK order [m, rad and their rates]."""
        return self.rows(DECK)

    @property
    def platform(self) -> np.ndarray:
        """The deck's surge, heave [m] and pitch [rad], (3, N)."""
        return self.rows(DECK[:3])

    def muscle_rows(self, prefix: str) -> np.ndarray | None:
        """The seven ``<prefix>_<M>`` columns (7, N) in names.MUSCLES order, or None when absent."""
        keys = [f"{prefix}_{m}" for m in MUSCLES]
        return self.rows(keys) if self.has(keys) else None

    # ------------------------------------------------------------------ time
    def _like(self, time, columns) -> "Trajectory":
        """A plain Trajectory with this one's units and name on a new time base."""
        return Trajectory(time, columns, units=self._units, name=self.name)

    def slice(self, t0: float, t1: float) -> "Trajectory":
        """The samples with ``t0 <= time <= t1`` [s] (bounds inclusive to 1e-9 s), a new Trajectory.

        Example
        -------
        >>> tr.slice(0.5, 1.0).time                                # doctest: +SKIP
        array([0.5, 1. ])
        """
        keep = (self.time >= t0 - 1e-9) & (self.time <= t1 + 1e-9)
        if not keep.any():
            raise DataError(f"trajectory '{self.name}': no sample in [{t0:g}, {t1:g}] s; it spans "
                            f"[{self.time[0]:g}, {self.time[-1]:g}] s")
        return self._like(self.time[keep], {k: v[keep] for k, v in self._columns.items()})

    def resample(self, time, kind: str = "cubic") -> "Trajectory":
        """The trajectory at the times ``time`` [s] inside its span, by a ``cubic`` spline through the
        samples (not-a-knot; linear below four samples) or ``linear`` interpolation; never extrapolated.

        Example
        -------
        >>> tr.resample(np.linspace(0.0, 1.0, 5), kind="linear")["knee"].size   # doctest: +SKIP
        5
        """
        time = np.asarray(time, dtype=float)
        tol = 1e-9 * max(1.0, abs(self.time[-1]))
        if time.size and (time.min() < self.time[0] - tol or time.max() > self.time[-1] + tol):
            raise DataError(f"trajectory '{self.name}' spans [{self.time[0]:g}, {self.time[-1]:g}] s; "
                            f"cannot resample onto [{time.min():g}, {time.max():g}] s (no extrapolation)")
        time_in = np.clip(time, self.time[0], self.time[-1])
        if kind == "linear" or self.time.size < 4:
            cols = {k: np.interp(time_in, self.time, v) for k, v in self._columns.items()}
        elif kind == "cubic":
            from scipy.interpolate import make_interp_spline
            if self._columns:
                spline = make_interp_spline(self.time, np.array(list(self._columns.values())).T, k=3)
                cols = dict(zip(self._columns, spline(time_in).T))
            else:
                cols = {}
        else:
            raise DataError(f"resample kind must be 'cubic' or 'linear', got {kind!r}")
        return self._like(time, cols)

    # ------------------------------------------------------------------ files
    def write_sto(self, path: str | os.PathLike, names=None, in_degrees: bool = False) -> str:
        """Write the time and the columns ``names`` (default all) as an OpenSim Storage file.

        ``in_degrees=False`` (default) writes SI with ``inDegrees=no``, the form OpenSim Moco
        writes, and :meth:`read_sto` reads back the same doubles; ``in_degrees=True`` writes the
        angular columns (rad, rad/s, rad/s^2) in degrees with ``inDegrees=yes``. Returns the path.

        Example
        -------
        >>> tr.write_sto("/tmp/motion.sto")                        # doctest: +SKIP
        '/tmp/motion.sto'
        """
        from .storage import write_storage
        path = os.fspath(path)
        keys = self.names if names is None else tuple(names)
        cols = {k: (np.degrees(self[k]) if in_degrees and self.unit(k) in ANGULAR_UNITS else self[k]) for k in keys}
        folder = os.path.dirname(os.path.abspath(path))
        os.makedirs(folder, exist_ok=True)
        write_storage(path, self.time, cols, in_degrees=in_degrees, name=self.name)
        return path

    @classmethod
    def read_sto(cls, path: str | os.PathLike, in_degrees: bool | None = None, units: Mapping | None = None,
                 name: str | None = None) -> "Trajectory":
        """Read an OpenSim Storage file (``.sto``/``.mot``) as a Trajectory, angular columns to rad.

        ``in_degrees`` overrides the header's ``inDegrees`` (required when it has none); with
        degrees, the columns whose name is angular (:func:`unit_of`: joints, deck pitch and their
        rates) are converted to rad. ``units`` names the units of extra columns. The name is the
        header's, else the file's stem.

        Example
        -------
        >>> Trajectory.read_sto("/tmp/motion.sto")["knee"]         # doctest: +SKIP
        """
        from .storage import read_storage
        where = os.fspath(path)
        header, labels, data = read_storage(where)
        if not labels or labels[0] != "time":
            raise DataError(f"{where}: the first column must be 'time', got {labels[:1]}")
        degrees = header.get("inDegrees") if in_degrees is None else in_degrees
        if degrees is None:
            raise DataError(f"{where}: the header has no inDegrees line; pass in_degrees=True or False")
        cols = {}
        for i, key in enumerate(labels[1:], start=1):
            v = data[:, i].copy()
            cols[key] = np.radians(v) if degrees and unit_of(key) in ANGULAR_UNITS else v
        stem = os.path.splitext(os.path.basename(where))[0]
        return cls(data[:, 0].copy(), cols, units=units, name=name or header.get("name") or stem)

    # ------------------------------------------------------------------ figure
    def plot(self, path, title=None):
        """The columns over time, one panel per unit (angles in deg); a PNG written to ``path``
        (drawn by :func:`nmsk_ocp.plots.trajectory.columns`); returns the path.

        Example
        -------
        >>> tr.plot("/tmp/motion.png")                              # doctest: +SKIP
        '/tmp/motion.png'
        """
        from nmsk_ocp.plots.trajectory import columns
        return columns(self, path, title or self.name)

    def __repr__(self):
        span = f"{self.time.size} samples over [{self.time[0]:g}, {self.time[-1]:g}] s"
        return f"<{type(self).__name__} '{self.name}': {span}, {len(self._columns)} columns>"
