"""The search for a two-part explanation (docs/diagnosis.md, "Algorithm", step 5), when no
single candidate reaches the floor.

Two effects can each remove little alone and explain the record together (a friction
and a slow AMB decay), or mask each other (a bearing offset imitates a side load's static
shift).  Whatever share of the excess the first removed, the search:

1. searches the whole catalog on top of the winner (a second effect masked by the
   missing first need not have shown in round one: on D07 the side load appears only on
   top of the winner) and fits that second jointly with the winner and with each of the
   other best singles (the winner may be the wrong half: on D07 a bearing offset
   imitates the side load's static shift and edges out friction);
2. then, unless a pair is within the floor, fits jointly the pairs among the best
   ``pool`` (the policy's) fitted singles, each from its two singles' fits after a short scan of the
   partner's size on top of the other (``partner_scan``);
3. then, unless a pair is within the floor, searches the whole catalog again on top of
   each other best single and fits its best second with it (forward selection from each:
   the winner can be the imitation and the runner-up the right half; on D07 with its
   probes' zeros fitted, a bearing offset wins round one by 0.1 floor units and the side
   load shows only on top of the friction).

At every step a pair is restarted along its own scale as soon as it is fitted, when it is
the best so far and ends short of the floor but not far from it (``along_its_scale``: a
least-squares fit stops in the first tooth of a comb-like landscape); a pair within the
floor ends the search; the best one not within it is polished under its own floor.

Every joint fit takes the failure instant along (``calibrate.joint_candidate``).  Whether
the partner is *claimed* is the verdict's business (``verdict.decisive``: a pair must
beat each of its singles, under the same floor, by the information criterion).
"""
from __future__ import annotations

from itertools import combinations

import numpy as np

from .calibrate import fit_candidate, joint_candidate
from .ranking import Ranked, own_floor, polish, round_of
from .search import Search


def best_pair(model, ranked: list[Ranked], evaluator, search: Search):
    """The best two-part explanation as ([first, second], joint), or None.  Budgets and
    reaches are the policy's (``pool``, ``far_from_floor``, ...)."""
    policy = evaluator.policy
    singles = [r for r in ranked if r.fitted and r.candidate.physical_size > 0 and r.kind != "joint"][:policy.pool]
    best = None

    def consider(first, second, joint):
        nonlocal best
        if joint is not None and (best is None or joint.whitened < best[1].whitened):
            best = ([first, second], joint)

    def within_floor() -> bool:
        return best is not None and best[1].whitened <= policy.explained

    tried = set()

    def pair(a, b, fit):
        if not within_floor() and frozenset((a.name, b.name)) not in tried and a.name != b.name:
            tried.add(frozenset((a.name, b.name)))
            joint = fit(model, (a, b), evaluator, search)
            consider(a, b, joint)
            if joint is not None and best[1] is joint and policy.near_miss(joint.whitened):
                # restarted at once: if it reaches the floor, the pairs after it are not needed
                consider(a, b, along_its_scale(model, ([a, b], joint), evaluator, search))

    first = ranked[0]
    second, other_kind = second_round(first, evaluator, search)
    if second is not None:
        # what the winner left unexplained is the other half's signature: the second also
        # pairs with the other singles (two effects can mask each other, so the winner alone
        # may be the wrong half); a pair that starts far from the floor is refitted last
        direct = [(b, second) for b in singles if b is not first]
        ordered = direct + [(first, second)] if policy.is_far(second.whitened) else \
            [(first, second)] + direct
        for a, b in ordered:
            pair(a, b, joint_refit)
    if other_kind is not None:
        pair(first, other_kind, joint_refit)     # an effect beside a mis-set rig parameter (or the reverse)
    for a, b in sorted(combinations(singles, 2), key=lambda p: p[0].whitened ** 2 + p[1].whitened ** 2):
        pair(a, b, pool_pair)
    for runner_up in [s for s in singles if s is not first]:
        # the winner can be the imitation and the runner-up the right half, whose partner
        # shows only on top of it (D07 with its probes' zeros fitted: a bearing offset wins
        # round one, and a side load is worse than the baseline alone but the truth on top
        # of the friction): the second round again, on top of each other best single
        if within_floor():
            break
        partner, _ = second_round(runner_up, evaluator, search)
        if partner is not None:
            pair(runner_up, partner, joint_refit)
    if best is not None and not within_floor():
        polish(best[1], evaluator, search.log)      # not there yet: go on under the pair's own floor
    return best


def along_its_scale(model, pair, evaluator, search: Search) -> Ranked | None:
    """A near miss (a pair short of the floor, not far from it) restarted along its own
    scale: both parts' sizes times each of the policy's ``near_miss_scales``, the failure
    instant kept, scored under the pair's floor; where none beats the pair, each part's
    size alone so; the best of them, if it beats the pair, fitted jointly again.  None if
    no start beats it.

    A drop's residuals are periodic in what sets a whirl's or a bounce's phase by the
    record's end, so a pair's landscape is a comb along the sizes that move that phase,
    and a least-squares fit from the singles' values stops in the first tooth: on D07
    (friction 0.15 + side load -15 N), simulated with a rotor basis that moved it by
    round-off (docs/rotor.md), the pair fitted from a bearing offset's round ended
    at mu 0.132, Fx -13.2 N, 3.45 floor units, its teeth ~10 % apart along the pair's
    scale (1.1x: 2.09, 1.25x: 5.3, the truth 0.90).  The teeth can run along one part
    alone: C03 (friction 0.110 + side load -9.9 N) read through fitted zeros ended at mu
    0.0975, Fy -8.86 N, 3.25; both scaled, the best start scored 3.89, the friction alone
    x1.15 2.87, and the fit from there reached the truth's 0.76."""
    (first, second), joint = pair
    policy = evaluator.policy
    for label, starts in _scaled_starts(joint, policy.near_miss_scales):
        scores = _scores(joint.candidate, starts, evaluator, joint.floor)
        best = int(np.argmin(scores))
        if scores[best] < joint.whitened:
            search.log(f"{joint.name} restarted at {policy.near_miss_scales[best]:g}x {label} "
                       f"(whitened {scores[best]:.3g}, was {joint.whitened:.3g})")
            return _joint_fit(model, (first, second), starts[best], (joint.floor, policy.joint_refit_evaluations),
                              evaluator, search)
    return None


def _scaled_starts(joint: Ranked, scales) -> list[tuple[str, list]]:
    """(what is scaled, the starts at each of ``scales``): both parts' sizes, then each
    part's alone, the other's and the failure instant kept, clipped as a fit clips its start."""
    candidate = joint.candidate
    physical, off = candidate.physical_z(joint.z), candidate.physical_z(candidate.off_z())
    lo, hi = candidate.bounds()
    sizes = [part.size for part in candidate.parts]
    scaled = [("its size", np.ones(physical.size, bool))] + \
        [(f"{part.name}'s size", np.repeat(np.arange(len(sizes)) == k, sizes))
         for k, part in enumerate(candidate.parts)]
    return [(label, [np.clip(candidate.timed_z(np.where(mask, off + scale * (physical - off), physical),
                                               candidate.offset(joint.z)), lo, hi) for scale in scales])
            for label, mask in scaled]


def partner_scan(model, first: Ranked, second: Ranked, evaluator) -> np.ndarray:
    """The joint z to start from: both singles' physical fits, the partner's scaled by each
    of the policy's ``partner_scales`` (scored under the evaluator's floor), the first's
    failure instant."""
    joint = joint_candidate(model, [first.candidate, second.candidate], with_offset=True)
    z_first, z_second = first.candidate.physical_z(first.z), second.candidate.physical_z(second.z)
    off_second = second.candidate.physical_z(second.candidate.off_z())
    starts = [joint.timed_z(np.concatenate([z_first, off_second + s * (z_second - off_second)]),
                            first.candidate.offset(first.z)) for s in evaluator.policy.partner_scales]
    return starts[int(np.argmin(_scores(joint, starts, evaluator)))]


def _scores(candidate, starts, evaluator, weights=None) -> list[float]:
    """The whitened score of ``candidate`` at each of ``starts`` (under ``weights``, a
    Floor, else the evaluator's), all submitted before the first is awaited, so they
    simulate in parallel."""
    futures = [evaluator.submit(candidate.model(z)) for z in starts]
    return [evaluator.score(f.result(), weights) for f in futures]


def pool_pair(model, pair: tuple[Ranked, Ranked], evaluator, search: Search) -> Ranked:
    """Two singles of round one fitted jointly, from ``partner_scan``'s start."""
    first, second = pair
    z0 = partner_scan(model, first, second, evaluator)
    return _joint_fit(model, pair, z0, (first.floor, evaluator.policy.pair_evaluations), evaluator, search)


def joint_refit(model, pair: tuple[Ranked, Ranked], evaluator, search: Search) -> Ranked:
    """A second found on top of ``first`` refitted with it, from their fitted values,
    weighted by the second round's floor."""
    first, second = pair
    joint = joint_candidate(model, [first.candidate, second.candidate], with_offset=True)
    z0 = joint.timed_z(np.concatenate([first.candidate.physical_z(first.z), second.candidate.physical_z(second.z)]),
                       second.candidate.offset(second.z))
    return _joint_fit(model, pair, z0, (second.floor, evaluator.policy.joint_refit_evaluations), evaluator, search)


def _joint_fit(model, pair, z0, budget: tuple, evaluator, search: Search) -> Ranked:
    """``pair`` fitted jointly from ``z0``; ``budget``: (the floor it is weighted by, None
    for the first's; least-squares evaluations)."""
    (first, second), (weights, max_nfev) = pair, budget
    joint = joint_candidate(model, [first.candidate, second.candidate], with_offset=True)
    weights = weights or evaluator.floor_of(first.model)
    fit = fit_candidate(joint, evaluator, z0, max_nfev=max_nfev, weights=weights)
    floor, whitened = own_floor(evaluator, fit.model)
    search.log(f"joint fit {joint.name} -> error {fit.error:.4g} (whitened {whitened:.3g})")
    search.steps.append({"joint": joint.name, "parameters": joint.values(fit.z), "t_fail_offset": joint.offset(fit.z),
                  "error": fit.error, "whitened": whitened})
    result = Ranked(joint, fit.z, fit.error, fit.model, True, whitened=whitened)
    result.floor, result.fit = floor, fit
    return result


def second_round(first: Ranked, evaluator, search: Search):
    """The search for a second explanation on top of ``first``, among all other candidates:
    (the best second, the best second of the other kind or None).  The kinds are effects
    and rig parameters: wear is a rising friction beside a clearance grown past the rig
    file's, and on top of the friction an effect can imitate part of a mis-set parameter
    and rank above it (a bearing offset 6 um down for a clearance 10 um larger, on W06):
    only the joint fit, judged by the same nested test, tells which pair it is."""
    policy = evaluator.policy
    others = [c for c in search.considered.candidates(first.model, policy.parameter_ratio) if c.name != first.name]
    floor = first.floor or evaluator.floor_of(first.model)
    second_ranked = round_of(first.model, evaluator, others, policy.second_top_fits, search, floor)
    second = second_ranked[0] if second_ranked else None
    search.steps.append({"base": first.model.describe(), "base_error": first.error, "base_whitened": first.whitened,
                         "best": second.as_dict() if second else None})
    kinds = {"effect": "parameter", "parameter": "effect"}
    other_kind = None if second is None else \
        next((r for r in second_ranked if r.kind == kinds.get(second.kind) and r.candidate.physical_size
              and r.whitened < first.whitened), None)    # it removes some of what is left
    return second, other_kind


def refit_singles(pair, ranked: list[Ranked], evaluator, log) -> list[Ranked]:
    """Each single of ``pair`` (([first, second], joint)) fitted again, alone on the
    diagnosis's base (its entry in round one's ``ranked``: a second found on top of the
    first has the first in its base), from its values in the joint fit and the joint's
    failure instant, under the joint's floor.  A single fitted from the scan can end in a
    local minimum (an unbalance's phase and the failure instant trade off: on a simulated
    3e-5 kg m at phase 0 the single stopped at 0.70 rad, 19 floor units, and a runout
    partner took the rest), and a pair is only evidence against the best fit of each of
    its singles.  Returns each single (of round one) at the better of its two fits."""
    parts, joint = pair
    offset = joint.candidate.offset(joint.z)
    out = []
    for part, z_part in zip(parts, joint.candidate.parts_z(joint.z)):
        single = next((r for r in ranked if r.name == part.name and r.kind != "joint"), None)
        if single is None or single.candidate.physical_size != len(z_part):
            continue
        z0 = single.candidate.timed_z(z_part, offset) if single.candidate.timed else np.asarray(z_part, float)
        fit = fit_candidate(single.candidate, evaluator, z0, max_nfev=evaluator.policy.refit_evaluations,
                           weights=joint.floor)
        floor, whitened = own_floor(evaluator, fit.model)
        log(f"{single.name} alone from the joint fit's values -> error {fit.error:.4g} (whitened {whitened:.3g}; "
            f"was {single.whitened:.3g})")
        if whitened < single.whitened:
            refit = Ranked(single.candidate, fit.z, fit.error, fit.model, True, whitened=whitened)
            refit.floor, refit.fit = floor, fit
            single = refit
        out.append(single)
    return out
