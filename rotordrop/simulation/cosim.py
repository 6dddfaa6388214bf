"""Co-simulate a drop with the FMUs and return arrays: ``simulate(model, scenario)``, the
Python API behind ``rotordrop simulate`` (``simulate_record`` turns its result into a
drop record).

The result holds the true journal-centre motion at the sensor planes, the spin and the
mount forces, sampled at the measurement rate, plus the master's accepted steps: cubic
Hermite on the positions with the rotor's velocities, linear on the rest, between the
step ends (and, with ``output_interval=1/rate``, the rotor's own values at every sample
instant, the master's dense output; measured to change D_val,a by 0.01 %, so it is off
by default, docs/masters.md "Accuracy of D_val,a").  ``rotordrop.chain.instruments``
turns it into a drop record (noise, runout).

The adaptive master's step is bounded by ``CONTACT_MAX_STEP`` in a drop: late in a drop
the journal rests in the bore in persistent contact, and there the step-mean coupling
damps the contact mode's micro-vibration that the path-length indicators add up.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from threadpoolctl import ThreadpoolController

from orchestrator.masters import DEFAULT_MASTER, AdaptiveMaster, master_class
from orchestrator.run import run_system
from orchestrator.system import SystemDescription

from ..model_file import ModelSpec
from ..records.drop_record import DropRecord
from ..rig import Scenario
from .assembly import PLANES, component_parameters, drop_system
from .fmu_cache import default_fmus, require_physics
from ..chain.instruments import result_to_record

# s: the adaptive master's longest step in a drop.  In persistent contact the contact
# mode (k_c = 2e7 N/m on the journal's ~0.5 kg, ~1 kHz) rings at 0.1 um; the master's
# defect control lets steps grow to ~180 us there (omega h ~ 1.1), where the step-mean
# coupling damps that ringing, which the path-length indicators add up.  Measured with
# the native rotor (benchmarks/master_accuracy.py, docs/masters.md), D_val,a of the
# default drop against the independent simulator: -1.5 % at 1e-4 s (omega h ~ 0.6,
# 0.68 s), -1.0 % at 5e-5 s (1.16 s), -0.3 % at 2.5e-5 s (omega h ~ 0.16, 2.2 s).  (With
# the Python rotor 1e-4 s gave -0.86 %: its RK4 substep damped the highest modes, an
# error that happened to offset this one.)  The diagnosis's hundreds of simulations
# bound the step at fitting.evaluator.EVALUATION_MAX_STEP instead, and measure what
# that costs in their floor.
CONTACT_MAX_STEP = 2.5e-5

PROBES = {
    "rotor": ["sensor_A.x", "sensor_A.y", "sensor_B.x", "sensor_B.y",
              "sensor_A.vx", "sensor_A.vy", "sensor_B.vx", "sensor_B.vy",
              "spin", "spin_angle", "lateral_kinetic_energy", "energy"],
    "bearing_A": ["mount_force.x", "mount_force.y", "normal_force", "gap", "energy", "race.spin"],
    "bearing_B": ["mount_force.x", "mount_force.y", "normal_force", "gap", "energy", "race.spin"],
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


def scenario_for(model: ModelSpec, speed0=None, t_fail=None, t_end=None) -> Scenario:
    """The scenario of ``model``'s rig with any of its values replaced.  ``t_fail`` is the
    logged failure instant (a record's trigger); the physics fails ``model.t_fail_offset``
    later (0 unless a fit of a record's failure instant set it)."""
    scenario = Scenario.of_rig(model.load_rig(), speed0, t_fail, t_end)
    if model.t_fail_offset:
        scenario = Scenario(scenario.speed0, scenario.t_fail + model.t_fail_offset, scenario.t_end)
    return scenario


def _progress_bar(t_end: float, enabled: bool):
    if not enabled:
        return None, lambda: None
    from ..progress import progress   # here: the workers' simulations never show progress
    # whole ms: n/total reads well; a bar on runs longer than a second only
    shown = progress("co-simulation", total=int(round(t_end * 1e3)), unit="ms", delay=1.0)

    def update(t):
        reached = min(int(t * 1e3), shown.total)
        if reached > shown.n:
            shown.done(reached - shown.n)
    return update, shown.close


@dataclass(frozen=True)
class DropAssembly:
    """How ``simulate`` makes the drop system, beyond the model, scenario and FMUs:
    ``fmu_overrides`` ({role: {FMU parameter: value}}) sets FMU parameters beyond the rig
    and model; ``coupling`` picks the port coupling (``assembly.COUPLINGS``); ``system``
    runs that drop system (e.g. read from an SSP file: its FMUs, connections and
    parameter values) instead of one assembled from the model."""
    fmu_overrides: dict | None = None
    coupling: str = "predictive"
    system: SystemDescription | None = None


def simulate(model: ModelSpec | None = None, scenario: Scenario | None = None, master: str = DEFAULT_MASTER,
             rate: float | None = None, progress: bool = False, fmu_paths=None,
             assembly: DropAssembly | None = None, **options) -> SimulationResult:
    """Co-simulate a drop of ``model`` (default: the reference rig's baseline) in
    ``scenario`` (default: the rig's), sampled at ``rate`` Hz (default: the rig's), with
    the FMUs of ``fmu_paths`` (default: the model's, built and cached) put together as
    ``assembly`` says (a ``DropAssembly``; default: as the model says); ``options`` go
    to the master algorithm."""
    model = model or ModelSpec()
    assembly = assembly or DropAssembly()
    rig = model.load_rig()
    scenario = scenario or Scenario.of_rig(rig)
    system = assembly.system
    if system is None:
        physics = model.physics_files()   # physics plugins: FMUs that carry them (docs/effects.md)
        if fmu_paths and physics:
            require_physics(fmu_paths, physics)
        if not fmu_paths:
            rotor = component_parameters(rig, model, scenario, assembly.fmu_overrides)["rotor"]
            fmu_paths = default_fmus(rig.rotor_geometry(), physics, rotor)
        system = drop_system(model, fmu_paths, scenario, assembly.fmu_overrides, assembly.coupling)
    started = time.perf_counter()
    update, close = _progress_bar(system.stop_time, progress)
    sample_rate = rate or rig.measurement.rate
    if issubclass(master_class(master), AdaptiveMaster):
        options.setdefault("max_step", CONTACT_MAX_STEP)
    # the matrices here are tiny: BLAS threads only add synchronisation, and on a busy
    # machine OpenBLAS's spinning workers slow each small product down by 10-50x
    try:
        with _blas_threads().limit(limits=1, user_api="blas"):
            run = run_system(system, PROBES, master, update, **options)
    finally:
        close()
    wall = time.perf_counter() - started
    return _sampled(run, sample_rate, system.stop_time, scenario, model, wall)


_BLAS: list = []


def _blas_threads():
    """threadpoolctl's view of the process's BLAS libraries, taken once: a new
    ``threadpool_limits`` lists the loaded libraries again every time (2 ms of a
    diagnosis's 80 ms simulation, issue 33); one loaded later is a thread pool's
    concern only, never a result's."""
    if not _BLAS:
        _BLAS.append(ThreadpoolController())
    return _BLAS[0]


def _sampled(run, rate, stop_time, scenario, model, wall) -> SimulationResult:
    """The probes of a run sampled at ``rate`` Hz from 0 to ``stop_time``."""
    samples = np.arange(0, int(np.floor(stop_time * rate + 1e-9)) + 1) / rate
    dense = run.dense

    def linear(component, port):
        times, values = dense[(component, port)]
        return np.interp(samples, times, values)
    return SimulationResult(
        t=samples, positions=_sample_positions(dense, samples),
        speed=linear("rotor", "spin"), angle=linear("rotor", "spin_angle"),
        mount_forces={p: (linear(f"bearing_{p}", "mount_force.x"), linear(f"bearing_{p}", "mount_force.y"))
                      for p in PLANES},
        step_times=run.times, step_values=run.columns, statistics=run.statistics, scenario=scenario, model=model,
        wall_time=wall)


def _sample_positions(dense, samples) -> dict:
    positions = {}
    for plane in PLANES:
        pair = []
        for axis in "xy":
            times, value = dense[("rotor", f"sensor_{plane}.{axis}")]
            _, slope = dense[("rotor", f"sensor_{plane}.v{axis}")]
            unique = np.concatenate([[True], np.diff(times) > 0])   # a zero-length step adds no point
            pair.append(cubic_hermite(times[unique], value[unique], slope[unique], samples))
        positions[plane] = tuple(pair)
    return positions


def cubic_hermite(times: np.ndarray, values: np.ndarray, slopes: np.ndarray, samples: np.ndarray) -> np.ndarray:
    """The piecewise cubic through ``values`` with ``slopes`` at the strictly increasing
    ``times``, at ``samples`` (inside [times[0], times[-1]]): what
    scipy.interpolate.CubicHermiteSpline computes (held to it by
    tests/test_cli_startup.py), written here because importing scipy.interpolate costs
    0.45 s of a whole ``rotordrop simulate`` that should take under a second
    (docs/decisions.md)."""
    k = np.clip(np.searchsorted(times, samples, side="right") - 1, 0, times.size - 2)
    h = times[k + 1] - times[k]
    s = (samples - times[k]) / h
    s2, s3 = s * s, s * s * s
    return ((2 * s3 - 3 * s2 + 1) * values[k] + (s3 - 2 * s2 + s) * h * slopes[k]
            + (-2 * s3 + 3 * s2) * values[k + 1] + (s3 - s2) * h * slopes[k + 1])


def simulate_record(model: ModelSpec | None = None, scenario: Scenario | None = None, *, noise: bool = False,
                    seed: int | None = None, name: str = "simulated", chain=None, **simulation) -> DropRecord:
    """Co-simulate a drop with the FMUs and return its drop record named ``name``,
    measured through ``chain`` (a ``chain.model.MeasurementChain``; default: the
    rig's), with the rig's noise if ``noise`` (drawn from ``seed``).  ``simulation``:
    ``simulate``'s other arguments by name (``master``, None for the default, ``rate``,
    ``progress``, ``fmu_paths``, ``assembly``) and the master's options."""
    model = model or ModelSpec()
    scenario = scenario or scenario_for(model)
    if simulation.get("master") is None:
        simulation.pop("master", None)
    result = simulate(model, scenario, **simulation)
    return result_to_record(result, noise=noise, seed=seed, name=name, chain=chain)
