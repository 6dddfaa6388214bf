"""Diagnosis: name what a model lacks to explain a drop record (docs/diagnosis.md; the
API behind ``rotordrop diagnose``).

    from rotordrop.fitting.diagnose import diagnose
    result = diagnose(record, model)        # model default: the rig's baseline
    result.to_json()                        # the CLI contract's JSON

Reasoning uses the record's samples only (never its notes).  The candidates are every
catalog effect the model lacks (user-registered effects included) and a set of rig
parameters that may be mis-set.  The method, in order:

1. The failure instant (``fitting.failure_instant``): the physical failure's offset from
   the logged t_fail is measured on the fall and fitted; every later fit takes it along.
2. The floor (``fitting.floor``): what a correct model would still leave, per residual:
   noise, numerical error, the drop's predictability and a stated model-form allowance.
   The *whitened* error (residual RMS in floor units, ~1 for a correct model) is what
   fits and verdicts use.
3. A round (``fitting.ranking``): every candidate scanned over its whole range
   (``fitting.scan``), the best fitted, ranked, the top rescored under their own floors.
4. Pairs (``fitting.pairs``) when no single reaches the floor.
5. Verdict (``fitting.verdict``): explained when the whitened error is <= EXPLAINED; a
   claim also needs most of the excess removed and no rival within DECISIVE of its
   information criterion (a pair: beating each of its singles).  Otherwise
   ``unexplained`` is true and nothing is claimed.
6. 95 % intervals of the claimed parameters and the offset (``fitting.uncertainty``), and
   detection limits of what was not claimed (``fitting.limits``).
"""
from __future__ import annotations

import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

from ..analysis.compare import default_model
from ..analysis.residuals import METRIC, residual_groups
from ..analysis.severity import DEFAULT_WINDOW
from ..effects import CATALOG, get_effect
from ..forms.tier import form_lines, propose_form
from ..errors import InputError
from ..model_file import DEFAULT_ALLOWANCE, ModelSpec
from ..interrupt import interrupted
from ..parameter_units import unit_of, unit_suffix as _unit, units_map, with_unit
from ..progress import progress as progress_of, stage
from ..records import DropRecord
from .calibrate import Candidate, effect_candidate, parameter_candidate
from .evaluator import EVALUATION_MAX_STEP, Evaluator
from .assessment import WHITENED_DEFINITION, Assessment, assess, error_phrase
from .failure_instant import offset_line, with_joint_interval
from .gains import gain_lines
from .limits import at_least_fitted, detection_limits, limit_lines
from .pairs import best_pair, refit_singles
from .ranking import POLISH_EVALUATIONS, Ranked, polish, round_of
from .uncertainty import parameter_intervals
from .verdict import DECISIVE, EXPLAINED, MOST_REMOVED, decisive, evidence, partner_evidence, score

DEFAULT_PARAMETERS = ("contact_stiffness", "contact_damping", "clearance", "mount_stiffness", "inner_mass",
                      "amb_stiffness")
TOP_FITS = 3                # candidates fitted in full after screening
POLISH_REACH = 4.0          # a winner beyond this x EXPLAINED is polished only if no pair is
                            # found: a polish gained at most 1.6 x on the development records,
                            # so a winner further off can only be a pair's part, and the joint
                            # fit refines it there

__all__ = ["DECISIVE", "DEFAULT_PARAMETERS", "Diagnosis", "DiagnosisError", "EXPLAINED", "MOST_REMOVED",
           "POLISH_EVALUATIONS", "Ranked", "candidates_for", "diagnose", "summary_lines"]


class DiagnosisError(InputError):
    pass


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
    t_fail_offset: dict = field(default_factory=dict)   # failure_instant.offset_report
    partners: list = field(default_factory=list)     # a pair against each of its singles (verdict)
    limits: dict = field(default_factory=dict)       # name -> {parameter: 95 % bound} (limits)
    measurement_chain: dict = field(default_factory=dict)   # the chain seen through (records.chain)
    form: dict = field(default_factory=dict)         # the forms tier's report when unexplained (forms.tier)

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
            "at_bound": self.at_bound, "t_fail_offset": self.t_fail_offset, "partner_evidence": self.partners,
            "detection_limits": self.limits, "measurement_chain": self.measurement_chain,
            "remaining_structure": self.structure, "form": self.form,
            "units": self.units(), "whitened_error_definition": WHITENED_DEFINITION,
        }

    def units(self) -> dict:
        """{candidate: {parameter: unit}} of every parameter the JSON gives a value of (the
        ranking, the final model, the intervals, the detection limits), "t_fail_offset": s."""
        merged = {}
        for table in [{r.name: r.parameters} for r in self.ranking] + [self.final_model.effects, self.intervals,
                                                                        self.limits]:
            for name, params in units_map(table).items():
                merged.setdefault(name, {}).update(params)
        return {**merged, "parameters": {k: unit_of(k, k) for k in self.final_model.parameters},
                "t_fail_offset": "s", "error": "1 (drop-residual/1)", "whitened_error": "1"}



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



def diagnose(record: DropRecord, model: ModelSpec | None = None, effects=None, parameters=DEFAULT_PARAMETERS,
             workers: int | None = None, progress: bool = False, top: int = TOP_FITS,
             window: float = DEFAULT_WINDOW, log=None, evaluator: Evaluator | None = None,
             fmu_paths: dict | None = None, limits: bool = True, forms: bool = True) -> Diagnosis:
    """Diagnose ``record`` against ``model`` (default: the rig's baseline model).
    ``effects``: effect names to consider (default: every registered effect);
    ``parameters``: rig keys to consider; ``log``: a function receiving progress lines;
    ``evaluator``: share simulations with a later calibration of the same record;
    ``fmu_paths``: {FMU kind: file} of a new evaluator's simulations (Evaluator);
    ``limits``: compute the detection limits of what is not claimed; ``forms``: when
    unexplained, run the forms tier (``forms.tier``, docs/forms.md)."""
    started = time.perf_counter()
    model = model or default_model(record)
    log = log or (lambda text: None)
    evaluator = evaluator or Evaluator(record, window=window, workers=workers, fmu_paths=fmu_paths,
                                       max_step=EVALUATION_MAX_STEP)
    threads = ThreadPoolExecutor(1 if evaluator.inline else max(1, top))
    try:
        with progress_of(f"diagnosis of {record.name}", enabled=progress):   # its simulations count in it
            diagnosis = _diagnose(record, model, effects, parameters, evaluator, top, threads, log, started, limits)
            if diagnosis.unexplained and forms:
                diagnosis.form = propose_form(diagnosis, evaluator, log)
                diagnosis.simulations, diagnosis.wall_time = evaluator.simulations, time.perf_counter() - started
            return diagnosis
    finally:
        threads.shutdown(wait=True, cancel_futures=interrupted())   # Ctrl-C: the queued candidates dropped


def _baseline(record, model, evaluator, log) -> Assessment:
    """The baseline at its fitted failure instant, assessed as every command assesses a
    model (``fitting.assessment``); the evaluator weighs by its floor from then on."""
    stage("failure instant and floor")
    first = evaluator.evaluate(model, keep=True)
    if first.failed:
        raise DiagnosisError(f"{record.path or record.name}: the model cannot simulate this record ({first.failed})")
    baseline = assess(record, model, evaluator)
    log(f"failure instant: logged t_fail {baseline.model.t_fail_offset * 1e3:+.3f} ms")
    return baseline


def _diagnose(record, model, effects, parameters, evaluator, top, threads, log, started, limits) -> Diagnosis:
    original = model
    assessed = _baseline(record, model, evaluator, log)
    model, floor = assessed.model, assessed.floor
    baseline, base_whitened = assessed.error, assessed.whitened
    log(f"baseline: {assessed.line()}")
    candidates = candidates_for(model, effects, parameters)
    explained_already = base_whitened <= EXPLAINED
    stage(f"screening {len(candidates)} candidates")
    # a model that already explains the record has nothing to rank: skip the screening
    ranked = [] if explained_already else round_of(model, evaluator, candidates, top, threads, log, floor)
    steps = [{"base": model.describe(), "base_error": baseline, "base_whitened": base_whitened,
              "t_fail_offset": model.t_fail_offset, "best": ranked[0].as_dict() if ranked else None}]
    accepted, final = [], None
    if ranked:
        first = ranked[0]
        far = first.whitened > POLISH_REACH * EXPLAINED     # a pair's part, refined by the joint fit
        if first.candidate.size and not far:
            polish(first, evaluator, log)
        accepted, final = [first], first
        log(f"best single explanation: {first.name} -> error {first.error:.4g} (whitened {first.whitened:.3g})")
        if first.whitened > EXPLAINED:
            stage("pairs")
            pair = best_pair(model, ranked, evaluator, effects, parameters, threads, log, steps, candidates_for)
            if pair is not None and pair[1].whitened < first.whitened:
                accepted, final = _pair_or_single(pair, ranked, evaluator, log)
            elif first.candidate.size and far:
                polish(first, evaluator, log)      # the single explanation stands: finish its fit
        ranked.sort(key=lambda r: (r.whitened, r.error))
    return _verdict(record, original, assessed, ranked, accepted, final, steps,
                    explained_already, evaluator, started, limits, effects, parameters)


def _pair_or_single(pair, ranked, evaluator, log) -> tuple[list, Ranked]:
    """The pair, or one of its singles where, refitted from the pair's values
    (``pairs.refit_singles``), it alone explains the record: the pair was then that
    single's way out of a local minimum, not a second effect.  The ranking takes the
    refitted singles (the pair's nested test is against them)."""
    singles = refit_singles(pair, ranked, evaluator, log)
    for single in singles:
        for i, r in enumerate(ranked):
            if r.name == single.name and r.kind != "joint" and single.whitened < r.whitened:
                ranked[i] = single
    best = min(singles, key=lambda r: r.whitened, default=None)
    return ([best], best) if best is not None and best.whitened <= EXPLAINED else pair


def _verdict(record, original, assessed, ranked, accepted, final, steps,
             explained_already, evaluator, started, limits, effects, parameters) -> Diagnosis:
    model, base_eval, floor, base_whitened = assessed.model, assessed.evaluation, assessed.floor, assessed.whitened
    explained = final is not None and final.whitened <= EXPLAINED
    stage("verdict, intervals and detection limits")
    score(ranked, base_eval.error, base_whitened, explained_already)
    is_decisive, partners = True, []
    if final is not None:
        count = final.floor.effective_count(evaluator.evaluate(final.model).residuals) if final.floor else \
            floor.effective_count(base_eval.residuals)
        evidence(ranked, final, count, base_whitened)
        if len(accepted) > 1:
            singles = [next((r for r in ranked if r.name == part.name and r.kind != "joint"), part)
                       for part in accepted]
            partners = partner_evidence(final, singles, evaluator, count)
        is_decisive = decisive(ranked, accepted, final, base_whitened, count, partners)
    # a parameter pinned at a bound of its plausible range has not been fitted: the record
    # asks for more than the effect can give, so it imitates physics that is not there
    pinned = final.candidate.pinned(final.z) if final is not None and explained else []
    claimed = accepted if explained and is_decisive and not pinned else []
    final_model = final.model if claimed else model
    final_floor = final.floor if claimed and final.floor is not None else floor
    intervals = _intervals(final, evaluator) if claimed else {}
    joint = intervals.pop("t_fail_offset", {}).get("t_fail_offset")
    bounds = at_least_fitted(detection_limits(final_model, _unclaimed(final_model, claimed, effects, parameters),
                                              evaluator, final_floor),
                             [] if claimed else ranked) if limits else {}   # the fits were on this model
    # the figures of the final model are what `compare` of it says (fitting.assessment);
    # the joint fit's offset interval, its parameters free, is kept beside them
    reported = assess(record, final_model, evaluator.sibling()) if claimed else assessed
    offset = with_joint_interval(reported.t_fail_offset, joint, evaluator.delay_uncertainty)
    residuals = reported.evaluation.residuals
    return Diagnosis(
        record=record.name, model=original, baseline_error=base_eval.error, noise_floor=floor.band(), ranking=ranked,
        missing_effects=[r.name for r in claimed if r.kind == "effect"],
        recalibrate=[r.name for r in claimed if r.kind == "parameter"], unexplained=not claimed and not explained_already,
        final_model=reported.model, final_error=reported.error, baseline_whitened=base_whitened,
        final_whitened=reported.whitened, steps=steps,
        simulations=evaluator.simulations,
        wall_time=time.perf_counter() - started, floor=floor, remaining=reported.floor.remaining(residuals),
        intervals=intervals, ambiguous=[] if is_decisive else [r.name for r in ranked[:2]], at_bound=pinned,
        structure=reported.floor.structure(residuals, residual_groups(reported.floor.blocks)),
        t_fail_offset=offset, partners=partners, limits=bounds,
        measurement_chain=reported.measurement_chain())


def _unclaimed(final_model, claimed, effects, parameters) -> list[Candidate]:
    """The candidates not in the final model: what the detection limits are for."""
    names = {r.name for r in claimed} | {part.name for r in claimed for part in r.candidate.parts}
    return [c for c in candidates_for(final_model, effects, parameters) if c.name not in names]


def _intervals(final: Ranked, evaluator) -> dict:
    """95 % intervals of the claimed parameters and the failure instant
    (uncertainty.parameter_intervals) under the final model's floor."""
    weights = final.floor or evaluator.floor_of(final.model)
    return parameter_intervals(final.candidate, final.z, evaluator, weights)


def chain_lines(chain: dict) -> list[str]:
    """The measurement chain seen through, apart from the physics: never a reason for a
    verdict, never a stand-in for an effect."""
    if not chain:
        return []
    lines = [f"measurement chain (not physics): {chain['described']}"] + gain_lines(chain.get("gains"), chain["chain"]["gains"])
    lines += [f"  measured from the record: {note}" for note in chain["measured_from_the_record"].values()]
    hum = chain.get("hum")
    if hum:
        fundamental = [c[0]["amplitude"] for c in hum["channels"].values() if c]
        lines.append(f"  mains hum at {hum['hum_hz']:g} Hz and harmonics profiled out of every comparison: "
                     f"fundamental {min(fundamental) * 1e6:.2f}-{max(fundamental) * 1e6:.2f} um on the position channels")
    return lines


def summary_lines(diagnosis: Diagnosis, rows: int = 6) -> list[str]:
    """A short human-readable table of the diagnosis."""
    lines = [f"baseline: {error_phrase(diagnosis.baseline_error, diagnosis.baseline_whitened, diagnosis.noise_floor)}",
             f"  (explained at whitened <= {EXPLAINED}; 'whitened' below is the same measure)",
             f"{'rank':>4}  {'kind':<9} {'name':<24} {'error':>9} {'whitened':>8} {'reduction':>9} {'conf.':>6}  "
             "parameters"]
    for i, r in enumerate(diagnosis.ranking[:rows], 1):
        params = ", ".join(with_unit(r.name, k, v) for k, v in r.parameters.items())
        lines.append(f"{i:>4}  {r.kind:<9} {r.name:<24} {r.error:>9.4g} {r.whitened:>8.3g} {r.reduction:>9.1%} "
                     f"{r.confidence:>6.2f}  "
                     f"{params}{'' if r.fitted else '  (screened)'}")
    verdict = ("nothing missing: the model explains the record to within the floor"
               if not (diagnosis.missing_effects or diagnosis.recalibrate or diagnosis.unexplained) else
               "unexplained: no known effect or parameter brings the error down to the floor, or none clearly "
               "better than the others"
               if diagnosis.unexplained else
               "missing: " + ", ".join(diagnosis.missing_effects or ["-"]) +
               "; recalibrate: " + ", ".join(diagnosis.recalibrate or ["-"]))
    if diagnosis.t_fail_offset:
        lines.append(offset_line(diagnosis.t_fail_offset))
    lines += chain_lines(diagnosis.measurement_chain)
    for name, values in diagnosis.intervals.items():
        lines.append(f"95 % intervals, {name}: " + ", ".join(f"{k} {lo:.4g} .. {hi:.4g}" + _unit(name, k)
                                                             for k, (lo, hi) in values.items()))
    for p in diagnosis.partners:
        lines.append(f"pair against {p['single']} alone (same floor): likelihood ratio {p['likelihood_ratio']:.1f}"
                     f" / dispersion {p['dispersion']:.2g}, {p['extra_parameters']} more parameters: partner "
                     f"{'claimed' if p['partner_claimed'] else 'not claimed'}")
    lines += limit_lines(diagnosis.limits) + form_lines(diagnosis.form)
    if diagnosis.ambiguous:
        lines.append("ambiguous: " + " and ".join(diagnosis.ambiguous) + " explain the record about equally well")
    lines.append(f"verdict: {verdict}  ({diagnosis.simulations} simulations, {diagnosis.wall_time:.0f} s)")
    return lines
