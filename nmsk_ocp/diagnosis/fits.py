"""The diagnosis's calibrations of candidates, in worker processes that reuse the compiled code."""

from __future__ import annotations

import dataclasses
import os
import time
from dataclasses import dataclass

import numpy as np

from nmsk_ocp.base.errors import DataError, SolverError
from nmsk_ocp.base.names import JOINTS
from nmsk_ocp.base.worker_pool import WorkerPool, usable_cores
from nmsk_ocp.diagnosis.analysis import bic, held_out_torques, tracking_bic
from nmsk_ocp.diagnosis.hypotheses import Criterion, dependence, enters
from nmsk_ocp.estimation.calibration import Calibration, free_parameters
from nmsk_ocp.model.effects import get_effect

# ----------------------------------------------------------------------------- fits, in worker processes


@dataclass
class FitContext:
    """What every fit needs; set once per worker process."""

    base: object
    P: object
    subject: object
    cal: list
    val: list
    free: object
    solver: dict
    criterion: Criterion
    n_eff: float
    #: per validation trial, the base fit's activations and target torques (reused by fits that
    #: free nothing they depend on)
    val_activation: dict = dataclasses.field(default_factory=dict)
    val_target: dict = dataclasses.field(default_factory=dict)
    #: the base model's noise floor on the validation trials (:func:`~nmsk_ocp.diagnosis.noise.noise_floor`),
    #: drawn again for fits that change the target; None: no floor
    floor: dict | None = None
    #: with a tracking comparison: the calibration trials marked for tracking, whose residual
    #: torques give the training BIC (:func:`~nmsk_ocp.diagnosis.analysis.tracking_bic`); else None
    cal_tracked: list | None = None


_CTX: FitContext | None = None


def set_fit_context(ctx):
    global _CTX
    _CTX = ctx


def fit_in_worker(hyps):
    return fit_hypotheses(_CTX, hyps)


def fit_hypotheses(ctx: FitContext, hyps) -> dict:
    """Calibrate base + the hypotheses ``hyps`` on the calibration trials; the held-out error.

    Returns ``norm``, ``rmse``, ``x``, ``p``, ``bic``, ``k``, ``nominal`` (the free
    variables' starting values), ``series`` (per validation trial: target and model torques,
    float32), ``floor`` (the noise floor's norm [N m] that applies to this fit, or None),
    ``own_floor`` (when the freed parameters change the inverse-dynamics target: that floor,
    drawn through this fit's model, :func:`~nmsk_ocp.diagnosis.noise.hypothesis_floor`; else
    None) and ``seconds``; or ``error``.
    """
    t0 = time.perf_counter()
    try:
        effects = tuple(dict.fromkeys(e for h in hyps for e in h.effects))
        model = ctx.base.with_effects(*effects).build(ctx.P, ctx.subject)
        free = free_parameters(model, ctx.free)
        narrowed = {name: (lo, hi) for h in hyps for name, lo, hi in h.bounds}
        free = [dataclasses.replace(f, lower=max(f.lower, narrowed[f.name][0]), upper=min(f.upper, narrowed[f.name][1]))
                if f.name in narrowed else f for f in free]
        taken = {t: f.name for f in free for t in f.targets}
        overridden = set(getattr(model, "_overrides", {}))
        extra = [f for h in hyps for f in h.free]
        for f in extra:
            for t in f.targets:
                if t in taken:
                    raise DataError(f"{t} is freed twice (by '{taken[t]}' and '{f.name}')")
                if t in overridden:
                    raise DataError(f"{t} is re-expressed by an effect of the combination")
                taken[t] = f.name
        if extra:
            unused = sorted(set(t for f in extra for t in f.targets) - set(enters(model, [t for f in extra
                                                                                    for t in f.targets])))
            if unused:
                raise DataError(f"{', '.join(unused)} does not enter the model (the base model has no part "
                                f"that uses it)")
        free = free + extra
        from nmsk_ocp.estimation.calibration import initial_values
        x0 = initial_values(model, free)
        r = Calibration(model, ctx.cal, free, **ctx.solver).solve(check=False)
        if not r.success:
            limit = (f"; stopped at solver.max_wall_time = {ctx.solver.get('max_wall_time') or 0:g} s"
                     if r.status == "Maximum_WallTime_Exceeded" else "")
            raise SolverError(f"Ipopt status '{r.status}' after {r.iterations} iterations "
                              f"({time.perf_counter() - t0:.0f} s{limit})")
        # what the freed parameters change: the activations and the target are the base fit's otherwise
        freed = [t for f in free for t in f.targets]
        dep = dependence(model, freed)
        series, ss, n = {}, np.zeros(3), 0
        for tr in ctx.val:
            tg, md = held_out_torques(model, tr, r.p,
                                      None if dep["activation"] else ctx.val_activation.get(tr.name),
                                      None if dep["target"] else ctx.val_target.get(tr.name))
            ss += np.sum((tg - md) ** 2, axis=1)
            n += tr.n
            series[tr.name] = (tg.astype(np.float32), md.astype(np.float32))
        rm = np.sqrt(ss / n)
        floor = (ctx.floor or {}).get("norm")
        own = None
        if dep["target"] and floor is not None:
            from nmsk_ocp.diagnosis.noise import hypothesis_floor
            own = hypothesis_floor(model, ctx.val, r.p, ctx.floor,
                                   None if dep["activation"] else ctx.val_activation)
            floor = own["norm"]
        # with a tracking comparison, the training BIC is the tracking residual's too
        fit_bic = (tracking_bic(model, ctx.cal_tracked, r.p, len(free), ctx.n_eff) if ctx.cal_tracked
                   else bic(r, ctx.cal, ctx.criterion, ctx.n_eff))
        return {"norm": float(np.linalg.norm(rm)), "rmse": dict(zip(JOINTS, map(float, rm))), "x": r.x,
                "floor": floor, "own_floor": own,
                "p": np.asarray(r.p, float), "bic": fit_bic, "k": len(free),
                "nominal": {f.name: float(v) for f, v in zip(free, x0)}, "series": series,
                "iterations": r.iterations, "seconds": time.perf_counter() - t0}
    except (SolverError, DataError, RuntimeError, ValueError) as e:
        return {"error": f"{type(e).__name__}: {e}", "seconds": time.perf_counter() - t0}


def cost_rank(hyps) -> int:
    """Expected cost of a fit, highest first (so the slow ones start first)."""
    score = 0
    for h in hyps:
        for e in h.effects:
            eff = get_effect(e)
            score += 100 if getattr(eff, "tendon", None) == "compliant" else 0
            score += 10 if (getattr(eff, "activation_dynamics", False) or hasattr(eff, "activation_series")
                            or hasattr(eff, "overrides")) else 1
            score += len(eff.parameters)
        score += len(h.free)
    return score


def default_workers() -> int:
    """Worker processes for the fits: ``$NMSK_DIAGNOSE_WORKERS``, else the machine's cores (at most 4)."""
    env = os.environ.get("NMSK_DIAGNOSE_WORKERS", "").strip()
    if env:
        return max(1, int(env))
    return min(4, usable_cores())


class FitRunner:
    """Runs fits in a pool of worker processes (or in this process with one worker), the
    slowest first."""

    def __init__(self, ctx, workers):
        self.ctx = ctx
        self.pool = WorkerPool(workers, initializer=set_fit_context, initargs=(ctx,))

    @property
    def workers(self) -> int:
        return self.pool.workers

    def map(self, jobs, done=None):
        order = sorted(range(len(jobs)), key=lambda i: -cost_rank(jobs[i]))
        return self.pool.map(fit_in_worker, lambda job: fit_hypotheses(self.ctx, job), jobs, order, done)

    def close(self):
        self.pool.close()
