"""Worker processes for independent solves that share one built model.

The workers start by ``fork`` where the platform has it, so they inherit the
parent's model, its cached CasADi Functions and any compiled libraries already
loaded, instead of importing and building them again (``spawn`` elsewhere).
Each worker runs its linear algebra on one thread: the workers already fill
the cores, and a multithreaded BLAS in each of them (MUMPS's, under Ipopt)
only makes them wait on each other. A worker that dies (out of memory, a crash
in native code) does not lose the run: what it had not finished is done in
this process.

Example
-------
>>> with WorkerPool(2) as pool:
...     pool.map(abs, abs, [-1, -2, -3])
[1, 2, 3]
"""

from __future__ import annotations

import ctypes
import os

__all__ = ["WorkerPool", "usable_cores", "single_threaded_blas"]

#: the thread-count variables of the BLAS and OpenMP runtimes a solver may load
THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


def usable_cores() -> int:
    """The cores this process may run on (its CPU affinity where the platform says; else all).

    Example
    -------
    >>> usable_cores() >= 1
    True
    """
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def single_threaded_blas() -> None:
    """Run this process's BLAS on one thread: the variables for libraries loaded from now on,
    and CasADi's OpenBLAS (the one MUMPS uses) if it is loaded already or loadable."""
    for var in THREAD_VARIABLES:
        os.environ[var] = "1"
    try:
        import casadi
        folder = os.path.dirname(casadi.__file__)
        for name in sorted(os.listdir(folder)):
            if "openblas" in name and name.endswith(".so"):
                ctypes.CDLL(os.path.join(folder, name)).openblas_set_num_threads(1)
    except (ImportError, OSError, AttributeError):
        pass                                  # no such library: nothing runs threads here


def _start_worker(initializer, initargs) -> None:
    single_threaded_blas()
    if initializer is not None:
        initializer(*initargs)


class WorkerPool:
    """A pool of ``workers`` processes kept across :meth:`map` calls (or none, for one worker).

    Parameters
    ----------
    workers : int
        Processes; 1 runs every job in this process.
    initializer, initargs
        Run once in each worker as it starts (e.g. to set the context its jobs read).
    """

    def __init__(self, workers: int, initializer=None, initargs=()):
        self.workers = max(1, int(workers))
        self.initializer, self.initargs = initializer, tuple(initargs)
        self.pool = None

    def map(self, remote, local, jobs, order=None, done=None, lost=None) -> list:
        """Run every job; return the results in the jobs' order.

        ``remote(job)`` runs in a worker (it must be a module-level function
        and its job and result picklable); ``local(job)`` is the same work in
        this process, used with one worker or one job. ``order`` gives the
        order in which jobs start (the slowest first keeps every core busy to
        the end); at most one job per worker is handed out at a time, so a
        worker that dies takes at most the jobs then running with it.
        ``done(i, result)`` is called as each finishes.

        When a worker dies, ``lost(job, error)`` (if given) is the result of
        each job then running, and a new pool runs the rest; without it, they
        and the rest run in this process.
        """
        results = [None] * len(jobs)
        queue = list(range(len(jobs))) if order is None else list(order)
        queue.reverse()                                   # pop() takes the next job from the end

        def finish(i, value):
            results[i] = value
            if done:
                done(i, value)

        if self.workers > 1 and len(jobs) > 1:
            from concurrent.futures import FIRST_COMPLETED, wait
            from concurrent.futures.process import BrokenProcessPool
            in_flight = {}

            def collect(futures) -> list:
                """Finish the jobs of ``futures``; return (index, error) of those a dead worker lost."""
                broken = []
                for fut in futures:
                    i = in_flight.pop(fut)
                    try:
                        finish(i, fut.result())
                    except BrokenProcessPool as e:
                        broken.append((i, e))
                return broken

            try:
                while queue or in_flight:
                    while queue and len(in_flight) < self.workers:
                        i = queue.pop()
                        in_flight[self.executor().submit(remote, jobs[i])] = i
                    broken = collect(wait(in_flight, return_when=FIRST_COMPLETED)[0])
                    if broken:
                        # the pool is gone: every job it was running is lost with it
                        broken += collect(wait(in_flight)[0])
                        self.close()
                        if lost is None:
                            self.workers = 1           # finish in this process
                            queue.extend(i for i, _ in sorted(broken, reverse=True))
                            break
                        for i, e in broken:
                            finish(i, lost(jobs[i], e))
            except OSError:                             # no processes on this platform: run here
                self.close()
                self.workers = 1
                queue.extend(sorted(in_flight.values(), reverse=True))
        while queue:
            i = queue.pop()
            finish(i, local(jobs[i]))
        return results

    def executor(self):
        """The process pool (started on first use)."""
        if self.pool is None:
            import multiprocessing as mp
            from concurrent.futures import ProcessPoolExecutor
            method = "fork" if "fork" in mp.get_all_start_methods() else "spawn"
            self.pool = ProcessPoolExecutor(self.workers, mp_context=mp.get_context(method),
                                            initializer=_start_worker, initargs=(self.initializer, self.initargs))
        return self.pool

    def close(self) -> None:
        """Stop the workers (waiting for running jobs; queued ones are dropped)."""
        if self.pool is not None:
            self.pool.shutdown(wait=True, cancel_futures=True)
            self.pool = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False
