"""The virtual instrumentation (physics.md section 5): turn a simulation's true motion
into a drop record (``result_to_record``).

Sensors read the journal centre at the bearing planes, sampled instantaneously (no
anti-alias filter), with independent white Gaussian noise; the speed and optional
mount-force channels likewise.  The model's measurement effects (``Effect.measure``,
e.g. ``sensor_runout``) change the readings before the noise is added.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..effects import Effect, get_effect
from ..records.drop_record import DropRecord


@dataclass
class Readings:
    """What the sensors read, before noise: measurement effects change it in place."""
    t: np.ndarray        # sample times, s
    angle: np.ndarray    # true rotor angle phi, rad
    x: dict              # plane -> position reading, m
    y: dict              # plane -> position reading, m
    speed: np.ndarray    # rad/s
    forces: dict         # channel ("Fx_A", ...) -> mount force, N


def measurement_effects(model) -> list[tuple[Effect, dict]]:
    """The model's measurement effects with their values, in the model's order."""
    found = [(get_effect(name), values) for name, values in model.effects.items()]
    return [(effect, values) for effect, values in found if effect.kind == "measurement"]


def measure(t, positions: dict, speed, angle, mount_forces: dict | None, *, rig_name: str, speed0: float,
            t_fail: float, rate: float, position_noise: float = 0.0, speed_noise: float = 0.0,
            force_noise: float = 0.0, effects=(), seed: int | None = None,
            name: str = "simulated", notes: dict | None = None) -> DropRecord:
    """Build a drop record from true signals: ``effects`` ((Effect, values) pairs, see
    ``measurement_effects``) change the readings, then the noise is added (stds of 0 give
    a noise-free record)."""
    rng = np.random.default_rng(seed)
    readings = Readings(np.asarray(t, dtype=float), angle, {p: px for p, (px, _) in positions.items()},
                        {p: py for p, (_, py) in positions.items()}, speed,
                        {f"F{axis}_{p}": f for p, pair in (mount_forces or {}).items() for axis, f in zip("xy", pair)})
    for effect, values in effects:
        effect.measure(values, readings)
    x, y = {}, {}
    for plane in positions:
        px, py = readings.x[plane], readings.y[plane]
        x[plane] = px + (rng.normal(0.0, position_noise, px.size) if position_noise else 0.0)
        y[plane] = py + (rng.normal(0.0, position_noise, py.size) if position_noise else 0.0)
    measured_speed = readings.speed + (rng.normal(0.0, speed_noise, readings.speed.size) if speed_noise else 0.0)
    forces = {}
    for plane in (mount_forces or {}):
        fx, fy = readings.forces[f"Fx_{plane}"], readings.forces[f"Fy_{plane}"]
        forces[f"Fx_{plane}"] = fx + (rng.normal(0.0, force_noise, fx.size) if force_noise else 0.0)
        forces[f"Fy_{plane}"] = fy + (rng.normal(0.0, force_noise, fy.size) if force_noise else 0.0)
    return DropRecord(name=name, t=readings.t, x=x, y=y, speed=np.asarray(measured_speed, float),
                      rig=rig_name, speed0=float(speed0), t_fail=float(t_fail), rate=float(rate),
                      forces=forces, notes=dict(notes or {}))


def logged_t_fail(result) -> float:
    """The failure instant a record of ``result`` logs (s): the trigger, which comes
    ``model.t_fail_offset`` before the physical failure (simulation.scenario_for)."""
    return result.scenario.t_fail - result.model.t_fail_offset


def result_to_record(result, noise: bool = False, seed: int | None = None,
                     name: str = "simulated", with_forces: bool = True,
                     position_noise: float | None = None) -> DropRecord:
    """``result`` (a ``SimulationResult``) as measured by the rig's sensors; ``noise`` adds the rig's measurement
    noise, with ``position_noise`` (m, std) in place of the rig's position noise if given."""
    model = result.model
    rig = model.load_rig()
    m = rig.measurement
    if position_noise is None:
        position_noise = m.position_noise
    return measure(result.t, result.positions, result.speed, result.angle,
                   result.mount_forces if with_forces else None, rig_name=model.rig,
                   speed0=result.scenario.speed0, t_fail=logged_t_fail(result), rate=1.0 / (result.t[1] - result.t[0]),
                   position_noise=position_noise if noise else 0.0, speed_noise=m.speed_noise if noise else 0.0,
                   force_noise=m.force_noise if noise else 0.0, effects=measurement_effects(model), seed=seed, name=name,
                   notes={"source": "rotordrop simulate", "model": model.describe(),
                          "noise": "rig measurement noise" if noise else "none",
                          **({"seed": str(seed)} if seed is not None else {})})
