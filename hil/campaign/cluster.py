"""Where a campaign's cases run: a Dask LocalCluster of worker processes (one thread each: a case is one
lock-step loop, and the GIL would serialise threads) sized to this machine, or any running Dask cluster
by its scheduler's address (`dask scheduler` and `dask worker`, dask-jobqueue, Kubernetes). A worker
needs the installed package; the FMU and the campaign are shipped to it."""

from __future__ import annotations

import contextlib
import logging
import os
from collections.abc import Iterator

from hil.errors import BadInputError, BenchError

# A case is one long pure-Python loop in the worker's thread: Dask's statistical profiler (a stack sample
# every 10 ms, taking the GIL from the case) costs it more than 10 %; a campaign has no use for it.
LOCAL_WORKER_CONFIG = {"distributed.worker.profile.enabled": False}


@contextlib.contextmanager
def client(workers: int | None = None, scheduler: str | None = None) -> Iterator:
    """A connected dask.distributed Client, closed (and its LocalCluster stopped) on leaving."""
    import dask
    from distributed import Client, LocalCluster

    if not logging.getLogger("hil").isEnabledFor(logging.INFO):  # Dask's own news, unless `hil -v`
        logging.getLogger("distributed").setLevel(logging.WARNING)
    if scheduler is not None:
        if workers is not None:
            raise BadInputError("--workers sizes a local cluster; with --scheduler the cluster has its own workers")
        try:
            connected = Client(scheduler, timeout=10)
        except (OSError, TimeoutError, ValueError) as error:
            raise BadInputError(f"--scheduler {scheduler}: cannot reach a Dask scheduler there ({error})") from None
        with connected:
            if not connected.scheduler_info().get("workers"):
                with contextlib.suppress(TimeoutError):
                    connected.wait_for_workers(1, timeout=30)
            yield connected
        return
    count = workers or len(os.sched_getaffinity(0))
    dask.config.set(LOCAL_WORKER_CONFIG)  # read by the LocalCluster's workers as they start
    try:
        cluster = LocalCluster(n_workers=count, threads_per_worker=1, processes=True, dashboard_address=":0",
                               silence_logs=logging.ERROR)
    except OSError as error:
        raise BenchError(f"cannot start a local Dask cluster: {error}") from None
    with cluster, Client(cluster) as connected:
        yield connected
