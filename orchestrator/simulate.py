"""Co-simulate a drop with the FMUs and return arrays (the Python API behind
``rotordrop simulate``).

The result holds the true journal-centre motion at the sensor planes, the spin and the
mount forces, sampled at the measurement rate (dense output: cubic Hermite on the
positions with the rotor's velocities, linear on the rest), plus the master's accepted
steps.  ``rotordrop.measurement`` turns it into a drop record (noise, runout).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from scipy.interpolate import CubicHermiteSpline
from threadpoolctl import threadpool_limits

from rotordrop.model_file import ModelSpec

from .assembly import PLANES, Scenario, drop_system
from .coupling import CoupledSystem
from .fmu_cache import ensure_fmus
from .masters import DEFAULT_MASTER, MASTERS

PROBES = {
    "rotor": ["sensor_A.x", "sensor_A.y", "sensor_B.x", "sensor_B.y",
              "sensor_A.vx", "sensor_A.vy", "sensor_B.vx", "sensor_B.vy",
              "spin", "spin_angle", "lateral_kinetic_energy", "energy"],
    "bearing_A": ["mount_force.x", "mount_force.y", "normal_force", "gap", "energy"],
    "bearing_B": ["mount_force.x", "mount_force.y", "normal_force", "gap", "energy"],
}


@dataclass
class SimulationResult:
    t: np.ndarray                        # sample times, s
    positions: dict                      # plane -> (x, y) arrays, m (true motion)
    speed: np.ndarray                    # rad/s
    angle: np.ndarray                    # rotor angle phi, rad
    mount_forces: dict                   # plane -> (Fx, Fy), N
    step_times: np.ndarray               # accepted step ends, s
    step_values: dict                    # (component, port) -> values at step ends
    statistics: dict = field(default_factory=dict)
    scenario: Scenario | None = None
    model: ModelSpec | None = None
    wall_time: float = 0.0


def _progress_bar(t_end: float, enabled: bool):
    if not enabled:
        return None, lambda: None
    from tqdm import tqdm
    bar = tqdm(total=round(t_end * 1e3, 3), unit="ms", desc="co-simulation", delay=1.0, leave=False)

    def update(t):
        bar.n = round(t * 1e3, 3)
        bar.refresh() if bar.n >= bar.total else bar.update(0)
    return update, bar.close


def run_system(description, master: str = DEFAULT_MASTER, progress: bool = False, **options):
    """Run a system description with a master; return (times, probe columns, stats)."""
    if master not in MASTERS:
        raise ValueError(f"unknown master {master!r}; choose from {sorted(MASTERS)}")
    update, close = _progress_bar(description.stop_time, progress)
    # the matrices here are tiny: BLAS threads only add synchronisation, and on a busy
    # machine OpenBLAS's spinning workers slow each small product down by 10-50x
    with threadpool_limits(limits=1, user_api="blas"), CoupledSystem(description) as system:
        system.initialize()
        algorithm = MASTERS[master](system, description.stop_time, probes=PROBES, **options)
        try:
            algorithm.run(update)
        finally:
            close()
        times, columns = algorithm.probes.as_arrays()
        return times, columns, algorithm.stats.as_dict()


def simulate(model: ModelSpec | None = None, scenario: Scenario | None = None, master: str = DEFAULT_MASTER,
             rate: float | None = None, progress: bool = False, fmu_paths=None, fmu_overrides=None,
             coupling: str = "predictive", **options) -> SimulationResult:
    """Co-simulate a drop.  ``fmu_overrides`` ({role: {FMU parameter: value}}) sets FMU
    parameters beyond the rig and model; ``options`` go to the master algorithm."""
    model = model or ModelSpec()
    rig = model.load_rig()
    scenario = scenario or Scenario.of_rig(rig)
    description = drop_system(model, fmu_paths or ensure_fmus(), scenario, fmu_overrides, coupling)
    return simulate_description(description, model, scenario, master, rate or rig.measurement.rate,
                                progress, **options)


def simulate_description(description, model: ModelSpec, scenario: Scenario, master: str = DEFAULT_MASTER,
                         rate: float = 20000.0, progress: bool = False, **options) -> SimulationResult:
    """Run a drop system description (built, or read from an SSP) and sample it."""
    started = time.perf_counter()
    times, columns, stats = run_system(description, master, progress, **options)
    wall = time.perf_counter() - started
    samples = np.arange(0, int(np.floor(description.stop_time * rate + 1e-9)) + 1) / rate
    return SimulationResult(
        t=samples, positions=_sample_positions(times, columns, samples),
        speed=np.interp(samples, times, columns[("rotor", "spin")]),
        angle=np.interp(samples, times, columns[("rotor", "spin_angle")]),
        mount_forces={p: (np.interp(samples, times, columns[(f"bearing_{p}", "mount_force.x")]),
                          np.interp(samples, times, columns[(f"bearing_{p}", "mount_force.y")])) for p in PLANES},
        step_times=times, step_values=columns, statistics=stats, scenario=scenario, model=model, wall_time=wall)


def _sample_positions(times, columns, samples) -> dict:
    unique = np.concatenate([[True], np.diff(times) > 0])   # a zero-length step adds no point
    positions = {}
    for plane in PLANES:
        pair = []
        for axis in "xy":
            value = columns[("rotor", f"sensor_{plane}.{axis}")][unique]
            slope = columns[("rotor", f"sensor_{plane}.v{axis}")][unique]
            pair.append(CubicHermiteSpline(times[unique], value, slope)(samples))
        positions[plane] = tuple(pair)
    return positions
