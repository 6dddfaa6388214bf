"""Diagnosis: name what a model lacks to explain a drop record (docs/diagnosis.md; the
API behind ``rotordrop diagnose``).

    from rotordrop.fitting.diagnose import diagnose
    result = diagnose(record, model)        # model default: the rig's baseline
    result.to_json()                        # the CLI contract's JSON

Reasoning uses the record's samples only (never its notes).  The candidates are every
catalog effect the model lacks (user-registered effects included) and a set of rig
parameters that may be mis-set (``fitting.search``).  Every number that steers it is the
``DiagnosisPolicy``'s (``fitting.policy``).  ``Diagnoser``'s stages, in order:

1. ``baseline``: the failure instant (``fitting.failure_instant``), its offset from the
   logged t_fail measured on the fall and fitted; every later fit takes it along.  The
   floor (``fitting.floor``): what a correct model would still leave, per residual:
   noise, numerical error, the drop's predictability and a stated model-form allowance.
   The *whitened* error (residual RMS in floor units, ~1 for a correct model) is what
   fits and verdicts use.
2. ``first_round`` (``fitting.ranking``): every candidate scanned over its whole range
   (``fitting.scan``), the best fitted, ranked, the top rescored under their own floors.
3. ``explanation``: the winner polished, or, when no single reaches the floor, the best
   pair (``fitting.pairs``).
4. ``verdict`` (``fitting.verdict``): explained when the whitened error is <= the policy's
   ``explained``; a claim also needs most of the excess removed and no rival within
   ``decisive`` of its information criterion (a pair: beating each of its singles).
   Otherwise ``unexplained`` is true and nothing is claimed.  95 % intervals of the
   claimed parameters and the offset (``fitting.uncertainty``), and ``limits``: the
   detection limits of what was not claimed (``fitting.limits``).
5. ``beyond_the_catalog``, when unexplained: the forms tier (``fitting.forms``,
   docs/forms.md), a generic force law at a port proposed by the same statistics.
"""
from __future__ import annotations

import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, replace

from ..analysis.compare import default_model
from ..analysis.residuals import residual_groups
from ..analysis.severity import DEFAULT_WINDOW
from ..chain.resolved import ResolvedRecord
from ..errors import InputError
from ..interrupt import interrupted
from ..model_file import ModelSpec
from ..progress import progress as progress_of, stage
from ..records import DropRecord
from .assessment import Assessment, assess
from .calibrate import Candidate
from .diagnosis import Diagnosis, chain_lines, summary_lines
from .forms.tier import propose_form
from .evaluator import EVALUATION_MAX_STEP, Evaluator
from .failure_instant import with_joint_interval
from .limits import at_least_fitted, detection_limits
from .pairs import best_pair, refit_singles
from .policy import DEFAULT_POLICY, DiagnosisPolicy
from .ranking import Ranked, polish, round_of
from .search import DEFAULT_PARAMETERS, Considered, Search, candidates_for
from .gains import gain_coupling, widened_gains
from .uncertainty import parameter_intervals
from .verdict import decisive, evidence, partner_evidence, score

__all__ = ["DEFAULT_PARAMETERS", "Diagnoser", "Diagnosis", "DiagnosisError", "DiagnosisOptions", "Ranked",
           "candidates_for", "chain_lines", "diagnose", "summary_lines"]


class DiagnosisError(InputError):
    pass


@dataclass(frozen=True)
class DiagnosisOptions:
    """How a diagnosis runs, apart from what decides it (the policy): ``workers`` of a new
    evaluator's pool, a ``progress`` bar, the severity ``window`` (s), the ``fmu_paths``
    ({FMU kind: file}) its simulations use, whether to compute the detection ``limits``,
    and ``log``, a function receiving progress lines."""
    workers: int | None = None
    progress: bool = False
    window: float = DEFAULT_WINDOW
    fmu_paths: dict | None = None
    limits: bool = True
    log: object = None
    forms: bool = True       # when unexplained, run the forms tier (``fitting.forms.tier``, docs/forms.md)


def diagnose(record: DropRecord | ResolvedRecord, model: ModelSpec | None = None, effects=None,
             parameters=DEFAULT_PARAMETERS, policy: DiagnosisPolicy | None = None, evaluator: Evaluator | None = None,
             **options) -> Diagnosis:
    """Diagnose ``record`` against ``model`` (default: the rig's baseline model).
    ``effects``: effect names to consider (default: every registered effect);
    ``parameters``: rig keys to consider; ``policy``: the numbers that steer it (default
    ``evaluator``'s, else ``DEFAULT_POLICY``); ``evaluator``: share simulations with a
    later calibration of the same record; ``options``: ``DiagnosisOptions``' fields, and
    ``top`` (the policy's ``top_fits``)."""
    policy = policy or getattr(evaluator, "policy", None) or DEFAULT_POLICY
    if "top" in options:
        policy = replace(policy, top_fits=options.pop("top"))
    run = DiagnosisOptions(**options)
    evaluator = evaluator or Evaluator(record, window=run.window, workers=run.workers, fmu_paths=run.fmu_paths,
                                       max_step=EVALUATION_MAX_STEP, policy=policy)
    record = record.record if isinstance(record, ResolvedRecord) else record
    model = model or default_model(record)
    case = getattr(evaluator, "case", None)      # the record resolved once, in the evaluator (``chain.resolved``)
    model = case.bind(model) if case is not None else model
    evaluator.policy = policy
    threads = ThreadPoolExecutor(1 if evaluator.inline else max(1, policy.top_fits))
    search = Search(Considered(None if effects is None else tuple(effects), tuple(parameters)), threads,
                    run.log or (lambda text: None))
    try:
        with progress_of(f"diagnosis of {record.name}", enabled=run.progress):   # its simulations count in it
            diagnoser = Diagnoser(record, model, evaluator, search, run.limits)
            diagnosis = diagnoser.run()
            if diagnosis.unexplained and run.forms:
                diagnosis = diagnoser.beyond_the_catalog(diagnosis)
            return diagnosis
    finally:
        threads.shutdown(wait=True, cancel_futures=interrupted())   # Ctrl-C: the queued candidates dropped


class Diagnoser:
    """One diagnosis of ``record`` against ``model``: its stages are the methods, in the
    order ``run`` calls them (the module docstring).  ``evaluator`` simulates and holds the
    policy; ``search`` is what is considered and the shared threads, log and steps."""

    def __init__(self, record: DropRecord, model: ModelSpec, evaluator: Evaluator, search: Search,
                 limits: bool = True):
        self.record, self.original, self.evaluator, self.search = record, model, evaluator, search
        self.policy: DiagnosisPolicy = evaluator.policy
        self.limits = limits
        self.started = time.perf_counter()
        self.assessed: Assessment | None = None

    @property
    def log(self):
        return self.search.log

    def run(self) -> Diagnosis:
        self.assessed = self.baseline()
        ranked = self.first_round()
        accepted, final = self.explanation(ranked)
        return self.verdict(ranked, accepted, final)

    # ----- stages -------------------------------------------------------------------
    def baseline(self) -> Assessment:
        """The baseline at its fitted failure instant, assessed as every command assesses
        a model (``fitting.assessment``); the evaluator weighs by its floor from then on."""
        stage("failure instant and floor")
        first = self.evaluator.evaluate(self.original, keep=True)
        if first.failed:
            raise DiagnosisError(f"{self.record.path or self.record.name}: the model cannot simulate this record "
                                 f"({first.failed})")
        assessed = assess(self.record, self.original, self.evaluator)
        self.log(f"failure instant: logged t_fail {assessed.model.t_fail_offset * 1e3:+.3f} ms")
        self.log(f"baseline: {assessed.line()}")
        return assessed

    @property
    def explained_already(self) -> bool:
        return self.assessed.whitened <= self.policy.explained

    def first_round(self) -> list[Ranked]:
        """Every candidate screened, the best fitted and ranked (none when the baseline
        already explains the record)."""
        model = self.assessed.model
        candidates = self.candidates(model)
        stage(f"screening {len(candidates)} candidates")
        ranked = [] if self.explained_already else \
            round_of(model, self.evaluator, candidates, self.policy.top_fits, self.search, self.assessed.floor)
        self.search.steps.append({"base": model.describe(), "base_error": self.assessed.error,
                                  "base_whitened": self.assessed.whitened, "t_fail_offset": model.t_fail_offset,
                                  "best": ranked[0].as_dict() if ranked else None})
        return ranked

    def explanation(self, ranked: list[Ranked]) -> tuple[list[Ranked], Ranked | None]:
        """(the accepted parts, the final fit): the winner, polished, or the best pair
        when no single reaches the floor; ``ranked`` is sorted again."""
        if not ranked:
            return [], None
        first = ranked[0]
        far = self.policy.is_far(first.whitened)     # a pair's part, refined by the joint fit
        if first.candidate.size and not far:
            polish(first, self.evaluator, self.log)
        accepted, final = [first], first
        self.log(f"best single explanation: {first.name} -> error {first.error:.4g} (whitened {first.whitened:.3g})")
        if first.whitened > self.policy.explained:
            stage("pairs")
            pair = best_pair(self.assessed.model, ranked, self.evaluator, self.search)
            if pair is not None and pair[1].whitened < first.whitened:
                accepted, final = self.pair_or_single(pair, ranked)
            elif first.candidate.size and far:
                polish(first, self.evaluator, self.log)      # the single explanation stands: finish its fit
        ranked.sort(key=lambda r: (r.whitened, r.error))
        return accepted, final

    def pair_or_single(self, pair, ranked: list[Ranked]) -> tuple[list, Ranked]:
        """The pair, or one of its singles where, refitted from the pair's values
        (``pairs.refit_singles``), it alone explains the record: the pair was then that
        single's way out of a local minimum, not a second effect.  The ranking takes the
        refitted singles (the pair's nested test is against them)."""
        singles = refit_singles(pair, ranked, self.evaluator, self.log)
        for single in singles:
            for i, r in enumerate(ranked):
                if r.name == single.name and r.kind != "joint" and single.whitened < r.whitened:
                    ranked[i] = single
        best = min(singles, key=lambda r: r.whitened, default=None)
        return ([best], best) if best is not None and best.whitened <= self.policy.explained else pair

    def claims(self, ranked, accepted, final) -> tuple[list, list, list, bool]:
        """(claimed, pinned, partner evidence, decisive): what the verdict may claim."""
        assessed, policy = self.assessed, self.policy
        score(ranked, assessed.evaluation.error, assessed.whitened, self.explained_already)
        if final is None:
            return [], [], [], True
        count = final.floor.effective_count(self.evaluator.evaluate(final.model).residuals) if final.floor else \
            assessed.floor.effective_count(assessed.evaluation.residuals)
        evidence(ranked, final, count, assessed.whitened)
        partners = []
        if len(accepted) > 1:
            singles = [next((r for r in ranked if r.name == part.name and r.kind != "joint"), part)
                       for part in accepted]
            partners = partner_evidence(final, singles, self.evaluator, count)
        is_decisive = decisive(ranked, accepted, final, assessed.whitened, count, partners, policy)
        explained = final.whitened <= policy.explained
        # a parameter pinned at a bound of its plausible range has not been fitted: the record
        # asks for more than the effect can give, so it imitates physics that is not there
        pinned = final.candidate.pinned(final.z, policy.pinned) if explained else []
        claimed = accepted if explained and is_decisive and not pinned else []
        return claimed, pinned, partners, is_decisive

    def verdict(self, ranked, accepted, final) -> Diagnosis:
        """The claims, their intervals, the detection limits of the rest, and the final
        model assessed as ``compare`` of it would be."""
        stage("verdict, intervals and detection limits")
        assessed, evaluator = self.assessed, self.evaluator
        claimed, pinned, partners, is_decisive = self.claims(ranked, accepted, final)
        model = assessed.model
        final_model = final.model if claimed else model
        weights = (final.floor or evaluator.floor_of(final.model)) if claimed else None   # the final model's floor, once
        intervals = self.intervals(final, weights) if claimed else {}
        trade_offs, widening = self.gain_coupling(final, weights) if claimed else ({}, {})
        joint = intervals.pop("t_fail_offset", {}).get("t_fail_offset")
        bounds = self.detection_limits(final_model, claimed, final, ranked) if self.limits else {}
        # the figures of the final model are what `compare` of it says (fitting.assessment);
        # the joint fit's offset interval, its parameters free, is kept beside them
        reported = assess(self.record, final_model, evaluator.sibling()) if claimed else assessed
        offset = with_joint_interval(reported.t_fail_offset, joint, evaluator.delay_uncertainty)
        residuals = reported.evaluation.residuals
        return Diagnosis(
            record=self.record.name, model=self.original, baseline_error=assessed.evaluation.error,
            floor_band=assessed.floor.band(), ranking=ranked,
            missing_effects=[r.name for r in claimed if r.kind == "effect"],
            recalibrate=[r.name for r in claimed if r.kind == "parameter"],
            unexplained=not claimed and not self.explained_already,
            final_model=reported.model, final_error=reported.error, baseline_whitened=assessed.whitened,
            final_whitened=reported.whitened, steps=self.search.steps, simulations=evaluator.simulations,
            wall_time=time.perf_counter() - self.started, floor=assessed.floor,
            remaining=reported.floor.remaining(residuals), intervals=intervals,
            ambiguous=[] if is_decisive else [r.name for r in ranked[:2]], at_bound=pinned,
            structure=reported.floor.structure(residuals, residual_groups(reported.floor.blocks)),
            t_fail_offset=offset, partners=partners, limits=bounds,
            measurement_chain=self.chain_report(reported, widening), policy=self.policy,
            trade_offs=trade_offs)

    def chain_report(self, reported, widening: dict) -> dict:
        """The final model's ``measurement_chain``, its profiled gains' intervals widened by
        the claimed parameters' uncertainty (``widening``: ``gains.gain_coupling``'s)."""
        chain = reported.measurement_chain()
        if widening and chain.get("gains"):
            chain = {**chain, "gains": widened_gains(chain["gains"], widening)}
        return chain

    def detection_limits(self, final_model: ModelSpec, claimed: list, final, ranked) -> dict:
        """The 95 % bounds of what was not claimed, on the final model, under its floor;
        never below a fit of the same candidate (``limits.at_least_fitted``)."""
        floor = final.floor if claimed and final.floor is not None else self.assessed.floor
        names = {r.name for r in claimed} | {part.name for r in claimed for part in r.candidate.parts}
        unclaimed = [c for c in self.candidates(final_model) if c.name not in names]
        return at_least_fitted(detection_limits(final_model, unclaimed, self.evaluator, floor),
                               [] if claimed else ranked)   # the fits were on this model

    def intervals(self, final: Ranked, weights) -> dict:
        """95 % intervals of the claimed parameters and the failure instant
        (uncertainty.parameter_intervals) under ``weights``, the final model's floor."""
        return parameter_intervals(final.candidate, final.z, self.evaluator, weights)

    def gain_coupling(self, final: Ranked, weights) -> tuple[dict, dict]:
        """The claimed parameters traded off against the probe gains, and the profiled
        gains' widening by them (``gains.gain_coupling``), under ``weights``, the final
        model's floor."""
        if getattr(self.evaluator, "case", None) is None:
            return {}, {}      # an evaluator of no record (a linear world): no gains to re-measure
        return gain_coupling(final.candidate, final.z, self.evaluator, weights)

    def beyond_the_catalog(self, diagnosis: Diagnosis) -> Diagnosis:
        """The forms tier (``fitting.forms.tier``, docs/forms.md) on an unexplained
        diagnosis: ``form`` is its report, proposed law or detection limits."""
        diagnosis.form = propose_form(diagnosis, self.evaluator, self.log)
        diagnosis.simulations, diagnosis.wall_time = self.evaluator.simulations, time.perf_counter() - self.started
        return diagnosis

    # ----- helpers --------------------------------------------------------------------
    def candidates(self, model: ModelSpec) -> list[Candidate]:
        return self.search.considered.candidates(model, self.policy.parameter_ratio)
