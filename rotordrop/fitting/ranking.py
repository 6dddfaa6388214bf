"""One round of a diagnosis: screen the candidates, fit the best, rank them under the
floor, rescore the top under their own floors, polish the winner (docs/diagnosis.md,
"Algorithm", steps 2-4).

    ranked = round_of(base_model, evaluator, candidates, top, search, floor)
"""
from __future__ import annotations

import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np

from ..model_file import ModelSpec
from .calibrate import Candidate, Fit, fit_candidate, timed
from .evaluator import Evaluator
from .floor import Floor, floor_variants
from .scan import Screened, screen


@dataclass
class Ranked:
    """A candidate explanation with its best fit (or, if not fitted, its best screening
    point).  ``candidate`` is timed (the failure instant is the last coordinate of ``z``)
    unless it only re-measures."""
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
                "whitened_error": self.whitened, "t_fail_offset": self.model.t_fail_offset if self.model else 0.0,
                "evidence": self.evidence}


def own_floor(evaluator, model: ModelSpec) -> tuple[Floor, float]:
    """(``model``'s own floor on the evaluator's record, ``model``'s whitened error under
    it): how every stage scores a fit where it ended."""
    floor = evaluator.floor_of(model)
    return floor, floor.whitened(evaluator.evaluate(model).residuals)


def competitive(score: float, best_score: float, baseline: float, policy) -> bool:
    """Whether a screened score can still win a fit against the best one's: within the
    policy's ``competitive`` x of it, or removing at least (1 - ``competitive_share``) of
    what the best removed from ``baseline``."""
    return score - best_score <= policy.competitive_share * (baseline - best_score) or \
        score <= policy.competitive * best_score


def fit_top(screened: list[Screened], evaluator: Evaluator, baseline: float, top: int,
            threads: ThreadPoolExecutor) -> list[Screened]:
    """Fit the best ``top`` screened candidates in full (side by side, the failure instant
    along) where they are competitive: a candidate far worse than the best after
    screening cannot win a fit (the policy's ``competitive`` and ``competitive_share``).
    ``baseline``: the unchanged model's score."""
    policy = evaluator.policy
    order = sorted(screened, key=lambda s: s.best()[2])
    best_score = order[0].best()[2] if order else baseline
    jobs = {}
    for s in order[:top]:
        z, _, score = s.best()
        if s.fit is None and s.candidate.size > 0 and score < baseline and \
                competitive(score, best_score, baseline, policy):
            max_nfev = policy.screening_budget(s.candidate.size)
            jobs[id(s)] = threads.submit(fit_candidate, s.timed, evaluator, z, max_nfev)
    for s in screened:
        if id(s) in jobs:
            s.fit = jobs[id(s)].result()
    return screened


def ranked_of(screened: list[Screened], evaluator: Evaluator, floor: Floor) -> list[Ranked]:
    """Ranked explanations, best (lowest whitened error under ``floor``) first, each at its
    best point, evaluated with the master's defaults (a scan point at its aligned failure
    instant).  Every point is submitted before any is waited for: the ~10 scan points
    that need a run at the defaults go to the workers side by side."""
    points = []
    for s in screened:
        z, _, _ = s.best()
        candidate = s.fit.candidate if s.fit is not None else s.timed
        model = candidate.model(z)
        points.append((s, z, candidate, model, evaluator.submit(model)))
    out = []
    for s, z, candidate, model, future in points:
        evaluation = future.result()
        fitted = s.fit is not None or s.candidate.physical_size == 0
        out.append(Ranked(candidate, np.asarray(z, float), evaluation.error, model, fitted,
                          whitened=floor.whitened(evaluation.residuals)))
    out.sort(key=lambda r: (r.whitened, r.error))
    return out


def rescore_with_own_floor(ranked: list[Ranked], evaluator: Evaluator) -> None:
    """The policy's ``own_floors`` top candidates' whitened errors under their own floors (a whirling rotor is less
    predictable, and measured differently, than one at rest); their floor runs go to the
    pool side by side."""
    top = ranked[:evaluator.policy.own_floors]
    for r in top:      # submit every floor run first, then wait
        for variant in floor_variants(evaluator.policy).values():
            evaluator.submit(r.model, variant=variant)
    for r in top:
        r.floor, r.whitened = own_floor(evaluator, r.model)
    ranked.sort(key=lambda r: (r.whitened, r.error))


def round_of(base: ModelSpec, evaluator: Evaluator, candidates, top, search, floor) -> list[Ranked]:
    """Screen ``candidates`` on top of ``base``, fit the best ``top``, rank under ``floor``
    and rescore the top under their own floors; ``search``: the diagnosis's
    ``search.Search`` (its threads and log)."""
    threads, log = search.threads, search.log
    base_eval = evaluator.evaluate(base, keep=True)
    started = time.perf_counter()
    screened = screen(candidates, evaluator, base_eval, threads)
    log(f"scanned {len(candidates)} candidates in {time.perf_counter() - started:.0f} s")
    if top > 0:
        started = time.perf_counter()
        fit_top(screened, evaluator, evaluator.score(base_eval), top, threads)
        log(f"fitted the best {top} in {time.perf_counter() - started:.0f} s")
    ranked = ranked_of(screened, evaluator, floor)
    if top > 0:
        rescore_with_own_floor(ranked, evaluator)
    return ranked


def polish(best: Ranked, evaluator, log) -> None:
    """Continue the best candidate's (or pair's) fit weighted by its own floor (screening
    fits stop early and weigh by the baseline's floor), then take the floor at the new
    point.  A measurement-only candidate re-measures one co-simulation at the base's
    failure instant, which the base fitted without it; where it ends short of the floor,
    it is polished with the failure instant along (``_as_polished``)."""
    weights = best.floor or evaluator.floor_of(best.model)
    candidate, z0 = _as_polished(best, evaluator.policy)
    fit = fit_candidate(candidate, evaluator, z0, max_nfev=evaluator.policy.polish_evaluations, weights=weights)
    floor, whitened = own_floor(evaluator, fit.model)
    if whitened < best.whitened:
        best.candidate, best.z, best.error, best.model, best.whitened, best.fitted, best.floor = \
            candidate, fit.z, fit.error, fit.model, whitened, True, floor
    best.fit = fit if best.fit is None or whitened <= best.whitened else best.fit
    log(f"polished {best.name} -> error {best.error:.4g} (whitened {best.whitened:.3g})")


def _as_polished(best: Ranked, policy) -> tuple[Candidate, np.ndarray]:
    """(the candidate a polish fits, its start): ``best``'s own, but the timed twin of a
    measurement-only one short of the floor.  The base's failure instant was fitted to a
    record whose probes the base misread: a runout of 10-15 um moved the baseline's
    instant by +0.06 ms, where the true runout scores 2.8 floor units against 0.8 at the
    true instant (the hidden-effect matrix's runout; the figures in docs/diagnosis.md)."""
    candidate = best.candidate
    if not candidate.measurement_only or best.whitened <= policy.explained:
        return candidate, best.z
    twin = timed(candidate)
    return twin, twin.timed_z(best.z, best.model.t_fail_offset)
