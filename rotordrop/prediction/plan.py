"""The plan of a prediction (docs/predictions.md): the simulations one scenario needs, each
with the part of the band it feeds.

- "value": the model itself (its indicators are the prediction);
- "input": the model at points of the calibration's parameter covariance (2P points
  along its principal axes, ``--method central``, or N Monte Carlo draws; ``bands``);
- "numerical": a rerun at a tighter master tolerance (``fitting.floor.VARIANTS["tight"]``);
- "predictability": twins nudged by what the prediction cannot know (the speed at t_fail
  within one reading of the rig's speed sensor, the failure instant within one sample, the
  unbalance's phase at failure when the model has one).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from orchestrator.masters.adaptive import DEFAULT_TOLERANCE

from ..analysis.severity import DEFAULT_WINDOW
from ..fitting.floor import VARIANTS
from ..fitting.simulation_job import IndicatorJob, SimulationJob
from ..model_file import ModelSpec
from ..rig import Scenario
from . import bands
from .calibration_file import CalibrationFile
from .settings import PredictionError, apply_settings, check_setting, fixed_coordinates

MEMBERS = 6            # nudged twins of the predictability ensemble
DATA_SEEDS = 5         # noise realisations of the data part
METHODS = ("central", "monte_carlo")


@dataclass(frozen=True)
class PredictionOptions:
    """How a prediction is made: ``method`` of the input propagation ("central": 2P
    points; "monte_carlo": ``samples`` draws), ``settings`` {(effect or "rig", parameter):
    value} held fixed (``settings.parse_setting``), ``members`` twins of the
    predictability ensemble, ``data_seeds`` noise draws of the data part, the severity
    ``window`` (s), and the ``seed`` of the draws, nudges and noise."""
    method: str = "central"
    samples: int = 64
    settings: dict = field(default_factory=dict)
    members: int = MEMBERS
    data_seeds: int = DATA_SEEDS
    window: float = DEFAULT_WINDOW
    seed: int = 0

    def checked(self, model: ModelSpec) -> "PredictionOptions":
        """These options, refused (``PredictionError``) where ``model`` cannot honour them."""
        if self.method not in METHODS:
            raise PredictionError(f"method must be one of {', '.join(METHODS)}, got {self.method!r}")
        if self.method == "monte_carlo" and self.samples < 2:
            raise PredictionError(f"--samples must be at least 2, got {self.samples}")
        for (name, parameter), value in self.settings.items():
            check_setting(model, name, parameter, value)
        return replace(self, settings=dict(self.settings))


@dataclass
class Run:
    """One simulation of the plan: its ``role`` ("value", "input", "numerical",
    "predictability") and the job a worker runs."""
    role: str
    job: IndicatorJob


def numerical_options() -> dict:
    """The master options of the numerical part's rerun: a tighter tolerance and step."""
    tight = VARIANTS["tight"]
    return {"tolerance": DEFAULT_TOLERANCE * tight["tolerance_factor"], "max_step": tight["max_step"]}


def nudged_twins(model: ModelSpec, scenario: Scenario, members: int, seed: int) -> list[tuple[ModelSpec, Scenario]]:
    """The predictability ensemble (docs/predictions.md): speed0 + N(0, speed sensor std),
    the physical failure U(-1/2, 1/2) sample after the logged one, and, when the model
    has an unbalance, its phase at failure U(-pi, pi)."""
    rig = model.load_rig()
    rng = np.random.default_rng(seed)
    dt = 1.0 / rig.measurement.rate
    twins = []
    for _ in range(members):
        offset = float(rng.uniform(-0.5, 0.5) * dt)
        twin = replace(model, t_fail_offset=model.t_fail_offset + offset)
        if model.has_effect("unbalance"):
            twin = twin.with_effect("unbalance", {**model.effects.get("unbalance", {}),
                                                  "phase": float(rng.uniform(-math.pi, math.pi))})
        speed0 = scenario.speed0 + float(rng.normal(0.0, rig.measurement.speed_noise))
        twins.append((twin, Scenario(speed0, scenario.t_fail + offset, scenario.t_end)))
    return twins


@dataclass
class InputPlan:
    """How the parameter covariance is sampled: the candidate, its z0 and covariance with
    the fixed coordinates removed, and the points."""
    candidate: object = None
    z0: np.ndarray | None = None
    covariance: np.ndarray | None = None
    kept: list = field(default_factory=list)
    fixed: list = field(default_factory=list)
    points: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    notes: list = field(default_factory=list)
    full_z0: np.ndarray | None = None      # z0 with the fixed coordinates still in

    def model_at(self, point, settings: dict) -> ModelSpec:
        z = np.array(self.full_z0, float)
        z[self.kept] = point
        return apply_settings(self.candidate.model(z), settings)


def input_plan(model: ModelSpec, calibration: CalibrationFile | None, options: PredictionOptions) -> InputPlan:
    """The input part's points: along the calibration covariance's principal axes or drawn
    from it, the coordinates ``options.settings`` fixes left out."""
    if calibration is None:
        return InputPlan(notes=["no calibration file: the input part is 0 (no parameter covariance to propagate)"])
    candidate = calibration.candidate(model)
    size = candidate.physical_size
    if len(calibration.z) < size:
        raise PredictionError(f"the calibration has {len(calibration.z)} coordinates, its parts need {size}")
    notes = []
    if len(calibration.z) > size:
        notes.append(f"the calibration's last {len(calibration.z) - size} coordinates are nuisances "
                     "(failure-instant offsets): marginalised out")
    full_z0 = np.asarray(calibration.z, float)[:size]
    covariance = calibration.covariance[:size, :size]
    fixed = fixed_coordinates(candidate, options.settings)
    z0, covariance, kept = bands.without_coordinates(full_z0, covariance, fixed)
    if fixed:
        notes.append(f"fixed by --set: coordinates {fixed} of z dropped from the covariance")
    points = bands.central_points(z0, covariance) if options.method == "central" else \
        bands.monte_carlo_points(z0, covariance, options.samples, options.seed)
    return InputPlan(candidate, z0, covariance, kept, fixed, points, notes, full_z0)


def scenario_runs(base: ModelSpec, plan: InputPlan, scenario: Scenario, rate: float | None,
                  options: PredictionOptions) -> list[Run]:
    """Every simulation of one scenario's prediction, sampled at ``rate`` Hz (a record's;
    None: the rig's): the value, the input points, the numerical rerun, the twins."""
    def run(role, model, at, master=None, keep=False):
        return Run(role, IndicatorJob(SimulationJob(model, at, rate, keep_result=keep, **(master or {})),
                                      options.window))
    runs = [run("value", base, scenario, keep=True)]
    runs += [run("input", plan.model_at(point, options.settings), scenario) for point in plan.points]
    runs.append(run("numerical", base, scenario, numerical_options()))
    runs += [run("predictability", twin, twin_scenario)
             for twin, twin_scenario in nudged_twins(base, scenario, options.members, options.seed + 1)]
    return runs
