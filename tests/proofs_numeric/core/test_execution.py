"""proofs_numeric.core.execution: the LocalCluster that verify and falsify open when no scheduler is given."""
from __future__ import annotations

import pytest

pytest.importorskip("distributed")


def _profiler_enabled() -> bool:
    import dask
    return bool(dask.config.get("distributed.worker.profile.enabled"))


def test_the_local_cluster_runs_its_workers_without_the_stack_profiler():
    """execution.dask_client's own LocalCluster: the workers' 10 ms stack sampler is off (nothing reads it),
    and the setting does not leak into this process's configuration."""
    from proofs_numeric.core.execution import dask_client
    before = _profiler_enabled()
    with dask_client() as client:
        assert set(client.run(_profiler_enabled).values()) == {False}
    assert _profiler_enabled() == before


def test_weights_must_match_the_items():
    from flexflock_base.errors import InvalidArgument
    from proofs_numeric.core.execution import execute

    class NoClient:  # the check comes before any submission
        def submit(self, *a, **k):
            raise AssertionError("submitted")
    with pytest.raises(InvalidArgument, match="2 weights for 3 items"):
        execute(abs, [1, 2, 3], client=NoClient(), progress=False, weights=[1, 2])


def _die(_item):
    import os
    os._exit(3)  # the worker process dies as a killed one would (no exception to send back)


def test_a_task_whose_worker_keeps_dying_ends_in_one_flexflock_error():
    """The scheduler gives up on a task whose workers died more than ``allowed-failures`` times
    (``KilledWorker``): execute raises WorkerLost, a FlexflockError, which the command line prints as one line
    with exit code 1 (before: the KilledWorker's traceback)."""
    import dask

    from flexflock_base.errors import FlexflockError, WorkerLost
    from proofs_numeric.core.execution import dask_client, execute
    with dask.config.set({"distributed.scheduler.allowed-failures": 0}), dask_client(n_workers=1) as client, \
            pytest.raises(WorkerLost, match="worker died") as got:
        execute(_die, [0], client=client, progress=False)
    assert isinstance(got.value, FlexflockError)
