"""The distributed engine for batch runs: dask.distributed.

``cluster()`` yields a dask ``Client``: on a local cluster of single-threaded worker
processes by default (one per core), or connected to an existing scheduler.  A dask
client submits like a ``concurrent.futures`` executor and retries a task whose worker
died on another worker.

The workers of a local cluster ignore Ctrl-C (SIGINT): the terminal sends it to the
whole process group, and it is the command, not each worker, that stops the sweep and
says so in one line; the workers are killed and the cluster closed without waiting
for the runs under way (``close_at_once``).  Their own dask logs
are silenced too: what goes wrong in a run comes back through its future, and at an
interrupted shutdown a busy worker's heartbeat races the scheduler's close and would
log a traceback.
"""
from __future__ import annotations

import logging
import os
import signal
import warnings
from contextlib import contextmanager

from ..interrupt import interrupted

SINGLE_THREAD_ENV = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
DEFAULT_WORKERS = max(1, min(2, os.cpu_count() or 1))   # one per core, at most 2


def start_client(scheduler: str | None = None, workers: int | None = None):
    """A dask client (and the local cluster it owns, or None); the caller closes both."""
    from distributed import Client, LocalCluster   # heavy (dask): only when a cluster is asked for
    if scheduler and scheduler != "local":
        return Client(scheduler, timeout="20s"), None
    workers = workers or DEFAULT_WORKERS
    # worker processes (the FMUs hold interpreter state, threads would share it), one
    # BLAS thread each (our matrices are small), no dashboard (no ports beyond loopback)
    local = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                         host="127.0.0.1", env=SINGLE_THREAD_ENV, silence_logs=40)
    client = Client(local)
    client.register_plugin(_interrupts_ignored())   # restarted workers get it too
    return client, local


def _interrupts_ignored():
    """A dask worker plugin that makes its worker ignore SIGINT (set up on the worker's
    main thread, where signal handlers can be changed) and keep its dask logs to itself."""
    from distributed import WorkerPlugin   # heavy (dask): only when a cluster is started

    class InterruptsIgnored(WorkerPlugin):
        name = "rotordrop-interrupts-ignored"

        def setup(self, worker):
            signal.signal(signal.SIGINT, signal.SIG_IGN)
            logging.getLogger("distributed").setLevel(logging.CRITICAL)
    return InterruptsIgnored()


@contextmanager
def cluster(scheduler: str | None = None, workers: int | None = None):
    client, local = start_client(scheduler, workers)
    try:
        yield client
    finally:
        if interrupted():   # Ctrl-C: the command exits at once, its workers' runs are dropped
            close_at_once(client, local)
        else:
            client.close()
            if local is not None:
                local.close()


QUIET_AFTER_INTERRUPT = ("distributed", "tornado", "asyncio")   # the loggers of the client's event loop


def _silence(prefixes) -> None:
    """No record from the loggers named ``prefixes`` or below them, from now on (a child
    with a level of its own, as dask's configuration gives some, is silenced too)."""
    names = [n for n in list(logging.root.manager.loggerDict) if n.split(".")[0] in prefixes]
    for name in [*prefixes, *names]:
        logging.getLogger(name).setLevel(logging.CRITICAL + 1)


def close_at_once(client, local) -> None:
    """Close ``client`` and its ``local`` cluster (or None) without waiting for the runs
    under way: the local workers are killed (their nannies told not to restart them).

    This process's own dask logs are silenced first: the scheduler (here, in a local
    cluster) and the client hold batched sends to the workers, and one under way when
    its worker is killed logs "Error in batched write" with a traceback from the event
    loop's thread, after the command's last line (issue 33).  Nothing they could say
    matters once the command is interrupted: its runs are dropped."""
    _silence(QUIET_AFTER_INTERRUPT)
    warnings.filterwarnings("ignore")      # nor the loop's "never awaited" at exit
    for nanny in list(getattr(local, "workers", {}).values()):
        pid = getattr(nanny, "pid", None)
        try:
            nanny.close_gracefully()      # a worker that goes away now is not restarted
            if pid:
                os.kill(pid, signal.SIGKILL)
        except (AttributeError, OSError):
            pass
    for closing in (client, local):
        if closing is not None:
            try:
                closing.close(timeout=2)
            except Exception:  # noqa: BLE001 - a timeout here must not hide the interrupt
                pass
