"""Run independent drop simulations in worker processes (both cores of the machine).

Diagnosis and calibration evaluate many models of one record; each evaluation is one
co-simulation plus the comparison's residual vector, and they do not depend on each
other, so they go to a pool of worker processes::

    pool = simulation_pool(workers=2)
    future = pool.submit(evaluation_job, EvaluationJob(model, case))   # rotordrop.fitting.simulation_job

The pool uses the 'spawn' start method (the FMUs are shared libraries holding interpreter
state; a forked copy of a process that already loaded them is not safe), and each worker
keeps its FMU imports between jobs.  Worker processes run single-threaded BLAS: on a
2-core machine two workers each wanting two BLAS threads only fight over the cores.

Ctrl-C belongs to the command (``rotordrop.interrupt``): the workers ignore SIGINT
(blocked while they are spawned, ignored from their first line of Python on), and on
Ctrl-C the command terminates them (``kill_workers``), which fails every pending job
at once; ``shutdown_pools`` then does not wait for them.

User-defined effects must exist in the workers too (``rotordrop.workers.plugins``):
plugin files are loaded again by every worker, and effects registered from an
importable module travel with each job by reference.  ``workers=1`` runs everything in
this process.

This module imports nothing heavy at the top, so a freshly spawned worker can still pick
its BLAS thread count before numpy is loaded.
"""
from __future__ import annotations

import atexit
import multiprocessing
import os
import signal
import threading
from concurrent.futures import BrokenExecutor, CancelledError, Executor, Future, InvalidStateError, ProcessPoolExecutor

from ..errors import InputError
from ..interrupt import interrupted, on_interrupt
from .cluster import DEFAULT_WORKERS, SINGLE_THREAD_ENV, close_at_once, start_client
from .plugins import load_plugin, loaded_plugins

_POOLS: dict[tuple, Executor] = {}
_DASK: dict[tuple, tuple] = {}    # dask client and its local cluster (or None), per pool
_POOL_LOCK = threading.Lock()


# ----- pools ----------------------------------------------------------------------------
class InlineExecutor(Executor):
    """An Executor that runs each job at once in the calling thread (workers=1).  After
    a Ctrl-C it refuses new jobs, as a killed pool does: a thread running simulations
    one after another stops at its next one."""

    def submit(self, fn, /, *args, **kwargs):
        if interrupted():
            raise BrokenExecutor("interrupted (Ctrl-C)")
        future = Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except BaseException as err:  # noqa: BLE001 - handed to the caller via the future
            future.set_exception(err)
        return future


class _WorkerPool(ProcessPoolExecutor):
    """A process pool whose workers never see the terminal's SIGINT: it is blocked in
    the submitting thread while a submit may spawn a worker (a spawned process inherits
    the mask), and the worker ignores it before unblocking it (``_worker_start``)."""

    def submit(self, fn, /, *args, **kwargs):
        blocked = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
        try:
            return super().submit(fn, *args, **kwargs)
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, blocked)


class _Interruptible(Executor):
    """A dask executor whose futures a Ctrl-C fails at once: each job's future is ours,
    settled from dask's (whose own run on until the client closes, at exit)."""

    def __init__(self, inner: Executor):
        self.inner, self.pending = inner, set()

    def submit(self, fn, /, *args, **kwargs):
        if interrupted():
            raise BrokenExecutor("interrupted (Ctrl-C)")
        ours = Future()
        theirs = self.inner.submit(fn, *args, **kwargs)
        self.pending.add(ours)
        theirs.add_done_callback(lambda done: self._settle(ours, done))   # at once if done already
        return ours

    def _settle(self, ours: Future, theirs: Future) -> None:   # in dask's thread: never raises
        self.pending.discard(ours)
        try:
            if theirs.cancelled():
                ours.set_exception(CancelledError())
            elif theirs.exception() is not None:
                ours.set_exception(theirs.exception())
            else:
                ours.set_result(theirs.result())
        except InvalidStateError:   # failed already by a Ctrl-C
            pass

    def fail_pending(self) -> None:
        """Ctrl-C: every job not done fails now (no lock taken: a signal handler's)."""
        for ours in list(self.pending):
            try:
                ours.set_exception(BrokenExecutor("interrupted (Ctrl-C)"))
            except InvalidStateError:
                pass

    def shutdown(self, wait=True, **options):
        self.inner.shutdown(wait=wait)


def _worker_start(plugins):
    signal.signal(signal.SIGINT, signal.SIG_IGN)   # a pending Ctrl-C is dropped with it
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
    os.environ.update(SINGLE_THREAD_ENV)
    for path in plugins:
        load_plugin(path)
    import rotordrop.simulation  # noqa: F401  (after the BLAS threads are set: the FMU host, once per worker)


def simulation_pool(workers: int | None = None) -> Executor:
    """A shared pool of ``workers`` processes (default: up to 2 = the cores here), created
    on first use and reused; plugins loaded so far are loaded in its workers.

    With ``$ROTORDROP_SCHEDULER`` set (a dask scheduler address, or ``local``), the
    simulations go to dask instead, the engine of ``rotordrop sweep``."""
    workers = DEFAULT_WORKERS if workers is None else int(workers)
    if workers < 1:
        raise InputError(f"--workers must be at least 1, got {workers}")
    scheduler = os.environ.get("ROTORDROP_SCHEDULER")
    if scheduler:
        return _dask_pool(scheduler, workers)
    if workers == 1:
        return InlineExecutor()
    key = (workers, loaded_plugins())
    with _POOL_LOCK:
        pool = _POOLS.get(key)
        if pool is None:
            asked = any(name in os.environ for name in SINGLE_THREAD_ENV)
            os.environ.update(SINGLE_THREAD_ENV)   # inherited by the spawned workers
            if not asked:
                _one_blas_thread_here()
            pool = _WorkerPool(workers, mp_context=multiprocessing.get_context("spawn"),
                                       initializer=_worker_start, initargs=(loaded_plugins(),))
            for _ in range(workers):   # every worker spawned now, side by side (the pool spawns one per
                pool.submit(_ready)    # submit otherwise: the second's ~0.8 s start fell inside the first floor)
            _POOLS[key] = pool
        return pool


def _one_blas_thread_here() -> None:
    """This process's BLAS on one thread from now on, where its environment named no
    thread count (an explicit one is the user's): its workers take every core, and its
    own matrices (a fit's least squares, a floor's profile, a comparison's) are small, so
    a threaded BLAS only spins against them (the command sets one thread before numpy
    loads, ``rotordrop.cli``; a script, a notebook or a benchmark calling ``diagnose``
    had as many as cores, and spinning threads slowed each small product 10-50x under
    load, docs/masters.md).  On D14's forms tier the difference is within the host's
    drift (docs/diagnosis.md, "Cost"): what it buys is that a benchmark runs as the
    command does."""
    from threadpoolctl import threadpool_limits   # loaded by the co-simulation already; not at import
    threadpool_limits(limits=1, user_api="blas")


def _ready() -> None:
    """A worker's first job: nothing, once it has started (``_worker_start``)."""


def _dask_pool(scheduler: str, workers: int) -> Executor:
    key = ("dask", scheduler, workers, loaded_plugins())
    with _POOL_LOCK:
        pool = _POOLS.get(key)
        if pool is None:
            client, local = start_client(scheduler, workers)
            client.run(_worker_start, loaded_plugins())   # plugins and FMU imports on every worker
            pool = _Interruptible(client.get_executor(pure=False))
            _DASK[key] = (client, local)
            _POOLS[key] = pool
        return pool


def kill_workers() -> None:
    """Kill every worker process of the process pools (Ctrl-C): their pending jobs fail
    with BrokenProcessPool at once; a dask pool's pending jobs fail too (its workers are
    left to ``shutdown_pools``: a nanny would restart a killed one).  Takes no lock (it
    runs in a signal handler)."""
    for pool in list(_POOLS.values()):
        if isinstance(pool, _Interruptible):
            pool.fail_pending()
        for process in _processes_of(pool):
            try:
                process.kill()
            except (OSError, ValueError, AttributeError):   # gone already
                pass


def _processes_of(pool) -> list:
    """The worker processes of a ProcessPoolExecutor (none for other executors)."""
    return list((getattr(pool, "_processes", None) or {}).values())


def shutdown_pools() -> None:
    """Close every pool; after a Ctrl-C without waiting for (killed) workers' jobs."""
    if interrupted():
        _shutdown_at_once()
        return
    with _POOL_LOCK:
        for pool in _POOLS.values():
            pool.shutdown(wait=True)
        _POOLS.clear()
        for client, local in _DASK.values():
            client.close()
            if local is not None:
                local.close()
        _DASK.clear()


def _shutdown_at_once() -> None:
    """After a Ctrl-C: the process pools' (killed) workers reaped, the dask clients and
    local clusters closed without waiting for their runs; nothing raised (an exit
    hook's error would print a traceback after the command's last line)."""
    with _POOL_LOCK:
        for pool in _POOLS.values():
            processes = _processes_of(pool)
            try:
                if isinstance(pool, ProcessPoolExecutor):
                    pool.shutdown(wait=False, cancel_futures=True)
                for process in processes:
                    process.join(timeout=1.0)
            except Exception:  # noqa: BLE001 - see above
                pass
        _POOLS.clear()
        for client, local in _DASK.values():
            close_at_once(client, local)
        _DASK.clear()


on_interrupt(kill_workers)
atexit.register(shutdown_pools)
