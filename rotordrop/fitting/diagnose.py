"""Diagnosis: name what a model lacks to explain a drop record (docs/diagnosis.md; the
API behind ``rotordrop diagnose``).

    from rotordrop.fitting.diagnose import diagnose
    result = diagnose(record, model)        # model default: the rig's baseline
    result.to_json()                        # the CLI contract's JSON

Reasoning uses the record's samples only (never its notes).  The candidates are every
catalog effect the model lacks (user-registered effects included) and a set of rig
parameters that may be mis-set.  The method, in order:

1. Noise: re-measure the model's own simulation with the record's noise (estimated from
   its samples) and compare with the noise-free simulation: per residual, the variance
   that noise alone gives (``fitting.noise.NoiseModel``).  The *whitened* error (residual RMS
   in noise stds) is ~1 for a correct model whatever the record; fits minimise it
   (weighted least squares) and verdicts are taken on it.
2. Screening (cheap sensitivities): each 1-parameter candidate is simulated at two probe
   values; a per-residual quadratic through those and the unchanged model predicts its
   best value.  Several-parameter candidates get one probe per coordinate and a bounded
   linear least-squares prediction.  Each prediction is simulated; a candidate's score is
   the best whitened error seen.  Measurement effects (sensor_runout) are fitted in full
   here: re-measuring an existing simulation costs no co-simulation.
3. Fits: the best ``top`` competitive candidates are fitted by bounded least squares
   from their best screening point (``fitting.calibrate.fit_candidate``), side by side.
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
from tqdm import tqdm

from ..analysis.compare import default_model
from ..analysis.residuals import METRIC
from ..analysis.severity import DEFAULT_WINDOW
from ..effects import CATALOG, get_effect
from ..errors import InputError
from ..model_file import ModelSpec
from ..records import DropRecord
from ..workers.pool import InlineExecutor
from .calibrate import Candidate, Fit, effect_candidate, fit_candidate, joint_candidate, parameter_candidate
from .coordinates import PolarCoordinate
from .evaluator import Evaluator
from .noise import NoiseModel, noise_model

DEFAULT_PARAMETERS = ("contact_stiffness", "contact_damping", "clearance", "mount_stiffness", "inner_mass",
                      "amb_stiffness")
EXPLAINED = 2.5             # whitened error (residual RMS in noise stds, ~1 for a correct
                            # model) at or below which the record is explained
PARTIAL_GAIN = 0.6          # a first candidate must bring the whitened error below this x the
                            # baseline's before a second one is searched on top of it
SECOND_GAIN = 0.7           # ... and a second one below this x the first one's
TOP_FITS = 3                # candidates fitted in full after screening ...
COMPETITIVE = 2.0           # ... those whose screening score is within this x the best one's
COMPETITIVE_SHARE = 0.25    # or that removed at least 75 % of what the best one removed
SECOND_TOP_FITS = 2
POLISH_EVALUATIONS = 8       # further evaluations for a best candidate not yet explaining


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
    whitened: float = float("inf")   # RMS residual in noise stds (~1: explained)
    reduction: float = 0.0
    confidence: float = 0.0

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
                "whitened_error": self.whitened}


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
        }


# ----- candidates -----------------------------------------------------------------------
def candidates_for(model: ModelSpec, effects=None, parameters=DEFAULT_PARAMETERS) -> list[Candidate]:
    """Every effect the model lacks (``effects``: the names to consider, default the whole
    catalog as registered now) and the rig ``parameters``."""
    names = sorted(CATALOG) if effects is None else list(effects)
    out = []
    for name in names:
        get_effect(name)   # an unknown name: a clear error now
        if model.has_effect(name):
            continue
        out.append(effect_candidate(model, name))
    rig = model.load_rig()
    for key in parameters:
        rig.parameter(key)   # unknown key: a clear error now
        out.append(parameter_candidate(model, key))
    return out


# ----- screening ------------------------------------------------------------------------
def _probe_points(candidate: Candidate) -> list[np.ndarray]:
    """Screening points: two per 1-D candidate; otherwise one per coordinate (two for a
    magnitude-angle pair), the other coordinates at their off values."""
    off = candidate.off_z()
    if candidate.size == 0:
        return [off]
    if candidate.size == 1:
        return [np.array(z, float) for z in candidate.coordinates[0].probe_z()]
    points, i = [], 0
    for c in candidate.coordinates:
        # a magnitude-angle pair: a coarse scan of the angle (4 quadrants at the typical
        # magnitude), because the residual is multimodal in the angle
        scan = [[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]]
        for probe in (scan if isinstance(c, PolarCoordinate) else [c.single_probe()]):
            z = off.copy()
            z[i:i + c.size] = probe
            points.append(z)
        i += c.size
    return points


def _predict(candidate: Candidate, off_residuals: np.ndarray, probes: list[tuple[np.ndarray, np.ndarray]]):
    """Predicted best z from the probes (residuals already whitened): a quadratic per
    residual in 1-D, a bounded linear least-squares step otherwise."""
    lo, hi = candidate.bounds()
    off = candidate.off_z()
    if candidate.size == 1:
        zs = np.array([off[0]] + [p[0][0] for p in probes])
        rs = np.array([off_residuals] + [p[1] for p in probes])
        coefficients = np.polyfit(zs, rs, 2)                      # (3, n_residuals)
        grid = np.linspace(lo[0], hi[0], 241)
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
    waves = {id(c): [(z, evaluator.submit(c.model(z))) for z in _probe_points(c)] for c in physical}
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


def _ranked(screened: list[Screened], evaluator: Evaluator, noise: NoiseModel) -> list[Ranked]:
    """Ranked explanations, best (lowest whitened error) first."""
    ranked = []
    for s in screened:
        z, error, _ = s.best()
        model = s.candidate.model(z)
        evaluation = evaluator.evaluate(model)
        fitted = s.fit is not None or s.candidate.size == 0
        ranked.append(Ranked(s.candidate, np.asarray(z, float), error, model, fitted,
                             whitened=noise.whitened(evaluation.residuals)))
    ranked.sort(key=lambda r: (r.whitened, r.error))
    return ranked


def _rescore_with_own_noise(ranked: list[Ranked], evaluator: Evaluator, record, count: int = 3) -> None:
    """The top candidates' whitened errors with their own noise models (a model that whirls
    is measured differently from one that rests)."""
    for r in ranked[:count]:
        result = evaluator.kept_result(r.model)
        if result is not None:
            own = noise_model(record, replace(result, model=r.model), evaluator.window, evaluator.rig)
            r.whitened = own.whitened(evaluator.evaluate(r.model).residuals)
    ranked.sort(key=lambda r: (r.whitened, r.error))


def _score(ranked: list[Ranked], baseline: float, baseline_whitened: float, explained: bool) -> None:
    """reduction = 1 - error/baseline; confidence = (share of the excess over noise removed)
    x (how clearly this candidate beats the best other one), both in whitened units."""
    for r in ranked:
        r.reduction = 1.0 - r.error / baseline if baseline > 0 else 0.0
        if explained or baseline_whitened <= 1.0:
            r.confidence = 0.0
            continue
        removed = np.clip((baseline_whitened - r.whitened) / (baseline_whitened - 1.0), 0.0, 1.0)
        others = [o.whitened for o in ranked if o is not r]
        runner_up = min(others) if others else baseline_whitened
        excess, other_excess = max(r.whitened - 1.0, 0.0), max(runner_up - 1.0, 1e-12)
        r.confidence = float(removed * np.clip(1.0 - excess / other_excess, 0.0, 1.0))


def _round(base: ModelSpec, evaluator: Evaluator, candidates, top, threads, log, noise) -> list[Ranked]:
    base_eval = evaluator.evaluate(base, keep=True)
    started = time.perf_counter()
    screened = screen(candidates, evaluator, base_eval, threads)
    log(f"screened {len(candidates)} candidates in {time.perf_counter() - started:.0f} s")
    if top > 0:
        started = time.perf_counter()
        _fit_top(screened, evaluator, evaluator.score(base_eval), top, threads)
        log(f"fitted the best {top} in {time.perf_counter() - started:.0f} s")
    ranked = _ranked(screened, evaluator, noise)
    if top > 0:
        _rescore_with_own_noise(ranked, evaluator, evaluator.record)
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
        bar = tqdm(total=0, unit="sim", desc="diagnosis", leave=False)
    if evaluator is None:
        evaluator = Evaluator(record, window=window, progress=bar, workers=workers)
    elif bar is not None:
        evaluator.progress = bar
    inline = isinstance(evaluator.pool, InlineExecutor)
    threads = ThreadPoolExecutor(1 if inline else max(1, top))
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
    noise = evaluator.use_noise_of(model)
    base_whitened = noise.whitened(base_eval.residuals)
    log(f"baseline error {baseline:.4g} ({base_whitened:.3g} noise stds; noise floor {noise.floor:.3g})")
    candidates = candidates_for(model, effects, parameters)
    explained_already = base_whitened <= EXPLAINED
    # a model that already explains the record has nothing to rank: skip the screening
    ranked = [] if explained_already else _round(model, evaluator, candidates, top, threads, log, noise)
    steps = [{"base": model.describe(), "base_error": baseline, "base_whitened": base_whitened,
              "best": ranked[0].as_dict() if ranked else None}]
    accepted, final_model, final_error, final_whitened = [], model, baseline, base_whitened
    if not explained_already and ranked:
        first = ranked[0]
        if first.whitened > EXPLAINED and first.candidate.size:
            _polish(first, evaluator, record, log)
        accepted, final_model, final_error, final_whitened = [first], first.model, first.error, first.whitened
        log(f"best single explanation: {first.name} -> error {first.error:.4g} ({first.whitened:.3g} noise stds)")
        if EXPLAINED < first.whitened < PARTIAL_GAIN * base_whitened:
            second = _second_round(first, evaluator, effects, parameters, threads, log, noise, steps)
            if second is not None and second.whitened < SECOND_GAIN * first.whitened:
                accepted = [first, second]
                final_model, final_error, final_whitened = _joint_refit(model, first, second, evaluator, record,
                                                                        log, steps)
    explained = final_whitened <= EXPLAINED
    _score(ranked, baseline, base_whitened, explained_already)
    claimed = accepted if explained else []
    return Diagnosis(
        record=record.name, model=model, baseline_error=baseline, noise_floor=noise.floor, ranking=ranked,
        missing_effects=[r.name for r in claimed if r.kind == "effect"],
        recalibrate=[r.name for r in claimed if r.kind == "parameter"], unexplained=not explained,
        final_model=final_model if claimed else model, final_error=final_error if claimed else baseline,
        baseline_whitened=base_whitened, final_whitened=final_whitened if claimed else base_whitened,
        steps=steps, simulations=evaluator.simulations, wall_time=time.perf_counter() - started)


def _polish(best: Ranked, evaluator, record, log) -> None:
    """Continue the best candidate's fit (screening fits stop early to save simulations)
    before judging whether it explains the record."""
    fit = fit_candidate(best.candidate, evaluator, best.z, max_nfev=POLISH_EVALUATIONS)
    result = evaluator.result_of(fit.model)
    own = noise_model(record, replace(result, model=fit.model), evaluator.window, evaluator.rig)
    whitened = own.whitened(evaluator.evaluate(fit.model).residuals)
    if whitened < best.whitened:
        best.z, best.error, best.model, best.whitened, best.fitted = fit.z, fit.error, fit.model, whitened, True
    log(f"polished {best.name} -> error {best.error:.4g} ({best.whitened:.3g} noise stds)")


def _second_round(first, evaluator, effects, parameters, threads, log, noise, steps):
    others = [c for c in candidates_for(first.model, effects, parameters) if c.name != first.name]
    ranked = _round(first.model, evaluator, others, SECOND_TOP_FITS, threads, log, noise)
    second = ranked[0] if ranked else None
    steps.append({"base": first.model.describe(), "base_error": first.error, "base_whitened": first.whitened,
                  "best": second.as_dict() if second else None})
    return second


def _joint_refit(model, first, second, evaluator, record, log, steps):
    joint = joint_candidate(model, [first.candidate, second.candidate])
    fit = fit_candidate(joint, evaluator, np.concatenate([first.z, second.z]), max_nfev=6)
    best_model, best_error = (fit.model, fit.error) if fit.error <= second.error else (second.model, second.error)
    result = evaluator.result_of(best_model)
    own = noise_model(record, replace(result, model=best_model), evaluator.window, evaluator.rig)
    whitened = own.whitened(evaluator.evaluate(best_model).residuals)
    log(f"joint refit {joint.name} -> error {best_error:.4g} ({whitened:.3g} noise stds)")
    steps.append({"joint": joint.name, "parameters": joint.values(fit.z), "error": fit.error, "whitened": whitened})
    return best_model, best_error, whitened


def summary_lines(diagnosis: Diagnosis, rows: int = 6) -> list[str]:
    """A short human-readable table of the diagnosis."""
    lines = [f"baseline error {diagnosis.baseline_error:.4g} ({diagnosis.baseline_whitened:.3g} noise stds; "
             f"a correct model: ~1, explained at <= {EXPLAINED})",
             f"{'rank':>4}  {'kind':<9} {'name':<24} {'error':>9} {'noise':>7} {'reduction':>9} {'conf.':>6}  parameters"]
    for i, r in enumerate(diagnosis.ranking[:rows], 1):
        params = ", ".join(f"{k}={v:.4g}" for k, v in r.parameters.items())
        lines.append(f"{i:>4}  {r.kind:<9} {r.name:<24} {r.error:>9.4g} {r.whitened:>7.3g} {r.reduction:>9.1%} "
                     f"{r.confidence:>6.2f}  "
                     f"{params}{'' if r.fitted else '  (screened)'}")
    verdict = ("nothing missing: the model explains the record to within noise"
               if not (diagnosis.missing_effects or diagnosis.recalibrate or diagnosis.unexplained) else
               "unexplained: no known effect or parameter brings the error to the noise floor"
               if diagnosis.unexplained else
               "missing: " + ", ".join(diagnosis.missing_effects or ["-"]) +
               "; recalibrate: " + ", ".join(diagnosis.recalibrate or ["-"]))
    lines.append(f"verdict: {verdict}  ({diagnosis.simulations} simulations, {diagnosis.wall_time:.0f} s)")
    return lines
