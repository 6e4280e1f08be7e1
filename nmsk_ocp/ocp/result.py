"""The result of an optimal-control solve: a plain, saveable object.

A :class:`Result` holds the trajectories by name on the transcription's grid
(every grid point: mesh nodes, and midpoints or Radau points), the solver's
report (``summary``: status, iterations, times, constraint violation,
dynamics error, goal values, the problem's description) and the study
metrics (:meth:`Result.metrics`: energy expended, peak muscle forces, joint
excursions, co-contraction index). It writes a folder and reads it back:

* ``trajectories.csv``: one row per grid point, ``time`` first; joint angles
  in deg and speeds in deg/s (the trial format's units, docs/data-formats.md section 3),
  everything else SI; ``quadrature_weight`` [s] integrates a column exactly as
  the solver did;
* ``states.sto``, ``controls.sto`` (OpenSim Storage, angles in degrees) and
  ``outputs.sto`` (forces, torques, power, head and deck motion; SI);
* ``summary.json``;
* ``trajectories.png`` (angles, excitations and activations, muscle forces,
  joint torques, energy rate), written by :meth:`Result.plot`.

Trajectory names: the problem's states, controls and algebraic variables
(``knee``, ``knee_vel``, ``twitch1_VAS``, ``excitation_VAS``,
``torque_knee``, ``fibre_velocity_SOL`` [1, per Vmax] of the implicit
compliant tendon), ``activation_<M>`` (the muscles' activations: the
EMG-to-activation chain's output, or its state with De Groote's muscle), and
``muscle_force_<M>`` (tendon force of one leg's muscle [N]),
``joint_torque_<joint>`` [N m], ``metabolic_power`` [W, whole body],
``energy_rate_<M>`` [W, one leg's muscle], ``head_x``, ``head_y`` [m] (the
HAT top, inertial), ``head_vx``, ``head_vy`` [m/s], ``head_ax``, ``head_ay`` [m/s^2],
``platform_x`` ... (the deck, names.DECK).

Example
-------
>>> res = Result.load("results/ocp_hold_posture")          # doctest: +SKIP
>>> res.trajectory("activation")["VAS"].max()               # doctest: +SKIP
"""

from __future__ import annotations

import csv
import json
import os
import platform

import numpy as np

from nmsk_ocp.base.errors import DataError
from nmsk_ocp.base.jsonio import jsonable
from nmsk_ocp.base.layout import DECK_LAYOUT
from nmsk_ocp.base.layout import GROUPS as VARIABLE_GROUPS
from nmsk_ocp.base.names import DECK, JOINTS, MUSCLES
from nmsk_ocp.base.result import Summary
from nmsk_ocp.trials.trajectory import Trajectory

from .goals import ANTAGONIST_PAIRS

#: Trajectory groups: name -> (name pattern, members): the problem's variables (the naming table of
#: :mod:`nmsk_ocp.base.layout`) and the outputs a result adds.
GROUPS = {g.problem_group: (g.pattern, g.members) for g in VARIABLE_GROUPS.values()
          if g.symbol in ("q", "qdot", "a", "u", "LM", "tau", "vM", "twitch1", "twitch2", "ad", "MF")}
GROUPS.update({"muscle_force": ("muscle_force_{}", MUSCLES), "joint_torque": ("joint_torque_{}", JOINTS),
               "energy_rate": ("energy_rate_{}", MUSCLES)})


def _group_names(group):
    pattern, members = GROUPS[group]
    return {m: pattern.format(m) for m in members}


def _is_angular(name):
    return name in JOINTS or (name.endswith("_vel") and name[:-4] in JOINTS)


class Result(Trajectory):
    """Trajectories by name, the solver's report and the study metrics of one solve: a
    :class:`~nmsk_ocp.trials.trajectory.Trajectory` on the transcription's grid.

    Parameters
    ----------
    time : array (N,)
        Grid times [s].
    trajectories : dict[str, array (N,)]
        SI units (angles in rad).
    summary : dict
        The report (see :func:`nmsk_ocp.ocp.solve`); JSON-serializable.
    weights : array (N,), optional
        Quadrature weights [s] of the grid points (default trapezoidal).
    is_node : array of bool (N,), optional
        Which points are mesh nodes.

    Example
    -------
    >>> import numpy as np
    >>> r = Result(np.linspace(0, 1, 3), {"knee": np.radians([-40.0, -41.0, -40.0])}, {"status": "x"})
    >>> round(r.metrics()["joint_excursion_deg"]["knee"], 6)
    1.0
    """

    def __init__(self, time, trajectories, summary, weights=None, is_node=None):
        super().__init__(time, trajectories, name="result")
        self.summary = summary
        if weights is None:
            dt = np.diff(self.time)
            weights = np.zeros_like(self.time)
            weights[:-1] += dt / 2
            weights[1:] += dt / 2
        self.weights = np.asarray(weights, float)
        self.is_node = np.ones(self.time.size, bool) if is_node is None else np.asarray(is_node, bool)

    # ------------------------------------------------------------------ the result protocol
    #: the tables of :meth:`table` (nmsk_ocp.base.result)
    TABLES = ("trajectories", "metrics")

    @property
    def summary(self) -> Summary:
        """The solver's report (``summary.json``) by name; called, the line a person reads."""
        return self._summary

    @summary.setter
    def summary(self, figures) -> None:
        self._summary = figures if isinstance(figures, Summary) else Summary(figures, report_text)

    @property
    def tables(self) -> tuple:
        return self.TABLES

    def table(self, name) -> list:
        """The rows of table ``name``: ``trajectories`` (one row per grid point, the columns of
        ``trajectories.csv``: angles in deg, speeds in deg/s, else SI) or ``metrics`` (one row per
        study metric and member: ``metric``, ``of`` (a muscle, joint or axis; "" for a scalar),
        ``value`` in the metric's unit, see :meth:`metrics`).

        Example
        -------
        >>> r.table("metrics")[0]                  # doctest: +SKIP
        {'metric': 'energy_J', 'of': '', 'value': 311.2}
        """
        if name == "trajectories":
            cols = self.columns()
            return [dict(zip(cols, row)) for row in zip(*(v.tolist() for v in cols.values()))]
        if name == "metrics":
            m = self.summary.get("metrics") or self.metrics()
            return [{"metric": k, "of": of, "value": jsonable(v)} for k, fig in m.items()
                    for of, v in (fig.items() if isinstance(fig, dict) else [("", fig)])]
        from nmsk_ocp.base.result import unknown_table
        raise unknown_table(name, self.TABLES)

    def columns(self) -> dict:
        """The columns of ``trajectories.csv`` by name: ``time`` [s], ``quadrature_weight`` [s],
        ``is_node`` (1 or 0), then each trajectory (angles deg, speeds deg/s, else SI)."""
        cols = {"time": self.time, "quadrature_weight": self.weights, "is_node": self.is_node.astype(float)}
        for k, v in self.trajectories.items():
            cols[k] = np.degrees(v) if _is_angular(k) else v
        return cols

    # ------------------------------------------------------------------ access
    @property
    def success(self) -> bool:
        return bool(self.summary.get("success", False))

    @property
    def status(self) -> str:
        return str(self.summary.get("status", "unknown"))

    @property
    def iterations(self):
        return self.summary.get("iterations")

    @property
    def objective(self):
        return self.summary.get("objective")

    @property
    def wall_time(self) -> dict:
        return self.summary.get("wall_time", {})

    def trajectory(self, name):
        """One trajectory (array, SI) by name, or a group as a dict by muscle/joint.

        Groups: angle, velocity, activation, excitation, fibre_length, torque,
        muscle_force, joint_torque, energy_rate.

        Example
        -------
        >>> r.trajectory("knee")                   # doctest: +SKIP
        >>> r.trajectory("activation")["SOL"]      # doctest: +SKIP
        """
        if name in self.trajectories:
            return self.trajectories[name]
        if name in GROUPS:
            out = {m: self.trajectories[n] for m, n in _group_names(name).items() if n in self.trajectories}
            if out:
                return out
        from ..config.keys import nearest_hint
        raise DataError(f"no trajectory '{name}' in this result{nearest_hint(name, list(self.trajectories))}")

    def integral(self, name) -> float:
        """The integral of a trajectory over the horizon with the solver's quadrature (unit x s)."""
        return float(self.weights @ self.trajectory(name))

    # ------------------------------------------------------------------ study metrics
    def metrics(self) -> dict:
        """The quantities a bracing study compares (those the trajectories allow).

        * ``energy_J``: integral of ``metabolic_power`` [J];
          ``mean_metabolic_power_W`` [W];
        * ``peak_muscle_force_N``: the largest tendon force of each muscle [N];
        * ``joint_excursion_deg``: max - min of each joint angle [deg];
        * ``co_contraction_index``: per joint, the Falconer-Winter index
          ``2 int min(a_i, a_j) dt / int (a_i + a_j) dt`` averaged over the
          joint's antagonist pairs (goals.ANTAGONIST_PAIRS), in [0, 1];
        * ``head_excursion_mm``: max - min of the head's x and y [mm];
          ``head_acceleration_rms``: RMS of its inertial acceleration [m/s^2];
        * ``effort``: ``integral sum_i u_i^2 dt``.
        """
        tr = self.trajectories
        m = {}
        if "metabolic_power" in tr:
            m["energy_J"] = self.integral("metabolic_power")
            m["mean_metabolic_power_W"] = m["energy_J"] / max(self.time[-1] - self.time[0], 1e-12)
        if "muscle_force_GLU" in tr:
            m["peak_muscle_force_N"] = {mu: float(np.max(tr[f"muscle_force_{mu}"])) for mu in MUSCLES}
        m["joint_excursion_deg"] = {j: float(np.degrees(np.ptp(tr[j]))) for j in JOINTS if j in tr}
        if "activation_GLU" in tr:
            cci = {}
            for j, pairs in ANTAGONIST_PAIRS.items():
                vals = []
                for a, b in pairs:
                    xa, xb = tr[f"activation_{a}"], tr[f"activation_{b}"]
                    den = self.weights @ (xa + xb)
                    vals.append(float(2 * (self.weights @ np.minimum(xa, xb)) / den) if den > 0 else 0.0)
                cci[j] = float(np.mean(vals))
            m["co_contraction_index"] = cci
        if "head_x" in tr:
            m["head_excursion_mm"] = {"x": float(1e3 * np.ptp(tr["head_x"])), "y": float(1e3 * np.ptp(tr["head_y"]))}
        if "head_ax" in tr:
            T = max(self.time[-1] - self.time[0], 1e-12)
            m["head_acceleration_rms"] = {k: float(np.sqrt(self.weights @ tr[f"head_a{k}"] ** 2 / T)) for k in "xy"}
        if "excitation_GLU" in tr:
            m["effort"] = float(sum(self.weights @ tr[f"excitation_{mu}"] ** 2 for mu in MUSCLES))
        return m

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_solution(cls, problem, w, info) -> "Result":
        """Build from a problem and its decision vector (used by :func:`nmsk_ocp.ocp.solve`)."""
        tr = problem.transcript
        X, U, _ = tr.unpack(w)
        model = problem.model
        p = problem.parameters
        traj = {n: X[i] for i, n in enumerate(problem.state_names)}
        traj.update({n: U[i] for i, n in enumerate(problem.control_names)})
        V = tr.algebraics(w) if tr.nv else np.zeros((0, tr.n_points))
        traj.update({n: V[i] for i, n in enumerate(problem.algebraic_names)})
        Xl = problem.layout("x")
        q, qd = X[Xl.q], X[Xl.qdot]
        D = problem.deck.evaluate(tr.time)
        if problem.actuation == "muscle":
            from .chain import outputs
            A, Un = (np.array(v) for v in outputs(problem, X, U, p, tr.n_points))
            traj.update({f"activation_{m}": A[i] for i, m in enumerate(MUSCLES)})
            ins = {"q": q, "qdot": qd, "a": A}
            if model.compliant:
                ins["LM"] = X[Xl.fibre_lengths]
            mt = model.evaluate("musculotendon", p=p, **ins)
            tau = model.evaluate("joint_torques", p=p, **ins)["tau"]
            en = model.evaluate("energetics", p=p, u=Un, **ins)
            for i, m in enumerate(MUSCLES):
                traj[f"muscle_force_{m}"] = mt["FT"][i]
                traj[f"energy_rate_{m}"] = en["Edot"][i]
            traj["metabolic_power"] = en["total"].ravel()
        else:
            tau = U
        for i, j in enumerate(JOINTS):
            traj[f"joint_torque_{j}"] = np.asarray(tau)[i]
        pts = model.evaluate("points", p=p, q=q, deck=D)
        traj["head_x"], traj["head_y"] = pts["head"][0], pts["head"][1]
        Hv, Ha = (np.array(v) for v in _head_motion(problem).map(tr.n_points)(np.vstack([X, U, V]), D, p))
        traj["head_vx"], traj["head_vy"], traj["head_ax"], traj["head_ay"] = Hv[0], Hv[1], Ha[0], Ha[1]
        for i, n in enumerate(DECK):
            traj[n] = D[i]
        summary = dict(info)
        summary["problem"] = describe_problem(problem)
        res = cls(tr.time, traj, summary, tr.quadrature_weights(), tr.is_node)
        res.summary["metrics"] = res.metrics()
        return res

    # ------------------------------------------------------------------ files
    def to_csv(self, path):
        """Write ``trajectories.csv`` (angles deg, speeds deg/s, else SI; a quadrature_weight column)."""
        cols = self.columns()
        os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
        with open(path, "w", newline="") as f:
            wr = csv.writer(f)
            wr.writerow(list(cols))
            for row in zip(*cols.values()):
                wr.writerow([repr(float(x)) for x in row])
        return path

    def to_sto(self, folder):
        """Write ``states.sto``, ``controls.sto`` (OpenSim Storage, angles in degrees) and ``outputs.sto`` (SI)."""
        from nmsk_ocp.trials.storage import write_storage
        os.makedirs(folder, exist_ok=True)
        states = self.summary.get("problem", {}).get("states", [])
        controls = self.summary.get("problem", {}).get("controls", [])
        paths = []
        for fname, names in (("states.sto", states), ("controls.sto", controls),
                             ("outputs.sto", [k for k in self.trajectories if k not in states + controls])):
            cols = {k: (np.degrees(self.trajectories[k]) if _is_angular(k) else self.trajectories[k])
                    for k in names if k in self.trajectories}
            path = os.path.join(folder, fname)
            # the outputs hold no joint angle (the deck pitch stays in rad)
            write_storage(path, self.time, cols, in_degrees=fname != "outputs.sto", name=fname[:-4])
            paths.append(path)
        return paths

    def save(self, folder, plot: bool = True) -> str:
        """Write the result folder (CSV, .sto, summary.json, and the figure); returns the folder."""
        os.makedirs(folder, exist_ok=True)
        self.to_csv(os.path.join(folder, "trajectories.csv"))
        self.to_sto(folder)
        with open(os.path.join(folder, "summary.json"), "w") as f:
            json.dump(jsonable(self.summary, infinity=1e308), f, indent=2)
        if plot:
            self.plot(os.path.join(folder, "trajectories.png"))
        return folder

    @classmethod
    def load(cls, folder) -> "Result":
        """Reopen a folder written by :meth:`save`."""
        csv_path = os.path.join(folder, "trajectories.csv")
        if not os.path.exists(csv_path):
            raise DataError(f"{folder}: no trajectories.csv (not a result folder written by Result.save)")
        with open(csv_path) as f:
            rows = list(csv.reader(f))
        header, data = rows[0], np.array(rows[1:], dtype=float)
        cols = {h: data[:, i] for i, h in enumerate(header)}
        time, weights, is_node = cols.pop("time"), cols.pop("quadrature_weight"), cols.pop("is_node") > 0.5
        traj = {k: (np.radians(v) if _is_angular(k) else v) for k, v in cols.items()}
        summary = {}
        sp = os.path.join(folder, "summary.json")
        if os.path.exists(sp):
            with open(sp) as f:
                summary = json.load(f)
        return cls(time, traj, summary, weights, is_node)

    # ------------------------------------------------------------------ figure
    def plot(self, path, title=None):
        """Angles, excitations and activations, muscle forces, joint torques, energy rate; a PNG
        (drawn by :func:`nmsk_ocp.plots.ocp.trajectories`)."""
        from ..plots.ocp import trajectories
        return trajectories(self, path, title)

    def animate(self, path, model=None, **options):
        """Animate the solution to ``path`` (.gif, .mp4 or .png): the body on the deck, muscles
        coloured by activation. ``model`` defaults to the one rebuilt from the config the summary
        names; options as :func:`nmsk_ocp.plots.animation.animate` (``fps``, ``speed``, ...)."""
        from nmsk_ocp.plots.scenes import motion_from_result

        from ..plots.animation import animate
        model = model if model is not None else model_for_result(None, self.summary)
        if model is None:
            raise DataError("this result's summary names no config to rebuild its model from; pass model=")
        return animate(model, [motion_from_result(self)], path, **options)

    def __repr__(self):
        return (f"<Result {self.summary.get('problem', {}).get('name', '')}: {self.status}, "
                f"{self.iterations} iterations, objective {self.objective}>")


def report_text(summary) -> str:
    """The text of a solve's report: status, iterations, solve time, objective, largest constraint
    violation and the scalar study metrics.

    Example
    -------
    >>> report_text({"status": "Solve_Succeeded", "iterations": 12, "objective": 0.5})
    'Solve_Succeeded in 12 iterations; objective 0.5'
    """
    def number(v):
        return f"{v:.6g}" if isinstance(v, (int, float)) and not isinstance(v, bool) else str(v)

    parts = [f"{summary.get('status', 'unknown')} in {summary.get('iterations')} iterations"]
    if "solve_s" in summary.get("wall_time", {}):
        parts.append(f"{summary['wall_time']['solve_s']:.2f} s")
    if summary.get("objective") is not None:
        parts.append(f"objective {number(summary['objective'])}")
    if "max" in summary.get("constraint_violation", {}):
        parts.append(f"max constraint violation {number(summary['constraint_violation']['max'])}")
    line = "; ".join(parts)
    scalars = {k: v for k, v in (summary.get("metrics") or {}).items() if not isinstance(v, dict)}
    return line + "".join(f"\n{k}: {number(v)}" for k, v in scalars.items())


def _head_motion(problem):
    """(z = [x; u; v], deck, p) -> head velocity [m/s], acceleration [m/s^2] (inertial, 2x1 each)."""
    import casadi as ca

    from .sample import Sample
    Z = problem.point_layout
    z = ca.SX.sym("z", Z.size)
    d, p = ca.SX.sym("deck", DECK_LAYOUT.size), ca.SX.sym("p", problem.model.p0.size)
    v = z[Z.v] if problem.algebraic_names else None
    s = Sample(problem, ca.SX.sym("t"), z[Z.x], z[Z.u], d, p, v=v)
    return ca.Function("head_motion", [z, d, p], [s.head_velocity, s.head_acceleration])


def describe_problem(problem) -> dict:
    """A JSON-ready description of a problem (what was solved)."""
    import casadi

    from nmsk_ocp.base.version import __version__
    model = problem.model
    b = {n: {k: list(v) for k, v in problem.bounds(n).items()}
         for n in problem.state_names + problem.control_names + problem.algebraic_names}
    return {
        "name": problem.name,
        "actuation": problem.actuation,
        "model": {"parameters": model.parameters.name, "source": model.parameters.source,
                  "muscle_model": getattr(model, "muscle_model", "thesis"),
                  "effects": [e.name for e in model.effects], "compliant": bool(model.compliant),
                  "moment_arms": model.geometry.moment_arms,
                  "activation_smoothing": model.activation_smoothing},
        "deck": getattr(problem.deck, "name", "still") if problem.deck is not None else "still",
        "horizon_s": [problem.start, problem.end],
        "transcription": problem.transcription.describe(),
        "goals": [g.describe() for g in problem.goals],
        "periodic": list(problem.periodic_names),
        "path_constraints": [c[0] for c in problem.path_constraints]
        + (["tendon_equilibrium"] if problem.implicit_tendon else []),
        # the control's clock shift per muscle: excitation_<M> at t is the envelope of t - this [s]
        "excitation_delay_s": dict(zip(MUSCLES, map(float, model.excitation_delay(problem.parameters))))
        if problem.actuation == "muscle" else {},
        "emg_rate_hz": model.emg_rate,
        "states": list(problem.state_names),
        "controls": list(problem.control_names),
        "algebraics": list(problem.algebraic_names),
        "tendon_dynamics": problem.tendon_dynamics if problem.model.compliant else None,
        "bounds": b,
        "versions": {"nmsk_ocp": __version__, "casadi": casadi.__version__, "numpy": np.__version__,
                     "python": platform.python_version()},
    }


def model_for_result(folder, summary):
    """The model a result was solved with, rebuilt from the config its summary names (None if
    that config is gone)."""
    cfg_path = summary.get("config")
    if not cfg_path or not os.path.exists(cfg_path):
        return None
    # the config's model section through the one model config (the same model the OCP built)
    from nmsk_ocp.config import read_yaml
    from nmsk_ocp.model.config import model_config
    section = read_yaml(cfg_path, "optimal-control config").get("model") or {}
    return model_config(section, os.path.dirname(os.path.abspath(cfg_path)), cfg_path).build()
