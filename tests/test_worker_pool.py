"""The worker pool that solves independent problems side by side."""

from __future__ import annotations

import os

import pytest

from nmsk_ocp.base.worker_pool import WorkerPool


def _square(x):
    return x * x


def _die_on_three(x):
    if x == 3:
        os._exit(1)              # a worker killed in native code, as by the out-of-memory killer
    return x * x


def _blas_threads(_):
    import ctypes

    import casadi
    folder = os.path.dirname(casadi.__file__)
    libs = [n for n in sorted(os.listdir(folder)) if "openblas" in n and n.endswith(".so")]
    if not libs:
        return None
    return ctypes.CDLL(os.path.join(folder, libs[0])).openblas_get_num_threads()


def test_results_come_back_in_the_jobs_order_whatever_the_submission_order():
    done = []
    with WorkerPool(2) as pool:
        out = pool.map(_square, _square, [1, 2, 3, 4], order=[3, 2, 1, 0], done=lambda i, r: done.append(i))
    assert out == [1, 4, 9, 16]
    assert sorted(done) == [0, 1, 2, 3]


def test_a_dead_worker_does_not_lose_the_run():
    with WorkerPool(2) as pool:
        out = pool.map(_die_on_three, _square, [1, 2, 3, 4])
        assert pool.workers == 1                   # the rest ran here
    assert out == [1, 4, 9, 16]


@pytest.mark.allowed_skip(reason="a CasADi built against the system's BLAS ships no OpenBLAS of its own")
def test_workers_run_blas_on_one_thread():
    with WorkerPool(2) as pool:
        threads = pool.map(_blas_threads, lambda _: -1, [0, 1])
    if threads[0] is None:
        pytest.skip("this CasADi ships no OpenBLAS")
    assert threads == [1, 1]


def test_with_lost_a_dead_workers_jobs_are_reported_and_a_new_pool_runs_the_rest():
    order = []
    with WorkerPool(2) as pool:
        out = pool.map(_die_on_three, _square, [1, 2, 3, 4, 5, 6], done=lambda i, r: order.append(i),
                       lost=lambda job, error: f"lost {job}: {type(error).__name__}")
        assert pool.workers == 2                   # the rest ran in a new pool, not here
    assert out[2] == "lost 3: BrokenProcessPool"
    # at most one other job ran beside the one that died; whatever was not lost is right
    assert sum(isinstance(v, str) for v in out) <= 2
    assert [v for v in out if not isinstance(v, str)] == [x * x for x in (1, 2, 4, 5, 6) if
                                                          f"lost {x}: BrokenProcessPool" not in out]
    assert sorted(order) == list(range(6))
