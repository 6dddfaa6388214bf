"""Run a system description with a master algorithm: the orchestrator's Python API.

    run = run_system(description, probes={"rotor": ["spin"]})
    run.times, run.columns[("rotor", "spin")], run.statistics

``description`` is a ``SystemDescription`` (built in code, or read from an SSP file with
``orchestrator.ssp.read_ssp``); ``probes`` names, per component, the outputs recorded
after every accepted communication step.  Nothing here knows what the FMUs model.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from .coupling import CoupledSystem
from .masters import DEFAULT_MASTER, master_class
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
               progress: Callable[[float], None] | None = None, **options) -> RunResult:
    """Run ``description`` from its start to its stop time with the master algorithm
    ``master`` (a name registered in ``MASTERS``, else `UnknownMaster`; ``options`` go to
    it, e.g. ``output_interval`` for dense output, docs/masters.md).
    ``progress(t)`` is called after every accepted step."""
    algorithm_class = master_class(master)
    with CoupledSystem(description) as system:
        system.initialize()
        algorithm = algorithm_class(system, description.stop_time, probes=probes, **options)
        algorithm.run(progress)
        times, columns = algorithm.probes.as_arrays()
        return RunResult(times, columns, algorithm.stats.as_dict(), algorithm.probes.dense_arrays())
