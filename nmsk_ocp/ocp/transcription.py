"""Direct collocation: an optimal-control problem turned into one NLP, built once.

Schemes on a uniform mesh of ``n_intervals`` intervals of length ``h``:

* ``trapezoidal``: states and controls at the mesh nodes;
  ``x[k+1] - x[k] = h/2 (f[k] + f[k+1])``; trapezoidal quadrature; controls
  linear between nodes.
* ``hermite-simpson`` (separated form, as Moco): states at the nodes and the
  interval midpoints, controls at the nodes with the midpoint control the
  average of its neighbours (Moco's default), i.e. controls linear between
  nodes;
  ``x[m] = (x[k] + x[k+1])/2 + h/8 (f[k] - f[k+1])``,
  ``x[k+1] - x[k] = h/6 (f[k] + 4 f[m] + f[k+1])``; Simpson quadrature.
* ``radau``: Legendre-Gauss-Radau collocation of degree ``d`` per interval
  (states at the interval start and the ``d`` Radau points, the last one the
  interval end), controls constant over each interval; Radau quadrature.

The model's ODE is one SX Function, mapped over every grid point at once;
the goals' integrands and path constraints likewise. Everything nonlinear is
a function of one grid point's state and control ``z = (x, u)``, and the
grid points' ``z`` are a constant linear map of the decision vector, so the
exact Jacobian and Hessian of the Lagrangian are assembled from small
per-point SX derivatives (built in milliseconds) instead of differentiating
the whole NLP graph. The deck motion at the grid points, the
goals' reference data and the model parameters are NLP *parameters*, so a
new deck motion or parameter vector reuses the same NLP. Derivatives, the
Hessian of the Lagrangian included, are CasADi's exact ones.

Algebraic variables (the implicit compliant tendon's normalized fibre
velocities, ``problem.algebraic_names``) have a value at every grid point,
like the states but without defects; they enter the ODE (``dLM/dt = vM
Vmax``) and the tendon-fibre equilibrium, a path constraint at every grid
point (``path:tendon_equilibrium``), so at each point where the dynamics are
collocated the fibre velocity is the one the equilibrium gives. (Controls
would not do: Hermite-Simpson's midpoint control is the mean of its nodes
and Radau's is constant per interval, leaving the equilibrium at the inner
points overdetermined.) The decision vector is ``[X; U_control; V]``.

Example
-------
>>> import nmsk_ocp as nm
>>> from nmsk_ocp.ocp import OptimalControlProblem, DirectCollocation, goals
>>> ocp = OptimalControlProblem(nm.build_model("consistent"), duration=0.5, goals=[goals.Effort()],
...                             transcription=DirectCollocation("trapezoidal", n_intervals=5))
>>> ocp.transcript.time.size
6
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from nmsk_ocp.base.errors import DataError
from nmsk_ocp.base.layout import Layout
from nmsk_ocp.base.names import DECK

from ..config.keys import nearest_hint
from .chain import steady_pairs
from .sample import Sample

#: Transcription schemes.
SCHEMES = ("trapezoidal", "hermite-simpson", "radau")


class DirectCollocation:
    """How to transcribe: the collocation scheme and the mesh.

    Parameters
    ----------
    scheme : {"trapezoidal", "hermite-simpson", "radau"}
    n_intervals : int
        Number of uniform mesh intervals.
    degree : int
        Collocation points per interval (``radau`` only).

    Example
    -------
    >>> DirectCollocation("hermite-simpson", n_intervals=50)
    DirectCollocation(scheme='hermite-simpson', n_intervals=50)
    """

    def __init__(self, scheme: str = "hermite-simpson", n_intervals: int = 50, degree: int = 3):
        if scheme not in SCHEMES:
            raise DataError(f"transcription scheme must be one of {', '.join(SCHEMES)}, got {scheme!r}"
                            f"{nearest_hint(scheme, SCHEMES)}")
        if int(n_intervals) != n_intervals or n_intervals < 1:
            raise DataError(f"n_intervals must be a positive integer, got {n_intervals!r}")
        if int(degree) != degree or not 1 <= degree <= 9:
            raise DataError(f"degree must be an integer in 1..9, got {degree!r}")
        self.scheme = scheme
        self.n_intervals = int(n_intervals)
        self.degree = int(degree)

    def __repr__(self):
        extra = f", degree={self.degree}" if self.scheme == "radau" else ""
        return f"DirectCollocation(scheme={self.scheme!r}, n_intervals={self.n_intervals}{extra})"

    def describe(self) -> dict:
        """The settings as a plain dict."""
        d = {"scheme": self.scheme, "n_intervals": self.n_intervals}
        if self.scheme == "radau":
            d["degree"] = self.degree
        return d

    def build(self, problem) -> "Transcript":
        """The NLP of ``problem`` (see :class:`Transcript`)."""
        return Transcript(problem, self)


def _radau_matrices(d):
    """Collocation points tau (d+1, with 0), derivative matrix C and quadrature weights B."""
    tau = np.append(0.0, ca.collocation_points(d, "radau"))
    C = np.zeros((d + 1, d + 1))
    B = np.zeros(d + 1)
    for j in range(d + 1):
        # Lagrange basis polynomial j through the points tau
        coef = np.poly1d([1.0])
        for r in range(d + 1):
            if r != j:
                coef *= np.poly1d([1.0, -tau[r]]) / (tau[j] - tau[r])
        dcoef = np.polyder(coef)
        for r in range(d + 1):
            C[j, r] = dcoef(tau[r])
        B[j] = np.polyint(coef)(1.0)
    return tau, C, B


class Transcript:
    """The NLP of one problem: decision variables, constraints, objective, bounds.

    Built by :meth:`DirectCollocation.build` (through ``problem.transcript``).

    Attributes
    ----------
    time : ndarray (n_points,)
        Times of the grid points [s] (mesh nodes, plus midpoints or Radau points).
    is_node : ndarray of bool (n_points,)
        Which grid points are mesh nodes.
    control_time : ndarray (n_controls,)
        Times of the control decision variables (nodes; interval starts for radau).
    nlp : dict
        ``{"x", "p", "f", "g"}`` (MX) for :func:`casadi.nlpsol`.
    lbx, ubx, lbg, ubg : ndarray
        Bounds of the decision variables and constraints.
    blocks : dict name -> ndarray of int
        Which rows of ``g`` are what: ``dynamics`` (the collocation defects),
        ``periodic_and_start`` (periodicity, steady start), ``path:<name>``
        (``path:tendon_equilibrium``: the implicit compliant tendon's).
    nv : int
        Number of algebraic variables per grid point (:meth:`algebraics`).
    derivatives : dict of casadi.Function
        ``grad_f``, ``jac_g``, ``hess_lag`` in the signatures Ipopt's CasADi
        interface takes as options: exact, assembled from per-point SX
        derivatives (``A' blockdiag(H_k) A``, z = A w the grid points' states
        and controls).
    goal_values : casadi.Function
        ``(w, P) -> (n_goals,)``: each goal's unweighted value (integral + endpoint).
    control_interpolation : {"linear", "constant"}
        How the controls vary between control points (the re-simulation uses it).

    Example
    -------
    >>> tr = ocp.transcript          # doctest: +SKIP
    >>> tr.nlp["x"].numel()          # doctest: +SKIP
    """

    def __init__(self, problem, dc: DirectCollocation):
        self.problem = problem
        self.scheme = dc.scheme
        self.N = N = dc.n_intervals
        self.h = h = problem.duration / N
        t0 = problem.start
        nx, nu = len(problem.state_names), len(problem.control_names)
        self.nx, self.nu = nx, nu
        model = problem.model
        nodes = t0 + h * np.arange(N + 1)
        if dc.scheme == "trapezoidal":
            self.time = nodes
            self.is_node = np.ones(N + 1, bool)
            self.control_time = nodes
            self.control_interpolation = "linear"
        elif dc.scheme == "hermite-simpson":
            self.time = t0 + 0.5 * h * np.arange(2 * N + 1)
            self.is_node = np.arange(2 * N + 1) % 2 == 0
            self.control_time = nodes
            self.control_interpolation = "linear"
        else:
            d = dc.degree
            tau, self._C, self._B = _radau_matrices(d)
            self.time = np.concatenate([[t0]] + [t0 + h * (k + tau[1:]) for k in range(N)])
            self.is_node = np.zeros(self.time.size, bool)
            self.is_node[::d] = True
            self.control_time = nodes[:-1]
            self.control_interpolation = "constant"
            self.degree = d
        # the final time is exact, not a sum of steps
        self.time[-1] = problem.end
        npts, ncp = self.time.size, self.control_time.size
        self.n_points, self.n_controls = npts, ncp

        # NLP parameters: deck at the grid points, goal references, model parameters
        self._ref_rows = [self._reference_rows(g, self.time, problem) for g in problem.goals]
        nref = sum(self._ref_rows)
        nd = len(DECK)
        self.n_parameters = nd * npts + nref * npts + model.p0.size
        nv = self.nv = len(problem.algebraic_names)
        ne = self.ne = problem.n_estimated
        nz = nx + nu + nv + ne
        #: The blocks of the decision vector and of the NLP parameters.
        self.decision_layout = Layout.sized("w", X=nx * npts, U=nu * ncp, V=nv * npts, E=ne)
        self.parameter_layout = Layout.sized("P", deck=nd * npts, reference=nref * npts, p=model.p0.size)
        Wl, Pl = self.decision_layout, self.parameter_layout
        w = ca.MX.sym("w", Wl.size)
        P = ca.MX.sym("P", self.n_parameters)
        X = ca.reshape(w[Wl.X], nx, npts)
        Ud = ca.reshape(w[Wl.U], nu, ncp)
        V = ca.reshape(w[Wl.V], nv, npts)
        E = w[Wl.E]
        D = ca.reshape(P[Pl.deck], nd, npts)
        R = ca.reshape(P[Pl.reference], nref, npts)
        p = P[Pl.p]
        M = ca.DM(self._control_matrix())                      # controls at points = Ud M
        U = ca.mtimes(Ud, M)
        # per grid point: z = (x, u[, v][, e]); the estimated variables repeat at every point
        Z = ca.vertcat(X, U, *([V] if nv else []), *([ca.repmat(E, 1, npts)] if ne else []))
        T = ca.DM(self.time).T

        # every nonlinear piece is a function of one grid point, built once in SX
        pt = self._point_functions()
        nc = pt["point"].size1_out(2)
        F, Lv, Cv = pt["point"].map(npts)(T, Z, D, R, p)

        # constant linear maps: z-stack from w, defects = Dw w + Df vec(F), periodicity
        Fs = ca.MX.sym("F", nx, npts)
        defects = self._defects(X, Fs)
        per = self._endpoint_links(X, Ud, V)
        lin = ca.Function("lin", [w, Fs], [ca.jacobian(ca.vec(Z), w), ca.jacobian(ca.vec(defects), w),
                                           ca.jacobian(ca.vec(defects), ca.vec(Fs)), ca.jacobian(per, w)])
        A, Dw, Df, Jper = (ca.sparsify(v) for v in lin(np.zeros(w.numel()), np.zeros((nx, npts))))
        g_dyn = ca.mtimes(Dw, w) + ca.mtimes(Df, ca.vec(F))
        g = ca.vertcat(g_dyn, ca.mtimes(Jper, w), ca.vec(Cv))
        n_dyn, n_per = int(g_dyn.numel()), int(per.numel())
        self.blocks = {"dynamics": np.arange(n_dyn)}
        if n_per:
            self.blocks["periodic_and_start"] = n_dyn + np.arange(n_per)
        # path constraints: all of them at point 0, then at point 1, ... (vec of nc x npts)
        lo_pts, hi_pts, row = [], [], 0
        for (name, _, lo, hi), k in zip(self.path_constraints, self._path_rows):
            lo_pts.append(np.broadcast_to(np.asarray(lo, float).reshape(-1, 1), (k, npts)))
            hi_pts.append(np.broadcast_to(np.asarray(hi, float).reshape(-1, 1), (k, npts)))
            idx = (np.arange(npts)[:, None] * nc + row + np.arange(k)[None, :]).ravel()
            self.blocks[f"path:{name}"] = n_dyn + n_per + np.sort(idx)
            row += k
        lbg = [np.zeros(n_dyn + n_per)] + ([np.vstack(lo_pts).ravel(order="F")] if nc else [])
        ubg = [np.zeros(n_dyn + n_per)] + ([np.vstack(hi_pts).ravel(order="F")] if nc else [])

        # objective: per-goal integrals by the scheme's quadrature, plus endpoints
        ng = len(problem.goals)
        weights = np.array([gl.weight for gl in problem.goals], float)
        Wq = self.quadrature_weights()
        i0, i1 = slice(0, nz), slice(nz * (npts - 1), nz * npts)
        ends_in = [self.time[0], Z[:, 0], D[:, 0], R[:, 0], self.time[-1], Z[:, -1], D[:, -1], R[:, -1], p]
        values = ca.mtimes(Lv, ca.DM(Wq)) + pt["endpoint"](*ends_in)
        J = ca.dot(ca.DM(weights), values) if ng else ca.MX(0)
        self.nlp = {"x": w, "p": P, "f": J, "g": g}
        self.lbg, self.ubg = np.concatenate(lbg), np.concatenate(ubg)
        self.goal_values = ca.Function("goal_values", [w, P], [values], ["w", "P"], ["values"])
        self._unpack = ca.Function("unpack", [w], [X, U, Ud], ["w"], ["X", "U", "Ucontrol"])
        self._unpack_v = ca.Function("unpack_v", [w], [V], ["w"], ["V"])
        self._unpack_e = ca.Function("unpack_e", [w], [E], ["w"], ["E"])
        self.lbx, self.ubx = self._variable_bounds()

        # exact derivatives assembled from the per-point derivative Functions (mapped)
        CL = ca.DM(np.outer(weights, Wq)) if ng else ca.DM(0, npts)
        A01 = ca.vertcat(A[i0, :], A[i1, :])
        Jode, Jc = pt["jac"].map(npts)(T, Z, D, R, p)
        jac_g = ca.vertcat(Dw + ca.mtimes(Df, ca.mtimes(_blockdiag(Jode, nz, npts), A)), Jper,
                           ca.mtimes(_blockdiag(Jc, nz, npts), A))
        G = pt["grad"].map(npts)(T, Z, D, R, p, CL)
        grad_f = ca.mtimes(A.T, ca.vec(G)) + ca.mtimes(A01.T, pt["endpoint_grad"](*ends_in, ca.DM(weights)))
        sigma = ca.MX.sym("lam_f")
        lam = ca.MX.sym("lam_g", g.numel())
        mu = ca.reshape(ca.mtimes(Df.T, lam[:n_dyn]), nx, npts)
        nu_ = ca.reshape(lam[n_dyn + n_per:], nc, npts)
        Hp = pt["hess"].map(npts)(T, Z, D, R, p, mu, sigma * CL, nu_)
        H = ca.mtimes(A.T, ca.mtimes(_blockdiag(Hp, nz, npts), A))
        H += ca.mtimes(A01.T, ca.mtimes(pt["endpoint_hess"](*ends_in, sigma * ca.DM(weights)), A01))
        H = ca.triu(H)
        self.derivatives = {
            "grad_f": ca.Function("nlp_grad_f", [w, P], [J, grad_f], ["x", "p"], ["f", "grad_f_x"]),
            "jac_g": ca.Function("nlp_jac_g", [w, P], [g, jac_g], ["x", "p"], ["g", "jac_g_x"]),
            "hess_lag": ca.Function("nlp_hess_l", [w, P, sigma, lam], [H],
                                    ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"]),
        }

    # ------------------------------------------------------------------ pieces
    @staticmethod
    def _reference_rows(goal, time, problem):
        ref = goal_reference(goal, problem, time)
        if ref is None:
            return 0
        ref = np.atleast_2d(np.asarray(ref, float))
        if ref.shape[1] != time.size:
            raise DataError(f"goal {goal!r}: reference(time) must return (k, {time.size}), got {ref.shape}")
        return ref.shape[0]

    def _control_matrix(self) -> np.ndarray:
        """M (n_controls x n_points): the controls at the grid points are ``U_control M``."""
        M = np.zeros((self.n_controls, self.n_points))
        if self.scheme == "trapezoidal":
            np.fill_diagonal(M, 1.0)
        elif self.scheme == "hermite-simpson":
            for k in range(self.N + 1):
                M[k, 2 * k] = 1.0
            for k in range(self.N):                  # midpoint control: the mean of its nodes (Moco)
                M[k, 2 * k + 1] = M[k + 1, 2 * k + 1] = 0.5
        else:
            d = self.degree
            M[0, 0] = 1.0
            for k in range(self.N):                  # constant over each interval
                M[k, k * d + 1: k * d + d + 1] = 1.0
        return M

    def _endpoint_links(self, X, Ud, V):
        """Linear equalities between the ends: periodicity, and the steady start a(t0) = u(t0)."""
        pr = self.problem
        rows = []
        for k in pr.periodic_names:
            if k in pr.state_names:
                i = pr.state_names.index(k)
                rows.append(X[i, -1] - X[i, 0])
            elif k in pr.algebraic_names:
                i = pr.algebraic_names.index(k)
                rows.append(V[i, -1] - V[i, 0])
            else:
                j = pr.control_names.index(k)
                rows.append(Ud[j, -1] - Ud[j, 0])
        if pr.steady_start:
            # the activation chain at rest at t0: its states equal u(t0) (linear in w; ocp/chain.py)
            for state, control in steady_pairs(pr):
                rows.append(X[pr.state_names.index(state), 0] - Ud[pr.control_names.index(control), 0])
        return ca.vertcat(*rows) if rows else ca.MX(0, 1)

    def _defects(self, X, F):
        h, N = self.h, self.N
        if self.scheme == "trapezoidal":
            return X[:, 1:] - X[:, :-1] - h / 2 * (F[:, 1:] + F[:, :-1])
        if self.scheme == "hermite-simpson":
            xk, xm, xn = X[:, 0:-1:2], X[:, 1::2], X[:, 2::2]
            fk, fm, fn = F[:, 0:-1:2], F[:, 1::2], F[:, 2::2]
            interp = xm - 0.5 * (xk + xn) - h / 8 * (fk - fn)
            simpson = xn - xk - h / 6 * (fk + 4 * fm + fn)
            return ca.vertcat(interp, simpson)
        d, C = self.degree, self._C
        rows = []
        for k in range(N):
            Xk = X[:, k * d: k * d + d + 1]                   # start + d Radau points
            dX = ca.mtimes(Xk, ca.DM(C[:, 1:]))               # derivative of the interpolant at tau_1..d
            rows.append(dX - h * F[:, k * d + 1: k * d + d + 1])
        return ca.horzcat(*rows)

    def quadrature_weights(self) -> np.ndarray:
        """Weights [s] of the grid points in the integral of a goal (sum = duration)."""
        h, N = self.h, self.N
        wq = np.zeros(self.n_points)
        if self.scheme == "trapezoidal":
            wq[:-1] += h / 2
            wq[1:] += h / 2
        elif self.scheme == "hermite-simpson":
            for k in range(N):
                wq[2 * k] += h / 6
                wq[2 * k + 1] += 4 * h / 6
                wq[2 * k + 2] += h / 6
        else:
            d = self.degree
            for k in range(N):
                wq[k * d + 1: k * d + d + 1] += h * self._B[1:]
        return wq

    def _point_functions(self) -> dict:
        """The per-grid-point SX Functions and their exact derivatives in z = (x, u).

        ``point(t, z, deck, ref, p) -> (xdot, L, C)``: the ODE, the goals'
        integrands, the path constraints; ``jac`` their Jacobians, ``grad``
        of ``c' L``, ``hess`` of ``mu' xdot + c' L + nu' C``; ``endpoint``
        (the goals' endpoint terms) with its gradient and Hessian of ``c' E``.
        """
        pr = self.problem
        nx, nu, nv, ne = self.nx, self.nu, self.nv, self.ne
        ng = len(pr.goals)
        nref = sum(self._ref_rows)

        def symbols(tag=""):
            return (ca.SX.sym("t" + tag), ca.SX.sym("z" + tag, nx + nu + nv + ne), ca.SX.sym("deck" + tag, len(DECK)),
                    ca.SX.sym("ref" + tag, nref))

        Z = pr.point_layout

        def physics_p(z, p):
            """The parameter vector the physics sees (the estimated model parameters substituted)."""
            return pr.estimated.effective_parameters(p, z[Z.e]) if ne else p

        def sample(t, z, dk, p, ref):
            return Sample(pr, t, z[Z.x], z[Z.u], dk, physics_p(z, p), ref, v=z[Z.v] if nv else None,
                          e=z[Z.e] if ne else None)

        def samples(t, z, dk, r, p):
            """One Sample per goal (each with its own reference rows)."""
            out, off = [], 0
            for k in self._ref_rows:
                out.append(sample(t, z, dk, p, r[off: off + k] if k else None))
                off += k
            return out

        t, z, dk, r = symbols()
        p = ca.SX.sym("p", pr.model.p0.size)
        if nv:
            xdot = pr.implicit_dynamics(z[Z.x], z[Z.u], z[Z.v], dk, physics_p(z, p))[0]
        else:
            xdot = pr.model.function(pr.ode_name)(z[Z.x], z[Z.u], dk, physics_p(z, p))
        L = []
        for g, s in zip(pr.goals, samples(t, z, dk, r, p)):
            e = g.integrand(s)
            L.append(ca.SX(0) if e is None else _scalar(e, g, "integrand"))
        L = ca.vertcat(*L) if L else ca.SX(0, 1)
        s_any = sample(t, z, dk, p, None)
        C, self._path_rows = [], []
        for name, fn, _, _ in self.path_constraints:
            e = ca.SX(fn(s_any))
            if e.size2() != 1:
                raise DataError(f"path constraint '{name}': the expression must be a column, got {e.shape}")
            C.append(e)
            self._path_rows.append(e.numel())
        C = ca.vertcat(*C) if C else ca.SX(0, 1)
        ins = [t, z, dk, r, p]
        names = ["t", "z", "deck", "ref", "p"]
        c = ca.SX.sym("c", ng)
        mu, nu_ = ca.SX.sym("mu", nx), ca.SX.sym("nu", C.numel())
        lag = ca.dot(mu, xdot) + ca.dot(c, L) + ca.dot(nu_, C)
        out = {
            "point": ca.Function("point", ins, [xdot, L, C], names, ["xdot", "L", "C"]),
            "jac": ca.Function("point_jac", ins, [ca.jacobian(xdot, z), ca.jacobian(C, z)], names,
                               ["jac_xdot", "jac_C"]),
            "grad": ca.Function("point_grad", ins + [c], [ca.gradient(ca.dot(c, L), z)], names + ["c"], ["g"]),
            "hess": ca.Function("point_hess", ins + [mu, c, nu_], [ca.hessian(lag, z)[0]],
                                names + ["mu", "c", "nu"], ["H"]),
        }
        t0, z0, d0, r0 = symbols("0")
        t1, z1, d1, r1 = symbols("1")
        E = []
        for g, s0, s1 in zip(pr.goals, samples(t0, z0, d0, r0, p), samples(t1, z1, d1, r1, p)):
            e = g.endpoint(s0, s1)
            E.append(ca.SX(0) if e is None else _scalar(e, g, "endpoint"))
        E = ca.vertcat(*E) if E else ca.SX(0, 1)
        eins = [t0, z0, d0, r0, t1, z1, d1, r1, p]
        z01 = ca.vertcat(z0, z1)
        out["endpoint"] = ca.Function("endpoint", eins, [E])
        out["endpoint_grad"] = ca.Function("endpoint_grad", eins + [c], [ca.gradient(ca.dot(c, E), z01)])
        out["endpoint_hess"] = ca.Function("endpoint_hess", eins + [c], [ca.hessian(ca.dot(c, E), z01)[0]])
        return out

    @property
    def path_constraints(self) -> list:
        """The path constraints transcribed: the problem's, then the implicit tendon's equilibrium."""
        pr = self.problem
        out = list(pr.path_constraints)
        if pr.implicit_tendon:
            k = len(pr.algebraic_names)
            out.append(("tendon_equilibrium", lambda s: s.tendon_equilibrium, np.zeros(k), np.zeros(k)))
        return out

    def _variable_bounds(self):
        """``(lbx, ubx)``: the bounds of the decision vector ``[X; U_control; V]``."""
        pr = self.problem
        blocks = [self._bounds_grid(pr.state_names, self.n_points),
                  self._bounds_grid(pr.control_names, self.n_controls),
                  self._bounds_grid(pr.algebraic_names, self.n_points)]
        if self.ne:
            blocks.append((pr.estimated.lower, pr.estimated.upper))
        return (np.concatenate([lo.ravel(order="F") for lo, _ in blocks]),
                np.concatenate([hi.ravel(order="F") for _, hi in blocks]))

    def _bounds_grid(self, names, n):
        """Lower and upper bounds (len(names), n) of the variables ``names`` at ``n`` points: the
        path bound everywhere, narrowed by the initial bound at the first point and by the final
        bound at the last."""
        lo, hi = np.zeros((len(names), n)), np.zeros((len(names), n))
        for i, name in enumerate(names):
            b = self.problem.bounds(name)
            lo[i], hi[i] = b["path"]
            for j, end in ((0, "initial"), (-1, "final")):
                lo[i, j], hi[i, j] = max(b["path"][0], b[end][0]), min(b["path"][1], b[end][1])
        return lo, hi

    # ------------------------------------------------------------------ numbers
    def parameter_values(self) -> np.ndarray:
        """The NLP parameter vector for the problem as it stands: deck, references, model p."""
        pr = self.problem
        D = pr.deck.evaluate(self.time) if pr.deck is not None else np.zeros((len(DECK), self.n_points))
        refs = [np.atleast_2d(np.asarray(goal_reference(g, pr, self.time), float)) for g, k in
                zip(pr.goals, self._ref_rows) if k]
        R = np.vstack(refs) if refs else np.zeros((0, self.n_points))
        return np.concatenate([np.asarray(D, float).ravel(order="F"), R.ravel(order="F"), pr.parameters])

    def unpack(self, w):
        """``(X (nx, n_points), U (nu, n_points), U_control (nu, n_controls))`` from a decision vector."""
        X, U, Ud = self._unpack(w)
        return np.array(X), np.array(U), np.array(Ud)

    def algebraics(self, w) -> np.ndarray:
        """The algebraic variables ``V (nv, n_points)`` of a decision vector (``problem.algebraic_names``)."""
        return np.array(self._unpack_v(w)).reshape(self.nv, self.n_points)

    def estimates(self, w) -> np.ndarray:
        """The estimated variables ``e`` of a decision vector (``problem.estimated`` order)."""
        return np.array(self._unpack_e(w)).ravel()

    def pack(self, X, Ud, V=None, E=None) -> np.ndarray:
        """The decision vector from states at the grid points, controls at the control points,
        algebraic variables at the grid points (default 0) and the estimated variables (default
        their initial values)."""
        X = np.asarray(X, float).reshape(self.nx, self.n_points)
        Ud = np.asarray(Ud, float).reshape(self.nu, self.n_controls)
        parts = [X.ravel(order="F"), Ud.ravel(order="F")]
        if self.nv:
            V = np.zeros((self.nv, self.n_points)) if V is None else np.asarray(V, float)
            V = V.reshape(self.nv, self.n_points)
            parts.append(V.ravel(order="F"))
        if self.ne:
            parts.append(self.problem.estimated.initial if E is None else np.asarray(E, float).ravel())
        return np.concatenate(parts)


def goal_reference(goal, problem, time):
    """A goal's time-varying data at ``time``: ``goal.reference_for(problem, time)`` where the goal
    needs the problem (e.g. the excitation's clock shift), else ``goal.reference(time)``."""
    if hasattr(goal, "reference_for"):
        return goal.reference_for(problem, time)
    return goal.reference(time)


def _blockdiag(M, nz, n):
    """Block-diagonal matrix from ``n`` blocks of ``nz`` columns side by side (a mapped output)."""
    return ca.diagcat(*ca.horzsplit(M, list(range(0, nz * n + 1, nz))))


def _scalar(e, goal, what):
    e = ca.SX(e)
    if e.numel() != 1:
        raise DataError(f"goal {goal!r}: {what} must be a scalar, got shape {e.shape}")
    return e
