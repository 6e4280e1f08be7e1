"""Running a study config: one solve, or several strategies compared side by side.

A config with a ``strategies`` section (e.g. ``configs/bracing_surge.yaml``)
solves the same problem once per strategy, each with its own goals, and
writes, beside one result folder per strategy, the comparison:
``comparison.json`` and ``comparison.csv`` (per strategy: energy expended,
peak muscle forces, joint excursions, co-contraction index, head excursion,
solver status) and ``comparison.png``.

Example
-------
>>> from nmsk_ocp.ocp.build import load_config
>>> results = run_config(load_config("configs/bracing_surge.yaml"))      # doctest: +SKIP
>>> sorted(results)                                                       # doctest: +SKIP
['co_contraction', 'head_stability', 'min_effort', 'min_metabolic_energy']
>>> results.status, results.table("comparison")[0]["strategy"]            # doctest: +SKIP
('all 4 converged', 'min_effort')
"""

from __future__ import annotations

import csv
import json
import os
import time
from collections.abc import Mapping
from concurrent.futures import wait
from dataclasses import dataclass

import numpy as np

from nmsk_ocp.base.errors import SolverError
from nmsk_ocp.base.jsonio import jsonable
from nmsk_ocp.base.names import JOINTS
from nmsk_ocp.base.object_result import ObjectResult
from nmsk_ocp.base.worker_pool import WorkerPool, usable_cores
from nmsk_ocp.ocp.build import build_deck, build_model_from_config, build_problem, resolve_guess

from .result import Result
from .solver import COMPILE_PAYS_AFTER_S, compile_if_it_pays, solve


def report_line(name, res) -> str:
    """One line a person reads: status, iterations, times, objective, violation, dynamics error."""
    s = res.summary
    de = s.get("dynamics_error", {}).get("interval", {})
    wt = s.get("wall_time", {})
    err = ", ".join(f"{k} {v:.3g}" for k, v in de.items())
    return (f"{name}: {res.status} in {res.iterations} iterations, {wt.get('solve_s', 0):.2f} s "
            f"(+{wt.get('build_nlp_s', 0) + wt.get('build_solver_s', 0):.2f} s build); objective "
            f"{res.objective:.6g}; max constraint violation {s['constraint_violation']['max']:.2g}; "
            f"re-simulation error per interval: {err}")


def default_workers(n_problems: int) -> int:
    """Worker processes for a config's solves: ``$NMSK_OCP_WORKERS``, else one per usable core,
    never more than there are problems (1: every solve in this process)."""
    env = os.environ.get("NMSK_OCP_WORKERS", "").strip()
    if env:
        try:
            n = int(env)
        except ValueError:
            from nmsk_ocp.base.errors import DataError
            raise DataError(f"$NMSK_OCP_WORKERS = {env!r}: give a whole number of worker processes") from None
    else:
        n = usable_cores()
    return max(1, min(n, n_problems))


@dataclass
class SolvePlan:
    """What each solve of a config needs (set once per worker process)."""

    cfg: object
    problems: dict
    guess: object
    folders: dict
    plots: bool
    descriptions: dict


#: the run a worker process solves for (set by its initializer)
_RUN: SolvePlan | None = None


def _set_run(run: SolvePlan) -> None:
    global _RUN
    _RUN = run


def solve_strategy(run: SolvePlan, name: str, compile_if_slow: bool = True):
    """Solve one strategy (or the config's one problem) and write its result folder."""
    res = solve(run.problems[name], run.cfg.solver_for(name), guess=run.guess, compile_if_slow=compile_if_slow)
    if run.descriptions.get(name):
        res.summary["description"] = run.descriptions[name]
    res.summary["config"] = run.cfg.source
    res.save(run.folders[name], plot=run.plots)
    return res


def _solve_in_worker(name: str):
    return solve_strategy(_RUN, name, compile_if_slow=False)


def request_compile(run: SolvePlan, job) -> None:
    """Ask for the background compile of strategy ``job = (name, solve_s)``'s NLP (for the next
    run) if that solve was slow; the compiles queue and run one at a time, at the lowest
    priority."""
    name, seconds = job
    compile_if_it_pays(run.problems[name].transcript, run.cfg.solver_for(name), seconds)


def _request_compile_in_worker(job) -> None:
    request_compile(_RUN, job)


def run_config(cfg, out_dir=None, plots=None, echo=print, only=None, workers=None) -> "StrategyRun":
    """Solve a config's problem (or each of its strategies) and write the results.

    The strategies are independent problems on one model, solved side by side
    in worker processes (one per core by default); each prints its line as it
    finishes. The results are the same as one after the other.

    Parameters
    ----------
    cfg : OCPConfig
    out_dir : str, optional
        Output folder (default: the config's ``output.directory``, else
        ``results/<name>``).
    plots : bool, optional
        Write the figures (default: the config's ``output.plots``, true).
    echo : callable
        Where progress lines go (``print``; ``None`` for silence).
    only : sequence of str, optional
        Run only these strategies.
    workers : int, optional
        Worker processes (default :func:`default_workers`; 1 solves each in
        this process, in the config's order).

    Returns
    -------
    StrategyRun
        Strategy name (or the config's name) -> Result, and their comparison.

    Raises
    ------
    SolverError
        After writing everything, if a solve did not converge (its ``result``: the StrategyRun).
    """
    echo = echo or (lambda *a, **k: None)
    out_dir = out_dir or cfg.output.get("directory") or os.path.join("results", cfg.name)
    plots = cfg.output.get("plots", True) if plots is None else plots
    t0 = time.perf_counter()
    model = build_model_from_config(cfg)
    deck = build_deck(cfg)
    guess = resolve_guess(cfg)
    runs = cfg.strategies or {cfg.name: {"goals": cfg.goals}}
    if only:
        missing = [n for n in only if n not in runs]
        if missing:
            from nmsk_ocp.base.errors import DataError

            from ..config.keys import nearest_hint
            raise DataError(f"no strategy '{missing[0]}' in {cfg.source}{nearest_hint(missing[0], runs)}")
        runs = {n: runs[n] for n in only}
    # every problem is checked before the first solve, so a bad strategy fails fast
    problems = {n: build_problem(cfg, goals=s["goals"], model=model, deck=deck, name=n) for n, s in runs.items()}
    for p in problems.values():
        p.validate()
    names = list(problems)
    single = len(problems) == 1 and not cfg.strategies
    run = SolvePlan(cfg, problems, guess,
                      folders={n: out_dir if single else os.path.join(out_dir, n) for n in names}, plots=plots,
                      descriptions={n: s.get("description") for n, s in runs.items()} if cfg.strategies else {})
    workers = default_workers(len(names)) if workers is None else max(1, min(int(workers), len(names)))

    def heading(k, name):
        ocp = problems[name]
        return (f"[{k + 1}/{len(names)}] {name}: solving ({ocp.transcription.scheme}, "
                f"{ocp.transcription.n_intervals} intervals, {ocp.duration:g} s horizon)")

    def local(name):
        # a line before each solve: a long solve is never a silent minute
        echo(heading(names.index(name), name))
        return solve_strategy(run, name, compile_if_slow=False)

    def done(i, res):
        echo(report_line(names[i], res))
        echo(f"  wrote {run.folders[names[i]]}")

    if workers > 1:
        echo(f"solving {len(names)} problems in {workers} worker processes; each reports as it finishes")
        for k, name in enumerate(names):
            echo(heading(k, name))
    with WorkerPool(workers, initializer=_set_run, initargs=(run,)) as pool:
        solved = pool.map(_solve_in_worker, local, names, done=done)
        results = dict(zip(names, solved))
        # the slow solves' compiles for the next run, slowest first, asked for only now: a compile
        # beside a solve slowed it by 40 % on 2 cores, even at the lowest priority (they share the
        # caches). The workers hold the problems and ask while this process writes the comparison.
        seconds = {n: r.wall_time.get("solve_s") or 0.0 for n, r in results.items()}
        slow = sorted(((n, s) for n, s in seconds.items() if s >= COMPILE_PAYS_AFTER_S), key=lambda j: -j[1])
        asked = [pool.executor().submit(_request_compile_in_worker, job) for job in slow] if pool.workers > 1 else []
        write_comparison(cfg, results, out_dir, plots, echo)
        if asked:
            wait(asked)              # closing the pool would drop the requests not yet started
        else:
            for job in slow:
                request_compile(run, job)
    echo(f"total {time.perf_counter() - t0:.1f} s")
    outcome = StrategyRun(results, out_dir, single=single)
    if not outcome.success:
        error = SolverError(f"{outcome.status}; results written to {out_dir}")
        error.result = outcome
        raise error
    return outcome


class StrategyRun(ObjectResult, Mapping):
    """What :func:`run_config` solved: strategy name (or the config's name) -> :class:`Result`,
    read as that mapping (``run["min_effort"].objective``), with the result protocol of
    :mod:`nmsk_ocp.base.result` around it.

    ``summary`` is the comparison (``comparison.json``: per strategy the study metrics of
    :meth:`Result.metrics`, status, iterations, objective, solve time [s]); ``table("comparison")``
    the rows of ``comparison.csv``; ``success`` is True when every solve converged. ``single``: the
    config had no strategies, its one result is the folder itself (no comparison files).

    Example
    -------
    >>> run = StrategyRun.load("results/bracing_surge")          # doctest: +SKIP
    >>> run.status, run.table("comparison")[0]["energy_J"]       # doctest: +SKIP
    ('all 4 converged', 311.2)
    """

    FILENAME = "comparison.json"
    TABLES = {"comparison": lambda document: comparison_rows(document)}
    INFINITY = 1e308

    def __init__(self, results: Mapping, folder=None, single: bool = False):
        self.results = dict(results)
        self.folder = None if folder is None else os.fspath(folder)
        self.single = bool(single)

    def __getitem__(self, name):
        return self.results[name]

    def __iter__(self):
        return iter(self.results)

    def __len__(self) -> int:
        return len(self.results)

    def __repr__(self):
        return f"<StrategyRun {list(self.results)}: {self.status}>"

    def to_document(self) -> dict:
        return comparison(self.results)

    @property
    def success(self) -> bool:
        return bool(self.results) and all(r.success for r in self.results.values())

    @property
    def status(self) -> str:
        if self.single:
            return next(iter(self.results.values())).status
        failed = [f"{n} ({r.status})" for n, r in self.results.items() if not r.success]
        if not failed:
            return f"all {len(self.results)} converged"
        return f"{len(failed)} of {len(self.results)} solve(s) did not converge: {', '.join(failed)}"

    def summary_text(self, figures) -> str:
        lines = [report_line(n, r) for n, r in self.results.items()]
        return "\n".join(lines if self.single else lines + [format_comparison(figures)])

    def save(self, folder, plots: bool = False) -> str:
        """Write each result's folder (``folder/<strategy>``, or ``folder`` itself for a config
        without strategies) and, with strategies, ``comparison.json`` and ``.csv`` (and ``.png``
        with ``plots``); returns the folder."""
        for name, res in self.results.items():
            res.save(folder if self.single else os.path.join(folder, name), plot=plots)
        if not self.single:
            write_comparison_files(self.results, folder, plots, lambda *a, **k: None)
        self.folder = os.fspath(folder)
        return self.folder

    @classmethod
    def from_document(cls, document, folder):
        return cls({n: Result.load(os.path.join(folder, n)) for n in document}, folder)

    @classmethod
    def load(cls, folder):
        """Reopen a folder :func:`run_config` (or :meth:`save`) wrote: a comparison's, or one result's."""
        if not os.path.exists(os.path.join(folder, cls.FILENAME)) and \
                os.path.exists(os.path.join(folder, "trajectories.csv")):
            res = Result.load(folder)
            name = res.summary.get("problem", {}).get("name") or os.path.basename(os.path.abspath(folder))
            return cls({name: res}, folder, single=True)
        return super().load(folder)


def write_comparison(cfg, results, out_dir, plots, echo) -> None:
    """With strategies: ``comparison.json``, ``.csv`` and (with ``plots``) ``.png`` in ``out_dir``,
    and the table on ``echo``."""
    if cfg.strategies:
        write_comparison_files(results, out_dir, plots, echo)


def write_comparison_files(results, out_dir, plots, echo) -> None:
    """``comparison.json``, ``.csv`` and (with ``plots``) ``.png`` of ``results`` (name -> Result)
    in ``out_dir``, and the table on ``echo``."""
    table = comparison(results)
    os.makedirs(out_dir, exist_ok=True)
    with open(os.path.join(out_dir, "comparison.json"), "w") as f:
        json.dump(jsonable(table, infinity=1e308), f, indent=2)
    write_comparison_csv(table, os.path.join(out_dir, "comparison.csv"))
    echo(format_comparison(table))
    if plots:
        echo(f"  wrote {comparison_figure(results, os.path.join(out_dir, 'comparison.png'))}")


def comparison(results) -> dict:
    """Per strategy: the Result metrics plus status, iterations, objective and solve time."""
    out = {}
    for name, r in results.items():
        m = dict(r.metrics())
        m.update(status=r.status, iterations=r.iterations, objective=r.objective,
                 solve_s=r.wall_time.get("solve_s"), description=r.summary.get("description", ""))
        out[name] = m
    return out


def comparison_rows(table) -> list:
    """One row per strategy of a :func:`comparison` table: ``strategy``, ``status``, ``iterations``,
    ``objective``, ``energy_J`` [J], ``mean_metabolic_power_W`` [W], ``effort``, then per muscle
    ``peak_force_<M>_N`` [N], per joint ``excursion_<j>_deg`` [deg] and ``cci_<j>``, per axis
    ``head_excursion_<x|y>_mm`` [mm] and ``head_acc_rms_<x|y>`` [m/s^2].

    Example
    -------
    >>> comparison_rows({"a": {"status": "Solve_Succeeded", "energy_J": 2.0}})[0]["energy_J"]
    2.0
    """
    rows = []
    for name, m in table.items():
        row = {"strategy": name, "status": m.get("status"), "iterations": m.get("iterations"),
               "objective": m.get("objective"), "energy_J": m.get("energy_J"),
               "mean_metabolic_power_W": m.get("mean_metabolic_power_W"), "effort": m.get("effort")}
        for mu, v in m.get("peak_muscle_force_N", {}).items():
            row[f"peak_force_{mu}_N"] = v
        for j, v in m.get("joint_excursion_deg", {}).items():
            row[f"excursion_{j}_deg"] = v
        for j, v in m.get("co_contraction_index", {}).items():
            row[f"cci_{j}"] = v
        for a, v in m.get("head_excursion_mm", {}).items():
            row[f"head_excursion_{a}_mm"] = v
        for a, v in m.get("head_acceleration_rms", {}).items():
            row[f"head_acc_rms_{a}"] = v
        rows.append(row)
    return rows


def write_comparison_csv(table, path):
    """One row per strategy, one column per scalar metric (:func:`comparison_rows`)."""
    rows = comparison_rows(table)
    keys = list(dict.fromkeys(k for r in rows for k in r))
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)
    return path


def format_comparison(table) -> str:
    """The comparison as a text table."""
    lines = [f"{'strategy':22s} {'energy J':>9s} {'mean W':>8s} {'peak F N (max)':>15s} "
             f"{'excursion deg a/k/h':>20s} {'CCI a/k/h':>15s} {'head mm x/y':>12s} {'head acc rms':>12s}"]
    for name, m in table.items():
        pk = m.get("peak_muscle_force_N", {})
        ex = m.get("joint_excursion_deg", {})
        cc = m.get("co_contraction_index", {})
        hd = m.get("head_excursion_mm", {})
        top = max(pk, key=pk.get) if pk else ""
        lines.append(f"{name:22s} {m.get('energy_J', float('nan')):9.1f} "
                     f"{m.get('mean_metabolic_power_W', float('nan')):8.1f} "
                     f"{(pk.get(top, float('nan'))):9.0f} {top:>5s} "
                     f"{'/'.join(f'{ex.get(j, np.nan):.1f}' for j in JOINTS):>20s} "
                     f"{'/'.join(f'{cc.get(j, np.nan):.2f}' for j in JOINTS):>15s} "
                     f"{hd.get('x', np.nan):5.1f}/{hd.get('y', np.nan):<5.1f} "
                     f"{m.get('head_acceleration_rms', {}).get('x', np.nan):6.3f}/"
                     f"{m.get('head_acceleration_rms', {}).get('y', np.nan):.3f}")
    return "\n".join(lines)


def comparison_figure(results, path):
    """Bars of energy, peak muscle forces, joint excursions, co-contraction; head and knee traces
    (drawn by :func:`nmsk_ocp.plots.bracing.comparison`)."""
    from ..plots.bracing import comparison as draw
    return draw(results, comparison(results), path)
