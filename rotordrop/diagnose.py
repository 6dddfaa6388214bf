"""Diagnosis: name what a model lacks to explain a drop record (docs/diagnosis.md; the
API behind ``rotordrop diagnose``).

    from rotordrop.diagnose import diagnose
    result = diagnose(record, model)        # model default: the rig's baseline
    result.to_json()                        # the CLI contract's JSON

Reasoning uses the record's samples only (never its notes).  The candidates are every
catalog effect the model lacks (user-registered effects included) and a set of rig
parameters that may be mis-set.  The method, in order:

1. Noise: re-measure the model's own simulation with the record's noise (estimated from
   its samples) and compare with the noise-free simulation: per residual, the variance
   that noise alone gives (``calibrate.NoiseModel``).  The *whitened* error (residual RMS
   in noise stds) is ~1 for a correct model whatever the record; fits minimise it
   (weighted least squares) and verdicts are taken on it.
2. Screening (cheap sensitivities): each 1-parameter candidate is simulated at two probe
   values; a per-residual quadratic through those and the unchanged model predicts its
   best value.  Several-parameter candidates get one probe per coordinate and a bounded
   linear least-squares prediction.  Each prediction is simulated; a candidate's score is
   the best whitened error seen.  Measurement effects (sensor_runout) are fitted in full
   here: re-measuring an existing simulation costs no co-simulation.
3. Fits: the best ``top`` competitive candidates are fitted by bounded least squares
   from their best screening point (``calibrate.fit_candidate``), side by side.
4. Verdict (greedy): explained when the whitened error is <= EXPLAINED.  If the baseline
   is, nothing is missing.  Otherwise the best candidate is taken; if it leaves an
   unexplained excess but removed a good part of it, the search repeats on top of it for a
   second candidate, then both are refitted jointly.  Effects and parameters are claimed
   only when the final model explains the record; if not, ``unexplained`` is true and
   nothing is claimed.
"""
from __future__ import annotations

import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.optimize import lsq_linear

from .calibrate import (SCAN_FRACTIONS, Candidate, Evaluator, Fit, LinearCoordinate, effect_candidate, fit_candidate,
                        joint_candidate, parameter_candidate, parameter_intervals)
from .compare import METRIC, default_model, residual_groups
from .effects import CATALOG, get_effect
from .errors import InputError
from .floor import DEFAULT_ALLOWANCE, VARIANTS, Floor, information_criterion
from .model_file import ModelSpec
from .record import DropRecord
from .severity import DEFAULT_WINDOW

DEFAULT_PARAMETERS = ("contact_stiffness", "contact_damping", "clearance", "mount_stiffness", "inner_mass",
                      "amb_stiffness")
EXPLAINED = 2.5             # whitened error (residual RMS in floor units, ~1 for a correct
                            # model) at or below which the record is explained
PARTIAL_GAIN = 0.6          # a first candidate must bring the whitened error below this x the
                            # baseline's before a second one is searched on top of it
SECOND_GAIN = 0.7           # ... and a second one below this x the first one's
TOP_FITS = 3                # candidates fitted in full after screening ...
COMPETITIVE = 2.0           # ... those whose screening score is within this x the best one's
COMPETITIVE_SHARE = 0.25    # or that removed at least 75 % of what the best one removed
SECOND_TOP_FITS = 2
POLISH_EVALUATIONS = 8       # further evaluations of the best candidate, under its own floor
OWN_FLOORS = 3              # top candidates rescored under their own floors
MOST_REMOVED = 0.9          # a claim removes at least this share of the excess over the floor ...
DECISIVE = 10.0             # ... and beats every other candidate by this information criterion


class DiagnosisError(InputError):
    pass


@dataclass
class Ranked:
    """A candidate explanation with its best fit (or, if not fitted, its best screening
    point)."""
    candidate: Candidate
    z: np.ndarray
    error: float
    model: ModelSpec
    fitted: bool = False
    whitened: float = float("inf")   # RMS residual in floor units (~1: explained)
    reduction: float = 0.0
    confidence: float = 0.0
    floor: Floor | None = None       # its own floor, for the top candidates
    fit: Fit | None = None
    evidence: dict = field(default_factory=dict)

    def removed(self, baseline_whitened: float) -> float:
        """Share of the baseline's excess over the floor (in squared floor units) removed."""
        if baseline_whitened <= 1.0:
            return 0.0
        return float(np.clip((baseline_whitened ** 2 - self.whitened ** 2) / (baseline_whitened ** 2 - 1.0), 0.0, 1.0))

    @property
    def kind(self) -> str:
        return self.candidate.kind

    @property
    def name(self) -> str:
        return self.candidate.name

    @property
    def parameters(self) -> dict:
        return self.candidate.values(self.z)

    def as_dict(self) -> dict:
        return {"kind": self.kind, "name": self.name, "parameters": self.parameters, "error_after": self.error,
                "reduction": self.reduction, "confidence": self.confidence, "fitted": self.fitted,
                "whitened_error": self.whitened, "evidence": self.evidence}


@dataclass
class Diagnosis:
    record: str
    model: ModelSpec
    baseline_error: float
    noise_floor: float
    ranking: list[Ranked]
    missing_effects: list[str]
    recalibrate: list[str]
    unexplained: bool
    final_model: ModelSpec
    final_error: float
    baseline_whitened: float = float("nan")
    final_whitened: float = float("nan")
    steps: list[dict] = field(default_factory=list)
    simulations: int = 0
    wall_time: float = 0.0
    floor: Floor | None = None
    remaining: dict = field(default_factory=dict)
    intervals: dict = field(default_factory=dict)
    ambiguous: list = field(default_factory=list)
    structure: dict = field(default_factory=dict)

    def to_json(self) -> dict:
        return {
            "record": self.record, "metric": METRIC, "baseline_error": self.baseline_error,
            "ranking": [r.as_dict() for r in self.ranking],
            "verdict": {"missing_effects": self.missing_effects, "recalibrate": self.recalibrate,
                        "unexplained": self.unexplained},
            "model": self.model.describe(), "noise_floor": self.noise_floor,
            "baseline_whitened_error": self.baseline_whitened, "explained_below": EXPLAINED,
            "final_model": self.final_model.describe(), "final_error": self.final_error,
            "final_whitened_error": self.final_whitened,
            "final_parameters": {"effects": self.final_model.effects, "parameters": self.final_model.parameters},
            "steps": self.steps, "simulations": self.simulations, "wall_time": self.wall_time,
            "floor": {"band": self.noise_floor, "parts": self.floor.parts() if self.floor else {},
                      "allowance": {**DEFAULT_ALLOWANCE, **self.model.allowance}},
            "remaining": self.remaining, "intervals": self.intervals, "ambiguous": self.ambiguous,
            "remaining_structure": self.structure,
        }


# ----- candidates -----------------------------------------------------------------------
def candidates_for(model: ModelSpec, effects=None, parameters=DEFAULT_PARAMETERS) -> list[Candidate]:
    """Every effect the model lacks (``effects``: the names to consider, default the whole
    catalog as registered now) and the rig ``parameters``."""
    names = sorted(CATALOG) if effects is None else list(effects)
    out = []
    for name in names:
        effect = get_effect(name)
        if model.has_effect(name):
            continue
        if effect.kind == "measurement" and name != "sensor_runout":
            continue   # the measurement model only knows sensor runout
        out.append(effect_candidate(model, name))
    rig = model.load_rig()
    for key in parameters:
        rig.parameter(key)   # unknown key: a clear error now
        out.append(parameter_candidate(model, key))
    return out


# ----- screening ------------------------------------------------------------------------
def scan_points(candidate: Candidate) -> list[np.ndarray]:
    """The global scan (``Coordinate.scan_z``): the whole range of each coordinate, the
    others at their off values.  Candidates of several coordinates scan fewer magnitudes
    per coordinate (a multi-start for the fit), which keeps a diagnosis within minutes."""
    off = candidate.off_z()
    if candidate.size == 0:
        return [off]
    fractions = SCAN_FRACTIONS if candidate.size == 1 else SCAN_FRACTIONS[::2] if candidate.size == 2 \
        else SCAN_FRACTIONS[:1]
    points, i = [], 0
    for c in candidate.coordinates:
        scan = c.scan_z(fractions) if isinstance(c, LinearCoordinate) else c.scan_z()
        for probe in scan:
            z = off.copy()
            z[i:i + c.size] = probe
            points.append(z)
        i += c.size
    return points


def _predict(candidate: Candidate, off_residuals: np.ndarray, probes: list[tuple[np.ndarray, np.ndarray]]):
    """Predicted best z from the scan (residuals already whitened).  1-D: a quadratic per
    residual through the best scanned point and its two neighbours (the off point counts
    as scanned), minimised between those neighbours.  Otherwise a bounded linear
    least-squares step from the best scanned point."""
    lo, hi = candidate.bounds()
    off = candidate.off_z()
    if candidate.size == 1:
        points = sorted([(float(off[0]), off_residuals)] + [(float(z[0]), r) for z, r in probes], key=lambda p: p[0])
        zs = np.array([p[0] for p in points])
        rs = np.array([p[1] for p in points])
        best = int(np.argmin(np.sum(rs ** 2, axis=1)))
        a, b = max(0, min(best - 1, len(zs) - 3)), max(0, min(best - 1, len(zs) - 3)) + 3
        coefficients = np.polyfit(zs[a:b], rs[a:b], 2)                      # (3, n_residuals)
        grid = np.linspace(zs[a], zs[b - 1], 241)
        values = np.stack([grid ** 2, grid, np.ones_like(grid)], axis=1) @ coefficients
        return np.array([grid[int(np.argmin(np.sum(values ** 2, axis=1)))]])
    # linear model r = r_off + J (z - off), J by least squares over all probes (a probe on
    # either side of off averages out the curvature of that coordinate)
    steps = np.array([z - off for z, _ in probes])
    changes = np.array([r - off_residuals for _, r in probes])
    jacobian = np.linalg.lstsq(steps, changes, rcond=None)[0].T
    solution = lsq_linear(jacobian, -off_residuals, bounds=(lo - off, hi - off))
    return off + solution.x


@dataclass
class Screened:
    """A candidate's evaluated points (z, metric error, score = whitened error) and its fit."""
    candidate: Candidate
    points: list = field(default_factory=list)
    fit: Fit | None = None

    def best(self) -> tuple[np.ndarray, float, float]:
        """(z, metric error, score) of the lowest score seen."""
        options = list(self.points)
        if self.fit is not None:
            options.append((self.fit.z, self.fit.error, self.fit.score))
        return min(options, key=lambda p: p[2])


def screen(candidates: list[Candidate], evaluator: Evaluator, base_eval, threads: ThreadPoolExecutor) -> list[Screened]:
    physical = [c for c in candidates if not c.measurement_only]
    measured = [c for c in candidates if c.measurement_only]
    waves = {id(c): [(z, evaluator.submit(c.model(z))) for z in scan_points(c)] for c in physical}
    runout_fits = {id(c): threads.submit(fit_candidate, c, evaluator, None, 10) for c in measured}
    base_objective = evaluator.objective(base_eval)
    out, predictions = [], {}
    for c in physical:
        evaluations = [(z, f.result()) for z, f in waves[id(c)]]
        screened = Screened(c, [(z, e.error, evaluator.score(e)) for z, e in evaluations])
        if c.size > 0 and all(e.failed is None for _, e in evaluations):
            z_star = _predict(c, base_objective, [(z, evaluator.objective(e)) for z, e in evaluations])
            predictions[id(c)] = (z_star, evaluator.submit(c.model(z_star)))
        out.append(screened)
    for screened in out:
        if id(screened.candidate) in predictions:
            z_star, future = predictions[id(screened.candidate)]
            evaluation = future.result()
            screened.points.append((z_star, evaluation.error, evaluator.score(evaluation)))
    for c in measured:
        out.append(Screened(c, [], runout_fits[id(c)].result()))
    return out


# ----- ranking and fits -----------------------------------------------------------------
def _fit_top(screened: list[Screened], evaluator: Evaluator, baseline: float, top: int,
             threads: ThreadPoolExecutor) -> list[Screened]:
    """Fit the best ``top`` screened candidates in full (side by side) where they are
    competitive: a candidate far worse than the best after screening cannot win a fit.
    ``baseline``: the unchanged model's score."""
    order = sorted(screened, key=lambda s: s.best()[2])
    best_score = order[0].best()[2] if order else baseline
    jobs = {}
    for s in order[:top]:
        z, _, score = s.best()
        competitive = score - best_score <= COMPETITIVE_SHARE * (baseline - best_score) or \
            score <= COMPETITIVE * best_score
        if s.fit is None and s.candidate.size > 0 and score < baseline and competitive:
            max_nfev = 6 if s.candidate.size <= 2 else 4
            jobs[id(s)] = threads.submit(fit_candidate, s.candidate, evaluator, z, max_nfev)
    for s in screened:
        if id(s) in jobs:
            s.fit = jobs[id(s)].result()
    return screened


def _ranked(screened: list[Screened], evaluator: Evaluator, floor: Floor) -> list[Ranked]:
    """Ranked explanations, best (lowest whitened error under ``floor``) first."""
    ranked = []
    for s in screened:
        z, error, _ = s.best()
        model = s.candidate.model(z)
        evaluation = evaluator.evaluate(model)
        fitted = s.fit is not None or s.candidate.size == 0
        ranked.append(Ranked(s.candidate, np.asarray(z, float), error, model, fitted,
                             whitened=floor.whitened(evaluation.residuals)))
    ranked.sort(key=lambda r: (r.whitened, r.error))
    return ranked


def _rescore_with_own_floor(ranked: list[Ranked], evaluator: Evaluator, count: int = OWN_FLOORS) -> None:
    """The top candidates' whitened errors under their own floors (a whirling rotor is less
    predictable, and measured differently, than one at rest); their floor runs go to the
    pool side by side."""
    top = ranked[:count]
    for r in top:      # submit every floor run first, then wait
        for name, variant in VARIANTS.items():
            evaluator.submit(r.model, variant=variant)
    for r in top:
        r.floor = evaluator.floor_of(r.model)
        r.whitened = r.floor.whitened(evaluator.evaluate(r.model).residuals)
    ranked.sort(key=lambda r: (r.whitened, r.error))


def _score(ranked: list[Ranked], baseline: float, baseline_whitened: float, explained: bool) -> None:
    """reduction = 1 - error/baseline; confidence = (share of the excess over the floor
    removed) x (how clearly this candidate beats the best other one), both in floor units."""
    for r in ranked:
        r.reduction = 1.0 - r.error / baseline if baseline > 0 else 0.0
        if explained or baseline_whitened <= 1.0:
            r.confidence = 0.0
            continue
        others = [o.whitened for o in ranked if o is not r]
        runner_up = min(others) if others else baseline_whitened
        excess, other_excess = max(r.whitened ** 2 - 1.0, 0.0), max(runner_up ** 2 - 1.0, 1e-12)
        r.confidence = float(r.removed(baseline_whitened) * np.clip(1.0 - excess / other_excess, 0.0, 1.0))


def _evidence(ranked: list[Ranked], best: Ranked, count: float, baseline_whitened: float) -> None:
    """Each candidate's information criterion (floor.information_criterion, with the best
    candidate's effective residual count) and its difference to the best one's."""
    best_ic = information_criterion(count, best.whitened, best.candidate.size)
    base_ic = information_criterion(count, baseline_whitened, 0)
    for r in ranked:
        r.evidence = {"information_criterion": information_criterion(count, r.whitened, r.candidate.size) - base_ic,
                      "behind_best": information_criterion(count, r.whitened, r.candidate.size) - best_ic,
                      "excess_removed": r.removed(baseline_whitened),
                      "own_floor": r.floor is not None}


def _round(base: ModelSpec, evaluator: Evaluator, candidates, top, threads, log, floor) -> list[Ranked]:
    base_eval = evaluator.evaluate(base, keep=True)
    started = time.perf_counter()
    screened = screen(candidates, evaluator, base_eval, threads)
    log(f"scanned {len(candidates)} candidates in {time.perf_counter() - started:.0f} s")
    if top > 0:
        started = time.perf_counter()
        _fit_top(screened, evaluator, evaluator.score(base_eval), top, threads)
        log(f"fitted the best {top} in {time.perf_counter() - started:.0f} s")
    ranked = _ranked(screened, evaluator, floor)
    if top > 0:
        _rescore_with_own_floor(ranked, evaluator)
    return ranked


def diagnose(record: DropRecord, model: ModelSpec | None = None, effects=None, parameters=DEFAULT_PARAMETERS,
             workers: int | None = None, progress: bool = False, top: int = TOP_FITS,
             window: float = DEFAULT_WINDOW, log=None, evaluator: Evaluator | None = None) -> Diagnosis:
    """Diagnose ``record`` against ``model`` (default: the rig's baseline model).
    ``effects``: effect names to consider (default: every registered effect);
    ``parameters``: rig keys to consider; ``log``: a function receiving progress lines;
    ``evaluator``: share simulations with a later calibration of the same record."""
    started = time.perf_counter()
    model = model or default_model(record)
    log = log or (lambda text: None)
    bar = None
    if progress and (evaluator is None or evaluator.progress is None):
        from tqdm import tqdm
        bar = tqdm(total=0, unit="sim", desc="diagnosis", leave=False)
    if evaluator is None:
        evaluator = Evaluator(record, window=window, progress=bar, workers=workers)
    elif bar is not None:
        evaluator.progress = bar
    threads = ThreadPoolExecutor(1 if evaluator.inline else max(1, top))
    try:
        return _diagnose(record, model, effects, parameters, evaluator, top, threads, log, started)
    finally:
        threads.shutdown(wait=True)
        if bar is not None:
            bar.close()
            evaluator.progress = None


def _diagnose(record, model, effects, parameters, evaluator, top, threads, log, started) -> Diagnosis:
    base_eval = evaluator.evaluate(model, keep=True)
    if base_eval.failed:
        raise DiagnosisError(f"{record.path or record.name}: the model cannot simulate this record ({base_eval.failed})")
    baseline = base_eval.error
    floor = evaluator.use_floor_of(model)
    base_whitened = floor.whitened(base_eval.residuals)
    log(f"baseline error {baseline:.4g} ({base_whitened:.3g} floor units, "
        f"{floor.noise_stds(base_eval.residuals):.3g} noise stds; floor {floor.band():.3g})")
    candidates = candidates_for(model, effects, parameters)
    explained_already = base_whitened <= EXPLAINED
    # a model that already explains the record has nothing to rank: skip the screening
    ranked = [] if explained_already else _round(model, evaluator, candidates, top, threads, log, floor)
    steps = [{"base": model.describe(), "base_error": baseline, "base_whitened": base_whitened,
              "best": ranked[0].as_dict() if ranked else None}]
    accepted, final = [], None
    if not explained_already and ranked:
        first = ranked[0]
        if first.candidate.size:
            _polish(first, evaluator, log)
        accepted, final = [first], first
        log(f"best single explanation: {first.name} -> error {first.error:.4g} ({first.whitened:.3g} floor units)")
        if EXPLAINED < first.whitened < PARTIAL_GAIN * base_whitened:
            second = _second_round(first, evaluator, effects, parameters, threads, log, steps)
            if second is not None and second.whitened < SECOND_GAIN * first.whitened:
                joint = _joint_refit(model, first, second, evaluator, log, steps)
                if joint.whitened < first.whitened:
                    accepted, final = [first, second], joint
        ranked.sort(key=lambda r: (r.whitened, r.error))
    explained = final is not None and final.whitened <= EXPLAINED
    _score(ranked, baseline, base_whitened, explained_already)
    decisive = True
    if final is not None:
        count = final.floor.effective_count(evaluator.evaluate(final.model).residuals) if final.floor else \
            floor.effective_count(base_eval.residuals)
        _evidence(ranked, final, count, base_whitened)
        decisive = _decisive(ranked, accepted, final, base_whitened, count)
    claimed = accepted if explained and decisive else []
    final_model = final.model if claimed else model
    final_floor = final.floor if claimed and final.floor is not None else floor
    final_eval = evaluator.evaluate(final_model)
    intervals = _intervals(final, evaluator) if claimed else {}
    return Diagnosis(
        record=record.name, model=model, baseline_error=baseline, noise_floor=floor.band(), ranking=ranked,
        missing_effects=[r.name for r in claimed if r.kind == "effect"],
        recalibrate=[r.name for r in claimed if r.kind == "parameter"], unexplained=not claimed and not explained_already,
        final_model=final_model, final_error=final_eval.error, baseline_whitened=base_whitened,
        final_whitened=final_floor.whitened(final_eval.residuals), steps=steps, simulations=evaluator.simulations,
        wall_time=time.perf_counter() - started, floor=floor, remaining=final_floor.remaining(final_eval.residuals),
        intervals=intervals, ambiguous=[] if decisive else [r.name for r in ranked[:2]],
        structure=final_floor.structure(final_eval.residuals, residual_groups(final_floor.blocks)))


def _decisive(ranked: list[Ranked], accepted: list[Ranked], final: Ranked, base_whitened: float,
              count: float) -> bool:
    """True when the accepted explanation removes most of the excess over the floor
    (MOST_REMOVED) and no other single candidate comes within DECISIVE of its information
    criterion (a BIC difference of 10: 'very strong' on the Kass-Raftery scale)."""
    if final.removed(base_whitened) < MOST_REMOVED:
        return False
    names = {r.name for r in accepted}
    rivals = [r for r in ranked if r.name not in names]
    if not rivals:
        return True
    final_ic = information_criterion(count, final.whitened, final.candidate.size)
    rival_ic = min(information_criterion(count, r.whitened, r.candidate.size) for r in rivals)
    return rival_ic - final_ic >= DECISIVE


def _polish(best: Ranked, evaluator, log) -> None:
    """Continue the best candidate's fit weighted by its own floor (screening fits stop
    early and weigh by the baseline's floor), then take the floor at the new point."""
    weights = best.floor or evaluator.floor_of(best.model)
    fit = fit_candidate(best.candidate, evaluator, best.z, max_nfev=POLISH_EVALUATIONS, weights=weights)
    floor = evaluator.floor_of(fit.model)
    whitened = floor.whitened(evaluator.evaluate(fit.model).residuals)
    if whitened < best.whitened:
        best.z, best.error, best.model, best.whitened, best.fitted, best.floor = \
            fit.z, fit.error, fit.model, whitened, True, floor
    best.fit = fit if best.fit is None or whitened <= best.whitened else best.fit
    log(f"polished {best.name} -> error {best.error:.4g} ({best.whitened:.3g} floor units)")


def _second_round(first, evaluator, effects, parameters, threads, log, steps):
    others = [c for c in candidates_for(first.model, effects, parameters) if c.name != first.name]
    floor = first.floor or evaluator.floor_of(first.model)
    ranked = _round(first.model, evaluator, others, SECOND_TOP_FITS, threads, log, floor)
    second = ranked[0] if ranked else None
    steps.append({"base": first.model.describe(), "base_error": first.error, "base_whitened": first.whitened,
                  "best": second.as_dict() if second else None})
    return second


def _joint_refit(model, first, second, evaluator, log, steps) -> Ranked:
    """Both candidates refitted together from their fitted values, weighted by the second
    round's floor; returned as one Ranked with its own floor."""
    joint = joint_candidate(model, [first.candidate, second.candidate])
    weights = second.floor or evaluator.floor_of(second.model)
    fit = fit_candidate(joint, evaluator, np.concatenate([first.z, second.z]), max_nfev=6, weights=weights)
    floor = evaluator.floor_of(fit.model)
    whitened = floor.whitened(evaluator.evaluate(fit.model).residuals)
    log(f"joint refit {joint.name} -> error {fit.error:.4g} ({whitened:.3g} floor units)")
    steps.append({"joint": joint.name, "parameters": joint.values(fit.z), "error": fit.error, "whitened": whitened})
    result = Ranked(joint, fit.z, fit.error, fit.model, True, whitened=whitened)
    result.floor, result.fit = floor, fit
    return result


def _intervals(final: Ranked, evaluator) -> dict:
    """95 % intervals of the claimed parameters (calibrate.parameter_intervals) under the
    final model's floor."""
    weights = final.floor or evaluator.floor_of(final.model)
    return parameter_intervals(final.candidate, final.z, evaluator, weights)


def summary_lines(diagnosis: Diagnosis, rows: int = 6) -> list[str]:
    """A short human-readable table of the diagnosis."""
    lines = [f"baseline error {diagnosis.baseline_error:.4g} ({diagnosis.baseline_whitened:.3g} floor units; "
             f"a correct model: ~1, explained at <= {EXPLAINED}; floor {diagnosis.noise_floor:.3g})",
             f"{'rank':>4}  {'kind':<9} {'name':<24} {'error':>9} {'floor':>7} {'reduction':>9} {'conf.':>6}  parameters"]
    for i, r in enumerate(diagnosis.ranking[:rows], 1):
        params = ", ".join(f"{k}={v:.4g}" for k, v in r.parameters.items())
        lines.append(f"{i:>4}  {r.kind:<9} {r.name:<24} {r.error:>9.4g} {r.whitened:>7.3g} {r.reduction:>9.1%} "
                     f"{r.confidence:>6.2f}  "
                     f"{params}{'' if r.fitted else '  (screened)'}")
    verdict = ("nothing missing: the model explains the record to within the floor"
               if not (diagnosis.missing_effects or diagnosis.recalibrate or diagnosis.unexplained) else
               "unexplained: no known effect or parameter brings the error down to the floor, or none clearly "
               "better than the others"
               if diagnosis.unexplained else
               "missing: " + ", ".join(diagnosis.missing_effects or ["-"]) +
               "; recalibrate: " + ", ".join(diagnosis.recalibrate or ["-"]))
    for name, values in diagnosis.intervals.items():
        lines.append(f"95 % intervals, {name}: " + ", ".join(f"{k} {lo:.4g} .. {hi:.4g}" for k, (lo, hi) in values.items()))
    if diagnosis.ambiguous:
        lines.append("ambiguous: " + " and ".join(diagnosis.ambiguous) + " explain the record about equally well")
    lines.append(f"verdict: {verdict}  ({diagnosis.simulations} simulations, {diagnosis.wall_time:.0f} s)")
    return lines
