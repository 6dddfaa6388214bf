"""Run independent drop simulations in worker processes (both cores of the machine).

Diagnosis and calibration evaluate many models of one record; each evaluation is one
co-simulation plus the comparison's residual vector, and they do not depend on each
other, so they go to a pool of worker processes::

    pool = simulation_pool(workers=2)
    future = pool.submit(evaluate_model, model, record, rig, window)

The pool uses the 'spawn' start method (the FMUs are shared libraries holding interpreter
state; a forked copy of a process that already loaded them is not safe), and each worker
keeps its FMU imports between jobs.  Worker processes run single-threaded BLAS: on a
2-core machine two workers each wanting two BLAS threads only fight over the cores.

User-defined effects must exist in the workers too: plugin files (``load_plugin``) are
loaded again by every worker, and effects registered from an importable module travel
with each job by reference (their ``fmu_parameters`` must then be a module-level
function).  ``workers=1`` runs everything in this process.

This module imports nothing heavy at the top, so a freshly spawned worker can still pick
its BLAS thread count before numpy is loaded.
"""
from __future__ import annotations

import atexit
import importlib.util
import os
import sys
import threading
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from pathlib import Path

from .errors import InputError

SINGLE_THREAD_ENV = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
DEFAULT_WORKERS = max(1, min(2, os.cpu_count() or 1))

_PLUGINS: list[str] = []          # plugin files loaded in this process, in order
_POOLS: dict[tuple, Executor] = {}
_DASK: dict[tuple, tuple] = {}    # dask client and its local cluster (or None), per pool
_POOL_LOCK = threading.Lock()


class PluginError(InputError):
    """A --plugin file cannot be loaded."""


# ----- user-defined effects ------------------------------------------------------------
def load_plugin(path: str | Path) -> None:
    """Execute a user's Python file that registers effects (``register_effect``).  This is
    the only way rotordrop runs user code: the user names the file explicitly."""
    path = Path(path).resolve()
    if str(path) in _PLUGINS:
        return
    if not path.is_file():
        raise PluginError(f"{path}: plugin file not found")
    module_name = f"rotordrop_plugin_{abs(hash(str(path))):x}"
    spec = importlib.util.spec_from_file_location(module_name, path)
    if spec is None or spec.loader is None:
        raise PluginError(f"{path}: not a Python file")
    module = importlib.util.module_from_spec(spec)
    sys.modules[module_name] = module   # so its functions pickle by reference
    try:
        spec.loader.exec_module(module)
    except InputError as err:
        raise PluginError(f"{path}: {err}") from None
    except Exception as err:  # noqa: BLE001 - any failure of user code is bad input
        del sys.modules[module_name]
        raise PluginError(f"{path}: the plugin failed: {type(err).__name__}: {err}") from None
    _PLUGINS.append(str(path))


def loaded_plugins() -> tuple[str, ...]:
    return tuple(_PLUGINS)


def foreign_effects(names) -> tuple:
    """The registered Effect objects, among ``names``, that a spawned worker does not know
    by itself (neither built in nor from a plugin file); they are sent with each job."""
    from .effects import get_effect
    shipped = []
    for name in names:
        effect = get_effect(name)
        module = getattr(effect.fmu_parameters, "__module__", "")
        if module == "rotordrop.effects" or module.startswith("rotordrop_plugin_"):
            continue
        shipped.append(effect)
    return tuple(shipped)


def _register_shipped(effects) -> None:
    from .effects import CATALOG, register_effect
    for effect in effects:
        if effect.name not in CATALOG:
            register_effect(effect)


# ----- the jobs -------------------------------------------------------------------------
def evaluate_model(model, record, rig, window, keep_result=False, shipped_effects=(), variant=None):
    """Simulate ``record``'s scenario with ``model`` (noise-free) and return
    (residual vector, trimmed SimulationResult or None).  Runs in a worker.
    ``variant`` (floor.VARIANTS): ``speed0_offset`` (rad/s) nudges the speed at t_fail,
    ``tolerance_factor`` scales the adaptive master's tolerance."""
    _register_shipped(shipped_effects)
    from .calibrate import residual_function   # cached measured side, per worker
    from .simulation import result_to_record, scenario_for
    from orchestrator.masters.adaptive import DEFAULT_TOLERANCE
    from orchestrator.simulate import simulate
    variant = variant or {}
    scenario = scenario_for(model, record.speed0 + variant.get("speed0_offset", 0.0), record.t_fail, record.t_end)
    options = {"tolerance": DEFAULT_TOLERANCE * variant["tolerance_factor"]} if "tolerance_factor" in variant else {}
    result = simulate(model, scenario, rate=record.rate, **options)
    result.step_values, result.step_times = {}, result.step_times[:0]   # keep the return small
    simulated = result_to_record(result, noise=False, name=f"{record.name}-model")
    residuals = residual_function(record, rig, window)(simulated)
    return residuals, (result if keep_result else None)


# ----- pools ----------------------------------------------------------------------------
class InlineExecutor(Executor):
    """An Executor that runs each job at once in the calling thread (workers=1)."""

    def submit(self, fn, /, *args, **kwargs):
        future = Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except BaseException as err:  # noqa: BLE001 - handed to the caller via the future
            future.set_exception(err)
        return future


def _worker_start(plugins):
    os.environ.update(SINGLE_THREAD_ENV)
    for path in plugins:
        load_plugin(path)
    import orchestrator.simulate  # noqa: F401  (import the FMU host once per worker)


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
            import multiprocessing
            os.environ.update(SINGLE_THREAD_ENV)   # inherited by the spawned workers
            pool = ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn"),
                                       initializer=_worker_start, initargs=(loaded_plugins(),))
            _POOLS[key] = pool
        return pool


def _dask_pool(scheduler: str, workers: int) -> Executor:
    key = ("dask", scheduler, workers, loaded_plugins())
    with _POOL_LOCK:
        pool = _POOLS.get(key)
        if pool is None:
            from .cluster import start_client
            client, local = start_client(scheduler, workers)
            client.run(_worker_start, loaded_plugins())   # plugins and FMU imports on every worker
            pool = client.get_executor(pure=False)
            _DASK[key] = (client, local)
            _POOLS[key] = pool
        return pool


def shutdown_pools() -> None:
    with _POOL_LOCK:
        for pool in _POOLS.values():
            pool.shutdown(wait=True)
        _POOLS.clear()
        for client, local in _DASK.values():
            client.close()
            if local is not None:
                local.close()
        _DASK.clear()


atexit.register(shutdown_pools)
