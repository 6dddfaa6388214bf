"""Run a system description with a master algorithm: the orchestrator's Python API.

    times, columns, statistics = run_system(description, probes={"rotor": ["spin"]})

``description`` is a ``SystemDescription`` (built in code, or read from an SSP file with
``orchestrator.ssp.read_ssp``); ``probes`` names, per component, the outputs recorded
after every accepted communication step.  Nothing here knows what the FMUs model.
"""
from __future__ import annotations

from typing import Callable

import numpy as np

from .coupling import CoupledSystem
from .masters import DEFAULT_MASTER, master_class
from .system import SystemDescription


def run_system(description: SystemDescription, probes: dict[str, list[str]], master: str = DEFAULT_MASTER,
               progress: Callable[[float], None] | None = None, **options
               ) -> tuple[np.ndarray, dict[tuple[str, str], np.ndarray], dict]:
    """Run ``description`` from its start to its stop time with the master algorithm
    ``master`` (a name registered in ``MASTERS``, else `UnknownMaster`; ``options`` go to
    it).  Returns (accepted step-end
    times in s, {(component, output): values at those times}, the master's statistics).
    ``progress(t)`` is called after every accepted step."""
    algorithm_class = master_class(master)
    with CoupledSystem(description) as system:
        system.initialize()
        algorithm = algorithm_class(system, description.stop_time, probes=probes, **options)
        algorithm.run(progress)
        times, columns = algorithm.probes.as_arrays()
        return times, columns, algorithm.stats.as_dict()
