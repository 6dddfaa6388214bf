"""The virtual instrumentation (physics.md section 5) and the ``sensor_runout``
measurement effect: turn a simulation's true motion into a drop record
(``result_to_record``).

Sensors read the journal centre at the bearing planes, sampled instantaneously (no
anti-alias filter), with independent white Gaussian noise; the speed and optional
mount-force channels likewise.  Runout adds ``r (cos(phi + phase), sin(phi + phase))``
to a plane's position channel, phi the rotor angle.
"""
from __future__ import annotations

import numpy as np

from ..records.drop_record import DropRecord


def runout(angle: np.ndarray, radius: float, phase: float) -> tuple[np.ndarray, np.ndarray]:
    return radius * np.cos(angle + phase), radius * np.sin(angle + phase)


def measure(t, positions: dict, speed, angle, mount_forces: dict | None, *, rig_name: str, speed0: float,
            t_fail: float, rate: float, position_noise: float = 0.0, speed_noise: float = 0.0,
            force_noise: float = 0.0, sensor_runout: dict | None = None, seed: int | None = None,
            name: str = "simulated", notes: dict | None = None) -> DropRecord:
    """Build a drop record from true signals.  Noise stds of 0 give a noise-free record."""
    rng = np.random.default_rng(seed)
    sensor_runout = sensor_runout or {}
    x, y = {}, {}
    for plane, (px, py) in positions.items():
        rx, ry = runout(angle, sensor_runout.get(f"r_{plane}", 0.0), sensor_runout.get(f"phase_{plane}", 0.0))
        x[plane] = px + rx + (rng.normal(0.0, position_noise, px.size) if position_noise else 0.0)
        y[plane] = py + ry + (rng.normal(0.0, position_noise, py.size) if position_noise else 0.0)
    measured_speed = speed + (rng.normal(0.0, speed_noise, speed.size) if speed_noise else 0.0)
    forces = {}
    for plane, (fx, fy) in (mount_forces or {}).items():
        forces[f"Fx_{plane}"] = fx + (rng.normal(0.0, force_noise, fx.size) if force_noise else 0.0)
        forces[f"Fy_{plane}"] = fy + (rng.normal(0.0, force_noise, fy.size) if force_noise else 0.0)
    return DropRecord(name=name, t=np.asarray(t, dtype=float), x=x, y=y, speed=np.asarray(measured_speed, float),
                      rig=rig_name, speed0=float(speed0), t_fail=float(t_fail), rate=float(rate),
                      forces=forces, notes=dict(notes or {}))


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
    runout = model.effects.get("sensor_runout", {})
    return measure(result.t, result.positions, result.speed, result.angle,
                   result.mount_forces if with_forces else None, rig_name=model.rig,
                   speed0=result.scenario.speed0, t_fail=result.scenario.t_fail, rate=1.0 / (result.t[1] - result.t[0]),
                   position_noise=position_noise if noise else 0.0, speed_noise=m.speed_noise if noise else 0.0,
                   force_noise=m.force_noise if noise else 0.0, sensor_runout=runout, seed=seed, name=name,
                   notes={"source": "rotordrop simulate", "model": model.describe(),
                          "noise": "rig measurement noise" if noise else "none",
                          **({"seed": str(seed)} if seed is not None else {})})
