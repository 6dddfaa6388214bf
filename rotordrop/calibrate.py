"""Calibration: fit effect parameters and rig parameters of a model to a drop record
through the co-simulation (docs/diagnosis.md; the API behind ``rotordrop model calibrate``).

    from rotordrop.calibrate import calibrate
    fit = calibrate(record, model, effect="contact_friction", parameters=["contact_stiffness"])
    fit.model, fit.error, fit.values

The objective is the comparison's residual vector (``compare.residual_vector``): its RMS
is the comparison error, and ``scipy.optimize.least_squares`` (trust-region reflective,
bounded) minimises its sum of squares.  Parameters are fitted in dimensionless
coordinates ``z`` of order one, chosen so that the residual is as smooth in z as it can
be made:

- a rig parameter: ``value = nominal * ratio**z``, z in [-1, 1] (x0.2 .. x5 by default);
- an effect parameter that spans decades (``scale = "log"``, or one-sided with an upper
  bound >= 10x its typical value): ``value = typical * 10**z``;
- other effect parameters: ``value = off + step * z`` (step: typical - off, or 1/20 of
  the range when the typical value is the off value);
- a magnitude followed by its angle (``periodic``), e.g. unbalance (u, phase): Cartesian
  ``z = (u/step) (cos phase, sin phase)`` -- the response to a rotating force or a runout
  is close to linear in these, while in (u, phase) it has a wrap-around and, at u = 0, no
  phase at all.

Jacobians are forward differences whose simulations are submitted together with the
point itself, so a pool of worker processes runs them side by side (``rotordrop.parallel``).
Measurement effects (sensor_runout) do not need a new co-simulation: the record is
re-measured from an existing simulation of the same physical model.
"""
from __future__ import annotations

import json
import math
import threading
from collections import OrderedDict
from concurrent.futures import Future
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.optimize import least_squares

from .compare import analysis_rig, residual_vector
from .effects import Effect, EffectParameter, get_effect
from .errors import InputError
from .floor import VARIANTS, Floor, build_floor
from .model_file import ModelSpec, model_to_dict
from .record import DropRecord
from .rig import Rig
from .severity import DEFAULT_WINDOW, estimate_noise_sigma

DEFAULT_RATIO = 5.0          # rig parameters are fitted within nominal x/÷ this
KEPT_RESULTS = 48            # recent simulation results kept in memory (~0.3 MB each)
FAILED_RESIDUAL = 10.0       # residual of a simulation that failed (far worse than any fit)
DIFF_STEP = 0.03             # forward-difference step in z (the co-simulation's adaptive
                             # steps make its output noisy below ~1e-3 relative changes)
NOISE_SEEDS = tuple(range(101, 109))   # re-measurements for the noise model
SCAN_POINTS = 4              # global scan: points per log-scaled coordinate ...
SCAN_FRACTIONS = (1 / 12, 1 / 6, 1 / 3, 2 / 3)   # ... fractions of a linear range, per side
SCAN_ANGLES = 6              # ... angles per magnitude-angle pair
LOG_DECADES_BELOW = 3.0      # a log parameter whose lower bound is 0 starts 3 decades below typical


class CalibrationError(InputError):
    """A calibration request is invalid (unknown effect, parameter, bad bounds)."""


# ----- the residual of one simulation ---------------------------------------------------
class ResidualFunction:
    """``compare.residual_vector(record, simulated)`` with the measured side (denoising,
    features) computed once: a fit evaluates the same record against many simulations."""

    def __init__(self, record: DropRecord, rig: Rig | None, window: float):
        self.record, self.window = record, window
        self.rig = rig or analysis_rig(record)
        try:
            from . import compare as cmp
            from .features import drop_features
            measured = cmp.prepare(record)
            features_m = drop_features(record, self.rig, measured.planes, window)
            self._cached = (cmp, drop_features, measured, features_m)
            self.blocks = cmp.residual_parts(measured, measured, features_m, features_m, self.rig, window).blocks()
        except (AttributeError, ImportError, TypeError):   # compare's internals moved: use the API
            self._cached = None

    def __call__(self, simulated: DropRecord) -> np.ndarray:
        if self._cached is None:
            return residual_vector(self.record, simulated, self.window, self.rig)
        cmp, drop_features, measured, features_m = self._cached
        cmp._check_pair(self.record, simulated)
        modelled = cmp.prepare(simulated, measured.t)
        return cmp.residual_parts(measured, modelled, features_m, drop_features(simulated, self.rig, None, self.window),
                                  self.rig, self.window).vector()


_RESIDUAL_FUNCTIONS: dict = {}


def residual_function(record: DropRecord, rig: Rig | None, window: float) -> ResidualFunction:
    """A ResidualFunction cached per (record, window) in this process."""
    key = (record.name, id(record) if record.path is None else str(record.path), record.n_samples,
           float(record.t[-1]), float(np.sum(record.x["A"][:50])), window)
    if key not in _RESIDUAL_FUNCTIONS:
        if len(_RESIDUAL_FUNCTIONS) > 8:
            _RESIDUAL_FUNCTIONS.clear()
        _RESIDUAL_FUNCTIONS[key] = ResidualFunction(record, rig, window)
    return _RESIDUAL_FUNCTIONS[key]


# ----- evaluating models against one record ---------------------------------------------
@dataclass
class Evaluation:
    model: ModelSpec
    residuals: np.ndarray
    error: float
    failed: str | None = None


def model_key(model: ModelSpec, variant: dict | None = None) -> str:
    """Cache key of a model's simulation (``variant``: a floor.VARIANTS entry, or None)."""
    return json.dumps({**model_to_dict(replace(model, name="")), "base": model.base_dir,
                       **({"variant": variant} if variant else {})}, sort_keys=True)


def physical_part(model: ModelSpec) -> ModelSpec:
    """The model without its measurement effects: what the co-simulation sees."""
    for name in list(model.effects):
        if get_effect(name).kind == "measurement":
            model = model.without_effect(name)
    return model


class Evaluator:
    """Evaluates models against one record: simulations go to a worker pool, results are
    cached by model, and models differing only in measurement effects re-use a kept
    simulation.  ``progress``: a tqdm bar counting simulations."""

    def __init__(self, record: DropRecord, pool=None, window: float = DEFAULT_WINDOW, progress=None,
                 workers: int | None = None):
        from .parallel import simulation_pool
        self.record, self.window = record, window
        self.rig = analysis_rig(record)
        self.pool = pool if pool is not None else simulation_pool(workers)
        self.progress = progress
        self._futures: dict[str, Future] = {}
        self._results: OrderedDict = OrderedDict()   # physical model key -> SimulationResult (recent)
        self._lock = threading.Lock()
        self.simulations = 0
        self._residual = residual_function(record, self.rig, window)
        self.noise: NoiseModel | None = None      # set: fits and scores use whitened residuals

    def objective(self, evaluation: Evaluation, weights=None) -> np.ndarray:
        """The residuals a fit minimises: whitened by ``weights`` (a Floor or NoiseModel;
        default the evaluator's own) when there is one (weighted least squares: each
        residual counts by how far above the floor it is)."""
        weights = self.noise if weights is None else weights
        if weights is None or evaluation.residuals.size != weights.variance.size:
            return evaluation.residuals
        return evaluation.residuals / np.sqrt(weights.variance)

    def score(self, evaluation: Evaluation, weights=None) -> float:
        """Whitened error with a floor or noise model, else the metric's error."""
        return _rms(self.objective(evaluation, weights)) if evaluation.failed is None else float("inf")

    def floor_of(self, model: ModelSpec, allowance: dict | None = None) -> Floor:
        """The floor of ``model`` on this record (floor.py): its noise model, its rerun at a
        tighter tolerance and its nudged twin (simulated side by side)."""
        futures = {name: self.submit(model, keep=name == "default", variant=variant)
                   for name, variant in (("default", None), *VARIANTS.items())}
        runs = {name: f.result() for name, f in futures.items()}
        if runs["default"].failed:
            raise CalibrationError(f"{self.record.path or self.record.name}: the model cannot simulate this record "
                                   f"({runs['default'].failed})")
        noise = noise_model(self.record, self.result_of(model), self.window, self.rig)
        others = {name: (None if e.failed else e.residuals) for name, e in runs.items()}
        return build_floor(noise.variance, runs["default"].residuals, others["tight"], others["nudged"],
                           self.blocks, allowance if allowance is not None else model.allowance)

    def use_floor_of(self, model: ModelSpec) -> Floor:
        """Estimate ``model``'s floor and weigh fits and scores by it from now on."""
        self.noise = self.floor_of(model)
        return self.noise

    @property
    def blocks(self):
        return self._residual.blocks

    @property
    def inline(self) -> bool:
        """True when simulations run one at a time in this thread (workers = 1)."""
        from .parallel import InlineExecutor
        return isinstance(self.pool, InlineExecutor)

    def use_noise_of(self, model: ModelSpec) -> NoiseModel:
        """Estimate the noise model from ``model``'s simulation and use it from now on."""
        self.noise = noise_model(self.record, self.result_of(model), self.window, self.rig)
        return self.noise

    # -- simulations ------------------------------------------------------------------
    def submit(self, model: ModelSpec, keep: bool = False, variant: dict | None = None) -> Future:
        """A future of the Evaluation of ``model`` (cached); ``variant``: a floor.VARIANTS
        entry (a rerun of the same model for its floor)."""
        key = model_key(model, variant)
        with self._lock:
            if key in self._futures and not (keep and self._needs_result(key, model, variant)):
                return self._futures[key]
        physical = physical_part(model)
        if physical is not model and model_key(physical, variant) in self._results:
            future = Future()
            future.set_result(self._remeasure(model, self._results[model_key(physical, variant)]))
        elif physical is not model:
            future = Future()
            base = self.submit(physical, keep=True, variant=variant)
            base.add_done_callback(lambda f: self._chain(f, model, future, variant))
        else:
            future = self._simulate(model, keep, variant)
        with self._lock:
            self._futures[key] = future
        return future

    def _needs_result(self, key: str, model: ModelSpec, variant=None) -> bool:
        """True when a finished evaluation's simulation is no longer kept."""
        future = self._futures[key]
        if not future.done() or future.exception() is not None or future.result().failed:
            return False
        return model_key(physical_part(model), variant) not in self._results

    def _chain(self, base_future: Future, model: ModelSpec, future: Future, variant=None) -> None:
        try:
            base_future.result()
            future.set_result(self._remeasure(model, self.kept_result(model, variant)))
        except BaseException as err:  # noqa: BLE001 - passed on through the future
            future.set_exception(err)

    def _simulate(self, model: ModelSpec, keep: bool, variant=None) -> Future:
        from .parallel import evaluate_model, foreign_effects
        job = self.pool.submit(evaluate_model, model, self.record, self.rig, self.window, True,
                               foreign_effects(model.effects), variant)
        self.simulations += 1
        if self.progress is not None:
            self.progress.total = (self.progress.total or 0) + 1
            self.progress.refresh()
        future = Future()

        def done(job_future):
            if self.progress is not None:
                self.progress.update(1)
            try:
                residuals, result = job_future.result()
                evaluation = Evaluation(model, residuals, _rms(residuals))
                if result is not None:
                    self._keep(model_key(model, variant), result)
            except InputError as err:      # bad input: the caller must hear of it
                future.set_exception(err)
                return
            except Exception as err:  # noqa: BLE001 - a model the co-simulation cannot run
                evaluation = self._failed(model, f"{type(err).__name__}: {err}")
            future.set_result(evaluation)
        job.add_done_callback(done)
        return future

    def _keep(self, key: str, result) -> None:
        with self._lock:
            self._results[key] = result
            while len(self._results) > KEPT_RESULTS:
                self._results.popitem(last=False)

    def kept_result(self, model: ModelSpec, variant=None):
        """The SimulationResult of ``model``'s physical part if still kept, else None."""
        with self._lock:
            return self._results.get(model_key(physical_part(model), variant))

    def _failed(self, model, reason) -> Evaluation:
        n = self._residual_length()
        return Evaluation(model, np.full(n, FAILED_RESIDUAL), FAILED_RESIDUAL, reason)

    def _residual_length(self) -> int:
        for future in self._futures.values():
            if future.done() and future.exception() is None and future.result().failed is None:
                return future.result().residuals.size
        return 1

    def _remeasure(self, model: ModelSpec, result) -> Evaluation:
        from .simulation import result_to_record
        if result is None:
            return self._failed(model, "its simulation failed")
        simulated = result_to_record(replace(result, model=model), noise=False, name=f"{self.record.name}-model")
        residuals = self._residual(simulated)
        return Evaluation(model, residuals, _rms(residuals))

    def evaluate(self, model: ModelSpec, keep: bool = False) -> Evaluation:
        return self.submit(model, keep).result()

    def evaluate_many(self, models, keep: bool = False) -> list[Evaluation]:
        futures = [self.submit(m, keep) for m in models]
        return [f.result() for f in futures]

    def result_of(self, model: ModelSpec):
        """The kept SimulationResult of ``model``'s physical part (simulating if needed)."""
        physical = physical_part(model)
        self.submit(physical, keep=True).result()
        return self.kept_result(physical)


def _rms(values) -> float:
    values = np.asarray(values, dtype=float)
    return float(np.sqrt(np.mean(values ** 2))) if values.size else 0.0


# ----- noise: what a perfect model would still show ----------------------------------------------------------------------
def record_noise(record: DropRecord) -> tuple[float, float]:
    """(position noise std, m; speed noise std, rad/s) estimated from the samples."""
    position = np.mean([estimate_noise_sigma(c[p]) for c in (record.x, record.y) for p in record.x])
    return float(position), float(estimate_noise_sigma(record.speed))


@dataclass
class NoiseModel:
    """What measurement noise alone does to the residual vector of a perfect model.

    ``variance``: per residual, its mean square over re-measurements (plus a quarter of
    the median, so that a residual that noise barely moves cannot dominate);
    ``floor``: the metric's RMS error a perfect model would show.  ``whitened(r)`` is the
    RMS of r in units of that noise: about 1 for a correct model, whatever the record.
    The metric's blocks react to noise very unequally (the spin-down rate of a rotor that
    hardly slows is pure noise), which is why decisions use the whitened error."""
    variance: np.ndarray
    floor: float

    def whitened(self, residuals: np.ndarray) -> float:
        residuals = np.asarray(residuals, float)
        if residuals.size != self.variance.size:
            return float("inf")
        return float(np.sqrt(np.mean(residuals ** 2 / self.variance)))


def noise_model(record: DropRecord, result, window: float = DEFAULT_WINDOW, rig=None) -> NoiseModel:
    """Re-measure ``result`` (a noise-free simulation) with the record's noise, estimated
    from its samples, NOISE_SEEDS times, and compare each with the noise-free record."""
    from .compare import residual_vector
    from .simulation import result_to_record
    position, speed = record_noise(record)
    clean = result_to_record(result, noise=False, name="noise-free")
    rig = rig or result.model.load_rig()
    rows = np.array([residual_vector(_remeasure_with_noise(result, position, speed, seed), clean, window, rig)
                     for seed in NOISE_SEEDS])
    mean_square = np.mean(rows ** 2, axis=0)
    variance = mean_square + 0.25 * max(float(np.median(mean_square)), 1e-18)
    return NoiseModel(variance, float(np.sqrt(np.mean(mean_square))))


def _remeasure_with_noise(result, position, speed, seed):
    from .measurement import measure
    model = result.model
    return measure(result.t, result.positions, result.speed, result.angle, None, rig_name=model.rig,
                   speed0=result.scenario.speed0, t_fail=result.scenario.t_fail, rate=1.0 / (result.t[1] - result.t[0]),
                   position_noise=position, speed_noise=speed, sensor_runout=model.effects.get("sensor_runout", {}),
                   seed=seed, name="noisy")


# ----- coordinates: parameters <-> dimensionless z --------------------------------------
class Coordinate:
    """One or two fit coordinates z for one or two physical parameters."""
    names: tuple[str, ...]

    size = 1

    def bounds(self) -> list[tuple[float, float]]:
        raise NotImplementedError

    def values(self, z) -> dict:
        raise NotImplementedError

    def to_z(self, values: dict) -> list[float]:
        raise NotImplementedError

    def off_z(self) -> list[float]:
        """z where the parameter is (nearly) off: the unchanged model."""
        raise NotImplementedError

    def probe_z(self) -> list[list[float]]:
        """Two screening values of z for a 1-D fit (the off point is the third)."""
        raise NotImplementedError

    def single_probe(self) -> list[float]:
        """The screening value of z when the candidate has several coordinates."""
        raise NotImplementedError

    def scan_z(self) -> list[list[float]]:
        """Points of the global scan over the coordinate's whole range (the off point is
        evaluated anyway): log-spaced where the scale is log, both signs where signed."""
        raise NotImplementedError


class LinearCoordinate(Coordinate):
    def __init__(self, p: EffectParameter):
        self.p, self.names = p, (p.name,)
        self.step = abs(p.typical - p.off) or (p.upper - p.lower) / 20.0
        self.one_sided = p.off <= p.lower

    def bounds(self):
        return [((self.p.lower - self.p.off) / self.step, (self.p.upper - self.p.off) / self.step)]

    def values(self, z):
        return {self.p.name: float(np.clip(self.p.off + self.step * z[0], self.p.lower, self.p.upper))}

    def to_z(self, values):
        return [(values[self.p.name] - self.p.off) / self.step]

    def off_z(self):
        return [0.0]

    def probe_z(self):
        lo, hi = self.bounds()[0]
        if lo <= -0.5 and hi >= 0.5:                 # room on both sides of off
            return [[max(-1.0, lo)], [min(1.0, hi)]]
        if hi > 0:
            return [[min(1.0, hi)], [min(2.0, hi)]]
        return [[max(-1.0, lo)], [max(-2.0, lo)]]

    def single_probe(self):
        return self.probe_z()[-1] if self.bounds()[0][0] <= -0.5 <= 0.5 <= self.bounds()[0][1] else self.probe_z()[0]

    def scan_z(self, fractions=None):
        """``fractions`` (default SCAN_FRACTIONS, a factor-2 progression up to 2/3) of the
        range on each side of off that has room: a parameter off at 0 with a range of 0.6
        scans 0.05, 0.1, 0.2, 0.4."""
        lo, hi = self.bounds()[0]
        return [[side * f] for side in (hi, lo) if abs(side) > 1e-12 for f in (fractions or SCAN_FRACTIONS)]


class LogCoordinate(Coordinate):
    def __init__(self, p: EffectParameter):
        self.p, self.names = p, (p.name,)
        self.floor = p.lower if p.lower > 0 else p.typical * 10 ** -LOG_DECADES_BELOW

    def bounds(self):
        return [(math.log10(self.floor / self.p.typical), math.log10(self.p.upper / self.p.typical))]

    def values(self, z):
        lo, hi = self.bounds()[0]
        return {self.p.name: float(self.p.typical * 10 ** float(np.clip(z[0], lo, hi)))}

    def to_z(self, values):
        value = values[self.p.name]
        return [math.log10(max(value, self.floor) / self.p.typical)]

    def off_z(self):
        lo, hi = self.bounds()[0]
        if self.p.off > 0:          # an effect switched off at a finite value (e.g. a factor of 1)
            return [float(np.clip(math.log10(self.p.off / self.p.typical), lo, hi))]
        return [lo]

    def probe_z(self):
        """The typical value and one decade further from off."""
        lo, hi = self.bounds()[0]
        far = min(1.0, hi) if self.off_z()[0] < 0 else max(-1.0, lo)
        return [[0.0], [far]]

    def single_probe(self):
        return [0.0]

    def scan_z(self):
        """Evenly spaced decades strictly inside the range."""
        lo, hi = self.bounds()[0]
        return [[float(z)] for z in np.linspace(lo, hi, SCAN_POINTS + 2)[1:-1]]


class PolarCoordinate(Coordinate):
    """A magnitude and its angle as Cartesian z = (m/step)(cos a, sin a)."""
    size = 2

    def __init__(self, magnitude: EffectParameter, angle: EffectParameter):
        self.m, self.a, self.names = magnitude, angle, (magnitude.name, angle.name)
        self.step = magnitude.typical if magnitude.typical > 0 else magnitude.upper / 20.0

    def bounds(self):
        limit = self.m.upper / self.step
        return [(-limit, limit), (-limit, limit)]

    def values(self, z):
        magnitude = min(math.hypot(z[0], z[1]) * self.step, self.m.upper)
        angle = math.atan2(z[1], z[0]) if magnitude > 0 else self.a.off
        return {self.m.name: float(max(magnitude, self.m.lower)), self.a.name: float(angle)}

    def to_z(self, values):
        r = values[self.m.name] / self.step
        return [r * math.cos(values[self.a.name]), r * math.sin(values[self.a.name])]

    def off_z(self):
        return [0.0, 0.0]

    def probe_z(self):
        return [[1.0, 0.0], [0.0, 1.0]]

    def scan_z(self):
        """SCAN_ANGLES angles at the typical magnitude and at 4x it."""
        angles = 2 * np.pi * np.arange(SCAN_ANGLES) / SCAN_ANGLES
        return [[r * float(np.cos(a)), r * float(np.sin(a))] for r in (1.0, 4.0) for a in angles]


class RigCoordinate(Coordinate):
    def __init__(self, key: str, nominal: float, ratio: float = DEFAULT_RATIO):
        if nominal <= 0:
            raise CalibrationError(f"rig parameter {key} = {nominal} cannot be fitted in log scale (must be > 0)")
        self.key, self.nominal, self.ratio, self.names = key, nominal, ratio, (key,)

    def bounds(self):
        return [(-1.0, 1.0)]

    def values(self, z):
        return {self.key: float(self.nominal * self.ratio ** float(np.clip(z[0], -1.0, 1.0)))}

    def to_z(self, values):
        return [math.log(values[self.key] / self.nominal) / math.log(self.ratio)]

    def off_z(self):
        return [0.0]

    def probe_z(self):
        return [[-0.5], [0.5]]

    def single_probe(self):
        return [0.5]

    def scan_z(self):
        return [[-1.0], [-0.5], [0.5], [1.0]]


def effect_coordinates(effect: Effect) -> list[Coordinate]:
    """Fit coordinates of an effect's parameters (see the module doc)."""
    coords, params, i = [], list(effect.parameters), 0
    while i < len(params):
        p = params[i]
        nxt = params[i + 1] if i + 1 < len(params) else None
        if not p.periodic and nxt is not None and nxt.periodic and p.lower >= 0:
            coords.append(PolarCoordinate(p, nxt))
            i += 2
            continue
        if p.periodic:   # an angle without a magnitude: fitted linearly over its range
            coords.append(LinearCoordinate(replace(p, off=p.typical)))
        elif p.scale == "log" or (p.off <= p.lower and p.typical > 0 and p.upper >= 10 * p.typical):
            coords.append(LogCoordinate(p))
        else:
            coords.append(LinearCoordinate(p))
        i += 1
    return coords


# ----- candidates: what a fit may change ------------------------------------------------
@dataclass
class Candidate:
    """One explanation to fit: a catalog effect switched on (kind "effect") or one rig
    parameter changed (kind "parameter"), on top of ``base``.  ``parts`` combines several
    (a joint fit)."""
    kind: str
    name: str
    base: ModelSpec
    coordinates: list = field(default_factory=list)
    parts: list = field(default_factory=list)

    @property
    def size(self) -> int:
        if self.parts:
            return sum(p.size for p in self.parts)
        return sum(c.size for c in self.coordinates)

    @property
    def measurement_only(self) -> bool:
        if self.parts:
            return all(p.measurement_only for p in self.parts)
        return self.kind == "effect" and get_effect(self.name).kind == "measurement"

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        pairs = [b for p in (self.parts or [self]) for c in p.coordinates for b in c.bounds()]
        return np.array([b[0] for b in pairs], float), np.array([b[1] for b in pairs], float)

    def _split(self, z):
        z, out = list(np.asarray(z, float)), []
        for part in self.parts:
            out.append(z[:part.size])
            z = z[part.size:]
        return out

    def values(self, z) -> dict:
        """Physical parameter values at z (joint: name -> values)."""
        if self.parts:
            return {p.name: p.values(zp) for p, zp in zip(self.parts, self._split(z))}
        out, z = {}, list(np.asarray(z, float))
        for c in self.coordinates:
            out.update(c.values(z[:c.size]))
            z = z[c.size:]
        return out

    def apply(self, model: ModelSpec, z) -> ModelSpec:
        if self.parts:
            for part, zp in zip(self.parts, self._split(z)):
                model = part.apply(model, zp)
            return model
        if self.kind == "parameter":
            return model.with_parameters(self.values(z))
        return model.with_effect(self.name, self.values(z))

    def model(self, z) -> ModelSpec:
        return self.apply(self.base, z)

    def to_z(self, values: dict) -> np.ndarray:
        if self.parts:
            return np.concatenate([p.to_z(values[p.name]) for p in self.parts])
        return np.array([v for c in self.coordinates for v in c.to_z(values)], float)

    def off_z(self) -> np.ndarray:
        if self.parts:
            return np.concatenate([p.off_z() for p in self.parts])
        return np.array([v for c in self.coordinates for v in c.off_z()], float)


def effect_candidate(base: ModelSpec, name: str) -> Candidate:
    effect = get_effect(name)
    coords = [] if effect.kind == "structural" else effect_coordinates(effect)
    return Candidate("effect", name, base, coords)


def parameter_candidate(base: ModelSpec, key: str, ratio: float = DEFAULT_RATIO) -> Candidate:
    try:
        nominal = base.load_rig().parameter(key)
    except InputError as err:
        raise CalibrationError(f"--parameter {key}: {err}") from None
    return Candidate("parameter", key, base, [RigCoordinate(key, nominal, ratio)])


def joint_candidate(base: ModelSpec, parts: list[Candidate]) -> Candidate:
    parts = [replace(p, base=base) for p in parts]
    return Candidate("joint", "+".join(p.name for p in parts), base, [], parts)


# ----- the fit --------------------------------------------------------------------------
@dataclass
class Fit:
    candidate: Candidate
    z: np.ndarray
    model: ModelSpec
    error: float
    values: dict
    evaluations: int
    success: bool
    message: str = ""
    score: float = float("nan")     # what the fit minimised: whitened error (or the metric's)


def fit_candidate(candidate: Candidate, evaluator: Evaluator, z0=None, max_nfev: int = 10,
                  diff_step: float = DIFF_STEP, weights=None) -> Fit:
    """Bounded least squares of the residual vector (whitened by ``weights``, a Floor, or
    else by the evaluator's floor or noise model) over the candidate's coordinates,
    starting at z0 (default: the off point).  The forward-difference simulations of a
    point are submitted with the point, so they run in parallel.  ``Fit.error`` is the
    metric's error at the best point."""
    lo, hi = candidate.bounds()
    if candidate.size == 0:
        evaluation = evaluator.evaluate(candidate.model([]))
        return Fit(candidate, np.zeros(0), evaluation.model, evaluation.error, {}, 1, evaluation.failed is None,
                   score=evaluator.score(evaluation, weights))
    z0 = candidate.off_z() if z0 is None else np.asarray(z0, float)
    z0 = np.clip(z0, lo + 1e-9 * (hi - lo), hi - 1e-9 * (hi - lo))
    seen: list[tuple[np.ndarray, float]] = []

    def steps(z):
        h = np.full(z.size, diff_step)
        return np.where(z + h > hi, -h, h)          # step back inside at an upper bound

    def submit_point(z):
        point = candidate.model(z)
        futures = [evaluator.submit(point)]
        if not candidate.measurement_only:            # speculative: the Jacobian will want them
            h = steps(z)
            futures += [evaluator.submit(candidate.model(z + h[i] * np.eye(z.size)[i])) for i in range(z.size)]
        return futures

    def objective_at(z):
        return evaluator.objective(evaluator.submit(candidate.model(z)).result(), weights)

    def fun(z):
        evaluation = submit_point(z)[0].result()
        seen.append((np.array(z), evaluator.score(evaluation, weights)))
        return evaluator.objective(evaluation, weights)

    def jac(z):
        return whitened_jacobian(candidate, evaluator, z, weights, steps(z))

    solution = least_squares(fun, z0, jac=jac, bounds=(lo, hi), x_scale=1.0, max_nfev=max_nfev,
                             xtol=1e-3, ftol=1e-3, gtol=1e-8, method="trf")
    z_best, _ = min(seen, key=lambda s: s[1]) if seen else (solution.x, None)
    best = evaluator.evaluate(candidate.model(z_best))
    return Fit(candidate, z_best, best.model, best.error, candidate.values(z_best), len(seen),
               bool(solution.success), str(solution.message), evaluator.score(best, weights))


def whitened_jacobian(candidate: Candidate, evaluator: Evaluator, z, weights, h=None) -> np.ndarray:
    """Forward-difference Jacobian of the whitened residuals in z (n_residuals x size); the
    simulations of all columns are submitted together."""
    z = np.asarray(z, float)
    lo, hi = candidate.bounds()
    if h is None:
        h = np.where(z + DIFF_STEP > hi, -DIFF_STEP, DIFF_STEP)
    points = [z] + [z + h[i] * np.eye(z.size)[i] for i in range(z.size)]
    futures = [evaluator.submit(candidate.model(p)) for p in points]
    rows = [evaluator.objective(f.result(), weights) for f in futures]
    return np.array([(rows[i + 1] - rows[0]) / h[i] for i in range(z.size)]).T


INTERVAL_Z = 1.96            # 95 % two-sided, normal


def parameter_intervals(candidate: Candidate, z, evaluator: Evaluator, floor) -> dict:
    """95 % intervals of the candidate's physical parameters at its fit ``z``, from the
    Jacobian J of the residuals whitened by ``floor``: cov(z) = (J^T J)^-1 s^2 n / n_eff,
    with s^2 = max(1, W^2) (the misfit left, if above the floor) and n / n_eff the
    correlation of neighbouring residuals (Floor.effective_count).  Each coordinate's
    interval is mapped through its own transform (asymmetric in log scale); a
    magnitude-angle pair goes through the delta method.  Returns {name: {parameter:
    [low, high]}} (joint candidates: one entry per part)."""
    z = np.asarray(z, float)
    if candidate.size == 0:
        return {}
    jacobian = whitened_jacobian(candidate, evaluator, z, floor)
    residuals = evaluator.objective(evaluator.evaluate(candidate.model(z)), floor)
    n = residuals.size
    count = floor.effective_count(residuals * np.sqrt(floor.variance))
    inflation = max(1.0, float(np.mean(residuals ** 2))) * n / count
    covariance = np.linalg.pinv(jacobian.T @ jacobian) * inflation
    sigma = np.sqrt(np.clip(np.diag(covariance), 0.0, None))
    out = {}
    for part, offset in _parts_with_offsets(candidate):
        values = {}
        i = offset
        for c in part.coordinates:
            zs = z[i:i + c.size]
            values.update(_coordinate_interval(c, zs, covariance[i:i + c.size, i:i + c.size], sigma[i:i + c.size]))
            i += c.size
        out[part.name] = values
    return out


def _parts_with_offsets(candidate: Candidate):
    offset = 0
    for part in (candidate.parts or [candidate]):
        yield part, offset
        offset += part.size


def _coordinate_interval(c: Coordinate, z, covariance, sigma) -> dict:
    if c.size == 1:
        lo, hi = c.bounds()[0]
        ends = [c.values([float(np.clip(z[0] + s * INTERVAL_Z * sigma[0], lo, hi))])[c.names[0]] for s in (-1, 1)]
        return {c.names[0]: [min(ends), max(ends)]}
    centre = c.values(list(z))
    derivative = np.zeros((c.size, c.size))
    for k in range(c.size):      # d(values)/dz numerically (the transforms are cheap)
        step = np.zeros(c.size)
        step[k] = 1e-6 * max(1.0, abs(z[k]))
        moved = c.values(list(z + step))
        derivative[:, k] = [(moved[name] - centre[name]) / step[k] for name in c.names]
    spread = np.sqrt(np.clip(np.diag(derivative @ covariance @ derivative.T), 0.0, None))
    return {name: [centre[name] - INTERVAL_Z * d, centre[name] + INTERVAL_Z * d] for name, d in zip(c.names, spread)}


# ----- calibration (rotordrop model calibrate) ------------------------------------------
@dataclass
class Calibration:
    model: ModelSpec
    error_before: float
    error: float
    values: dict          # effect -> {parameter: value} and/or "parameters" -> {key: value}
    evaluations: int
    simulations: int
    intervals: dict = field(default_factory=dict)   # part -> {parameter: [low, high]} (95 %)
    whitened: float = float("nan")                 # error left, in floor units


def calibrate(record: DropRecord, model: ModelSpec, effect: str | None = None, parameters=(),
              start: dict | None = None, ratio: float = DEFAULT_RATIO, max_nfev: int = 12,
              workers: int | None = None, progress: bool = False,
              evaluator: Evaluator | None = None) -> Calibration:
    """Fit ``effect``'s parameters (switching it on if the model lacks it) and the rig
    ``parameters`` (keys, within x/÷ ``ratio`` of the model's current values) of ``model``
    to ``record``.  The effect starts at ``start`` (its parameter values), else at the
    model's values, else at its typical values."""
    if effect is None and not parameters:
        raise CalibrationError("nothing to calibrate: name an --effect and/or --parameter keys")
    parts = []
    if effect is not None:
        found = get_effect(effect)
        if found.kind == "structural" or not found.parameters:
            raise CalibrationError(f"effect {effect} has no parameters to fit; use 'rotordrop model add-effect'")
        parts.append(effect_candidate(model, effect))
    parts += [parameter_candidate(model, key, ratio) for key in parameters]
    candidate = parts[0] if len(parts) == 1 else joint_candidate(model, parts)
    start_values = {}
    for part in parts:
        if part.kind == "parameter":
            start_values[part.name] = {part.name: part.coordinates[0].nominal}
        else:
            values = start or model.effects.get(part.name) or {}
            start_values[part.name] = get_effect(part.name).complete(values)
    z0 = candidate.to_z(start_values if candidate.parts else start_values[candidate.name])
    bar = _progress_bar(progress, "calibration")
    evaluator = evaluator or Evaluator(record, progress=bar, workers=workers)
    try:
        before = evaluator.submit(model, keep=True)
        if evaluator.noise is None:
            evaluator.use_floor_of(model)
        fit = fit_candidate(candidate, evaluator, np.clip(z0, *candidate.bounds()), max_nfev=max_nfev)
        error_before = before.result().error
        floor = evaluator.floor_of(fit.model)
        intervals = parameter_intervals(candidate, fit.z, evaluator, floor)
    finally:
        if bar is not None:
            bar.close()
    values = fit.values if candidate.parts else {candidate.name: fit.values}
    name = model.name if model.name.endswith("calibrated") else f"{model.name}-calibrated"
    return Calibration(replace(fit.model, name=name), error_before, fit.error, values, fit.evaluations,
                       evaluator.simulations, intervals, floor.whitened(evaluator.evaluate(fit.model).residuals))


def _progress_bar(enabled: bool, description: str):
    if not enabled:
        return None
    from tqdm import tqdm
    return tqdm(total=0, unit="sim", desc=description, leave=False)
