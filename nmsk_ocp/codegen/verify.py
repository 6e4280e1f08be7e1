"""Checking generated code against CasADi's virtual machine: sample inputs (the reference posture,
random in-range values), the comparison and the ``nmsk codegen --check`` table.

Example
-------
>>> print(format_check_table([{"function": "muscle_torques", "max_abs": 1e-14, "max_rel": 2e-16}]))
function        max abs error  max rel error  ok
-------------------------------------------------
muscle_torques      1.000e-14      2.000e-16  yes
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from nmsk_ocp.base.errors import DataError
from nmsk_ocp.base.layout import GROUPS
from nmsk_ocp.base.names import DECK, JOINT_RANGES_DEG, JOINTS, MUSCLES, N_JOINTS, N_MUSCLES, REFERENCE_POSTURE_DEG

from .toolchain import rename_function, same_signature

__all__ = ["CHAIN_RANGES", "CHECK_RTOL", "compare_functions", "format_check_table", "random_inputs", "reference_inputs",
           "verify_exported"]

#: The relative tolerance of ``nmsk codegen --check``.
CHECK_RTOL = 1e-12


#: Ranges of the EMG-to-activation chain's states (``Model.layout`` symbols) in :func:`random_inputs`:
#: the twitch filter's lags and the activation-dynamics state carry excitations and activations
#: (normalized, [0.01, 1] as ``u`` and ``a``); the fatigued fraction ``MF`` of a muscle is kept below
#: one half, where a fatigued muscle still has force to compare.
CHAIN_RANGES = {"twitch1": (0.01, 1.0), "twitch2": (0.01, 1.0), "ad": (0.01, 1.0), "MF": (0.0, 0.5)}


def _state_rows(model, kind: str | None, nnz: int):
    """(symbol, index) of each row of the ODE state ``x`` of model function ``kind``, or None.

    The rows come from the model's public :meth:`~nmsk_ocp.model.Model.layout` (its groups in the
    naming table :data:`~nmsk_ocp.base.layout.GROUPS`), so a state group the model adds (the
    EMG-to-activation chain's ``twitch1``, ``twitch2``, ``ad``, ``MF``) needs no change here: each
    row is the member's entry in the full-length vector of its symbol (``q``, ``a``, ``LM``, ...).
    """
    if model is None or kind not in model.state_names:
        return None
    lay = model.layout(kind)
    if lay.size != nnz:
        return None
    return [(GROUPS[g.name].symbol, GROUPS[g.name].members.index(m)) for g in lay.groups for m in g.members]


def _needed_symbols(f, model, kind) -> set:
    """The input names of ``f`` and the symbols of its ODE state's rows."""
    rows = _state_rows(model, kind, f.nnz_in(f.name_in().index("x"))) if "x" in f.name_in() else None
    return set(f.name_in()) | {sym for sym, _ in rows or ()}


def _assemble(f, values: dict, model, kind, fill) -> list[np.ndarray]:
    """Nonzeros of every input of ``f``: ``values[name]`` where it fits, ``x`` from its parts, else ``fill``."""
    out = []
    for i, name in enumerate(f.name_in()):
        nnz = f.nnz_in(i)
        rows = _state_rows(model, kind, nnz) if name == "x" else None
        if rows is not None:
            # a row of a state group without a value here (none so far) is drawn like an unnamed input
            v = np.array([values[sym][k] if sym in values else fill(1)[0] for sym, k in rows])
        elif name in values and np.size(values[name]) == nnz and f.sparsity_in(i).is_dense():
            v = np.asarray(values[name], dtype=float).ravel()
        else:
            v = fill(nnz)
        out.append(np.asarray(v, dtype=float))
    return out


def reference_inputs(f: ca.Function, model=None, kind: str | None = None) -> dict:
    """One sample of ``f``'s inputs by name: the reference posture and the model's ``p``.

    ``q`` is the semi-squat of ``names.REFERENCE_POSTURE_DEG`` (rad); velocities,
    accelerations, torques and deck motion are 0; activations and excitations
    0.1; fibre lengths the static equilibrium (compliant tendon); for a
    function with the EMG-to-activation chain's states (``twitch1``,
    ``twitch2``, ``ad``, ``MF``), the chain at rest with activations 0.1 and
    ``u`` the excitation that holds it (``Model.chain_at_rest``); ``p`` the model's
    ``p0``; an ODE state ``x`` of model function ``kind`` (default
    ``f.name()``) stacks these. Other inputs are 0. Arrays have ``f``'s shapes.

    Example
    -------
    >>> model = nm.build_model("consistent")                                   # doctest: +SKIP
    >>> reference_inputs(model.function("ode_excitation"), model)["x"].shape   # doctest: +SKIP
    (20, 1)
    """
    kind = kind or f.name()
    q = np.radians([REFERENCE_POSTURE_DEG[j] for j in JOINTS])
    a = np.full(N_MUSCLES, 0.1)
    values = {"q": q, "qdot": np.zeros(N_JOINTS), "qddot": np.zeros(N_JOINTS), "tau": np.zeros(N_JOINTS),
              "deck": np.zeros(len(DECK)), "a": a, "u": a.copy()}
    if model is not None:
        values["p"] = model.p0.copy()
        needed = _needed_symbols(f, model, kind)
        if model.compliant and "LM" in needed:
            values["LM"] = model.equilibrium_fibre_length(q, a)
        if needed & set(CHAIN_RANGES):
            # the chain at rest with a = 0.1 (the twitch lags and the activation-dynamics state equal
            # the neural drive, no fatigue) and the excitation that holds it there: their rows of the
            # ODE's xdot are 0 at this sample
            rest = model.chain_at_rest(a)
            values.update({GROUPS[g].symbol: v for g, v in rest.items() if g in GROUPS})
            values["u"] = rest["excitation"]
    nz = _assemble(f, values, model, kind, np.zeros)
    return {name: v.reshape(f.size_in(i), order="F") for i, (name, v) in enumerate(zip(f.name_in(), nz))}


def random_inputs(f: ca.Function, rng: np.random.Generator, model=None, kind: str | None = None) -> list:
    """One random in-range sample of ``f``'s inputs (nonzeros, in input order).

    Joint angles are uniform in ``names.JOINT_RANGES_DEG`` (rad); speeds in
    +/-3 rad/s, accelerations +/-20 rad/s^2, torques +/-150 N m, deck motion
    +/-0.1 (SI); activations and excitations in [0.01, 1]; fibre lengths in
    [0.7, 1.3] L0; the EMG-to-activation chain's states in
    :data:`CHAIN_RANGES` (normalized); ``p`` is ``p0`` scaled by U(0.95, 1.05);
    an ODE state ``x`` of model function ``kind`` (default ``f.name()``)
    stacks these. Inputs with other names are U(-1, 1).

    Example
    -------
    >>> f = model.function("ode_excitation")                                        # doctest: +SKIP
    >>> [v.size for v in random_inputs(f, np.random.default_rng(0), model)]         # doctest: +SKIP
    [20, 7, 9, 89]
    """
    kind = kind or f.name()
    lo = np.radians([JOINT_RANGES_DEG[j][0] for j in JOINTS])
    hi = np.radians([JOINT_RANGES_DEG[j][1] for j in JOINTS])
    values = {"q": rng.uniform(lo, hi), "qdot": rng.uniform(-3, 3, N_JOINTS),
              "qddot": rng.uniform(-20, 20, N_JOINTS), "tau": rng.uniform(-150, 150, N_JOINTS),
              "deck": rng.uniform(-0.1, 0.1, len(DECK)), "a": rng.uniform(0.01, 1, N_MUSCLES),
              "u": rng.uniform(0.01, 1, N_MUSCLES)}
    if model is not None:
        L0 = np.array([model.p0[model.index[f"{m}.L0"]] for m in MUSCLES])
        values["LM"] = L0 * rng.uniform(0.7, 1.3, N_MUSCLES)
        values["p"] = model.p0 * rng.uniform(0.95, 1.05, model.p0.size)
        # drawn last and only for a function that has them, so that the draws of every other
        # function (and the numbers its check reports for a seed) are those before the chain existed
        needed = _needed_symbols(f, model, kind)
        for sym, (low, high) in CHAIN_RANGES.items():
            if sym in needed:
                values[sym] = rng.uniform(low, high, N_MUSCLES)
    return _assemble(f, values, model, kind, lambda nnz: rng.uniform(-1, 1, nnz))


def compare_functions(fc: ca.Function, fvm: ca.Function, n_samples: int, rng, model=None, label=None,
                      kind=None) -> dict:
    """Max absolute and normwise-relative difference of ``fc`` and ``fvm`` on random samples.

    ``kind`` names the model function whose input ranges apply (default
    ``fvm``'s name). Returns ``{"function", "max_abs", "max_rel"}``; NaN in
    both counts as equal, in one only as an infinite error.
    """
    if not same_signature(fc, fvm):
        raise DataError(f"{label or fc.name()}: the compiled function's signature differs from the CasADi one")
    c_cols = [[] for _ in range(fvm.n_out())]
    v_cols = [[] for _ in range(fvm.n_out())]
    for _ in range(n_samples):
        nz = random_inputs(fvm, rng, model, kind)
        args = [ca.DM(fvm.sparsity_in(i), v) for i, v in enumerate(nz)]
        for k, (oc, ov) in enumerate(zip(fc.call(args), fvm.call(args))):
            c_cols[k].append(np.array(oc.nonzeros()))
            v_cols[k].append(np.array(ov.nonzeros()))
    max_abs = max_rel = 0.0
    for cs, vs in zip(c_cols, v_cols):
        c, v = np.concatenate(cs) if cs else np.zeros(0), np.concatenate(vs) if vs else np.zeros(0)
        if c.size == 0:
            continue
        both_nan = np.isnan(c) & np.isnan(v)
        diff = np.where(both_nan, 0.0, np.abs(c - v))
        diff = np.where(np.isnan(diff), np.inf, diff)
        scale = np.max(np.abs(np.where(np.isnan(v), 0.0, v)))
        err = float(np.max(diff))
        max_abs = max(max_abs, err)
        max_rel = max(max_rel, err / scale if scale > 0 else err)
    return {"function": label or fc.name(), "max_abs": max_abs, "max_rel": max_rel}


def format_check_table(rows, rtol=CHECK_RTOL) -> str:
    """The ``nmsk codegen --check`` table: one line per function, worst errors, verdict."""
    width = max([len("function")] + [len(r["function"]) for r in rows])
    lines = [f"{'function':<{width}}  {'max abs error':>13}  {'max rel error':>13}  ok",
             "-" * (width + 35)]
    for r in rows:
        ok = "yes" if r["max_rel"] <= rtol else "NO"
        lines.append(f"{r['function']:<{width}}  {r['max_abs']:13.3e}  {r['max_rel']:13.3e}  {ok}")
    return "\n".join(lines)


def verify_exported(exported, functions: dict, model=None, n_samples: int = 100, seed: int = 0) -> list[dict]:
    """Compare every function of an export (and its Jacobians) with the virtual machine.

    Parameters
    ----------
    exported : ExportedCode
        A compiled export (see :func:`nmsk_ocp.codegen.export_c`).
    functions : dict
        Name -> the casadi.Function exported under that name.
    model : Model, optional
        The model they came from (its parameters and states set the input ranges).
    n_samples, seed : int
        Random samples per function, and their seed.

    Returns
    -------
    list of dict
        One row per exported function (see :func:`compare_functions`).

    Example
    -------
    >>> verify_exported(export_c(model, ("muscle_torques",), "build/c/t", "t"),
    ...                 {"muscle_torques": model.function("muscle_torques")}, model)    # doctest: +SKIP
    [{'function': 'muscle_torques', 'max_abs': 0.0, 'max_rel': 0.0}]
    """
    rng = np.random.default_rng(seed)
    rows = []
    for entry in exported.manifest["functions"]:
        base = entry.get("jacobian_of") or entry["name"]
        vm = rename_function(functions[base], entry["symbol"]) if not entry.get("jacobian_of") \
            else rename_function(functions[base], entry["symbol"][len("jac_"):]).jacobian()
        rows.append(compare_functions(exported.function(entry["name"]), vm, n_samples, rng, model,
                                      label=entry["name"], kind=base))
    return rows
