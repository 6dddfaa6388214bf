"""Simulate a drop with the FMUs and return it as a drop record (the Python API behind
``rotordrop simulate``, used by compare, diagnose and calibrate)."""
from __future__ import annotations

from orchestrator.assembly import Scenario
from orchestrator.simulate import SimulationResult, simulate

from .measurement import measure
from .model_file import ModelSpec
from .record import DropRecord


def scenario_for(model: ModelSpec, speed0=None, t_fail=None, t_end=None) -> Scenario:
    return Scenario.of_rig(model.load_rig(), speed0, t_fail, t_end)


def result_to_record(result: SimulationResult, noise: bool = False, seed: int | None = None,
                     name: str = "simulated", with_forces: bool = True,
                     position_noise: float | None = None) -> DropRecord:
    """``result`` as measured by the rig's sensors; ``noise`` adds the rig's measurement
    noise, with ``position_noise`` (m, std) in place of the rig's position noise if given."""
    model = result.model
    rig = model.load_rig()
    m = rig.measurement
    if position_noise is None:
        position_noise = m.position_noise
    runout = model.effects.get("sensor_runout", {})
    return measure(result.t, result.positions, result.speed, result.angle,
                   result.mount_forces if with_forces else None, rig_name=model.rig,
                   speed0=result.scenario.speed0, t_fail=result.scenario.t_fail, rate=1.0 / (result.t[1] - result.t[0]),
                   position_noise=position_noise if noise else 0.0, speed_noise=m.speed_noise if noise else 0.0,
                   force_noise=m.force_noise if noise else 0.0, sensor_runout=runout, seed=seed, name=name,
                   notes={"source": "rotordrop simulate", "model": model.describe(),
                          "noise": "rig measurement noise" if noise else "none",
                          **({"seed": str(seed)} if seed is not None else {})})


def simulate_record(model: ModelSpec | None = None, scenario: Scenario | None = None, *, noise: bool = False,
                    seed: int | None = None, name: str = "simulated", master: str | None = None,
                    progress: bool = False, rate: float | None = None, **options) -> DropRecord:
    """Co-simulate a drop with the FMUs and return its drop record."""
    model = model or ModelSpec()
    scenario = scenario or scenario_for(model)
    kwargs = {"master": master} if master else {}
    result = simulate(model, scenario, progress=progress, rate=rate, **kwargs, **options)
    return result_to_record(result, noise=noise, seed=seed, name=name)
