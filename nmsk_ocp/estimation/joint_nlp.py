"""Several trials' transcriptions as one NLP, their estimated variables shared where they are one.

Each trial is an optimal-control transcription (:mod:`nmsk_ocp.ocp.transcription`) whose
decision vector ends with its estimated variables ``e_k``. The joint decision vector is

    W = [core_1; ...; core_K; theta],    w_k = T_k W,

``core_k`` a trial's trajectories and ``theta`` every estimated variable once: a shared one (a
model parameter, an EMG gain of electrodes kept on) in one column for all trials, a per-trial one (an angle
bias) in its own. ``T_k`` is a constant selection, so the joint objective ``sum f_k``, the
stacked constraints and the exact derivatives are the trials' own, mapped:
``grad = sum T_k' grad_k``, ``jac = [J_k T_k]``, ``H = sum T_k' H_k T_k``.

:func:`covariance` gives the covariance of chosen variables at a solution from the KKT matrix
(the reduced Hessian's inverse, the constraints and the active bounds honoured).

Example
-------
>>> nlp = JointNLP([tr1, tr2], [["VAS.Fiso", "bias_0"], ["VAS.Fiso", "bias_0"]], shared={"VAS.Fiso"})  # doctest: +SKIP
>>> nlp.theta_names                                                                          # doctest: +SKIP
['VAS.Fiso', 'bias_0@0', 'bias_0@1']
"""

from __future__ import annotations

import atexit
import contextlib
import os
import sys

import casadi as ca
import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spl

from nmsk_ocp.base.errors import SolverError


class JointNLP:
    """The joint NLP of several transcripts (see the module docstring).

    Parameters
    ----------
    transcripts : list of Transcript
        One per trial, each with its estimated variables last in its decision vector.
    local_names : list of list of str
        The estimated variables of each transcript, in its order.
    shared : set of str
        The names that are one variable across trials; the others get ``name@k``.
    """

    def __init__(self, transcripts, local_names, shared):
        self.transcripts = list(transcripts)
        theta, index = [], {}
        maps = []
        for k, names in enumerate(local_names):
            cols = []
            for n in names:
                key = n if n in shared else f"{n}@{k}"
                if key not in index:
                    index[key] = len(theta)
                    theta.append(key)
                cols.append(index[key])
            maps.append(cols)
        self.theta_names = theta
        self.theta_index = index
        cores = [tr.decision_layout.size - tr.ne for tr in self.transcripts]
        self.core_offsets = np.concatenate([[0], np.cumsum(cores)]).astype(int)
        n_core = int(self.core_offsets[-1])
        self.n = n_core + len(theta)
        self.theta_slice = slice(n_core, self.n)
        self.selections = []
        #: per trial, the column of W each entry of its decision vector takes
        self.columns = []
        for k, tr in enumerate(self.transcripts):
            rows = np.arange(tr.decision_layout.size)
            cols = np.concatenate([self.core_offsets[k] + np.arange(cores[k]), n_core + np.array(maps[k], int)])
            self.columns.append(cols)
            self.selections.append(sp.csc_matrix((np.ones(rows.size), (rows, cols)),
                                                 shape=(tr.decision_layout.size, self.n)))
        self.parameter_sizes = [tr.n_parameters for tr in self.transcripts]
        self._build()

    def _build(self):
        W = ca.MX.sym("W", self.n)
        P = ca.MX.sym("P", int(sum(self.parameter_sizes)))
        sigma = ca.MX.sym("lam_f")
        ng = [tr.lbg.size for tr in self.transcripts]
        lam = ca.MX.sym("lam_g", int(sum(ng)))
        f, grad, gs, jacs, H = 0, 0, [], [], 0
        po, go = 0, 0
        for tr, T, npar, m in zip(self.transcripts, self.selections, self.parameter_sizes, ng):
            Tm = ca.DM(T)
            wk = ca.mtimes(Tm, W)
            pk = P[po: po + npar]
            lk = lam[go: go + m]
            fk, gfk = tr.derivatives["grad_f"](wk, pk)
            gk, jk = tr.derivatives["jac_g"](wk, pk)
            hk = tr.derivatives["hess_lag"](wk, pk, sigma, lk)
            hk = hk + hk.T - ca.diag(ca.diag(hk))              # triu -> symmetric, then mapped
            f += fk
            grad += ca.mtimes(Tm.T, gfk)
            gs.append(gk)
            jacs.append(ca.mtimes(jk, Tm))
            H += ca.mtimes(Tm.T, ca.mtimes(hk, Tm))
            po += npar
            go += m
        g = ca.vertcat(*gs)
        J = ca.vertcat(*jacs)
        self.nlp = {"x": W, "p": P, "f": f, "g": g}
        self.derivatives = {
            "grad_f": ca.Function("joint_grad_f", [W, P], [f, grad], ["x", "p"], ["f", "grad_f_x"]),
            "jac_g": ca.Function("joint_jac_g", [W, P], [g, J], ["x", "p"], ["g", "jac_g_x"]),
            "hess_lag": ca.Function("joint_hess_l", [W, P, sigma, lam], [ca.triu(H)],
                                    ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"]),
        }
        self.lbg = np.concatenate([tr.lbg for tr in self.transcripts])
        self.ubg = np.concatenate([tr.ubg for tr in self.transcripts])

    # ------------------------------------------------------------------ vectors
    def bounds(self):
        """``(lbx, ubx)`` of W: each trial's trajectory bounds, the estimated variables' once."""
        lo, hi = np.zeros(self.n), np.zeros(self.n)
        for tr, cols in zip(self.transcripts, self.columns):
            lo[cols], hi[cols] = tr.lbx, tr.ubx
        return lo, hi

    def pack(self, ws) -> np.ndarray:
        """W from the trials' decision vectors (a shared variable takes the last trial's value)."""
        W = np.zeros(self.n)
        for cols, w in zip(self.columns, ws):
            W[cols] = w
        return W

    def split(self, W) -> list:
        """The trials' decision vectors ``w_k = T_k W``."""
        return [T @ np.asarray(W, float) for T in self.selections]

    def parameters(self, Ps) -> np.ndarray:
        """The joint NLP parameter vector from the trials' own (``Transcript.parameter_values``)."""
        return np.concatenate([np.asarray(p, float) for p in Ps])


@contextlib.contextmanager
def quiet_c_output():
    """Silence what compiled code writes to the process's standard output (file descriptor 1)."""
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
            yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)


_RELEASE_SILENCED = []


def _silence_release_at_exit():
    """MUMPS prints its banner again when CasADi releases the solver, at the interpreter's exit:
    point file descriptor 1 at the null device then (once per process)."""
    if not _RELEASE_SILENCED:
        _RELEASE_SILENCED.append(True)
        atexit.register(lambda: (sys.stdout.flush(), os.dup2(os.open(os.devnull, os.O_WRONLY), 1)))


def _kkt_solve(K, R):
    """``K^-1 R`` by MUMPS (the sparse symmetric-indefinite solver Ipopt uses; on the KKT matrix of 2 s
    of a squat, 9468 rows: 0.33 s against 3.4 s for SuperLU), checked by its residual: CasADi's MUMPS
    returns ``R`` unchanged when the factorisation fails, so a failed or inaccurate solve is redone
    by SuperLU, and a singular matrix is a SolverError."""
    singular = SolverError("the KKT matrix at the estimate is singular: the data do not determine every "
                           "estimated variable; add priors or fix the ones the report flags")
    scale = max(1.0, float(abs(K).max()))

    def accurate(X):
        return np.all(np.isfinite(X)) and np.abs(K @ X - R).max() <= 1e-8 * scale * max(1.0, np.abs(X).max())
    try:
        Kd = ca.DM(K)
        with quiet_c_output():                  # MUMPS prints a banner per factorisation to fd 1
            lin = ca.Linsol("kkt", "mumps", Kd.sparsity())
            lin.sfact(Kd)
            lin.nfact(Kd)
            X = np.array(lin.solve(Kd, ca.DM(R)))
            _silence_release_at_exit()
        if accurate(X):
            return X
    except RuntimeError:
        pass
    try:
        X = spl.splu(K).solve(R)
    except RuntimeError:
        raise singular from None
    if not accurate(X):
        raise singular
    return X


def covariance(nlp: JointNLP, W, P, lam_g, lam_x, columns, active_tol: float = 1e-7):
    """The covariance of ``W[columns]`` at a solution: the inverse reduced Hessian's block.

    The objective must be a negative log-likelihood (the sensors' and the priors'). With ``K =
    [[H, J'], [J, 0]]`` over the free variables (those not held by an active bound) and the
    equality constraints, the top-left block of ``K^-1`` is ``Z (Z' H Z)^-1 Z'``, the
    constrained Fisher information's inverse; it is solved for the requested columns only.
    A requested variable on an active bound gets NaN (its uncertainty is one-sided).

    Returns ``(cov (k, k), on_bound (k,) bool)``.
    """
    d = nlp.derivatives
    H = d["hess_lag"](W, P, 1.0, lam_g).sparse()
    H = (H + H.T - sp.diags(H.diagonal())).tocsc()
    J = d["jac_g"](W, P)[1].sparse().tocsc()
    lbx, ubx = nlp.bounds()
    held = (np.abs(lam_x) > 0) & ((np.abs(W - lbx) < active_tol) | (np.abs(W - ubx) < active_tol))
    held |= lbx == ubx
    free = np.flatnonzero(~held)
    pos = -np.ones(nlp.n, int)
    pos[free] = np.arange(free.size)
    eq = np.flatnonzero(np.abs(nlp.ubg - nlp.lbg) < 1e-12)
    Hf = H[free][:, free]
    Jf = J[eq][:, free]
    K = sp.bmat([[Hf, Jf.T], [Jf, None]], format="csc")
    K.sum_duplicates()
    K.sort_indices()                            # CasADi reads a CSC matrix's indices as sorted
    cols = np.asarray(columns, int)
    on_bound = pos[cols] < 0
    cov = np.full((cols.size, cols.size), np.nan)
    ok = np.flatnonzero(~on_bound)
    if ok.size:
        R = np.zeros((K.shape[0], ok.size))
        R[pos[cols[ok]], np.arange(ok.size)] = 1.0
        X = _kkt_solve(K, R)
        C = X[pos[cols[ok]], :]
        cov[np.ix_(ok, ok)] = 0.5 * (C + C.T)
    return cov, on_bound
