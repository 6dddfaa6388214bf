"""The diagnosis of a whole campaign (``rotordrop campaign diagnose``; docs/campaigns.md).

1. Each drop is diagnosed alone (``fitting.diagnose``), with its own failure instant.
2. What any drop names (missing effects, mis-set parameters) is fitted jointly over all the
   drops, starting from the mean of the drops' own fits.
3. An effect that only some drops name must earn its place in the joint fit: the joint
   fit without it against the joint fit with it, by the nested test the single-record
   diagnosis applies to a partner (``fitting.verdict.partner_claimed``, the evidence of all
   drops added).  One every drop names has passed that test drop by drop already.
4. Each drop's error with the joint model is given in its own floor's units: a drop the
   shared model leaves above the policy's ``explained`` is unexplained by it.
5. The consistency check (``campaign.consistency``): each drop refitted alone from the
   joint fit (converged under its own floor); a shared parameter whose drops disagree
   beyond their intervals is flagged as the model's form, not its parameters, being wrong.
6. Beyond the catalog, only on a flag (``campaign.forms``, docs/forms.md): the forms
   whose variable could carry the difference, fitted jointly over all drops; the law
   that makes the drops consistent is proposed.
"""
from __future__ import annotations

import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np

from ..interrupt import interrupted
from ..parameter_units import units_map
from ..fitting.diagnose import diagnose
from ..fitting.policy import DEFAULT_POLICY, DiagnosisPolicy
from ..fitting.verdict import partner_claimed
from .calibrate import CampaignCalibration, calibrate_campaign, drop_by_drop, drop_fit, evaluators_for
from .campaign_file import Campaign
from .consistency import consistency, coordinate_names
from .forms import campaign_forms


@dataclass
class CampaignDiagnosis:
    campaign: str
    drops: list                      # per drop: its own diagnosis' verdict, and its error with the joint model
    missing_effects: list
    recalibrate: list
    unexplained: bool
    joint: CampaignCalibration | None
    consistency: list = field(default_factory=list)
    evidence: list = field(default_factory=list)     # the nested tests of effects only some drops name
    simulations: int = 0
    wall_time: float = 0.0
    policy: DiagnosisPolicy = DEFAULT_POLICY
    form: dict = field(default_factory=dict)         # the forms tier on a flagged coordinate (campaign.forms)

    @property
    def inconsistent(self) -> list[str]:
        return [c["coordinate"] for c in self.consistency if c["flagged"]]

    def to_json(self) -> dict:
        joint = self.joint
        return {"campaign": self.campaign, "records": [d["record"] for d in self.drops],
                "verdict": {"missing_effects": self.missing_effects, "recalibrate": self.recalibrate,
                            "unexplained": self.unexplained, "inconsistent": self.inconsistent},
                "drops": self.drops,
                "joint": None if joint is None else {"parameters": joint.values, "units": units_map(joint.values),
                                                     "intervals": joint.intervals,
                                                     "whitened_error": joint.whitened, "drops": joint.drops},
                "consistency": self.consistency, "partner_evidence": self.evidence, "form": self.form,
                "explained_below": self.policy.explained, "simulations": self.simulations,
                "wall_time": self.wall_time, "policy": self.policy.to_json()}


def diagnose_campaign(campaign: Campaign, workers=None, progress: bool = False, log=None,
                      fmu_paths: dict | None = None, effects=None,
                      policy: DiagnosisPolicy = DEFAULT_POLICY, forms: bool = True) -> CampaignDiagnosis:
    """Diagnose every drop, fit what they name jointly and check it holds for each drop.
    ``effects``: the catalog effects to consider (default: all); ``log``: progress lines;
    ``policy``: the numbers that steer every drop's diagnosis and the joint tests;
    ``forms``: on a flagged coordinate, try the forms (``campaign.forms``)."""
    started = time.perf_counter()
    log = log or (lambda text: None)
    evaluators = evaluators_for(campaign, workers, fmu_paths=fmu_paths)
    for evaluator in evaluators:
        evaluator.policy = policy
    singles = _diagnosed_alone(campaign, evaluators, effects, policy, progress, log)
    named_effects = _union(d.missing_effects for d in singles)
    named_parameters = _union(d.recalibrate for d in singles)
    suspected = forms and not named_effects and not named_parameters and all(d.unexplained for d in singles)
    if suspected:
        # every drop unexplained alone: their common best single explanation is fitted
        # jointly, so that the consistency check can say whether one value serves them all
        named_effects, named_parameters = _common_best(singles)
        if named_effects or named_parameters:
            log(f"every drop unexplained alone; their common best: {', '.join(named_effects + named_parameters)}")
    rows = [_single_row(d) for d in singles]
    if not named_effects and not named_parameters:
        return CampaignDiagnosis(campaign.name, rows, [], [], any(d.unexplained for d in singles), None,
                                 simulations=sum(e.simulations for e in evaluators),
                                 wall_time=time.perf_counter() - started, policy=policy)
    start = _mean_start(singles, named_effects)
    log(f"joint fit of {', '.join(named_effects + named_parameters)} over {len(evaluators)} drops")
    joint = calibrate_campaign(campaign, named_effects, named_parameters, start=start, evaluators=evaluators)
    evidence, joint = _earn_places(campaign, singles, joint, named_effects, named_parameters, start, evaluators, log)
    claimed = [n for n in named_effects if n in joint.values]
    recalibrate = [n for n in named_parameters if n in joint.values]
    log("consistency: each drop refitted alone from the joint fit")
    fits = drop_by_drop(campaign, claimed, recalibrate, evaluators=evaluators, start=joint.values)
    if suspected:           # fitted for the check, not claimed: no drop claimed it
        claimed, recalibrate = [], []
    names = coordinate_names(joint.candidate.physical)
    checks = consistency([drop_fit(f) for f in fits], names, joint.z)
    for row, drop in zip(rows, joint.drops):
        row.update({"joint_error": drop["error"], "joint_whitened": drop["whitened"],
                    "t_fail_offset": drop["t_fail_offset"], "t_fail_offset_interval": drop["t_fail_offset_interval"]})
    unexplained = any(d["whitened"] > policy.explained for d in joint.drops)
    form = {}
    if forms and any(c["flagged"] for c in checks):
        log("beyond the catalog: the forms that could carry the flagged difference, jointly over the drops")
        form = campaign_forms(campaign, joint, checks, evaluators, log)
    return CampaignDiagnosis(campaign.name, rows, claimed, recalibrate, unexplained, joint, checks, evidence,
                             sum(e.simulations for e in evaluators), time.perf_counter() - started, policy, form)


DROPS_SIDE_BY_SIDE = 2     # drops diagnosed at once: one's serial stages leave the pool to the other's runs


def _diagnosed_alone(campaign, evaluators, effects, policy, progress, log) -> list:
    """Each drop diagnosed alone (``fitting.diagnose``; forms and detection limits are the
    campaign's own: step 6), DROPS_SIDE_BY_SIDE of them at once on the shared pool: a
    diagnosis alone leaves the workers idle part of its time (its failure instant,
    floors and least-squares steps wait on one run at a time), two side by side fill
    each other's gaps.  Each drop's diagnosis is its own (its evaluator, its threads),
    so its result is the same as one after the other; in-process runs (one worker)
    go one after the other."""
    def alone(record, evaluator):
        log(f"{record.name}: diagnosing alone")
        single = diagnose(record, campaign.model, effects=effects, policy=policy, evaluator=evaluator,
                          progress=progress, limits=False, forms=False)
        claimed = ", ".join(single.missing_effects + single.recalibrate)
        log(f"{record.name}: {claimed or ('unexplained' if single.unexplained else 'nothing missing')}")
        return single
    side_by_side = 1 if any(e.inline for e in evaluators) else DROPS_SIDE_BY_SIDE
    threads = ThreadPoolExecutor(side_by_side)
    try:
        return list(threads.map(alone, campaign.records, evaluators))
    finally:
        threads.shutdown(wait=True, cancel_futures=interrupted())   # Ctrl-C: the drops not begun dropped


def _earn_places(campaign, singles, joint, effects, parameters, start, evaluators, log):
    """The nested test of each effect or parameter only some drops name: dropped from the
    joint fit when the joint fit without it is not decisively worse."""
    evidence = []
    for name in [n for n in effects + parameters
                 if not all(n in d.missing_effects + d.recalibrate for d in singles)]:
        others_e = [n for n in effects if n != name and n in joint.values]
        others_p = [n for n in parameters if n != name and n in joint.values]
        if not others_e and not others_p:
            continue        # the only thing named: the drops that name it decide (their own tests)
        without = calibrate_campaign(campaign, others_e, others_p, start=start, evaluators=evaluators)
        floor, with_residuals = joint.floor, _residuals(evaluators, joint)
        count = floor.effective_count(with_residuals)
        w_with, w_without = floor.whitened(with_residuals), floor.whitened(_residuals(evaluators, without))
        extra = joint.candidate.physical_size - without.candidate.physical_size
        kept = partner_claimed(count, w_without, w_with, extra, evaluators[0].policy)
        evidence.append({"name": name, "named_by": [d.record for d in singles if name in d.missing_effects + d.recalibrate],
                         "whitened_with": w_with, "whitened_without": w_without, "effective_count": count,
                         "extra_parameters": extra, "claimed": kept})
        log(f"{name}: {'kept' if kept else 'not claimed'} by the joint nested test "
            f"(whitened {w_without:.3g} -> {w_with:.3g})")
        if not kept:
            joint = without
    return evidence, joint


def _residuals(evaluators, fit: CampaignCalibration) -> np.ndarray:
    """The stacked residuals of ``fit``'s models (each drop's cached evaluation)."""
    return np.concatenate([e.evaluate(m).residuals for e, m in zip(evaluators, fit.models())])


def _common_best(singles) -> tuple[list, list]:
    """([effect], []) or ([], [parameter]): the best fitted single of every drop's ranking
    when it is the same for all drops, else nothing."""
    bests = []
    for d in singles:
        best = next((r for r in d.ranking if r.fitted and r.kind in ("effect", "parameter")
                     and r.candidate.physical_size > 0), None)
        bests.append(None if best is None else (best.kind, best.name))
    if None in bests or len(set(bests)) != 1:
        return [], []
    kind, name = bests[0]
    return ([name], []) if kind == "effect" else ([], [name])


def _union(lists) -> list[str]:
    out = []
    for names in lists:
        out += [n for n in names if n not in out]
    return out


def _mean_start(singles, effects) -> dict:
    """Each named effect's parameters averaged over the drops that fitted it."""
    start = {}
    for name in effects:
        fitted = [d.final_model.effects[name] for d in singles if name in d.final_model.effects]
        if fitted:
            start[name] = {k: float(np.mean([f[k] for f in fitted])) for k in fitted[0]}
    return start


def _single_row(d) -> dict:
    return {"record": d.record, "missing_effects": d.missing_effects, "recalibrate": d.recalibrate,
            "unexplained": d.unexplained, "baseline_whitened": d.baseline_whitened,
            "final_whitened": d.final_whitened,
            "parameters": {"effects": d.final_model.effects, "parameters": d.final_model.parameters},
            "t_fail_offset_alone": d.t_fail_offset.get("value"), "simulations": d.simulations}
