"""What a diagnosis may claim (docs/diagnosis.md, "Algorithm", step 6): the explained
threshold, the share of the excess a claim must remove, and the information-criterion
tests against the rivals and, for a pair, against each of its singles.

The comparisons are BIC differences under the inflated Gaussian noise model
(``floor.information_criterion``): n_eff W^2 + k ln n_eff.  A difference of ``decisive`` = 10
is 'very strong' evidence on the Kass-Raftery scale (posterior odds of e^5, about 150 to 1,
under unit-information priors).  For a pair against one of its singles this is the
likelihood-ratio statistic n_eff (W_single^2 - W_pair^2), divided by the misfit's
dispersion max(1, W_pair^2) as in a quasi-likelihood criterion, against ``decisive`` + k_partner
ln n_eff: a partner must lower the misfit by more than its parameters' price, measured
against what the pair leaves unexplained (``partner_claimed``).  Both are
scored under the *same* floor, the pair's own (a pair's whirling motion can have a larger
floor than its single's, and comparing each under its own would let that difference pass
for evidence).  The thresholds are the policy's (``fitting.policy``: ``explained``,
``most_removed``, ``decisive``).
"""
from __future__ import annotations

import math

import numpy as np

from .floor import information_criterion
from .policy import DEFAULT_POLICY, DiagnosisPolicy


def score(ranked, baseline: float, baseline_whitened: float, explained: bool) -> None:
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


def evidence(ranked, best, count: float, baseline_whitened: float) -> None:
    """Each candidate's information criterion (with the best candidate's effective residual
    count) relative to the baseline's (fitted in its failure instant only: one parameter),
    and its difference to the best one's."""
    best_ic = information_criterion(count, best.whitened, best.candidate.size)
    base_ic = information_criterion(count, baseline_whitened, 1)
    for r in ranked:
        ic = information_criterion(count, r.whitened, r.candidate.size)
        r.evidence = {"information_criterion": ic - base_ic, "behind_best": ic - best_ic,
                      "excess_removed": r.removed(baseline_whitened), "own_floor": r.floor is not None}


def partner_claimed(count: float, single_whitened: float, pair_whitened: float, extra_parameters: int,
                    policy: DiagnosisPolicy = DEFAULT_POLICY) -> bool:
    """The nested test of a pair against one of its singles: the likelihood-ratio statistic
    n_eff (W_single^2 - W_pair^2), divided by the dispersion max(1, W_pair^2) the pair
    leaves, must exceed the partner's BIC price k ln n_eff by ``decisive`` (a quasi-likelihood
    BIC: a misfit the floor does not hold is a discrepancy, and a partner that absorbs a
    share of it has not been seen)."""
    dispersion = max(1.0, pair_whitened ** 2)
    ratio = count * (single_whitened ** 2 - pair_whitened ** 2) / dispersion
    return ratio - extra_parameters * math.log(max(count, 2.0)) >= policy.decisive


def partner_evidence(final, singles, evaluator, count: float) -> list[dict]:
    """For a pair, per single it contains: the single's whitened error under the pair's own
    floor, the likelihood-ratio statistic n_eff (W_single^2 - W_pair^2), the dispersion it
    is divided by, and whether the partner is claimed (``partner_claimed``)."""
    floor = final.floor or evaluator.floor_of(final.model)
    out = []
    for single in singles:
        whitened = floor.whitened(evaluator.evaluate(single.model).residuals)
        extra = final.candidate.size - single.candidate.size
        out.append({"single": single.name, "whitened_under_pair_floor": whitened,
                    "likelihood_ratio": count * (whitened ** 2 - final.whitened ** 2),
                    "dispersion": max(1.0, final.whitened ** 2), "extra_parameters": extra,
                    "partner_claimed": partner_claimed(count, whitened, final.whitened, extra, evaluator.policy)})
    return out


def decisive(ranked, accepted, final, base_whitened: float, count: float, partners: list[dict],
             policy: DiagnosisPolicy = DEFAULT_POLICY) -> bool:
    """True when the accepted explanation removes most of the excess over the floor
    (``most_removed``), a pair beats each of its singles (``partners``, partner_evidence) and
    no other single candidate comes within ``decisive`` of its information criterion."""
    if final.removed(base_whitened) < policy.most_removed:
        return False
    if len(accepted) > 1 and not all(p["partner_claimed"] for p in partners):
        return False
    names = {r.name for r in accepted}
    return not alike(final, [r for r in ranked if r.name not in names], count, policy)


def alike(reference, others, count: float, policy: DiagnosisPolicy = DEFAULT_POLICY) -> list:
    """Those of ``others`` (Ranked) whose information criterion comes within the policy's
    ``decisive`` of ``reference``'s, or below it, under the same ``count`` (n_eff): the
    explanations the record cannot tell from ``reference``."""
    ic = information_criterion(count, reference.whitened, reference.candidate.size)
    return [r for r in others if information_criterion(count, r.whitened, r.candidate.size) - ic < policy.decisive]
