"""The jobs a worker runs: one noise-free co-simulation of a model, and what is made of it
there (docs/diagnosis.md, docs/predictions.md).

Every simulation of a diagnosis, a calibration or a prediction goes to a worker pool
(``rotordrop.workers.pool``) as one small, picklable job object, and comes back small
(the result's per-step values dropped):

- ``SimulationJob``: a model in a scenario, sampled at a rate, with the master's
  tolerance and step bound if not the drop's defaults, on given FMUs;
- ``EvaluationJob`` (``evaluation_job``): a record's scenario simulated and compared with
  the record, the residual vector (``fitting.evaluator``);
- ``IndicatorJob`` (``indicator_job``): a scenario simulated and its severity indicators
  over [t_fail, t_end] (``prediction``).

The jobs are module-level functions of one argument, so that a process pool or a dask
cluster can ship them.  The effects a model uses that are not built in travel with the
job (``shipped_effects``, taken where the job is made) and are registered in the worker.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field, replace

import numpy as np

from orchestrator.masters.adaptive import DEFAULT_TOLERANCE

from ..analysis.comparator import Comparator
from ..analysis.onset import onset_shift, shifted
from ..analysis.severity import DEFAULT_WINDOW, severity_indicators
from ..chain.resolved import ResolvedRecord
from ..effects import CATALOG, get_effect
from ..model_file import ModelSpec, model_to_dict
from ..records import POSITION_LIMIT, DropRecord, off_the_axis
from ..rig import Scenario
from ..simulation import result_to_record, scenario_for, simulate
from ..workers.plugins import foreign_effects, register_shipped


def _shipped(job, model: ModelSpec) -> None:
    """Take the model's non-built-in effects into ``job`` where it is made (a frozen
    dataclass: set once, in the submitting process)."""
    if job.shipped_effects is None:
        object.__setattr__(job, "shipped_effects", foreign_effects(model.effects))


@dataclass(frozen=True)
class SimulationJob:
    """One noise-free co-simulation: ``model`` in ``scenario`` sampled at ``rate`` Hz (None:
    the rig's); ``tolerance`` and ``max_step`` (s) of the adaptive master (None: the drop's
    defaults, ``DEFAULT_TOLERANCE`` and ``simulation.cosim.CONTACT_MAX_STEP``);
    ``fmu_paths``: {FMU kind: file} (None: the Python FMUs); ``keep_result``: the
    trimmed SimulationResult comes back too."""
    model: ModelSpec
    scenario: Scenario
    rate: float | None = None
    tolerance: float | None = None
    max_step: float | None = None
    fmu_paths: dict | None = None
    keep_result: bool = False
    shipped_effects: tuple | None = None     # default: the model's non-built-in effects

    def __post_init__(self):
        _shipped(self, self.model)

    def run(self):
        """The SimulationResult, its per-step values dropped (the return stays small)."""
        register_shipped(self.shipped_effects)
        options = {key: value for key, value in (("tolerance", self.tolerance), ("max_step", self.max_step))
                   if value is not None}
        result = simulate(self.model, self.scenario, rate=self.rate, fmu_paths=self.fmu_paths, **options)
        result.step_values, result.step_times = {}, result.step_times[:0]
        return result


def variant_options(variant: dict | None) -> dict:
    """The master options of a variant (``floor.VARIANTS``, the scan's ``SCAN_VARIANT``, the
    evaluator's step bound): ``tolerance_factor`` scales ``DEFAULT_TOLERANCE``,
    ``max_step`` (s) bounds the step; as ``SimulationJob``'s keywords."""
    variant = variant or {}
    options = {"tolerance": DEFAULT_TOLERANCE * variant["tolerance_factor"]} if "tolerance_factor" in variant else {}
    if "max_step" in variant:
        options["max_step"] = variant["max_step"]
    return options


@dataclass(frozen=True)
class EvaluationJob:
    """The scenario of ``case``'s record simulated with ``model`` and compared with the
    record (the residual vector of ``analysis.comparator``, its measured side cached per
    worker).  ``case``: the record resolved once (``chain.resolved.ResolvedRecord``: its
    rig, measurement chain and hum test travel with the job; nothing is re-estimated in
    the worker).  ``variant`` (floor.VARIANTS): ``speed0_offset`` (rad/s) nudges the speed
    at t_fail, ``align_onset`` (the scan's) shifts the simulation in time so that it falls
    with the record (``analysis.onset``), ``tolerance_factor`` and ``max_step`` as
    ``variant_options``."""
    model: ModelSpec
    case: ResolvedRecord
    window: float = DEFAULT_WINDOW
    keep_result: bool = False
    variant: dict | None = None
    fmu_paths: dict | None = None
    shipped_effects: tuple | None = field(default=None, init=False)   # the model's non-built-in effects

    def __post_init__(self):
        _shipped(self, self.model)

    @property
    def record(self) -> DropRecord:
        return self.case.record

    def simulation(self) -> SimulationJob:
        """The co-simulation of this evaluation (its scenario made in the worker: a nudge
        the rig cannot run fails that one evaluation, not its submission)."""
        variant, record = self.variant or {}, self.record
        scenario = scenario_for(self.model, record.speed0 + variant.get("speed0_offset", 0.0), record.t_fail,
                                record.t_end)
        return SimulationJob(self.model, scenario, record.rate, fmu_paths=self.fmu_paths,
                             keep_result=self.keep_result, shipped_effects=self.shipped_effects,
                             **variant_options(variant))


# ----- the residual of one simulation ---------------------------------------------------
class ResidualFunction:
    """``comparator.residual_vector(record, simulated)`` with the measured side (denoising,
    features) computed once: a fit evaluates the same record against many simulations."""

    def __init__(self, case: ResolvedRecord, window: float):
        self.record, self.window = case.record, window
        self.comparator = Comparator(case, window)

    def __call__(self, simulated: DropRecord) -> np.ndarray:
        return self.comparator.residuals(simulated)

    @property
    def blocks(self):
        return self.comparator.blocks


_RESIDUAL_FUNCTIONS: dict = {}


def residual_function(case: ResolvedRecord, window: float) -> ResidualFunction:
    """A ResidualFunction of the resolved record ``case`` cached per (record, window) in
    this process."""
    record = case.record
    key = (record.name, id(record) if record.path is None else str(record.path), record.n_samples,
           float(record.t[-1]), float(np.sum(record.x["A"][:50])), window,
           repr(sorted((record.measurement or {}).items())))   # a stated tolerance changes the comparison
    if key not in _RESIDUAL_FUNCTIONS:
        if len(_RESIDUAL_FUNCTIONS) > 8:
            _RESIDUAL_FUNCTIONS.clear()
        _RESIDUAL_FUNCTIONS[key] = ResidualFunction(case, window)
    return _RESIDUAL_FUNCTIONS[key]


def evaluation_job(job: EvaluationJob):
    """(residual vector, trimmed SimulationResult or None, (onset shift s, its standard
    error s)) of ``job``; with ``align_onset`` the residuals are the shifted simulation's,
    a kept result the unshifted one."""
    result = job.simulation().run()
    simulated = result_to_record(result, noise=False, name=f"{job.record.name}-model", chain=job.case.chain)
    left_the_bearing(simulated)
    shift = sigma = 0.0
    if (job.variant or {}).get("align_onset"):     # the scan: the failure instant profiled by a time shift
        found = onset_shift(job.record, simulated)
        shift, sigma = found.value, found.sigma
        simulated = shifted(simulated, shift)
    residuals = residual_function(job.case, job.window)(simulated)   # cached measured side, per worker
    return residuals, (result if job.keep_result else None), (shift, sigma)


class DivergedSimulation(RuntimeError):
    """A model whose simulated journal left the backup bearing: no record can be explained
    by it, so its evaluation fails (``fitting.evaluator`` scores it FAILED_RESIDUAL)."""


def left_the_bearing(simulated: DropRecord) -> None:
    """Raise ``DivergedSimulation`` where ``simulated``'s positions go farther than
    POSITION_LIMIT off the sensor axis (or are not finite).  A record's such samples are a
    logging fault, set aside with a warning (``records.without_impossible_positions``);
    a model's are its rotor thrown out of the bearing (a candidate far outside what the
    rig allows, e.g. a softened contact the journal passes through), and setting them
    aside would compare, and warn the user of, a trajectory that is no physics."""
    for axis, channels in (("x", simulated.x), ("y", simulated.y)):
        for plane, values in channels.items():
            bad = off_the_axis(values)
            if bad.any():
                first = int(np.flatnonzero(bad)[0])
                raise DivergedSimulation(f"the model's journal left the bearing: {axis}_{plane} more than "
                                         f"{POSITION_LIMIT} m off the sensor axis from t = {simulated.t[first]:.6g} s")


@dataclass(frozen=True)
class IndicatorJob:
    """A scenario simulated (``simulation``) and its severity indicators over [t_fail,
    t_end] (``analysis.severity``, noise-free, summed over the raw samples), per
    ``window`` (s)."""
    simulation: SimulationJob
    window: float = DEFAULT_WINDOW


def indicator_job(job: IndicatorJob):
    """(the severity JSON of ``job``'s simulation, the trimmed SimulationResult or None)."""
    result = job.simulation.run()
    record = result_to_record(result, noise=False, name="predicted")
    t_d = job.simulation.scenario.t_end - record.t_fail
    severity = severity_indicators(record, job.simulation.model.load_rig(), window=job.window, t_d=t_d, denoise=False)
    return severity, (result if job.simulation.keep_result else None)


def model_key(model: ModelSpec, variant: dict | None = None) -> str:
    """Cache key of a model's simulation (``variant``: a ``floor.floor_variants`` entry, or
    None).  An effect that is plain at zero (``Effect.zero_is_plain``: a form built into the
    FMUs) with every value 0 is left out: that model is the model without it, so the forms
    tier's start with a form off (one per form screened) is the base's simulation and floor,
    not a new one (a floor is three simulations and a noise re-measurement)."""
    plain = [name for name, values in model.effects.items()
             if getattr(CATALOG.get(name), "zero_is_plain", False) and all(v == 0.0 for v in values.values())]
    for name in plain:
        model = model.without_effect(name)
    return json.dumps({**model_to_dict(replace(model, name="")), "base": model.base_dir,
                       "t_fail_offset": model.t_fail_offset,
                       **({"variant": variant} if variant else {})}, sort_keys=True)


def physical_part(model: ModelSpec) -> ModelSpec:
    """The model without its measurement effects: what the co-simulation sees."""
    for name in list(model.effects):
        if get_effect(name).kind == "measurement":
            model = model.without_effect(name)
    return model
