"""Diagnosis: name what a model lacks to explain a drop record (docs/diagnosis.md; the
API behind ``rotordrop diagnose``).

    from rotordrop.fitting.diagnose import diagnose
    result = diagnose(record, model)        # model default: the rig's baseline
    result.to_json()                        # the CLI contract's JSON

Reasoning uses the record's samples only (never its notes).  The candidates are every
catalog effect the model lacks (user-registered effects included) and a set of rig
parameters that may be mis-set.  The method, in order:

1. The floor (``fitting.floor``): what a correct model would still leave, per residual:
   noise, numerical error (the evaluations run at EVALUATION_MAX_STEP; a rerun at the
   drop's bound and a tighter tolerance), the drop's predictability (a twin nudged far
   below anything measurable) and a stated model-form allowance.  The *whitened* error
   (residual RMS in floor units, ~1 for a correct model) is what fits and verdicts use.
2. Global scan (``fitting.scan``): every candidate over its whole range, then a local
   prediction from the scan.
3. Fits: the best ``top`` competitive candidates are fitted by bounded least squares from
   their best scan point (``fitting.calibrate.fit_candidate``), side by side; the top three
   are rescored under their own floors and the best is polished under its own.
4. Verdict: explained when the whitened error is <= EXPLAINED.  A claim also needs most of
   the excess removed and no rival within DECISIVE of its information criterion; a second
   candidate is searched on top of a first that removed a good part of the excess, and both
   are refitted jointly.  Otherwise ``unexplained`` is true and nothing is claimed.
5. 95 % intervals of the claimed parameters (``fitting.uncertainty``).
"""
from __future__ import annotations

import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np
from tqdm import tqdm

from ..analysis.compare import default_model
from ..analysis.residuals import METRIC, residual_groups
from ..analysis.severity import DEFAULT_WINDOW
from ..effects import CATALOG, get_effect
from ..errors import InputError
from ..model_file import DEFAULT_ALLOWANCE, ModelSpec
from ..records import DropRecord
from .calibrate import Candidate, Fit, effect_candidate, fit_candidate, joint_candidate, parameter_candidate
from .evaluator import EVALUATION_MAX_STEP, Evaluator
from .floor import VARIANTS, Floor, information_criterion
from .scan import Screened, screen
from .uncertainty import parameter_intervals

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
BRANCH = 1.25               # a runner-up this close to the first-round winner gets its own second round
POLISH_EVALUATIONS = 8       # further evaluations of the best candidate, under its own floor
POLISH_REACH = 4.0           # ... polished before a second round only within this x EXPLAINED:
                             # a polish gained at most 1.6 x on the development records, so a
                             # winner further off can only be a second round's base, and the
                             # joint refit refines it there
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
    at_bound: list = field(default_factory=list)     # fitted parameters pinned at a bound: not claimed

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
            "at_bound": self.at_bound,
            "remaining_structure": self.structure,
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
        z, _, _ = s.best()
        model = s.candidate.model(z)
        evaluation = evaluator.evaluate(model)       # the master's defaults, also for a scan point
        fitted = s.fit is not None or s.candidate.size == 0
        ranked.append(Ranked(s.candidate, np.asarray(z, float), evaluation.error, model, fitted,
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
             window: float = DEFAULT_WINDOW, log=None, evaluator: Evaluator | None = None,
             fmu_paths: dict | None = None) -> Diagnosis:
    """Diagnose ``record`` against ``model`` (default: the rig's baseline model).
    ``effects``: effect names to consider (default: every registered effect);
    ``parameters``: rig keys to consider; ``log``: a function receiving progress lines;
    ``evaluator``: share simulations with a later calibration of the same record;
    ``fmu_paths``: {FMU kind: file} of a new evaluator's simulations (Evaluator)."""
    started = time.perf_counter()
    model = model or default_model(record)
    log = log or (lambda text: None)
    new_bar = progress and (evaluator is None or evaluator.progress is None)
    bar = tqdm(total=0, unit="sim", desc="diagnosis", leave=False) if new_bar else None
    evaluator = evaluator or Evaluator(record, window=window, workers=workers, fmu_paths=fmu_paths,
                                       max_step=EVALUATION_MAX_STEP)
    if bar is not None:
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
        # a winner far off the floor that a pair search will build on is refined by the
        # joint refit there; it is polished only if no pair is accepted
        deferred = POLISH_REACH * EXPLAINED < first.whitened < PARTIAL_GAIN * base_whitened
        if first.candidate.size and not deferred:
            _polish(first, evaluator, log)
        accepted, final = [first], first
        log(f"best single explanation: {first.name} -> error {first.error:.4g} ({first.whitened:.3g} floor units)")
        if EXPLAINED < first.whitened < PARTIAL_GAIN * base_whitened:
            pair = _best_pair(model, ranked, base_whitened, evaluator, effects, parameters, threads, log, steps)
            if pair is not None:
                accepted, final = pair
            elif first.candidate.size and deferred:
                _polish(first, evaluator, log)      # the single explanation stands: finish its fit
        ranked.sort(key=lambda r: (r.whitened, r.error))
    explained = final is not None and final.whitened <= EXPLAINED
    _score(ranked, baseline, base_whitened, explained_already)
    decisive = True
    if final is not None:
        count = final.floor.effective_count(evaluator.evaluate(final.model).residuals) if final.floor else \
            floor.effective_count(base_eval.residuals)
        _evidence(ranked, final, count, base_whitened)
        decisive = _decisive(ranked, accepted, final, base_whitened, count)
    # a parameter pinned at a bound of its plausible range has not been fitted: the record
    # asks for more than the effect can give, so it imitates physics that is not there
    pinned = final.candidate.pinned(final.z) if final is not None and explained else []
    if pinned:
        log(f"not claimed: {', '.join(pinned)} at the bound of its range")
    claimed = accepted if explained and decisive and not pinned else []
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
        intervals=intervals, ambiguous=[] if decisive else [r.name for r in ranked[:2]], at_bound=pinned,
        structure=final_floor.structure(final_eval.residuals, residual_groups(final_floor.blocks)))


def _decisive(ranked: list[Ranked], accepted: list[Ranked], final: Ranked, base_whitened: float,
              count: float) -> bool:
    """True when the accepted explanation removes most of the excess over the floor
    (MOST_REMOVED) and no other single candidate comes within DECISIVE of its information
    criterion (a BIC difference of 10: 'very strong' on the Kass-Raftery scale)."""
    if final.removed(base_whitened) < MOST_REMOVED:
        return False
    final_ic = information_criterion(count, final.whitened, final.candidate.size)
    if len(accepted) > 1:     # the second explanation must earn its parameters too
        first = accepted[0]
        if information_criterion(count, first.whitened, first.candidate.size) - final_ic < DECISIVE:
            return False
    names = {r.name for r in accepted}
    rivals = [r for r in ranked if r.name not in names]
    if not rivals:
        return True
    rival_ic = min(information_criterion(count, r.whitened, r.candidate.size) for r in rivals)
    return rival_ic - final_ic >= DECISIVE


def _polish(best: Ranked, evaluator, log) -> None:
    """Continue the best candidate's (or pair's) fit weighted by its own floor (screening
    fits stop early and weigh by the baseline's floor), then take the floor at the new
    point."""
    weights = best.floor or evaluator.floor_of(best.model)
    fit = fit_candidate(best.candidate, evaluator, best.z, max_nfev=POLISH_EVALUATIONS, weights=weights)
    floor = evaluator.floor_of(fit.model)
    whitened = floor.whitened(evaluator.evaluate(fit.model).residuals)
    if whitened < best.whitened:
        best.z, best.error, best.model, best.whitened, best.fitted, best.floor = \
            fit.z, fit.error, fit.model, whitened, True, floor
    best.fit = fit if best.fit is None or whitened <= best.whitened else best.fit
    log(f"polished {best.name} -> error {best.error:.4g} ({best.whitened:.3g} floor units)")


def _best_pair(model, ranked, base_whitened, evaluator, effects, parameters, threads, log, steps):
    """The best two-part explanation, or None: a second round on top of the first-round
    winner; unless that pair already explains the record, the runner-up (when it is within
    BRANCH of the winner: two effects can mask each other, so the winner alone may be the
    wrong half) is tried too, first with the second found on top of the winner (what the
    winner left unexplained is the other half's signature), then, if that does not reach
    the floor either, with a second round of its own.  Each pair is refitted jointly; a
    refit that starts beyond POLISH_REACH (the second fitted on top of the first is that
    far from the floor) waits until the other pairs have been tried, as a far polish does.
    Returns ([first, second], joint)."""
    first = ranked[0]
    runner_up = [r for r in ranked[1:2] if r.candidate.size and r.whitened <= BRANCH * first.whitened
                 and r.whitened < PARTIAL_GAIN * base_whitened]
    best, found, waiting = None, None, []

    def consider(base, second, others_left=False):
        nonlocal best
        if others_left and second.whitened > POLISH_REACH * EXPLAINED:
            waiting.append((base, second))   # far from the floor: the cheap tries first
            return
        joint = _joint_refit(model, base, second, evaluator, log, steps)
        if joint.whitened < base.whitened and (best is None or joint.whitened < best[1].whitened):
            best = ([base, second], joint)

    def within_floor() -> bool:   # a pair within the floor: no other half is needed
        return best is not None and best[1].whitened <= EXPLAINED

    for base in [first] + runner_up:
        if within_floor():
            break
        if base is not first and found is not None and found.name != base.name:
            consider(base, found)
            if within_floor():
                break
        if base is not first and base.whitened <= POLISH_REACH * EXPLAINED:
            _polish(base, evaluator, log)
        second = _second_round(base, evaluator, effects, parameters, threads, log, steps)
        if second is None or second.whitened >= SECOND_GAIN * base.whitened:
            continue
        found = found or second
        consider(base, second, others_left=base is first and bool(runner_up))
    for base, second in waiting:
        if not within_floor():
            consider(base, second)
    if best is not None and not within_floor():
        _polish(best[1], evaluator, log)      # not there yet: go on under the pair's own floor
    return best


def _second_round(first, evaluator, effects, parameters, threads, log, steps):
    """The search for a second explanation on top of ``first``, among all other candidates
    (a second effect masked by the missing first one need not have shown in the first
    round)."""
    others = [c for c in candidates_for(first.model, effects, parameters) if c.name != first.name]
    floor = first.floor or evaluator.floor_of(first.model)
    second_ranked = _round(first.model, evaluator, others, SECOND_TOP_FITS, threads, log, floor)
    second = second_ranked[0] if second_ranked else None
    steps.append({"base": first.model.describe(), "base_error": first.error, "base_whitened": first.whitened,
                  "best": second.as_dict() if second else None})
    return second


def _joint_refit(model, first, second, evaluator, log, steps) -> Ranked:
    """Both candidates refitted together from their fitted values, weighted by the second
    round's floor; returned as one Ranked with its own floor (``_best_pair`` polishes the
    best pair if it is not within the floor, once every pair has been tried)."""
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
