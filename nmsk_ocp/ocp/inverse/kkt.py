"""Inverse KKT: the goal weights under which a measured trajectory satisfies the optimality conditions.

A trajectory ``w`` (the NLP's decision vector on the problem's grid) is an
optimum of the problem with goal weights ``theta`` when there are multipliers
``lambda`` of the constraints ``g(w) = 0`` and ``z`` of the bounds it sits on
such that the Lagrangian is stationary::

    sum_i theta_i grad J_i(w) + J_g(w)' lambda + z = 0            (rows of the decision variables)

For a fixed ``w`` this is linear in ``(theta, lambda, z)``. Variables fixed by
their bounds (the measured initial and final state) and variables on a bound
(within ``bound_tolerance`` of it, e.g. silent muscles) take a bound
multiplier of either sign, i.e. their rows leave the residual; their sign is
checked afterwards (``sign_violations``). Eliminating ``lambda`` by the
projection onto the null space of the constraint Jacobian (one sparse
factorization of the augmented system ``[W^-2 J'; J 0]``, ``W`` the row
weights, one solve per goal) leaves ``r(theta) = sum_i theta_i r_i`` with
``r_i = P grad J_i``, and the weights minimize the relative residual
``|r(theta)| / sum_i theta_i |r_i|`` on the simplex (``theta >= 0``,
``sum theta = 1``): on the unit columns a small QP in as many unknowns as
goals, solved exactly over the active sets; a goal with no effect is left out
(it would explain anything). Only the Gram matrix ``r_i' r_j`` is kept
(:class:`Projection`), so the weights for other goal scales cost nothing
(:func:`fit_weights`).

Every gradient is CasADi's exact one: the goals' values are the transcript's
``goal_values`` Function, differentiated once (``goal_gradients``), and the
constraint Jacobian is the transcript's ``jac_g``.

Example
-------
>>> fit = inverse_kkt(problem, w_measured, scales=[0.04, 0.13, 1e-3])     # doctest: +SKIP
>>> fit.weights.round(3), fit.residual, fit.determined                     # doctest: +SKIP
"""

from __future__ import annotations

import itertools
import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from nmsk_ocp.base.errors import DataError

#: Unknowns of the simplex QP above which it is solved by NNLS instead of over all active sets.
MAX_EXACT_GOALS = 10
#: Projected goal gradients whose norm is below this fraction of the raw gradient have no effect on the trial.
NO_EFFECT = 1e-6
#: Normalized projected gradients closer than this (cos, same direction) count as one goal on this trial.
COLLINEAR = 0.95


@dataclass
class KKTFit:
    """What the inverse KKT found (see the module docstring).

    Attributes
    ----------
    weights : ndarray (k,)
        Normalized goal weights (each goal divided by its scale), >= 0, sum 1.
    residual : float
        Relative stationarity residual ``|r(theta)| / sum_i theta_i |r_i|`` in [0, 1]:
        0 when the weights make the trajectory exactly stationary, 1 when the goals' projected
        gradients do not cancel at all.
    residual_abs : float
        ``|r(theta)|`` (objective units per decision variable).
    singular_values : ndarray (k,)
        Of the projected gradient matrix with unit columns, descending. The last is the
        residual direction; a second small one means two goals' effects cannot be separated.
    intervals : ndarray (k, 2)
        Per goal, the weights whose residual is within the tolerance of the best (see
        :func:`inverse_kkt`), clipped to [0, 1]: a measure of how well the trial pins the weight.
    determined : ndarray of bool (k,)
    indistinguishable : list of (i, j, cos)
        Pairs of undetermined goals whose projected gradients point (nearly) the same way, so
        weight moves between them without changing the residual.
    no_effect : list of int
        Goals whose gradient the constraints absorb entirely on this trial (left out of the fit:
        weight 0, interval [0, 1], not determined).
    counts : dict
        ``variables``, ``rows`` (in the residual), ``fixed``, ``on_bounds``, ``constraints``.
    sign_violations : int
        Variables on a bound whose implied multiplier has the wrong sign (pull into the bound
        is expected; a positive count says the measured active set is not exactly optimal).
    timing : dict
        Seconds: ``gradients``, ``projection``, ``qp``.
    column_norms : ndarray (k,)
        ``|r_i| / s_i``: each scaled goal's projected gradient norm.
    """

    weights: np.ndarray
    residual: float
    residual_abs: float
    singular_values: np.ndarray
    intervals: np.ndarray
    determined: np.ndarray
    indistinguishable: list = field(default_factory=list)
    no_effect: list = field(default_factory=list)
    counts: dict = field(default_factory=dict)
    sign_violations: int = 0
    timing: dict = field(default_factory=dict)
    column_norms: np.ndarray | None = None


def goal_gradients(transcript) -> ca.Function:
    """``(w, P) -> (n_w, n_goals)``: the exact gradient of each goal's unweighted value (integral plus
    endpoint) with respect to the decision vector, from the transcript's ``goal_values``.

    Example
    -------
    >>> G = np.array(goal_gradients(problem.transcript)(w, problem.transcript.parameter_values()))  # doctest: +SKIP
    """
    cache = transcript.__dict__.setdefault("_identify_cache", {})
    if "goal_gradients" not in cache:
        w, P = transcript.nlp["x"], transcript.nlp["p"]
        values = transcript.goal_values(w, P)
        cache["goal_gradients"] = ca.Function("goal_gradients", [w, P], [ca.jacobian(values, w).T], ["w", "P"],
                                              ["G"])
    return cache["goal_gradients"]


def _scipy_sparse(m):
    import scipy.sparse as sp
    m = ca.DM(m)
    rows, cols = m.sparsity().get_triplet()
    return sp.csc_matrix((np.array(m.nonzeros()), (rows, cols)), shape=m.shape)


def decision_index(transcript) -> np.ndarray:
    """The variable name of each entry of the decision vector ``[X; U; V]`` (states at the grid points,
    controls at the control points, algebraic variables at the grid points; point by point, as
    ``Transcript.pack`` lays them out)."""
    pr = transcript.problem
    names = [np.tile(np.array(pr.state_names, dtype=object), transcript.n_points),
             np.tile(np.array(pr.control_names, dtype=object), transcript.n_controls)]
    if transcript.nv:
        names.append(np.tile(np.array(pr.algebraic_names, dtype=object), transcript.n_points))
    return np.concatenate(names)


def complete_states(problem, w, unknown, P=None, iterations: int = 30, tol: float = 1e-10) -> np.ndarray:
    """Fill the unmeasured variables of ``w`` so that their own dynamics hold on the grid.

    ``unknown`` is a boolean mask over the decision vector (e.g. the activations). The rows
    solved are the collocation defects of the unknown states (row ``r`` of the dynamics block
    is the defect of state ``r mod nx`` in every scheme), the endpoint links that involve only
    unknown variables and controls (the steady start ``a(t0) = u(t0)``), and the implicit
    tendon's equilibrium. Gauss-Newton on the sparse normal equations (square systems
    converge in a few steps; the rest in the least-squares sense). Fixed variables stay fixed.

    Example
    -------
    >>> w = complete_states(problem, w, names_of_w.astype(str) == "activation_SOL")     # doctest: +SKIP
    """
    import scipy.sparse as sp
    import scipy.sparse.linalg as spl
    tr = problem.transcript
    P = tr.parameter_values() if P is None else P
    w = np.array(w, float)
    cols = np.flatnonzero(unknown & (tr.ubx - tr.lbx > 1e-12))
    if not cols.size:
        return w
    names = decision_index(tr)
    unknown_states = {n for n in names[cols] if n in problem.state_names}
    state_of_row = np.array(problem.state_names, dtype=object)[tr.blocks["dynamics"] % tr.nx]
    rows = [tr.blocks["dynamics"][np.isin(state_of_row, list(unknown_states))]]
    J0 = _scipy_sparse(tr.derivatives["jac_g"](w, P)[1]).tocsr()
    controls = np.zeros(w.size, bool)
    controls[tr.decision_layout.U] = True
    allowed = unknown | controls
    for r in tr.blocks.get("periodic_and_start", np.array([], int)):
        nz = J0[r].indices
        if nz.size and allowed[nz].all() and unknown[nz].any():
            rows.append(np.array([r]))
    for name, idx in tr.blocks.items():
        if name == "path:tendon_equilibrium":
            rows.append(idx)
    rows = np.concatenate(rows).astype(int)
    for _ in range(iterations):
        g, J = tr.derivatives["jac_g"](w, P)
        g = np.array(g).ravel()[rows]
        if np.abs(g).max(initial=0.0) < tol:
            break
        Js = _scipy_sparse(J).tocsr()[rows][:, cols]
        A = (Js.T @ Js).tocsc()
        mu = 1e-12 * max(A.diagonal().max(initial=0.0), 1e-300)
        w[cols] += spl.spsolve(A + mu * sp.identity(cols.size, format="csc"), -(Js.T @ g))
    return np.clip(w, tr.lbx, tr.ubx)


def simplex_least_squares(Q) -> np.ndarray:
    """``argmin theta' Q theta`` over the simplex (``theta >= 0``, ``sum theta = 1``), Q (k, k) PSD.

    Exact over all supports for up to :data:`MAX_EXACT_GOALS` goals (on each support the
    equality-constrained minimizer, from its KKT system in the least-squares sense, so a singular
    ``Q`` is fine); NNLS with the sum as a heavy row above.

    Example
    -------
    >>> simplex_least_squares(np.array([[1.0, -1.0], [-1.0, 1.0]])).round(6).tolist()
    [0.5, 0.5]
    """
    Q = np.asarray(Q, float)
    k = Q.shape[0]
    if k == 1:
        return np.ones(1)
    if k > MAX_EXACT_GOALS:
        from scipy.optimize import nnls
        L = np.linalg.cholesky(Q + 1e-14 * np.trace(Q) * np.eye(k)).T
        rho = 1e3 * np.linalg.norm(L)
        x, _ = nnls(np.vstack([L, rho * np.ones((1, k))]), np.r_[np.zeros(k), rho])
        return x / x.sum()
    best, best_val = None, np.inf
    for size in range(1, k + 1):
        for S in itertools.combinations(range(k), size):
            S = list(S)
            n = len(S)
            A = np.block([[Q[np.ix_(S, S)], np.ones((n, 1))], [np.ones((1, n)), np.zeros((1, 1))]])
            t = np.linalg.lstsq(A, np.r_[np.zeros(n), 1.0], rcond=None)[0][:n]
            if not np.all(np.isfinite(t)) or abs(t.sum() - 1.0) > 1e-6 or np.any(t < -1e-12):
                continue
            theta = np.zeros(k)
            theta[S] = np.clip(t, 0, None)
            theta /= theta.sum()
            val = float(theta @ Q @ theta)
            if val < best_val - 1e-15 * max(abs(best_val), 1e-300) or best is None:
                best, best_val = theta, val
    return best


def _intervals(Q, theta, margin, floor):
    """Per goal, the weights within the tolerated residual of the best (see :func:`inverse_kkt`): the
    ellipsoid ``r(theta)^2 <= r_tol^2`` on the simplex's plane, its extent along each weight."""
    k = theta.size
    r_min = float(np.sqrt(max(theta @ Q @ theta, 0.0)))
    ref = float(np.sqrt(np.clip(np.diag(Q), 0, None)) @ theta)
    r_tol = max((1.0 + margin) * r_min, floor * ref)
    # tangent space of the simplex: directions with sum 0
    Z = np.linalg.svd(np.ones((1, k)))[2][1:].T
    M = Z.T @ Q @ Z
    ev, V = np.linalg.eigh(M)
    big = ev > 1e-12 * max(ev.max(initial=0.0), 1e-300)
    budget = np.sqrt(max(r_tol ** 2 - r_min ** 2, 0.0))
    half = np.empty(k)
    for i in range(k):
        zi = Z[i] @ V                   # the goal's weight along each eigen-direction
        if np.any(np.abs(zi[~big]) > 1e-9):
            half[i] = np.inf
        else:
            half[i] = budget * np.sqrt(np.sum(zi[big] ** 2 / ev[big]))
    lo, hi = np.clip(theta - half, 0, 1), np.clip(theta + half, 0, 1)
    return np.column_stack([lo, hi]), half


@dataclass
class Projection:
    """The goals' stationarity residuals on one trajectory, the multipliers eliminated (raw goal units).

    ``gram`` (k, k): ``r_i' r_j`` of the projected (and row-weighted) gradients ``r_i``; ``raw_norms``:
    the norms of the gradients before the projection (same rows); ``bound_rows`` (n_on_bounds, k): each
    goal's residual on the rows of the variables on a bound (their implied multipliers), with
    ``bound_sign`` +1 at a lower and -1 at an upper bound; ``counts`` and ``timing`` as in :class:`KKTFit`.
    The weights follow from it for any scales (:func:`fit_weights`) without a new factorization.
    """

    gram: np.ndarray
    raw_norms: np.ndarray
    bound_rows: np.ndarray
    bound_sign: np.ndarray
    counts: dict
    timing: dict


def project_gradients(problem, w, bound_tolerance: float = 0.01, rows: str = "controls", P=None) -> Projection:
    """Each candidate goal's stationarity residual at trajectory ``w``, the constraint multipliers
    eliminated (the module docstring; parameters as :func:`inverse_kkt`)."""
    import scipy.sparse as sp
    import scipy.sparse.linalg as spl
    if rows not in ("all", "controls"):
        raise DataError(f"inverse KKT: rows must be 'all' or 'controls', got {rows!r}")
    tr = problem.transcript
    k = len(problem.goals)
    P = tr.parameter_values() if P is None else P
    w = np.asarray(w, float)
    t0 = time.perf_counter()
    G = np.array(goal_gradients(tr)(w, P)).reshape(w.size, k)
    Jg = _scipy_sparse(tr.derivatives["jac_g"](w, P)[1])
    t1 = time.perf_counter()
    lb, ub = tr.lbx, tr.ubx
    finite = np.isfinite(lb) & np.isfinite(ub)
    span = np.where(finite, ub - lb, np.inf)
    fixed = finite & (span <= 1e-12 * np.maximum(1.0, np.abs(np.where(finite, lb, 0.0))))
    tol = bound_tolerance * np.where(finite, span, 0.0)       # a one-sided bound: on it only when exactly on it
    at_lo = ~fixed & (w - lb <= tol)
    at_hi = ~fixed & (ub - w <= tol)
    free = ~fixed & ~at_lo & ~at_hi
    F = np.flatnonzero(free)
    m = Jg.shape[0]
    weight = np.ones(F.size)
    if rows == "controls":
        is_u = np.zeros(w.size, bool)
        is_u[tr.decision_layout.U] = True
        weight = np.where(is_u[F], 1.0, 1e4)       # state rows held (nearly) exactly
    JF = Jg[:, F]
    K = sp.bmat([[sp.diags(1.0 / weight ** 2), JF.T], [JF, -1e-10 * sp.identity(m)]], format="csc")
    sol = spl.splu(K).solve(np.vstack([G[F], np.zeros((m, k))]))
    R = sol[:F.size] / weight[:, None]            # weighted residual of each goal, multipliers eliminated
    lam = sol[F.size:]
    B = at_lo | at_hi
    # the residual rows are grad f - J' lam; on a lower bound they equal z_lo >= 0, on an upper -z_hi <= 0
    bound_rows = G[B] - Jg[:, B].T @ lam if B.any() else np.zeros((0, k))
    return Projection(gram=R.T @ R, raw_norms=np.linalg.norm(G[F] * weight[:, None], axis=0),
                      bound_rows=np.asarray(bound_rows), bound_sign=np.where(at_lo[B], 1.0, -1.0),
                      counts={"variables": int(w.size), "rows": int(F.size), "fixed": int(fixed.sum()),
                              "on_bounds": int(B.sum()), "constraints": int(m)},
                      timing={"gradients": t1 - t0, "projection": time.perf_counter() - t1})


def _theta_of(phi, c, i, value):
    """Weight ``i`` in the scaled units when its unit-column share is ``value`` and the others keep their
    relative shares (``phi`` the unit-column weights, ``c`` the column norms)."""
    rest = np.delete(phi, i)
    cr = np.delete(c, i)
    share = rest / rest.sum() if rest.sum() > 0 else np.full(rest.size, 1.0 / max(rest.size, 1))
    a = value / c[i]
    b = (1.0 - value) * float(np.sum(share / cr)) if rest.size else 0.0
    return float(a / (a + b)) if a + b > 0 else 0.0


def determined_half_widths(theta, phi, phi_half, act) -> np.ndarray:
    """Each goal's interval half-width in the weights ``theta`` [1], before any clipping to [0, 1].

    ``phi_half`` is the half-width of the active goals ``act`` in the unit-column weights ``phi``
    (from the residual's ellipsoid, unclipped, ``inf`` along a direction the trial does not bound);
    near the best weights ``theta_i`` is proportional to ``phi_i``, so the relative width carries
    over: ``half_i = theta_i * phi_half / phi_i``. Goals outside ``act``, and a goal at weight 0 whose
    ellipsoid has no width in ``phi`` terms, get ``inf``. Taking the width before clipping keeps an interval such
    as [-0.03, 0.18], reported as [0, 0.18], from counting as half as wide as it is.

    Example
    -------
    >>> determined_half_widths(np.array([0.5, 0.5]), np.array([0.5, 0.5]), np.array([0.05, 0.6]), [0, 1])
    array([0.05, 0.6 ])
    """
    theta = np.asarray(theta, float)
    half = np.full(theta.size, np.inf)
    for j, i in enumerate(act):
        if np.isfinite(phi_half[j]) and phi[i] > 0:
            half[i] = theta[i] * phi_half[j] / phi[i]
    return half


def fit_weights(proj: Projection, scales=None, interval_margin: float = 0.5, interval_floor: float = 0.05,
                determined_width: float = 0.1, determined_relative_width: float = 0.5) -> KKTFit:
    """The weights on the simplex for goals divided by ``scales`` (default 1), from a :class:`Projection`:
    the small QP (the relative residual minimized, so the scales set only the units), the residual,
    the singular values, the intervals and what is determined.

    A goal is determined when its interval's half-width, before clipping to [0, 1]
    (:func:`determined_half_widths`), is at most ``determined_width`` on the simplex and at most
    ``determined_relative_width`` times its own weight: a weight of 0.075 with an interval reaching
    0.18 is not determined, whatever the absolute width."""
    t0 = time.perf_counter()
    k = proj.gram.shape[0]
    scales = np.ones(k) if scales is None else np.asarray(scales, float)
    if scales.shape != (k,) or np.any(~np.isfinite(scales)) or np.any(scales <= 0):
        raise DataError(f"inverse KKT: scales must be {k} positive numbers, got {scales}")
    D = 1.0 / scales
    Q = proj.gram * np.outer(D, D)
    col = np.sqrt(np.clip(np.diag(Q), 0, None))
    no_effect = [i for i in range(k) if col[i] <= NO_EFFECT * max(proj.raw_norms[i] * D[i], 1e-300)]
    # a goal without effect would explain the trial trivially (zero residual at all the weight): it is
    # left out of the fit, its weight 0 and undetermined
    act = [i for i in range(k) if i not in no_effect]
    if not act:
        raise DataError("inverse KKT: no candidate goal has an effect on this trial (the constraints absorb "
                        "every goal's gradient); add goals the deck-driven motion depends on")
    nz = np.where(col > 0, col, 1.0)
    C = Q / np.outer(nz, nz)                      # the Gram matrix of the unit columns: cosines
    # the relative residual |R theta| / sum theta_i |r_i| is minimized: on the unit columns
    # (phi_i = theta_i |r_i|, normalized) a least-squares problem on the simplex, so no goal gains by a
    # small gradient and the answer does not depend on the scales, which only set the units
    A = np.ix_(act, act)
    phi = np.zeros(k)
    phi[act] = simplex_least_squares(C[A])
    theta = phi / nz
    theta /= theta.sum()
    r_abs = float(np.sqrt(max(theta @ Q @ theta, 0.0)))
    ref = float(col @ theta)
    residual = r_abs / ref if ref > 0 else 0.0
    sv = np.sqrt(np.clip(np.linalg.eigvalsh(C), 0, None))[::-1]
    intervals = np.tile([0.0, 1.0], (k, 1))
    iv, _ = _intervals(C[A], phi[act], interval_margin, interval_floor)
    intervals[act] = [[_theta_of(phi[act], nz[act], j, a), _theta_of(phi[act], nz[act], j, b)]
                      for j, (a, b) in enumerate(iv)]
    phi_half = _intervals(C[A], phi[act], interval_margin, interval_floor)[1]
    half = determined_half_widths(theta, phi, phi_half, act)
    # a goal at weight 0: its interval, symmetric about 0 before clipping, is [0, upper] after it, so
    # the upper end is its half-width; it is determined (absent) when that is small on the simplex
    zero = [i for j, i in enumerate(act) if phi[i] == 0 and np.isfinite(phi_half[j])]
    half[zero] = intervals[zero, 1]
    relative_ok = (half <= determined_relative_width * theta) | (theta == 0)
    determined = (half <= determined_width) & relative_ok & ~np.isin(np.arange(k), no_effect)
    pairs = []
    for i, j in itertools.combinations(range(k), 2):
        if determined[i] and determined[j] or col[i] == 0 or col[j] == 0:
            continue
        # the same direction: weight moves from one to the other at no cost (opposite directions are
        # the balance that fixes their ratio)
        if C[i, j] >= COLLINEAR:
            pairs.append((i, j, float(C[i, j])))
    zB = proj.bound_rows @ (theta * D)
    violations = int(np.sum(proj.bound_sign * zB < -1e-2 * max(np.abs(zB).max(initial=0.0), 1e-300)))
    return KKTFit(weights=theta, residual=residual, residual_abs=r_abs, singular_values=sv, intervals=intervals,
                  determined=determined, indistinguishable=pairs, no_effect=no_effect, counts=dict(proj.counts),
                  sign_violations=violations, column_norms=col,
                  timing={**proj.timing, "qp": time.perf_counter() - t0})


def inverse_kkt(problem, w, scales=None, bound_tolerance: float = 0.01, rows: str = "controls",
                interval_margin: float = 0.5, interval_floor: float = 0.05, determined_width: float = 0.1,
                P=None, determined_relative_width: float = 0.5) -> KKTFit:
    """The normalized goal weights that make trajectory ``w`` most nearly stationary (module docstring).

    Parameters
    ----------
    problem : OptimalControlProblem
        With the candidate goals (their weights are not used) and the measurement's grid,
        bounds and constraints.
    w : array
        The measured trajectory as the problem's decision vector.
    scales : array (k,), optional
        Each goal's value at its own pure optimum; goal ``i`` enters as ``J_i / scales[i]``, so
        the weights are unit-free (default 1).
    bound_tolerance : float
        A variable within this fraction of its bound range of a bound counts as on it [1].
    rows : {"controls", "all"}
        The stationarity rows in the residual: the controls only (the state rows then fix the
        multipliers exactly, the minimum principle's form), or all free variables alike.
    interval_margin, interval_floor : float
        A goal's interval holds the weights whose residual stays below
        ``max((1 + interval_margin) x best, interval_floor x sum_i theta_i |r_i|)`` [1]: up to half
        again the best residual, and at least a relative residual that cannot be told from zero.
    determined_width, determined_relative_width : float
        A goal is determined when its interval's half-width (before clipping) is at most
        ``determined_width`` (weights on the simplex) and at most ``determined_relative_width``
        times its weight [1].

    Returns
    -------
    KKTFit
    """
    proj = project_gradients(problem, w, bound_tolerance, rows, P)
    return fit_weights(proj, scales, interval_margin, interval_floor, determined_width, determined_relative_width)
