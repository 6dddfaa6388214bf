"""Predict a drop's severity indicators with 95 % bands (docs/predictions.md; the API
behind ``rotordrop predict``)::

    from rotordrop.campaign.predict import predict
    prediction = predict(model, read_calibration("fitted.toml"), Scenario(1047.2, 0.05, 0.45))
    prediction.bands["D_val_a.A"].half_width, prediction.to_json()

One prediction is a set of co-simulations submitted together to a worker pool
(``rotordrop.workers.pool``): the model itself (the value), the input propagation (2P
points along the calibration covariance's principal axes, or N Monte Carlo draws:
``bands``), a rerun at a tighter master tolerance (the numerical part,
``fitting.floor.VARIANTS["tight"]``) and an ensemble of twins nudged by what the
prediction cannot know (the predictability part: the speed at t_fail within one reading
of the rig's speed sensor, the failure instant within one sample, the unbalance's phase
at failure when the model has one).  With a record, the model's own simulation is also
measured as that record was (its chain, the rig's noise, several seeds) and denoised as
``severity`` does: the spread of those is the data part u_D, their mean the comparable S.
"""
from __future__ import annotations

import math
import time
from pathlib import Path
from concurrent.futures import as_completed
from dataclasses import dataclass, field, replace

import numpy as np

from orchestrator.masters.adaptive import DEFAULT_TOLERANCE

from ..analysis.noise_spectrum import effective_chain
from ..analysis.severity import DEFAULT_WINDOW, severity_indicators
from ..model_file import ModelSpec
from ..progress import progress as progress_of
from ..records import DropRecord, read_record
from ..records.chain import rig_chain
from ..rig import Scenario, load_rig
from ..simulation import result_to_record, simulate
from ..simulation.measurement import logged_t_fail
from ..workers.plugins import foreign_effects, register_shipped
from ..workers.pool import simulation_pool
from ..fitting.floor import VARIANTS
from . import bands
from .calibration_file import CalibrationFile, model_form_std
from .settings import PredictionError, apply_settings, check_setting, fixed_coordinates, parse_setting  # noqa: F401

FORMAT = "rotordrop-prediction/1"
MEMBERS = 6            # nudged twins of the predictability ensemble
DATA_SEEDS = 5         # noise realisations of the data part
METHODS = ("central", "monte_carlo")
UNITS = {"D_val_a": "1", "V_val_a": "1/s", "D_val": "1", "V_val": "1/s", "impact_velocity_max": "m/s",
         "impulse_max": "N s", "kinetic_energy_max": "J", "F_peak_max": "N", "F_peak": "N"}


# ----- the indicators ----------------------------------------------------------------------
def indicator_values(severity: dict) -> dict[str, float]:
    """The predicted indicators of a severity JSON (``analysis.severity``), flat: per
    plane P ``D_val_a.P``, ``V_val_a.P`` and per window k ``D_val.P.wKK``, ``V_val.P.wKK``;
    ``impact_velocity_max`` (m/s), ``impulse_max`` (N s), ``kinetic_energy_max`` (J) and,
    where the record has mount forces, ``F_peak_max`` (N, the impacts' peak force) and
    per plane ``F_peak.P`` (N, the mount force's largest magnitude after t_fail)."""
    out = {}
    for plane, values in severity["planes"].items():
        out[f"D_val_a.{plane}"] = float(values["D_val_a"])
        out[f"V_val_a.{plane}"] = float(values["V_val_a"])
    for plane, values in severity["planes"].items():
        for k, window in enumerate(values["windows"]):
            out[f"D_val.{plane}.w{k:02d}"] = float(window["D_val"])
            out[f"V_val.{plane}.w{k:02d}"] = float(window["V_val"])
    impacts = severity.get("impacts") or []
    out["impact_velocity_max"] = max((float(i["v_in"]) for i in impacts), default=0.0)
    out["impulse_max"] = max((float(i["impulse"]) for i in impacts), default=0.0)
    out["kinetic_energy_max"] = float(severity["kinetic_energy"]["max"])
    forces = [float(i["F_peak"]) for i in impacts if "F_peak" in i]
    if forces:
        out["F_peak_max"] = max(forces)
    for plane, peak in (severity.get("mount_force_peak") or {}).items():
        out[f"F_peak.{plane}"] = float(peak)      # the mount force's largest magnitude after t_fail
    return out


def unit_of(indicator: str) -> str:
    return UNITS[indicator.split(".")[0]]


def vector(values: dict, names: list[str]) -> np.ndarray:
    return np.array([values.get(name, 0.0) for name in names], float)


# ----- the job a worker runs ---------------------------------------------------------------
def indicator_job(model: ModelSpec, scenario: Scenario, options: dict, rate: float | None, window: float,
                  keep_result: bool = False, shipped_effects=()):
    """Simulate ``model`` in ``scenario`` (noise-free) and return (its severity JSON over
    [t_fail, t_end], the trimmed SimulationResult or None).  Module-level: it runs in a
    worker process."""
    register_shipped(shipped_effects)
    result = simulate(model, scenario, rate=rate, **options)
    result.step_values, result.step_times = {}, result.step_times[:0]   # keep the return small
    record = result_to_record(result, noise=False, name="predicted")
    t_d = scenario.t_end - record.t_fail
    severity = severity_indicators(record, model.load_rig(), window=window, t_d=t_d, denoise=False)
    return severity, (result if keep_result else None)


# ----- the plan of one prediction -----------------------------------------------------------
@dataclass
class Run:
    role: str               # "value", "input", "numerical", "predictability"
    model: ModelSpec
    scenario: Scenario
    options: dict = field(default_factory=dict)
    keep: bool = False


def numerical_options() -> dict:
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


def input_plan(model: ModelSpec, calibration: CalibrationFile | None, settings: dict, method: str,
               samples: int, seed: int) -> InputPlan:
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
    fixed = fixed_coordinates(candidate, settings)
    z0, covariance, kept = bands.without_coordinates(full_z0, covariance, fixed)
    if fixed:
        notes.append(f"fixed by --set: coordinates {fixed} of z dropped from the covariance")
    points = bands.central_points(z0, covariance) if method == "central" else \
        bands.monte_carlo_points(z0, covariance, samples, seed)
    return InputPlan(candidate, z0, covariance, kept, fixed, points, notes, full_z0)


# ----- the prediction ------------------------------------------------------------------------
@dataclass
class Prediction:
    scenario: Scenario
    model: ModelSpec
    bands: dict                       # indicator -> bands.Band
    method: dict
    notes: list
    severity: dict                    # the value run's severity JSON
    calibration: dict | None = None
    simulations: int = 0
    wall_time: float = 0.0
    input_values: np.ndarray | None = None   # the input runs' indicators (rows: runs, columns: bands' order)

    def to_json(self) -> dict:
        return {"format": FORMAT, "model": self.model.describe(),
                "scenario": {"speed0": self.scenario.speed0, "t_fail": self.scenario.t_fail,
                             "t_end": self.scenario.t_end},
                "calibration": self.calibration, "method": self.method, "notes": self.notes,
                "indicators": {name: band.to_json(unit_of(name)) for name, band in self.bands.items()},
                "simulations": self.simulations, "wall_time": self.wall_time}


def predict(model: ModelSpec, calibration: CalibrationFile | None, scenario: Scenario,
            record: DropRecord | None = None, workers=None, progress=False, **options) -> Prediction:
    """The indicators of ``model`` in ``scenario`` with their 95 % bands, part by part
    (module doc; ``options`` as ``predict_many``'s)."""
    return predict_many(model, calibration, [scenario], [record], workers, progress, **options)[0]


def predict_many(model: ModelSpec, calibration: CalibrationFile | None, scenarios: list[Scenario],
                 records: list | None = None, workers=None, progress=False, method: str = "central",
                 samples: int = 64, settings: dict | None = None, members: int = MEMBERS,
                 data_seeds: int = DATA_SEEDS, window: float = DEFAULT_WINDOW, seed: int = 0) -> list[Prediction]:
    """One prediction per scenario, every simulation submitted to one pool at once.
    ``records[i]`` (or None): the record scenario i is compared with (the data part).
    ``method``: "central" (2P points) or "monte_carlo" (``samples`` draws); ``settings``:
    {(effect or "rig", parameter): value} fixed values (``parse_setting``)."""
    if method not in METHODS:
        raise PredictionError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
    if method == "monte_carlo" and samples < 2:
        raise PredictionError(f"--samples must be at least 2, got {samples}")
    settings = dict(settings or {})
    for (name, parameter), value in settings.items():
        check_setting(model, name, parameter, value)
    records = list(records or [None] * len(scenarios))
    started = time.perf_counter()
    plan = input_plan(model, calibration, settings, method, samples, seed)
    base = apply_settings(model, settings)
    runs = [scenario_runs(base, plan, settings, s, members, seed) for s in scenarios]
    done = run_all(runs, records, window, workers, progress)
    wall = time.perf_counter() - started
    request = Request(base, calibration, plan, method, settings, members, data_seeds, window, seed)
    return [assemble(request, scenario, record, outcomes, wall)
            for scenario, record, outcomes in zip(scenarios, records, done)]


def scenario_runs(base: ModelSpec, plan: InputPlan, settings: dict, scenario: Scenario, members: int,
                  seed: int) -> list[Run]:
    runs = [Run("value", base, scenario, keep=True)]
    runs += [Run("input", plan.model_at(point, settings), scenario) for point in plan.points]
    runs.append(Run("numerical", base, scenario, numerical_options()))
    runs += [Run("predictability", twin, twin_scenario)
             for twin, twin_scenario in nudged_twins(base, scenario, members, seed + 1)]
    return runs


def run_all(grouped: list[list[Run]], records: list, window: float, workers, progress) -> list[list]:
    """Submit every run of every scenario; per scenario the (run, severity, result)
    triples in plan order."""
    pool = simulation_pool(workers)
    rates = [record.rate if record is not None else None for record in records]
    futures, owners = [], []
    for i, group in enumerate(grouped):
        for run in group:
            futures.append(pool.submit(indicator_job, run.model, run.scenario, run.options, rates[i], window,
                                       run.keep, foreign_effects(run.model.effects)))
            owners.append((i, run))
    with progress_of("prediction", total=len(futures), enabled=progress) as shown:
        for future in as_completed(futures):
            future.result()
            shown.done(1)
    out = [[] for _ in grouped]
    for future, (i, run) in zip(futures, owners):
        severity, result = future.result()
        out[i].append((run, severity, result))
    return out


@dataclass
class Request:
    """What every prediction of one ``predict_many`` call shares."""
    model: ModelSpec                 # with the --set values
    calibration: CalibrationFile | None
    plan: InputPlan
    method: str
    settings: dict
    members: int
    data_seeds: int
    window: float
    seed: int


def assemble(request: Request, scenario: Scenario, record, outcomes, wall: float) -> Prediction:
    value_severity, value_result = next((s, r) for run, s, r in outcomes if run.role == "value")
    values = indicator_values(value_severity)
    names = list(values)
    f0 = vector(values, names)
    of = {role: np.array([vector(indicator_values(s), names) for run, s, _ in outcomes if run.role == role])
          .reshape(-1, len(names)) for role in ("input", "numerical", "predictability")}
    notes = list(request.plan.notes)
    u_input, input_mean = input_part(request.method, f0, of["input"], names, notes)
    quantiles = np.percentile(of["input"], [2.5, 97.5], axis=0) if request.method == "monte_carlo" else None
    u_num = np.abs(of["numerical"][0] - f0)
    u_pred, _ = bands.sample_spread(of["predictability"])
    model_form = (request.calibration.model_form if request.calibration is not None else {}) or {}
    if not model_form:
        notes.append("no model-form allowance in the calibration (no campaign validation has run): that part is 0")
    data = data_part(value_result, record, request.model, request.window, request.data_seeds, scenario, names,
                     request.seed)
    result = {}
    for k, name in enumerate(names):
        band = bands.Band(float(f0[k]), float(u_input[k]), float(u_num[k]), float(u_pred[k]),
                          float(model_form_std(model_form, name, float(f0[k])) or 0.0),
                          input_mean=float(input_mean[k]) if request.plan.points.size else None,
                          as_measured=(float(data[1][k]), float(data[0][k])),
                          input_interval=None if quantiles is None else (float(quantiles[0, k]), float(quantiles[1, k])))
        if record is not None:
            band.data, band.comparable, band.measured = (float(v[k]) for v in data)
        result[name] = band
    return Prediction(scenario, request.model, result, method_summary(request, record), notes, value_severity,
                      calibration_summary(request), len(outcomes), wall, of["input"])


def input_part(method: str, f0, f_input, names: list[str], notes: list) -> tuple[np.ndarray, np.ndarray]:
    """(u_input, the input propagation's mean of f); a note names the summary indicators
    whose central-difference spread is mostly curvature."""
    if method != "central":
        return bands.sample_spread(f_input)
    u_input, shift = bands.central_spread(f0, f_input)
    rough = [n for n, flag in zip(names, bands.curvature_dominated(f0, f_input))
             if flag and not n.startswith(("D_val.", "V_val."))]     # the windows are too many to list
    if rough:
        notes.append(f"{', '.join(rough)}: over a quarter of the input variance is curvature (far from linear, "
                     "or not smooth, over one standard deviation): the central-difference input part is "
                     "rough there; --method monte_carlo is the reference")
    return u_input, f0 + shift


def method_summary(request: Request, record) -> dict:
    measurement = request.model.load_rig().measurement
    return {"input": request.method if request.plan.points.size else "none",
            "input_points": int(len(request.plan.points)), "numerical": numerical_options(),
            "predictability": {"members": request.members, "speed0_std": measurement.speed_noise,
                               "t_fail_within": 1.0 / measurement.rate,
                               "unbalance_phase": request.model.has_effect("unbalance")},
            "data_seeds": request.data_seeds, "data_chain": "the record's" if record is not None else "the rig's",
            "window": request.window, "seed": request.seed, "confidence": 0.95, "coverage_factor": bands.Z95}


def calibration_summary(request: Request) -> dict | None:
    calibration, plan = request.calibration, request.plan
    if calibration is None:
        return None
    return {"parts": calibration.parts, "z": [float(v) for v in plan.full_z0],
            "fixed": [f"{n}.{p}={v:g}" for (n, p), v in request.settings.items()], "fixed_coordinates": plan.fixed,
            "drops": [d.get("record") for d in calibration.drops]}


def data_part(result, record: DropRecord | None, model: ModelSpec, window: float, seeds: int, scenario: Scenario,
              names: list[str], seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """(u_D, S, D): the model's simulation measured as ``record`` was (its chain, the rig's
    noise; without a record, the rig's own chain) with ``seeds`` noise draws, denoised as
    severity does; D from the record (None without one)."""
    rig = model.load_rig()
    chain = effective_chain(record, rig)[0] if record is not None else rig_chain(rig)
    t_d = scenario.t_end - logged_t_fail(result)
    measured = None
    if record is not None:
        t_d = min(scenario.t_end, float(record.t[-1])) - float(record.t_fail)
        measured = vector(indicator_values(severity_indicators(record, rig, window=window, t_d=t_d)), names)
    draws = []
    for k in range(seeds):
        noisy = result_to_record(replace(result, model=model), noise=True, seed=seed + 1000 + k,
                                 name="predicted-measured", chain=chain)
        draws.append(vector(indicator_values(severity_indicators(noisy, rig, window=window, t_d=t_d)), names))
    u_data, comparable = bands.sample_spread(np.array(draws))
    return u_data, comparable, measured


# ----- the measured drops of a calibration ---------------------------------------------------
def measured_drops(calibration: CalibrationFile | None, folder, t_d: float | None = None,
                   window: float = DEFAULT_WINDOW) -> tuple[list[dict], list[str]]:
    """The indicators the calibration's drops measure (their records denoised as severity
    does; a path is read as given, else beside the calibration file in ``folder``):
    ([{"record", "speed0", "indicators", "severity"}], notes on the drops left out)."""
    out, notes = [], []
    for drop in (calibration.drops if calibration is not None else []):
        path = drop.get("path")
        candidates = [Path(path), Path(folder) / path] if path else []
        found = next((c for c in candidates if c.is_file()), None)
        if found is None:
            notes.append(f"drop {drop.get('record')}: its record {path!r} is not readable here; not plotted")
            continue
        record = read_record(found)
        rig = load_rig(record.rig, relative_to=found.parent)
        span = float(record.t[-1]) - float(record.t_fail)
        severity = severity_indicators(record, rig, window=window, t_d=min(span, t_d) if t_d else None)
        out.append({"record": record.name, "speed0": float(record.speed0), "path": str(found),
                    "indicators": indicator_values(severity), "severity": severity})
    return out, notes
