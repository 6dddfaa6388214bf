"""A drop simulated: the rig and model assembled into the FMU system
(``assembly``), co-simulated by a master algorithm (``cosim``) and measured by the
virtual instrumentation (``measurement``); the monolithic reference (``monolithic``) is
the accuracy oracle of the co-simulation.

The two public ways to simulate a drop::

    from rotordrop.simulation import simulate, simulate_record
    result = simulate(model, scenario)          # arrays: a SimulationResult
    record = simulate_record(model, scenario)   # a DropRecord, as the rig would measure it
"""
from ..rig import Scenario
from .cosim import DropAssembly, SimulationResult, scenario_for, simulate, simulate_record
from ..chain.instruments import result_to_record

__all__ = ["DropAssembly", "Scenario", "SimulationResult", "result_to_record", "scenario_for", "simulate", "simulate_record"]
