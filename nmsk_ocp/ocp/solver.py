"""Solving: Ipopt on the transcribed NLP, then an honest report of what came out.

:func:`solve` is the only place Ipopt runs. It builds the problem's NLP (once
per problem), starts from a static-posture guess or a previous solution,
runs Ipopt with CasADi's exact first and second derivatives and MUMPS, and
returns a :class:`~nmsk_ocp.ocp.result.Result` whatever happened: the
solver status, iterations, wall times, the largest constraint violation of
the returned point, and the *dynamics error*: the optimal controls
re-simulated by CVODES (interpolated between control points as the
transcription assumes) and compared with the collocation states, both
interval by interval (the local error of the mesh) and over the whole
horizon from the initial state (the open-loop error, which also grows with
any instability of the motion).

Example
-------
>>> import numpy as np
>>> import nmsk_ocp as nm
>>> from nmsk_ocp.ocp import OptimalControlProblem, DirectCollocation, goals, solve
>>> model = nm.build_model("consistent")
>>> ocp = OptimalControlProblem(model, duration=0.4, goals=[goals.Effort(exponent=2)],
...                             transcription=DirectCollocation(n_intervals=8))
>>> ocp.initial_posture(); ocp.final_posture()
>>> res = solve(ocp)                                            # doctest: +SKIP
>>> res.success, res.status                                     # doctest: +SKIP
(True, 'Solve_Succeeded')
"""

from __future__ import annotations

import dataclasses
import time as _time

import casadi as ca
import numpy as np

from nmsk_ocp.base.errors import DataError, SolverError
from nmsk_ocp.base.layout import Layout
from nmsk_ocp.base.names import JOINTS, MUSCLES, REFERENCE_POSTURE_DEG
from nmsk_ocp.deck.motion import still_if_none
from nmsk_ocp.ocp.config import IpoptOptions

from . import chain

#: Ipopt return statuses that count as a converged solution.
SUCCESS_STATUSES = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
#: Ipopt's barrier strategy for problems with the implicit compliant tendon (the monotone one stalls).
IMPLICIT_TENDON_MU = "adaptive"


# ---------------------------------------------------------------------- the deck as a function of time


def deck_expression(deck, t):
    """The deck's 9-vector (names.DECK order) as a CasADi expression of time ``t`` [s].

    The deck motion's own expression (:meth:`~nmsk_ocp.deck.DeckMotion.expression`):
    chirp, multisine and still axes are their exact formulas (written once,
    in :mod:`nmsk_ocp.deck.profiles`); a sampled axis (a trial's deck) is a
    cubic B-spline through its values at 1 kHz; a still deck is ``DeckMotion.still`` (``None`` is
    turned into one by :func:`~nmsk_ocp.deck.motion.still_if_none`, the problem's ``deck`` already is one).

    Example
    -------
    >>> from nmsk_ocp.deck import DeckMotion
    >>> t = ca.SX.sym("t")
    >>> f = ca.Function("d", [t], [deck_expression(DeckMotion.chirp("surge", 0.01, f0=1.0, kf=0.0,
    ...                                                                duration=2.0), t)])
    >>> round(float(f(0.25)[0]), 6)
    0.01
    """
    return still_if_none(deck, 1.0).expression(t)


# ---------------------------------------------------------------------- initial guess


def initial_guess(problem, guess=None) -> np.ndarray:
    """The starting decision vector of the problem's NLP.

    Parameters
    ----------
    problem : OptimalControlProblem
    guess : None, "static", dict, or Result
        ``None``/``"static"``: a static posture, the initial posture if fixed
        (otherwise the reference semi-squat clipped to the bounds), zero
        speeds, activations 0.1 (the activation chain at rest there, and the
        excitation that holds it), the static holding torque
        (torque-driven), the equilibrium fibre length and zero fibre
        velocities (compliant tendon).
        A dict changes that static guess by name (``{"activation": 0.05}``,
        ``{"knee": -0.7}``; groups allowed; an activation sets the chain's
        states at rest). A :class:`Result` (a previous solution, of this or
        another mesh or horizon) is interpolated onto this grid by name (the
        chain's states from its activations when it has no chain).

    Returns
    -------
    ndarray
        The decision vector, clipped into its bounds.

    Example
    -------
    >>> w0 = initial_guess(ocp, {"activation": 0.05})       # doctest: +SKIP
    """
    tr = problem.transcript
    X = np.zeros((tr.nx, tr.n_points))
    Ud = np.zeros((tr.nu, tr.n_controls))
    V = np.zeros((tr.nv, tr.n_points))
    values = _static_values(problem)
    if isinstance(guess, dict):
        given = {}
        for name, v in guess.items():
            for m in problem.members(name):
                given[m] = float(v)
        values.update(chain.guess_aliases(problem, given))
    elif guess is not None and guess != "static" and not hasattr(guess, "trajectories"):
        raise DataError(f"guess must be None, 'static', a dict of values by name, or a Result; got {guess!r}")
    for i, n in enumerate(problem.state_names):
        X[i] = values[n]
    for i, n in enumerate(problem.control_names):
        Ud[i] = values[n]
    for i, n in enumerate(problem.algebraic_names):
        V[i] = values[n]
    if hasattr(guess, "trajectories"):
        t_old = np.asarray(guess.time, float)
        for alias, names in problem.chain_states.items():     # a result without the chain's states
            if alias in guess.trajectories and not any(n in guess.trajectories for n in names):
                i = MUSCLES.index(alias[len("activation_"):])
                a = np.interp(tr.time, t_old, guess.trajectories[alias])
                drive = np.array([chain.to_chain(problem, np.full(len(MUSCLES), v))[i] for v in a])
                for n in names:
                    X[problem.state_names.index(n)] = drive
        for i, n in enumerate(problem.state_names):
            if n in guess.trajectories:
                X[i] = np.interp(tr.time, t_old, guess.trajectories[n])
        for i, n in enumerate(problem.control_names):
            if n in guess.trajectories:
                Ud[i] = np.interp(tr.control_time, t_old, guess.trajectories[n])
        for i, n in enumerate(problem.algebraic_names):
            if n in guess.trajectories:
                V[i] = np.interp(tr.time, t_old, guess.trajectories[n])
    w0 = tr.pack(X, Ud, V) if tr.nv else tr.pack(X, Ud)
    return np.clip(w0, tr.lbx, tr.ubx)


def _static_values(problem) -> dict:
    model = problem.model
    vals = {}
    q = []
    for j in JOINTS:
        b = problem.bounds(j)
        lo, hi = b["initial"]
        ref = np.radians(REFERENCE_POSTURE_DEG[j])
        v = 0.5 * (lo + hi) if hi - lo < 1e-9 else float(np.clip(ref, *b["path"]))
        vals[j] = v
        q.append(v)
        vals[f"{j}_vel"] = 0.0
    q = np.array(q)
    if problem.actuation == "torque":
        z = np.zeros(3)
        deck0 = problem.deck.evaluate([problem.start])[:, 0]
        tau = np.array(model.function("inverse_dynamics")(q, z, z, deck0, problem.parameters)).ravel()
        for j, v in zip(JOINTS, tau):
            vals[f"torque_{j}"] = float(v)
        return vals
    vals.update(chain.static_values(problem, 0.1))
    if model.compliant:
        LM = model.equilibrium_fibre_length(q, np.full(7, 0.1), problem.parameters)
        for m, v in zip(MUSCLES, LM):
            vals[f"fibre_length_{m}"] = float(v)
    for n in problem.algebraic_names:            # the static posture: fibres at rest
        vals[n] = 0.0
    return vals


# ---------------------------------------------------------------------- solve


def _solver(tr, options: IpoptOptions):
    key = repr(dataclasses.asdict(options))
    cache = tr.__dict__.setdefault("_solvers", {})
    if key not in cache:
        t = _time.perf_counter()
        try:
            from ..codegen import compiled_nlpsol, fast_core_enabled
            if fast_core_enabled():
                # the fast core: the NLP's functions as compiled C, cached by content (-O1 compiles
                # large NLPs twice as fast as -O2 for a few percent of run time)
                # a first solve of a new problem does not wait for the compiler: the virtual machine
                # solves it, and compile_if_it_pays() compiles for the next run when that solve was slow
                # (NMSK_COMPILE=wait compiles first and waits)
                solver = compiled_nlpsol("ocp", "ipopt", tr.nlp, options.nlpsol_options(tr), flags=("-O1",),
                                         background=True, spawn=False)
            else:
                solver = ca.nlpsol("ocp", "ipopt", tr.nlp, options.nlpsol_options(tr))
        except RuntimeError as e:
            msg = str(e)
            if "IPOPT option" in msg or "option" in msg.lower():
                reason = msg.splitlines()[-1].split(": ", 1)[-1]
                raise DataError(f"solver options rejected by Ipopt: {reason}") from None
            raise
        cache[key] = (solver, _time.perf_counter() - t)
    return cache[key]


#: A solve on the virtual machine slower than this [s] has the NLP compiled for the next run.
COMPILE_PAYS_AFTER_S = 2.0


def compile_if_it_pays(tr, options: IpoptOptions, solve_s: float) -> None:
    """Ask for the background compile of a transcript's NLP when its solve took longer than
    :data:`COMPILE_PAYS_AFTER_S`: started now, or queued behind a compile already running (a
    no-op when it is cached already, or compiled code is off)."""
    from ..codegen import compiled_nlpsol, fast_core_enabled, nlpsol_cached
    if solve_s < COMPILE_PAYS_AFTER_S or not fast_core_enabled():
        return
    opts = options.nlpsol_options(tr)
    if not nlpsol_cached("ocp", "ipopt", tr.nlp, opts, flags=("-O1",)):
        compiled_nlpsol("ocp", "ipopt", tr.nlp, opts, flags=("-O1",), background=True, spawn=True)


def solve(problem, options: IpoptOptions | None = None, guess=None, check: bool = False,
          resimulate: bool = True, compile_if_slow: bool = True):
    """Solve an optimal-control problem with Ipopt; always returns a Result.

    Parameters
    ----------
    problem : OptimalControlProblem
    options : IpoptOptions, optional
    guess : None, "static", dict or Result
        See :func:`initial_guess`.
    check : bool
        Raise :class:`~nmsk_ocp.base.errors.SolverError` when Ipopt did not converge.
    resimulate : bool
        Re-simulate the optimal controls and report the dynamics error.
    compile_if_slow : bool
        Ask for the background compile of the NLP (for the next run) when
        this solve ran on the virtual machine for longer than
        :data:`COMPILE_PAYS_AFTER_S`; false when the caller asks later
        itself, e.g. once parallel solves are done, so that no compile runs
        beside them.

    Returns
    -------
    Result
        ``success``, ``status``, ``iterations``, ``objective``, ``goal_values``,
        ``wall_time`` (``build_s``, ``solve_s``), ``constraint_violation``,
        ``dynamics_error``, trajectories by name.

    Raises
    ------
    DataError
        The problem is not well posed (checked before building).
    SolverError
        ``check=True`` and Ipopt failed.

    Example
    -------
    >>> res = solve(ocp, IpoptOptions(print_level=0))          # doctest: +SKIP
    >>> res.summary["status"]                                    # doctest: +SKIP
    'Solve_Succeeded'
    """
    from .result import Result
    options = options or IpoptOptions()
    if problem.implicit_tendon and "mu_strategy" not in options.extra:
        options = dataclasses.replace(options, extra={**options.extra, "mu_strategy": IMPLICIT_TENDON_MU})
    t_build = _time.perf_counter()
    if problem.actuation == "muscle":        # refused before Ipopt runs, also after a change of parameters
        problem.model.check_excitation_chain(problem.parameters)
    tr = problem.transcript
    build_nlp = _time.perf_counter() - t_build
    solver, build_solver = _solver(tr, options)
    P = tr.parameter_values()
    w0 = initial_guess(problem, guess)
    t0 = _time.perf_counter()
    sol = solver(x0=w0, p=P, lbx=tr.lbx, ubx=tr.ubx, lbg=tr.lbg, ubg=tr.ubg)
    solve_s = _time.perf_counter() - t0
    if compile_if_slow:
        compile_if_it_pays(tr, options, solve_s)
    stats = solver.stats()
    status = str(stats.get("return_status", "unknown"))
    if status == "Invalid_Option":
        raise DataError(f"Ipopt rejected an option in {options.extra or options}; see Ipopt's option list")
    w = np.array(sol["x"]).ravel()
    g = np.array(sol["g"]).ravel()
    viol = np.maximum(np.maximum(tr.lbg - g, g - tr.ubg), 0)
    bviol = np.maximum(np.maximum(tr.lbx - w, w - tr.ubx), 0)
    by_block = {name: float(viol[idx].max()) if idx.size else 0.0 for name, idx in tr.blocks.items()}
    success = bool(stats.get("success", False)) and status in SUCCESS_STATUSES
    iters = stats.get("iter_count")
    info = {
        "success": success,
        "status": status,
        "iterations": int(iters) if iters is not None else None,
        "objective": float(sol["f"]),
        "goal_values": {f"{i}:{type(gl).__name__}": float(v) for i, (gl, v) in
                        enumerate(zip(problem.goals, np.array(tr.goal_values(w, P)).ravel()))},
        "wall_time": {"build_nlp_s": build_nlp, "build_solver_s": build_solver, "solve_s": solve_s,
                      "ipopt_s": float(stats.get("t_wall_total", solve_s))},
        "constraint_violation": {"max": float(max(viol.max(initial=0.0), bviol.max(initial=0.0))),
                                 "bounds": float(bviol.max(initial=0.0)), **by_block},
        "n_variables": int(w.size), "n_constraints": int(g.size),
    }
    result = Result.from_solution(problem, w, info)
    if resimulate:
        result.summary["dynamics_error"] = dynamics_error(problem, w)
    if check and not success:
        raise SolverError(f"problem '{problem.name}': Ipopt returned {status} after {info['iterations']} "
                          f"iterations (largest constraint violation {info['constraint_violation']['max']:.3g})")
    return result


# ---------------------------------------------------------------------- re-simulation


def _interval_integrator(problem, tr, rtol=1e-8, atol=1e-9):
    """CVODES over one interval on scaled time s in [0, 1]: (x0, [uA; uB; t0; h], p) -> x(1)."""
    model = problem.model
    nx = tr.nx
    x = ca.SX.sym("x", nx)
    s = ca.SX.sym("s")
    L = _interval_layout(problem)
    prm = ca.SX.sym("prm", L.size)
    ua, ub, t0, h, p = (prm[L[k]] for k in ("ua", "ub", "t0", "h", "p"))
    u = ua + s * (ub - ua)
    t = t0 + s * h
    f = model.function(problem.ode_name)(x, u, deck_expression(problem.deck, t), p)
    dae = {"x": x, "p": prm, "t": s, "ode": h * f}
    return ca.integrator("resimulate", "cvodes", dae, 0.0, 1.0,
                         {"reltol": rtol, "abstol": atol, "max_num_steps": 100000})


def _interval_layout(problem) -> Layout:
    """The integrator's parameter vector of one interval: controls at its ends, start time, length, p."""
    nu = len(problem.control_names)
    return Layout.sized("interval", ua=nu, ub=nu, t0=1, h=1, p=problem.model.p0.size)


def dynamics_error(problem, w) -> dict:
    """Re-simulate the controls of decision vector ``w`` and compare with its states.

    Each mesh interval is integrated by CVODES from the collocation state at
    its start with the controls interpolated as the transcription assumes
    (linear between nodes for trapezoidal and Hermite-Simpson, constant per
    interval for Radau); the state reached is compared with the collocation
    state at the interval's end (``interval``, the local error of the mesh).
    The same integration chained from the initial state gives the open-loop
    trajectory (``open_loop``). Errors by group: angles [deg], speeds
    [deg/s], activations [1], fibre lengths [mm].

    With the implicit compliant tendon the integrator runs the *explicit*
    compliant model (``ode_excitation``: the fibre velocity from the fibre
    length by the inverted force-velocity curve), an independent check of
    the implicit transcription; ``tendon_equilibrium`` is the largest
    equilibrium residual (per Fiso) at the grid points and
    ``fibre_velocity`` the largest difference between the algebraic fibre
    velocities and the explicit ones at the grid points (per Vmax). A failed
    integration is reported (``failed``), not raised.

    Returns
    -------
    dict
        ``{"interval": {...}, "open_loop": {...}, "method": str}`` (and
        ``tendon_equilibrium``, ``fibre_velocity`` with the implicit tendon).
    """
    tr = problem.transcript
    X, U, Ud = tr.unpack(w)
    N = tr.N
    F = _interval_integrator(problem, tr)
    nodes = np.flatnonzero(tr.is_node)
    t_nodes = tr.time[nodes]
    if tr.control_interpolation == "linear":
        UA, UB = Ud[:, :-1], Ud[:, 1:]
    else:
        UA = UB = Ud
    parts = {"ua": UA, "ub": UB, "t0": t_nodes[:-1][None, :], "h": np.diff(t_nodes)[None, :],
             "p": np.repeat(problem.parameters[:, None], N, axis=1)}
    prm = np.vstack([parts[g] for g in _interval_layout(problem).group_names])
    Xn = X[:, nodes]
    what = "on the explicit compliant-tendon model, " if problem.implicit_tendon else ""
    out = {"method": f"CVODES (rtol 1e-8) {what}controls {tr.control_interpolation} between control points"}
    for key, run in (("interval", lambda: F.map(N)(x0=Xn[:, :-1], p=prm)["xf"]),
                     ("open_loop", lambda: F.mapaccum(N)(x0=Xn[:, 0], p=prm)["xf"])):
        try:                                 # a failed or non-finite integration is reported, not raised
            Xs = np.array(run())
            if not np.all(np.isfinite(Xs)):
                k = int(np.argmax(~np.all(np.isfinite(Xs), axis=0)))
                raise RuntimeError(f"non-finite state after the interval ending at {t_nodes[k + 1]:g} s")
            out[key] = _group_errors(problem, Xs, Xn[:, 1:], prm)
        except RuntimeError as e:
            out[key] = {"failed": str(e).strip().splitlines()[-1][:200]}
    if problem.implicit_tendon:
        out.update(_implicit_errors(problem, tr, X, U, tr.algebraics(w)))
    return out


def _implicit_errors(problem, tr, X, U, V) -> dict:
    """The implicit tendon at the grid points: equilibrium residual, algebraic vs explicit fibre velocity."""
    model, p = problem.model, problem.parameters
    D = problem.deck.evaluate(tr.time)
    F = problem.implicit_dynamics.map(tr.n_points)
    res = np.array(F(X, U, V, D, p)[1])
    x = problem.layout("x").split(X)
    a = np.array(chain.outputs(problem, X, U, p, tr.n_points)[0])
    vM = model.evaluate("musculotendon", p=p, q=x["q"], qdot=x["qdot"], a=a, LM=x["fibre_lengths"])["vM"]
    rows = [MUSCLES.index(m) for m in problem.layout("v").get("fibre_velocities").members]
    return {"tendon_equilibrium": float(np.abs(res).max()),
            "fibre_velocity": float(np.abs(np.asarray(vM)[rows] - V).max())}


def _group_errors(problem, Xs, Xc, prm) -> dict:
    """The largest differences of the re-simulated states ``Xs`` from the collocation's ``Xc`` (mesh
    nodes as columns) by group; ``activation`` [1] compares the activations the muscles use (the
    EMG-to-activation chain's output, docs/model.md section 1.5)."""
    X = problem.layout("x")
    E = Xs - Xc
    out = {}
    groups = [("angle_deg", "q", np.degrees(1.0)), ("velocity_deg_s", "qdot", np.degrees(1.0)),
              ("activation", None, 1.0), ("fibre_length_mm", "fibre_lengths", 1e3)]
    for key, group, scale in groups:
        if group is None and problem.actuation == "muscle":
            n, L = Xs.shape[1], _interval_layout(problem)
            a = [np.array(chain.outputs(problem, Z, prm[L.ub], problem.parameters, n)[0]) for Z in (Xs, Xc)]
            out[key] = float(np.abs(a[0] - a[1]).max())
        elif group is not None and X.get(group) is not None:
            out[key] = float(np.abs(E[X[group]]).max() * scale)
    return out
