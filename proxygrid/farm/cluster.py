"""Where parallel work runs: a Dask LocalCluster, an existing Dask scheduler, or this process.

``workers=N`` starts a `distributed.LocalCluster` of N single-threaded worker processes (default: the
number of cores) for the duration of the call; ``scheduler="tcp://host:port"`` uses a cluster
started with ``dask scheduler`` / ``dask worker`` (the workers need proxygrid installed, nothing
else of ours); ``workers=0`` runs the tasks one after another in this process, without Dask.
`run_tasks` hands results back as they finish and, on Ctrl-C, cancels what has not finished.
dask.distributed is the optional extra ``dask``; without it, a clear one-line error.
"""

from __future__ import annotations

import contextlib
import importlib.util
import logging
import os
from collections.abc import Callable, Iterator, Sequence
from typing import Any

from .._errors import ProxygridError

__all__ = ["MISSING", "client_for", "require_dask", "run_tasks", "worker_count"]

#: What to do when dask.distributed is missing.
MISSING = ("needs dask.distributed: install it with python -m pip install -e \".[dask]\" "
           "(or pip install \"dask[distributed]\")")
#: Seconds to wait for a scheduler to answer.
CONNECT_TIMEOUT = 10


def require_dask(option: str) -> None:
    """ProxygridError '<option>: needs dask.distributed: ...' when it is not installed."""
    try:
        found = importlib.util.find_spec("distributed") is not None
    except (ImportError, ValueError):
        found = False
    if not found:
        raise ProxygridError(f"{option}: {MISSING}")


def worker_count(workers: int | None) -> int:
    """The LocalCluster's worker processes: ``workers``, or the number of cores."""
    if workers is None:
        return max(1, os.cpu_count() or 1)
    if workers < 0:
        raise ProxygridError(f"--workers: expected 0 (this process) or more, got {workers}")
    return workers


@contextlib.contextmanager
def client_for(workers: int | None = None, scheduler: str | None = None) -> Iterator[Any]:
    """A `distributed.Client` on a new LocalCluster (``workers``) or on ``scheduler``; None for
    ``workers=0`` (this process). The LocalCluster is closed on leaving, whatever happened."""
    if scheduler is None and worker_count(workers) == 0:
        yield None
        return
    require_dask("--scheduler" if scheduler is not None else "--workers")
    from distributed import Client, LocalCluster

    if scheduler is not None:
        try:
            client = Client(scheduler, timeout=CONNECT_TIMEOUT)
        except (OSError, TimeoutError, ValueError) as err:
            raise ProxygridError(f"--scheduler: {scheduler}: cannot connect: {' '.join(str(err).split())}") from None
        with contextlib.closing(client):
            yield client
        return
    cluster = LocalCluster(n_workers=worker_count(workers), threads_per_worker=1, processes=True,
                           dashboard_address=None, silence_logs=logging.ERROR)
    try:
        with Client(cluster) as client:
            yield client
    finally:
        cluster.close()


def run_tasks(client: Any, task: Callable[[Any], Any], items: Sequence[Any], on_result: Callable[[int, Any], None],
              on_lost: Callable[[int, BaseException], Any]) -> list[int]:
    """Run ``task(item)`` for every item, on ``client`` (None: here, in order); call
    ``on_result(i, result)`` as each finishes, or ``on_lost(i, error)`` when a worker dies under it.

    Returns the indices not finished when Ctrl-C came ([] when all finished); those still queued or
    running on the cluster are cancelled. The KeyboardInterrupt is not raised again.
    """
    done: set[int] = set()
    if client is None:
        try:
            for i, item in enumerate(items):
                result = task(item)
                done.add(i)  # before it is said: a Ctrl-C while saying it must not undo a finished case
                on_result(i, result)
        except KeyboardInterrupt:
            pass
        return [i for i in range(len(items)) if i not in done]
    from distributed import as_completed

    futures = [client.submit(task, item, pure=False) for item in items]
    index = {f.key: i for i, f in enumerate(futures)}
    try:
        for future in as_completed(futures):
            i = index[future.key]
            try:
                result = future.result()
            except Exception as err:  # a worker lost under the task (the task itself reports its errors)
                result = on_lost(i, err)
            done.add(i)  # before it is said: a Ctrl-C while saying it must not undo a finished case
            on_result(i, result)
    except KeyboardInterrupt:
        left = [f for i, f in enumerate(futures) if i not in done]
        with contextlib.suppress(Exception):
            client.cancel(left, force=True)
    return [i for i in range(len(items)) if i not in done]
