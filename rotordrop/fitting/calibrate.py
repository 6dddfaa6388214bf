"""Calibration: fit effect parameters and rig parameters of a model to a drop record
through the co-simulation (docs/diagnosis.md; the API behind ``rotordrop model calibrate``).

    from rotordrop.fitting.calibrate import calibrate
    fit = calibrate(record, model, effect="contact_friction", parameters=["contact_stiffness"])
    fit.model, fit.error, fit.values

The objective is the comparison's residual vector (``analysis.residuals.residual_vector``): its RMS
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
point itself, so a pool of worker processes runs them side by side (``rotordrop.workers.pool``).
Measurement effects (sensor_runout) do not need a new co-simulation: the record is
re-measured from an existing simulation of the same physical model
(``rotordrop.fitting.evaluator``).
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
from scipy.optimize import least_squares

from ..chain.estimate import widen_for_probe_delay
from ..effects import get_effect
from ..errors import InputError
from ..model_file import ModelSpec
from ..progress import progress as progress_of
from ..records import DropRecord
from .coordinates import DEFAULT_RATIO, OFFSET, PINNED, CalibrationError, RigCoordinate, effect_coordinates
from .evaluator import EVALUATION_MAX_STEP, Evaluator
from .uncertainty import parameter_uncertainty, whitened_jacobian


# ----- candidates: what a fit may change ------------------------------------------------
@dataclass
class Candidate:
    """One explanation to fit: a catalog effect switched on (kind "effect") or one rig
    parameter changed (kind "parameter"), on top of ``base``.  ``parts`` combines several
    (a joint fit).  ``timed``: the failure instant's offset (``coordinates.OFFSET``) is
    fitted with it, as the last coordinate of z (a nuisance: never part of ``values``)."""
    kind: str
    name: str
    base: ModelSpec
    coordinates: list = field(default_factory=list)
    parts: list = field(default_factory=list)
    timed: bool = False

    @property
    def physical_size(self) -> int:
        if self.parts:
            return sum(p.physical_size for p in self.parts)
        return sum(c.size for c in self.coordinates)

    @property
    def size(self) -> int:
        return self.physical_size + int(self.timed)

    @property
    def measurement_only(self) -> bool:
        if self.timed:
            return False           # a new failure instant is a new co-simulation
        if self.parts:
            return all(p.measurement_only for p in self.parts)
        return self.kind == "effect" and get_effect(self.name).kind == "measurement"

    def groups(self) -> list[tuple[str, list]]:
        """(name, coordinates) in the order of z: each part's, then the offset's."""
        out = [(p.name, p.coordinates) for p in (self.parts or [self])]
        return out + ([("t_fail_offset", [OFFSET])] if self.timed else [])

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        pairs = [b for _, coords in self.groups() for c in coords for b in c.bounds()]
        return np.array([b[0] for b in pairs], float), np.array([b[1] for b in pairs], float)

    def physical_z(self, z) -> np.ndarray:
        return np.asarray(z, float)[:self.physical_size]

    def offset(self, z) -> float:
        """The failure instant's offset (s) at z: fitted when timed, else the base's."""
        return OFFSET.values([float(np.asarray(z, float)[-1])])["t_fail_offset"] if self.timed \
            else self.base.t_fail_offset

    def parts_z(self, z) -> list:
        """The physical z of each part of a joint candidate, in order."""
        return self._split(z)

    def _split(self, z):
        z, out = list(self.physical_z(z)), []
        for part in self.parts:
            out.append(z[:part.size])
            z = z[part.size:]
        return out

    def pinned(self, z, share: float = PINNED) -> list[str]:
        """``candidate.parameter`` names whose fitted z sits at a bound of its plausible
        range (Coordinate.pinned)."""
        names, z = [], list(np.asarray(z, float))
        for name, coords in self.groups():
            for c in coords:
                names += [f"{name}.{n}" for n, at in zip(c.names, c.pinned(z[:c.size], share)) if at]
                z = z[c.size:]
        return names

    def values(self, z) -> dict:
        """Physical parameter values at z (joint: name -> values)."""
        if self.parts:
            return {p.name: p.values(zp) for p, zp in zip(self.parts, self._split(z))}
        out, z = {}, list(self.physical_z(z))
        for c in self.coordinates:
            out.update(c.values(z[:c.size]))
            z = z[c.size:]
        return out

    def apply(self, model: ModelSpec, z) -> ModelSpec:
        if self.timed:
            model = replace(model, t_fail_offset=self.offset(z))
        if self.parts:
            for part, zp in zip(self.parts, self._split(z)):
                model = part.apply(model, zp)
            return model
        if self.kind == "parameter":
            return model.with_parameters(self.values(z))
        return model.with_effect(self.name, self.values(z)) if self.kind == "effect" else model

    def model(self, z) -> ModelSpec:
        return self.apply(self.base, z)

    def to_z(self, values: dict, offset: float | None = None) -> np.ndarray:
        """z of physical ``values`` (joint: name -> values) and, when timed, of ``offset`` (s;
        default the base's)."""
        if self.parts:
            z = np.concatenate([p.to_z(values[p.name]) for p in self.parts])
        else:
            z = np.array([v for c in self.coordinates for v in c.to_z(values)], float)
        return self._with_offset(z, offset)

    def off_z(self) -> np.ndarray:
        if self.parts:
            z = np.concatenate([p.off_z() for p in self.parts])
        else:
            z = np.array([v for c in self.coordinates for v in c.off_z()], float)
        return self._with_offset(z, None)

    def _with_offset(self, z: np.ndarray, offset: float | None) -> np.ndarray:
        if not self.timed:
            return z
        offset = self.base.t_fail_offset if offset is None else offset
        return np.append(z, OFFSET.to_z({"t_fail_offset": offset}))

    def timed_z(self, z_physical, offset: float) -> np.ndarray:
        """The timed twin's z from a physical z and an offset (s)."""
        return np.append(np.asarray(z_physical, float)[:self.physical_size], OFFSET.to_z({"t_fail_offset": offset}))


def timed(candidate: Candidate) -> Candidate:
    """The candidate with the failure instant fitted alongside (its parts stay untimed)."""
    return candidate if candidate.timed else replace(candidate, timed=True)


def offset_candidate(base: ModelSpec) -> Candidate:
    """Nothing changed but the failure instant: the baseline's own fit."""
    return Candidate("nuisance", "t_fail_offset", base, [], [], True)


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


def joint_candidate(base: ModelSpec, parts: list[Candidate], with_offset: bool = False) -> Candidate:
    parts = [replace(p, base=base, timed=False) for p in parts]
    return Candidate("joint", "+".join(p.name for p in parts), base, [], parts, with_offset)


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
                  diff_step: float | None = None, weights=None) -> Fit:
    """Bounded least squares of the residual vector (whitened by ``weights``, a Floor, or
    else by the evaluator's floor or noise model) over the candidate's coordinates,
    starting at z0 (default: the off point).  The forward-difference simulations of a
    point are submitted with the point, so they run in parallel.  ``diff_step``: the
    difference step in z (default the policy's).  ``Fit.error`` is the metric's error at
    the best point."""
    diff_step = evaluator.policy.diff_step if diff_step is None else diff_step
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
    t_fail_offset: float = 0.0                     # s: the fitted failure instant's offset (a nuisance)
    t_fail_offset_interval: list | None = None     # its 95 % interval, s
    candidate: Candidate | None = None             # what was fitted (timed: the offset last in z)
    z: np.ndarray | None = None                    # the fit's coordinates
    covariance: np.ndarray | None = None           # of z (95 % half-widths = 1.96 sqrt(diag))


@dataclass(frozen=True)
class CalibrationOptions:
    """How ``calibrate`` starts and runs: the effect's ``start`` values, the rig parameters'
    ``ratio`` (x/÷ of the model's values), the least-squares budget ``max_nfev``, and, for a
    new evaluator, its ``workers``, ``fmu_paths`` ({FMU kind: file}) and a ``progress`` bar."""
    start: dict | None = None
    ratio: float = DEFAULT_RATIO
    max_nfev: int = 12
    workers: int | None = None
    progress: bool = False
    fmu_paths: dict | None = None


def calibrate(record: DropRecord, model: ModelSpec, effect: str | None = None, parameters=(),
              evaluator: Evaluator | None = None, **options) -> Calibration:
    """Fit ``effect``'s parameters (switching it on if the model lacks it) and the rig
    ``parameters`` (keys, within x/÷ ``ratio`` of the model's current values) of ``model``
    to ``record``.  The effect starts at ``start`` (its parameter values), else at the
    model's values, else at its typical values.  ``options``: ``CalibrationOptions``'
    fields."""
    run = CalibrationOptions(**options)
    if effect is None and not parameters:       # refused before the record is resolved
        raise CalibrationError("nothing to calibrate: name an --effect and/or --parameter keys")
    evaluator = evaluator or Evaluator(record, workers=run.workers, fmu_paths=run.fmu_paths,
                                       max_step=EVALUATION_MAX_STEP)
    case = getattr(evaluator, "case", None)     # the record resolved once: the model reads its rig from it
    model = case.bind(model) if case is not None else model
    parts = calibration_parts(model, effect, parameters, run.ratio)
    # the failure instant is fitted alongside, unless the fit only re-measures (a new
    # instant would need a co-simulation per guess): then it stays where the fall puts it
    joint = parts[0] if len(parts) == 1 else joint_candidate(model, parts)
    candidate = joint if joint.measurement_only else timed(joint)
    start_values = {part.name: start_of(part, model, run.start) for part in parts}
    return _calibrated(record, model, candidate, start_values, evaluator, run)


def start_of(part: Candidate, model: ModelSpec, given: dict | None = None) -> dict:
    """Where a calibration starts ``part``: a rig parameter at the model's value; an effect
    at ``given`` values, else the model's, else its typical ones."""
    if part.kind == "parameter":
        return {part.name: part.coordinates[0].nominal}
    return get_effect(part.name).complete(given or model.effects.get(part.name) or {})


def calibration_parts(model: ModelSpec, effect: str | None, parameters, ratio: float) -> list[Candidate]:
    """The candidates a calibration fits: ``effect`` (None: none) and the rig ``parameters``."""
    if effect is None and not parameters:
        raise CalibrationError("nothing to calibrate: name an --effect and/or --parameter keys")
    parts = []
    if effect is not None:
        found = get_effect(effect)
        if found.kind == "structural" or not found.parameters:
            raise CalibrationError(f"effect {effect} has no parameters to fit; use 'rotordrop model add-effect'")
        parts.append(effect_candidate(model, effect))
    return parts + [parameter_candidate(model, key, ratio) for key in parameters]


def _calibrated(record, model, candidate, start_values, evaluator, run: CalibrationOptions) -> Calibration:
    """``candidate`` fitted from ``start_values`` (by part name), its intervals and floor."""
    with progress_of(f"calibration to {record.name}", enabled=run.progress):   # its simulations count in it
        before = evaluator.submit(model, keep=True)
        # the failure instant starts where the model's fall lies on the record's and is
        # fitted alongside (docs/diagnosis.md, "The failure instant")
        start_offset = evaluator.aligned(model).t_fail_offset
        z0 = candidate.to_z(start_values if candidate.parts else start_values[candidate.name], start_offset)
        candidate = replace(candidate, base=replace(candidate.base, t_fail_offset=start_offset))
        if evaluator.weights is None:
            evaluator.use_floor_of(replace(model, t_fail_offset=start_offset))
        fit = fit_candidate(candidate, evaluator, np.clip(z0, *candidate.bounds()), max_nfev=run.max_nfev)
        error_before = before.result().error
        floor = evaluator.floor_of(fit.model)
        intervals, covariance = parameter_uncertainty(candidate, fit.z, evaluator, floor)
        whitened = floor.whitened(evaluator.evaluate(fit.model).residuals)
    values = fit.values if candidate.parts else {candidate.name: fit.values}
    name = model.name if model.name.endswith("calibrated") else f"{model.name}-calibrated"
    offset_interval = widen_for_probe_delay(intervals.pop("t_fail_offset", {}).get("t_fail_offset"),
                                            fit.model.t_fail_offset, evaluator.delay_uncertainty)
    return Calibration(replace(fit.model, name=name), error_before, fit.error, values, fit.evaluations,
                       evaluator.simulations, intervals, whitened, fit.model.t_fail_offset, offset_interval,
                       candidate, np.asarray(fit.z), covariance)

