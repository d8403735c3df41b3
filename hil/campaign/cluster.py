"""Where a campaign's cases run: a Dask LocalCluster of worker processes (one thread each: a case is one
lock-step loop, and the GIL would serialise threads) sized to this machine, or any running Dask cluster
by its scheduler's address (`dask scheduler` and `dask worker`, dask-jobqueue, Kubernetes). A worker
needs the installed package; the FMU and the campaign are shipped to it. Local workers start with SIGINT
ignored, so a terminal's Ctrl-C reaches the campaign alone, which stops them."""

from __future__ import annotations

import ast
import contextlib
import inspect
import logging
import os
import signal
import sys
import threading
import time
from collections.abc import Generator, Iterable, Iterator

from hil.errors import BadInputError, BenchError

# A case is one long pure-Python loop in the worker's thread: Dask's statistical profiler (a stack sample
# every 10 ms, taking the GIL from the case) costs it more than 10 %; a campaign has no use for it.
LOCAL_WORKER_CONFIG = {"distributed.worker.profile.enabled": False}
WORKER_EXIT_S = 5.0  # a stopped worker's process has this long to end before it is killed
INTERRUPT_POLL_S = 0.05  # how often the wait for finished cases looks for a Ctrl-C


@contextlib.contextmanager
def client(workers: int | None = None, scheduler: str | None = None) -> Iterator:
    """A connected dask.distributed Client, closed (and its LocalCluster stopped) on leaving."""
    import dask
    from distributed import Client, LocalCluster

    if not logging.getLogger("hil").isEnabledFor(logging.INFO):  # Dask's own news, unless `hil -v`
        logging.getLogger("distributed").setLevel(logging.ERROR)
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
    check_main_guard()
    count = workers or len(os.sched_getaffinity(0))
    dask.config.set(LOCAL_WORKER_CONFIG)  # read by the LocalCluster's workers as they start
    with _sigint_ignored_by_children():
        try:
            cluster = LocalCluster(n_workers=count, threads_per_worker=1, processes=True, dashboard_address=":0",
                                   silence_logs=logging.ERROR)
        except OSError as error:
            raise BenchError(f"cannot start a local Dask cluster: {error}") from None
    with _workers_ended(cluster), cluster, Client(cluster) as connected:
        try:
            yield connected
        except BaseException:  # stopped (Ctrl-C) or failed: what the scheduler says as it is shut down with
            logging.getLogger("distributed").setLevel(logging.CRITICAL)  # work in hand (keys forgotten) is no news
            raise


@contextlib.contextmanager
def _workers_ended(cluster) -> Iterator[None]:
    """Leave only once the cluster's worker processes have ended: a nanny told to stop returns before its
    worker's process is gone, and a campaign that says it stopped must have stopped them. One stuck past
    WORKER_EXIT_S is killed."""
    import psutil

    processes = [psutil.Process(worker.process.pid) for worker in cluster.workers.values()
                 if getattr(worker, "process", None) is not None and worker.process.pid is not None]
    try:
        yield
    finally:
        _, stuck = psutil.wait_procs(processes, timeout=WORKER_EXIT_S)
        for process in stuck:
            with contextlib.suppress(psutil.NoSuchProcess):
                process.kill()
        psutil.wait_procs(stuck, timeout=WORKER_EXIT_S)


def finished(futures: Iterable) -> Generator:
    """The futures as they finish. A Ctrl-C here is noted by the handler and raised by this wait, between
    two cases: Python raises KeyboardInterrupt wherever the main thread is when it handles the signal, and
    one raised inside a collector callback (Dask's scheduler installs one) is printed as "Exception
    ignored" and lost, so that the campaign flew on to its end."""
    from distributed import as_completed

    interrupted = threading.Event()
    main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGINT, lambda *_: interrupted.set()) if main else None
    try:
        pending = as_completed(list(futures))
        while not pending.is_empty():
            if interrupted.is_set():
                raise KeyboardInterrupt
            if pending.has_ready():
                yield next(pending)
            else:
                time.sleep(INTERRUPT_POLL_S)
    finally:
        if main:
            signal.signal(signal.SIGINT, previous if previous is not None else signal.SIG_DFL)


@contextlib.contextmanager
def _sigint_ignored_by_children() -> Iterator[None]:
    """SIGINT ignored while the workers start: a process started with it ignored keeps it ignored (Python
    installs its KeyboardInterrupt handler only over the default), and the parent's own handler returns."""
    if threading.current_thread() is not threading.main_thread():  # only the main thread sets handlers
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous if previous is not None else signal.SIG_DFL)


def in_main_guard(tree: ast.Module, line: int) -> bool:
    """Whether `line` of a module lies in a top-level `if __name__ == "__main__":` block."""
    for node in tree.body:
        if node.lineno <= line <= (node.end_lineno or node.lineno):
            test = node.test if isinstance(node, ast.If) else None
            return isinstance(test, ast.Compare) and {ast.unparse(test.left), ast.unparse(test.comparators[0])} \
                == {"__name__", "'__main__'"}
    return False


def check_main_guard() -> None:
    """Local workers are spawned processes that import the script being run, as `__mp_main__`: a campaign
    started from a script's top level, outside `if __name__ == "__main__":`, would start again in each of
    them. Refuse that at once, naming the line, before any process starts."""
    main = sys.modules.get("__main__")
    path = getattr(main, "__file__", None)
    name = getattr(getattr(main, "__spec__", None), "name", "") or ""
    if name.endswith("__main__"):
        return  # a package's __main__ (`python -m pkg`): multiprocessing does not import it again
    frame = inspect.currentframe()
    while frame is not None and not (frame.f_globals is getattr(main, "__dict__", None)
                                     and frame.f_code.co_name == "<module>"):
        frame = frame.f_back
    if frame is None or not path:
        return  # not called from a script's top level (an interactive session, a notebook, a function)
    line = frame.f_lineno
    try:
        tree = ast.parse(open(path, encoding="utf-8").read())
    except (OSError, SyntaxError, UnicodeDecodeError):
        return
    if not in_main_guard(tree, line):
        raise BadInputError(f"{path}:{line}: a campaign on a local cluster starts worker processes that import "
                            "this script again; call it under `if __name__ == \"__main__\":`")
