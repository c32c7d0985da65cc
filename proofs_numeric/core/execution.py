"""Run a list of pure tasks in-process or on Dask (a LocalCluster on loopback, or an existing scheduler).

Results are collected in item order, never completion order, so serial and cluster runs agree.
"""
from __future__ import annotations

import logging
import sys
from contextlib import contextmanager

from flexflock_base.errors import InvalidArgument, WorkerLost

__all__ = ["dask_client", "dask_session", "execute"]

#: clients kept open by the innermost :func:`dask_session` ((scheduler, n_workers) -> (context, client))
_SESSION: dict = {}


@contextmanager
def dask_session():
    """Within this block :func:`dask_client` opens each cluster once and reuses it (the ledger's campaigns and
    scale runs share one LocalCluster, its start and the workers' imports paid once); closed on exit."""
    if "open" in _SESSION:  # nested: the outer session owns the clients
        yield
        return
    _SESSION["open"] = {}
    try:
        yield
    finally:
        opened = _SESSION.pop("open")
        for cm, _client in reversed(list(opened.values())):
            cm.__exit__(None, None, None)


@contextmanager
def dask_client(scheduler: str | None = None, n_workers: int = 2):
    """A ``dask.distributed.Client``: to ``scheduler`` if given, else a LocalCluster of ``n_workers``
    single-threaded processes on loopback (closed on exit, or at the end of the enclosing
    :func:`dask_session`)."""
    if "open" in _SESSION:
        key = (scheduler, n_workers)
        if key not in _SESSION["open"]:
            cm = _new_client(scheduler, n_workers)
            _SESSION["open"][key] = (cm, cm.__enter__())
        yield _SESSION["open"][key][1]
        return
    with _new_client(scheduler, n_workers) as client:
        yield client


@contextmanager
def _new_client(scheduler: str | None, n_workers: int):
    from dask.distributed import Client, LocalCluster
    if scheduler:
        with Client(scheduler) as client:
            yield client
        return
    import dask

    from flexflock_base.interrupts import spawn_with_sigint_ignored
    # under the command line the nannies spawn their workers (restarts too) with SIGINT ignored: a Ctrl-C reaches
    # the whole process group, and the command ends them, without a traceback from each (flexflock_base.interrupts)
    spawn_with_sigint_ignored()
    # no statistical profiler in the workers: it samples every thread's stack, with the GIL, for
    # a dashboard this cluster does not have (the config reaches the workers through their nannies); the
    # preload makes a worker ignore SIGINT should it have been started otherwise
    with dask.config.set({"distributed.worker.profile.enabled": False,
                          "distributed.worker.preload": ["flexflock_base.interrupts"]}), \
            LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                         dashboard_address=None, silence_logs=logging.ERROR,
                         # the scheduler's HTTP server (health, metrics) on a free port: on 8787, taken by any
                         # other cluster of the machine, it warned on stderr at every start
                         scheduler_kwargs={"dashboard_address": "127.0.0.1:0"}) as cluster, Client(cluster) as client:
        yield client


def _bar(total: int, desc: str, progress: bool):
    if progress and sys.stderr.isatty():
        from tqdm import tqdm
        return tqdm(total=total, desc=desc, file=sys.stderr, leave=False)
    return None


def execute(fn, items: list, *, client=None, progress: bool = True, desc: str = "tasks", weights=None,
            on_result=None) -> list:
    """``[fn(item) for item in items]``, in-process (client None) or on ``client``; result order = item order.

    ``on_result(index, result)``, when given, is called as each task finishes (completion order), e.g. to save
    the work done so far before a long run ends.

    ``weights`` (one number per item, larger = expected to take longer): on a cluster the heavier items are
    started first, so that the run does not end on one long task with the other workers idle; the results and
    their order do not depend on it (each task is pure, with its own seed)."""
    bar = _bar(len(items), desc, progress)
    try:
        if client is None:
            out = []
            for i, it in enumerate(items):
                out.append(fn(it))
                if on_result is not None:
                    on_result(i, out[-1])
                if bar:
                    bar.update(1)
            return out
        return _on_cluster(fn, items, client, bar, weights, on_result)
    finally:
        if bar:
            bar.close()


def _on_cluster(fn, items: list, client, bar, weights, on_result) -> list:
    from dask.distributed import as_completed
    from distributed import KilledWorker
    try:
        if weights is None:
            futures = client.map(fn, items, pure=False)
        else:
            if len(weights) != len(items):
                raise InvalidArgument(f"execute: {len(weights)} weights for {len(items)} items")
            futures = [client.submit(fn, it, pure=False, priority=float(w)) for it, w in zip(items, weights)]
        index = {f.key: i for i, f in enumerate(futures)}
        for f in as_completed(futures):
            if on_result is not None:
                on_result(index[f.key], f.result())
            if bar:
                bar.update(1)
        return client.gather(futures)
    except KilledWorker as exc:
        # a worker that dies once is replaced and its task rerun (the result is the same: tasks are pure);
        # only when the scheduler gives up (distributed.scheduler.allowed-failures) does the run end, in one line
        raise WorkerLost(f"a Dask worker died running {len(items)} task(s) more often than the scheduler allows "
                         f"({type(exc).__name__}: {exc}); the run stopped") from None
