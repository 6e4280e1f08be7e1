"""Batch studies: a sweep of calibrations, diagnoses or optimal-control solves, run on Dask (``nmsk study``).

A study YAML names a command, a base config of that command, and the cases
(the product of lists, or an explicit list)::

    command: calibrate              # calibrate | diagnose | ocp
    base: calibrate_demo.yaml       # that command's config: a path, or an inline mapping
    sweep:                          # the product of these lists, in this order
      subject: [S1, S2, S3]
      trial: [squat, surge_chirp]
      solver.max_iter: [20, 100]    # a variable no 'set' entry mentions sets the base key of its name
    set:                            # base keys set from the variables, {name} is a variable's label
      subject: ../nmsk_ocp/data/demo/{subject}/{subject}.yaml
      trials: ["../nmsk_ocp/data/demo/{subject}/{subject}_{trial}.csv.gz"]
    out: ../results/my_study        # the study folder (relative to this file's folder)
    plot: {metric: rmse_training_norm, group: subject}   # optional: what study.png shows

or, instead of ``sweep``, explicit cases (each a mapping of variables, with an
optional ``id`` and an optional ``set`` of its own)::

    cases:
      - {subject: S1, trial: squat}
      - {id: S2_long, subject: S2, trial: combined, set: {solver.max_iter: 500}}

How a case's config is made: the base, then each variable that no ``set``
entry mentions written to the base key of its own name, then the study's
``set``, then the case's ``set`` (later wins). Keys are dotted paths into
nested mappings (``solver.max_iter``, ``deck.amplitude``; an integer indexes
a list: ``goals.0.weight``). In ``set`` strings, ``{name}`` is replaced by
that variable's label; a string that is exactly ``{name}`` is replaced by
the variable's value itself (a list or a mapping keeps its type). A variable's
values are a list (labels: the values as text, lists joined with ``+``,
``none`` for an empty list or null) or a mapping label -> value (for values
that have no short text, such as deck profiles or goal lists). Quote a
template inside a YAML ``[...]`` list: there ``{`` opens a mapping.
Relative paths in case configs are resolved against one folder: the base
file's folder when ``base`` is a path, else the study file's folder.

A case's id is its labels joined with ``_`` (``S1_squat``; an explicit case
may give ``id``), made filesystem-safe; ids that would collide get a short
hash of the case's values. Each case runs in ``out/cases/<id>/``:

* the command's own outputs (for ``calibrate``: ``summary.json``, the tables,
  the figures, ``model_calibrated.yaml``), and ``done.json`` (the case's
  variables, config and result figures) or ``failed.json`` (the error's type,
  message and traceback; the partial outputs stay beside it);
* the folder is filled in a temporary folder beside it and installed by one
  ``os.replace``: a killed run leaves no half-written case, and a case is done
  if and only if its ``done.json`` exists. Rerunning skips done cases and
  failed ones; ``--retry-failed`` reruns the failed ones.

The study table gathers the results: ``out/study.csv`` and ``out/study.json``
(one row per case: its id, outcome, variables and result figures) and
``out/study.png`` (a metric per case, grouped by a variable).

Execution
---------
By default on this machine: one worker process per core (``--workers N`` to
choose), forked from the ``nmsk study`` process, one case at a time each, their
BLAS on one thread. A worker that dies (a crash in compiled code, out of
memory) fails the cases it and its peers were running, and a new pool runs the
rest. The background compiles the local workers' cases ask for (for the next
run: a trial's residual from 3,000 samples on) wait until every worker is done,
then one background process compiles them (a compile beside two busy workers
takes the cores and caches they need). On Dask (``dask.distributed``): an existing cluster (``--scheduler
tcp://host:8786``, or the path of a scheduler file, or a client), or a local
``LocalCluster`` with one single-threaded worker process per core
(``--local-cluster``: its scheduler and logs, each case about a quarter slower
on 2 cores than in a forked worker). ``--sequential`` runs the cases one by one
in this process (the reference). Cases travel as plain configs and every worker rebuilds
its models from them (CasADi Functions are never shipped); the generated-code
cache of :mod:`nmsk_ocp.codegen` (``$NMSK_CACHE_DIR``) installs its entries
atomically, so workers on one machine share it safely. On a cluster the
workers need this package installed and the study folder and the data at the
same paths (a shared filesystem). Progress: one line per finished case with
the cases done, running, failed and left, and an estimate of the time left;
a failed case's line gives its reason (the error's type and the first line of
its message), and the closing summary lists the failed cases with theirs.

SLURM, through ``dask-jobqueue`` (``pip install dask-jobqueue``; not a
dependency of this package). A driver run on the login node (or in a small
job) asks SLURM for worker jobs and hands the client to :func:`run_study`::

    from dask_jobqueue import SLURMCluster
    from distributed import Client
    from nmsk_ocp.study import load_study, run_study

    # one single-threaded worker process per core, 32 per job (a node)
    cluster = SLURMCluster(cores=32, processes=32, memory="64GB", walltime="04:00:00",
                           account="my_project", queue="compute",
                           job_script_prologue=["source ~/venvs/nmsk/bin/activate",
                                                "export NMSK_CACHE_DIR=$TMPDIR/nmsk_codegen"])
    cluster.scale(jobs=8)                       # or cluster.adapt(minimum_jobs=0, maximum_jobs=8)
    run_study(load_study("configs/study_demo.yaml"), client=Client(cluster))

When the jobs hit their wall time, run the driver again: done cases are
skipped. Without dask-jobqueue, start ``dask scheduler --scheduler-file
sched.json`` and ``srun dask worker --scheduler-file sched.json --nthreads 1``
in one batch job and run ``nmsk study CONFIG.yaml --scheduler sched.json``.

Modules: :mod:`.config` (the YAML, the cases, templating), :mod:`.runners`
(one case per command, :func:`register_runner`), :mod:`.caseio` (case folders
and records, the study lock), :mod:`.scheduling` (:func:`run_study`, Dask,
progress), :mod:`.table` (the study table), :mod:`.values` (reading result figures
from table rows); the figure is drawn by
:mod:`nmsk_ocp.plots.study`.

Example
-------
>>> from nmsk_ocp.study import load_study, run_study
>>> study = load_study("configs/study_demo.yaml")
>>> len(study.cases), study.cases[0].id
(21, 'S1_squat')
>>> run = run_study(study, workers=2)                    # doctest: +SKIP
>>> run.counts                                           # doctest: +SKIP
{'done': 21, 'failed': 0, 'pending': 0}
"""

from nmsk_ocp.base.lazy import lazy_exports

#: public name -> the module that defines it (each imported on first use, so that checking a study
#: config does not import the figures' matplotlib)
PUBLIC = {"plot_study": "..plots.study",
          **dict.fromkeys(("case_record", "error_record", "execute_case", "reason_line"), "caseio"),
          **dict.fromkeys(("CASE_RESERVED", "PLOT_KEYS", "STUDY_KEYS", "Case", "Study", "load_study",
                           "study_from_dict", "value_label"), "config"),
          **dict.fromkeys(("DEFAULT_METRIC", "RUNNERS", "command_module", "register_runner", "run_calibrate_case",
                           "run_diagnose_case", "run_ocp_case"), "runners"),
          **dict.fromkeys(("StudyRun", "run_study"), "scheduling"),
          **dict.fromkeys(("ROW_TRAILING", "table_rows", "write_table"), "table"),
          **dict.fromkeys(("METRIC_UNITS", "metric_value"), "values")}

__all__ = ["Study", "Case", "StudyRun", "load_study", "study_from_dict", "run_study", "register_runner",
           "run_calibrate_case", "run_diagnose_case", "run_ocp_case", "command_module", "execute_case",
           "case_record", "table_rows", "write_table", "plot_study", "RUNNERS", "DEFAULT_METRIC", "METRIC_UNITS",
           "STUDY_KEYS", "PLOT_KEYS", "CASE_RESERVED", "ROW_TRAILING", "value_label", "metric_value",
           "error_record", "reason_line"]

__getattr__, __dir__ = lazy_exports(__name__, PUBLIC, globals())
