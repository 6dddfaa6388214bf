"""Run a system description with a master algorithm: the orchestrator's Python API.

    run = run_system(description, probes={"rotor": ["spin"]})
    run.times, run.columns[("rotor", "spin")], run.statistics

``description`` is a ``SystemDescription`` (built in code, or read from an SSP file with
``orchestrator.ssp.read_ssp``); ``probes`` names, per component, the outputs recorded
after every accepted communication step.  Nothing here knows what the FMUs model.

Where every FMU is native (compiled, no Python inside), the built-in masters run in the
compiled master loop (``orchestrator.native_master``), to the bit the same run as the
Python master's; ``compiled=False`` or ``ROTORDROP_MASTER_LOOP=python`` asks for the
Python master.  The statistics say which ran (``master_loop``) and, when the Python
master ran on its own choice, why (``master_loop_note``).  The compiled loop hosts FMI
2.0 and FMI 3.0 FMUs, in any mix (with the FMI 3.0 bearing's early return at onsets, and
FMI 3.0 event mode: an FMU's nextEventTime ends a step, as in the Python masters).
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from .coupling import CoupledSystem
from .masters import DEFAULT_MASTER, master_class
from .native_master import MasterLoopUnavailable, compiled_loop_refusal, run_compiled
from .system import SystemDescription


@dataclass
class RunResult:
    """What a run recorded.  ``times``: accepted step ends, s; ``columns``:
    {(component, output): values at those times}; ``statistics``: the master's;
    ``dense``: {(component, output): (times, values)} at the step ends and the output
    instants inside steps (with ``output_interval``; else the step ends only)."""
    times: np.ndarray
    columns: dict[tuple[str, str], np.ndarray]
    statistics: dict
    dense: dict[tuple[str, str], tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)


def run_system(description: SystemDescription, probes: dict[str, list[str]], master: str = DEFAULT_MASTER,
               progress: Callable[[float], None] | None = None, compiled: bool | None = None,
               **options) -> RunResult:
    """Run ``description`` from its start to its stop time with the master algorithm
    ``master`` (a name registered in ``MASTERS``, else `UnknownMaster`; ``options`` go to
    it, e.g. ``output_interval`` for dense output, docs/masters.md).
    ``progress(t)`` is called after every accepted step (every chunk of steps in the
    compiled loop).  ``compiled``: True requires the compiled master loop
    (`MasterLoopUnavailable` where it cannot run), False the Python master, None (the
    default) the compiled loop where it can run, unless ``ROTORDROP_MASTER_LOOP=python``."""
    algorithm_class = master_class(master)
    with CoupledSystem(description) as system:
        system.initialize()
        algorithm = algorithm_class(system, description.stop_time, probes=probes, **options)
        loop = _run(algorithm, progress, compiled)
        times, columns = algorithm.probes.as_arrays()
        statistics = {**algorithm.stats.as_dict(), **loop}
        return RunResult(times, columns, statistics, algorithm.probes.dense_arrays())


def _run(algorithm, progress, compiled: bool | None) -> dict:
    """Run ``algorithm`` to its end, in the compiled loop or in Python; return which, and
    why Python when that was not asked for."""
    if compiled is None and os.environ.get("ROTORDROP_MASTER_LOOP", "") == "python":
        compiled = False
    if compiled is False:
        algorithm.run(progress)
        return {"master_loop": "python"}
    refusal = compiled_loop_refusal(algorithm)
    if refusal is None:
        timing = os.environ.get("ROTORDROP_MASTER_LOOP_TIMING", "") == "1"   # a benchmark's: the FMUs' own time
        try:
            inside = run_compiled(algorithm, progress, timing)
            return {"master_loop": "compiled", **({"fmi_seconds": inside} if timing else {})}
        except MasterLoopUnavailable as err:   # raised before any step: the Python master can still run
            refusal = str(err)
    if compiled:
        raise MasterLoopUnavailable(f"the compiled master loop cannot run this system: {refusal}")
    algorithm.run(progress)
    return {"master_loop": "python", "master_loop_note": refusal}
