"""Run a list of pure tasks in-process or on Dask (a LocalCluster on loopback, or an existing scheduler).

Results are collected in item order, never completion order, so serial and cluster runs agree.
"""
from __future__ import annotations

import logging
import sys
from contextlib import contextmanager

__all__ = ["dask_client", "execute"]


@contextmanager
def dask_client(scheduler: str | None = None, n_workers: int = 2):
    """A ``dask.distributed.Client``: to ``scheduler`` if given, else a LocalCluster of ``n_workers``
    single-threaded processes on loopback (closed on exit)."""
    from dask.distributed import Client, LocalCluster
    if scheduler:
        with Client(scheduler) as client:
            yield client
        return
    with LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None, silence_logs=logging.ERROR) as cluster, Client(cluster) as client:
        yield client


def _bar(total: int, desc: str, progress: bool):
    if progress and sys.stderr.isatty():
        from tqdm import tqdm
        return tqdm(total=total, desc=desc, file=sys.stderr, leave=False)
    return None


def execute(fn, items: list, *, client=None, progress: bool = True, desc: str = "tasks") -> list:
    """``[fn(item) for item in items]``, in-process (client None) or on ``client``; result order = item order."""
    bar = _bar(len(items), desc, progress)
    try:
        if client is None:
            out = []
            for it in items:
                out.append(fn(it))
                if bar:
                    bar.update(1)
            return out
        from dask.distributed import as_completed
        futures = client.map(fn, items, pure=False)
        for _f in as_completed(futures):
            if bar:
                bar.update(1)
        return client.gather(futures)
    finally:
        if bar:
            bar.close()
