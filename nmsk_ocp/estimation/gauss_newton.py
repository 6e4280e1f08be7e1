"""The Gauss-Newton terms of a least-squares cost, from one evaluation of the residual and its
Jacobian per point.

Ipopt asks for the gradient ``J^T r`` and the Hessian ``J^T J`` of ``0.5 |r(x)|^2`` in two separate
calls at the same point. When ``J`` is costly (a compliant tendon's fibre lengths go through a
Newton solve at every sample, and their Jacobian through all of them), evaluating it twice per
iteration doubles the calibration's time. :class:`GaussNewtonTerms` evaluates ``(r, J)`` once per
distinct point and serves both calls from that evaluation.

Example
-------
>>> import casadi as ca, numpy as np
>>> x = ca.MX.sym("x", 2)
>>> r = ca.vertcat(x[0] - 1, 10 * (x[1] - x[0] ** 2))
>>> terms = GaussNewtonTerms(ca.Function("rJ", [x], [r, ca.jacobian(r, x).T]))
>>> cost, grad, hess = terms(np.array([0.0, 0.0]))
>>> float(cost), np.array(grad).ravel().tolist()
(0.5, [-1.0, 0.0])
"""

from __future__ import annotations

import casadi as ca
import numpy as np


class GaussNewtonTerms(ca.Callback):
    """``x -> (0.5 r^T r, J^T r, J^T J)`` of ``residual_and_transposed_jacobian: x -> (r, J^T)``.

    ``r`` is the residual (in the residual's units; the cost is in their square), ``J^T`` its
    transposed Jacobian (nx x len(r)). The last point's terms are kept, so a second call at the same
    ``x`` (Ipopt's Hessian after its gradient) costs nothing. Keep a reference to the object for as
    long as a Function built on it is used: CasADi holds callbacks by a weak reference.
    """

    def __init__(self, residual_and_transposed_jacobian: ca.Function):
        ca.Callback.__init__(self)
        self.rJ = residual_and_transposed_jacobian
        self.nx = int(self.rJ.size1_in(0))
        self.key, self.terms, self.evaluations = None, None, 0
        self.construct("gauss_newton_terms", {})

    def get_n_in(self):
        return 1

    def get_n_out(self):
        return 3

    def get_sparsity_in(self, i):
        return ca.Sparsity.dense(self.nx, 1)

    def get_sparsity_out(self, i):
        return (ca.Sparsity.scalar(), ca.Sparsity.dense(self.nx, 1), ca.Sparsity.dense(self.nx, self.nx))[i]

    def eval(self, arg):
        x = np.array(arg[0], float).ravel()
        key = x.tobytes()
        if key != self.key:
            r, JT = (np.array(v, float) for v in self.rJ(x))
            r = r.ravel()
            self.terms = (ca.DM(0.5 * float(r @ r)), ca.DM(JT @ r), ca.DM(JT @ JT.T))
            self.key = key
            self.evaluations += 1
        return list(self.terms)
