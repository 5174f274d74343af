"""Where a study's tasks run (studies/cluster.py): the same results everywhere."""

from __future__ import annotations

import numpy as np
import pytest

from loadersim.errors import InputError, LoadersimError
from loadersim.studies.cluster import Cluster, Runner, run_tasks


def _noisy_sum(shared, seed):
    """A task whose result depends on its own seed and the shared array only."""
    rng = np.random.default_rng(seed)
    return float(np.dot(shared, rng.standard_normal(shared.size)))


def _refuse(shared, t):
    if t == 3:
        raise InputError(f"task {t}: refused")
    return t


@pytest.fixture(scope="module")
def local_scheduler():
    """An existing Dask cluster of 2 workers on the loopback address, for the module."""
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        host="127.0.0.1",
        dashboard_address="127.0.0.1:0",  # its HTTP server on loopback, a free port
        processes=True,
    ) as cluster:
        yield cluster.scheduler_address


@pytest.mark.slow
@pytest.mark.network
def test_two_local_workers_give_the_serial_results_bit_for_bit():
    shared = np.random.default_rng(7).standard_normal(500)
    seeds = list(range(40))
    serial = run_tasks(_noisy_sum, seeds, shared=shared, cluster=Cluster(workers=0))
    # The reference: the plain loop, in this process.
    assert serial == [_noisy_sum(shared, s) for s in seeds]
    dask = run_tasks(_noisy_sum, seeds, shared=shared, cluster=Cluster(workers=2), chunk=3)
    assert dask == serial


@pytest.mark.slow
@pytest.mark.network
def test_a_scheduler_by_address_gives_the_serial_results(local_scheduler):
    shared = np.arange(10.0)
    seeds = [5, 1, 4]
    got = run_tasks(_noisy_sum, seeds, shared=shared, cluster=Cluster(scheduler=local_scheduler))
    assert got == [_noisy_sum(shared, s) for s in seeds]


@pytest.mark.network
def test_a_task_error_reaches_the_caller_as_itself(local_scheduler):
    with pytest.raises(InputError, match="task 3: refused"):
        run_tasks(_refuse, range(6), cluster=Cluster(scheduler=local_scheduler))


@pytest.mark.slow
@pytest.mark.network
def test_no_scheduler_at_the_address_is_one_line():
    # Port 9 (discard) on loopback: nothing listens there in the test machines.
    with pytest.raises(InputError, match="no Dask scheduler answered within 1 s"):
        run_tasks(_noisy_sum, [1], cluster=Cluster(scheduler="tcp://127.0.0.1:9", timeout_s=1.0))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"workers": -1}, "workers -1"),
        ({"workers": 1.5}, "workers 1.5"),
        ({"scheduler": "10.0.0.5"}, "scheduler '10.0.0.5'"),
    ],
)
def test_bad_cluster_arguments_are_refused(kwargs, match):
    with pytest.raises(LoadersimError, match=match):
        Cluster(**kwargs)


def test_chunk_must_be_positive():
    with pytest.raises(InputError, match="chunk 0"):
        run_tasks(_noisy_sum, [1], shared=np.ones(2), cluster=Cluster(workers=0), chunk=0)


@pytest.mark.slow
@pytest.mark.network
def test_a_runner_keeps_its_cluster_for_several_rounds():
    shared = np.linspace(0.0, 1.0, 50)
    with Runner(Cluster(workers=2)) as runner:
        handle = runner.share(shared)
        rounds = [runner.map(_noisy_sum, range(k, k + 6), shared=handle, chunk=2) for k in (0, 6)]
    assert rounds[0] + rounds[1] == [_noisy_sum(shared, s) for s in range(12)]


@pytest.mark.network
def test_the_same_shared_data_in_two_rounds(local_scheduler):
    """Two rounds each sharing equal data (a tuple) anew: the second is not confused with
    the first's copy on the workers (Dask would name both by their content's hash)."""
    shared = (np.arange(20.0), 2.0)
    with Runner(Cluster(scheduler=local_scheduler)) as runner:
        rounds = [runner.map(_scaled_sum, range(4), shared=shared) for _ in range(2)]
    want = [_scaled_sum(shared, s) for s in range(4)]
    assert rounds == [want, want]


def _scaled_sum(shared, seed):
    values, k = shared
    return float(k * _noisy_sum(values, seed))
