"""When the consistency check flags a shared coordinate, the forms whose variable could
carry the difference, fitted jointly over all drops (docs/forms.md, "Campaigns").

A flag says that one value of, say, ``contact_friction.mu`` does not serve every drop:
the model's form is wrong.  The forms built on that coordinate (``Form.companion``, or a
coefficient that spans it) are the laws whose local variable could make the drops'
constants differ: a friction coefficient that changes with the slip speed or the normal
load takes, in each drop, the value of its law weighted by that drop's contacts.  So:

1. **Start.** Each drop's own constant m_i (its converged drop-by-drop fit, with its
   standard error s_i) is its law's normal-force-weighted mean, ~ the law at the drop's
   pivot x_i (``law.visited_range``'s third entry, one simulation of the drop's own fit).
   The weighted line m_i = a + c1 x_i / scale is the form's first start (the constant a,
   the first coefficient c1): the drops' disagreement, read as a law.  A law on a catalog
   constant is also started tilted about points of the visited range, as the single-record
   tier does, and the fit starts from whichever scores lowest over the drops.
2. **Joint fit** over all drops (``calibrate_campaign``: the shared constant, the form's
   coefficients, the other shared parts, each drop's offset), refitted under its own floor
   until converged; the second coefficient only when the first does not reach the floor.
3. **Proposal** when the joint fit reaches the floor on every drop, passes the nested test
   against the catalog's joint fit (``verdict.partner_claimed``, the evidence of all drops
   added, both under the form's floors), its coefficients' 95 % intervals exclude zero,
   and the consistency check run again with the form shows no flag.  Two forms passing
   alike (within the policy's decisive in information criterion): ambiguous, none proposed.
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..effects import get_effect
from ..fitting.coordinates import DEFAULT_RATIO
from ..fitting.floor import information_criterion
from ..fitting.forms.catalog import FORMS, registered
from ..fitting.forms.law import law_curve, visited_range, CURVE_POINTS
from ..fitting.forms.text import proposal_lines
from ..fitting.forms.bases import TILTS, tilt_pivots, tilt_share
from ..fitting.verdict import partner_claimed
from .calibrate import JointFitOptions, calibrate_campaign, drop_by_drop, drop_fit
from .consistency import consistency, coordinate_names

FORM_ROUNDS = 2             # a joint form fit's refits under its own floor


def forms_for(coordinate: str, forms=FORMS) -> list:
    """The forms whose variable could carry a flagged ``part.parameter``'s difference: the
    forms built on that catalog constant (``Form.companion``: friction's mu), or on that
    rig parameter (``Form.rig_law``, or a coefficient that spans it: the contact form and
    ``contact_stiffness``, the mount form and ``mount_stiffness``).  Never a limits-only
    form (the tier cannot fit it)."""
    part = coordinate.split(".", 1)[0]
    return [f for f in forms if not f.limits_only
            and (f.companion == part or part in f.rig_law or part in f.spans(max(f.orders)))]


def _built_on(form, coordinate: str) -> bool:
    return bool(forms_for(coordinate, (form,)))


def campaign_forms(campaign, joint, checks, evaluators, log=None, forms=FORMS) -> dict:
    """The forms tier of a campaign whose ``checks`` flag a coordinate of ``joint`` (the
    catalog's joint fit): {"flagged", "tried", "proposed" (None or the law), "ambiguous"};
    {} when nothing is flagged or no form builds on what is."""
    log = log or (lambda text: None)
    flagged = [c for c in checks if c["flagged"]]
    candidates = list(dict.fromkeys(f for c in flagged for f in forms_for(c["coordinate"], forms)))
    if not candidates:
        return {}
    with registered(forms):      # the forms' effects exist only while the tier runs
        tried = [_try(form, campaign, joint, flagged, evaluators, log) for form in candidates]
        proposal, ambiguous = _select(tried, evaluators[0].policy)
        return {"flagged": [c["coordinate"] for c in flagged], "tried": [_row(t) for t in tried],
                "ambiguous": ambiguous, "proposed": None if proposal is None else _proposed(proposal)}


def _effects_of(joint) -> tuple[list, list]:
    parts = joint.candidate.physical.parts or [joint.candidate.physical]
    return [p.name for p in parts if p.kind == "effect"], [p.name for p in parts if p.kind == "parameter"]


def _start(form, joint, flagged, campaign, evaluators) -> list[dict]:
    """The form's starts from the drops' disagreement (the module doc, 1): first the drops'
    constants m_i against the form's gain at each drop's pivot, g_i (``_gain``: how much
    the form's first coefficient moves the constant the catalog's law would need there),
    on the weighted line m_i = a + c1 g_i, its slope clipped into the coefficient's range,
    the line through the drops' weighted centre.  For a friction form g_i = x_i / scale,
    and the law tilted about the visited range follows (``_ranked_starts`` ranks them)."""
    check = next(c for c in flagged if _built_on(form, c["coordinate"]))
    part, constant = check["coordinate"].split(".", 1)
    values = np.array([d["value"] for d in check["drops"]], float)
    sigma = np.array([max(abs(d["interval"][1] - d["interval"][0]) / 2 / evaluators[0].policy.interval_z, 1e-12)
                      for d in check["drops"]], float)
    rig = part != form.companion
    pivots, highest = [], 0.0
    for record, model in zip(campaign.records, joint.models()):
        value = float(values[len(pivots)])
        # a rig parameter's pivot under the joint's value: a drop fitted stiffer penetrates less
        # in its own model, which would read the law's stiffening backwards
        drop_model = model if rig else model.with_effect(part, {constant: value})
        visited = visited_range(form, drop_model, record)
        highest = max(highest, visited[1] / form.scale)
        # a rig parameter's linear constant is set by a drop's hardest contacts: its largest value
        pivots.append(_gain(form, model, part, visited[1]) if rig else visited[2] / form.scale)
    pivots, weights = np.asarray(pivots), 1.0 / sigma ** 2
    slope = np.polyfit(pivots, values, 1, w=1.0 / sigma)[0]
    first = form.coefficients[0]
    slope = float(np.clip(slope, first.lower, first.upper))
    # the line through the drops' weighted centre, its constant inside the effect's range
    centre = float(np.sum(weights * values) / np.sum(weights)), float(np.sum(weights * pivots) / np.sum(weights))
    if rig:
        nominal = campaign.model.load_rig().parameter(part)
        low, high = nominal / DEFAULT_RATIO, nominal * DEFAULT_RATIO
    else:
        bounds = next(p for p in get_effect(form.companion).parameters if p.name == constant)
        low, high = bounds.lower, bounds.upper
    intercept = float(np.clip(centre[0] - slope * centre[1], low, high))
    line = {part: {constant: intercept}, form.effect_name(1): {first.name: slope}}
    if rig:
        return [line]
    # the law tilted about points of the range the drops visited, as the single-record tier
    # starts it (forms.screening.tilted_starts): each drop's constant is its law's mean weighted by
    # its contacts, and on C05-C07 those pivots sit low, so the drops' line (mu 0.074, c1
    # 0.099) ended at 1.73 floor units where the truth (0.06, 0.04) is 0.81
    starts = [line]
    for pivot in tilt_pivots(centre[1], highest):
        for tilt in TILTS:
            c = tilt * first.typical
            starts.append({part: {constant: float(np.clip(centre[0] - tilt_share(first, c, pivot), low, high))},
                           form.effect_name(1): {first.name: c}})
    return starts


def _ranked_starts(form, starts: list, joint, evaluators, log) -> list[dict]:
    """``starts`` ranked by how their models score over the drops, lowest first (RMS of
    each drop's whitened error under its evaluator's weights, every drop at its joint
    fit's offset), all submitted at once."""
    if len(starts) == 1:
        return starts
    models = joint.models()
    futures = [[e.submit(m.with_effects(start)) for e, m in zip(evaluators, models)] for start in starts]
    scores = [float(np.sqrt(np.mean([e.score(f.result()) ** 2 for e, f in zip(evaluators, row)]))) for row in futures]
    order = [int(k) for k in np.argsort(scores)]
    log(f"campaign forms: {form.name}: best of {len(starts)} starts {starts[order[0]]} (whitened "
        f"{scores[order[0]]:.3g}; the drops' line {scores[0]:.3g})")
    return [starts[k] for k in order]


def _other_valley(form, ranked: list) -> dict | None:
    """The best of ``ranked`` (starts, best first) whose first coefficient differs from the
    best's: another tilt of the law, the start of a second fit."""
    name, first = form.effect_name(1), form.coefficients[0].name
    return next((s for s in ranked[1:] if s[name][first] != ranked[0][name][first]), None)


GAIN_STEP = 1e-3        # relative step of the rig parameter in the law's slope


def _gain(form, model, key: str, x: float) -> float:
    """How much the rig parameter ``key`` of the catalog's law at ``x`` must change to do what
    one unit of the form's first coefficient does there: (law(c = 1) - law(c = 0)) /
    (d law / d key), the form's linear reading of a drop's own constant."""
    value = float(model.parameters[key]) if key in model.parameters else float(model.load_rig().parameter(key))
    first = form.coefficients[0]
    plain = float(form.law(model, [x])[0])
    moved = float(form.law(model.with_effect(form.effect_name(1), {first.name: 1.0}), [x])[0])
    stiffer = float(form.law(model.with_parameters({key: value * (1.0 + GAIN_STEP)}), [x])[0])
    slope = (stiffer - plain) / (value * GAIN_STEP)
    return (moved - plain) / slope if slope else 0.0


def _try(form, campaign, joint, flagged, evaluators, log) -> dict:
    effects, parameters = _effects_of(joint)
    ranked = _ranked_starts(form, _start(form, joint, flagged, campaign, evaluators), joint, evaluators, log)
    start = {**joint.values, **ranked[0]}
    log(f"campaign forms: {form.name} from {start}")
    if form.companion is None:
        # a rig parameter's fit starts at the model's value (``start_of``): the form's start puts it there
        campaign = replace(campaign, model=campaign.model.with_parameters(
            {k: start[k][k] for k in parameters if k in start}))
    options = JointFitOptions(floor_rounds=FORM_ROUNDS)
    fits, policy = [], evaluators[0].policy
    # a coefficient that spans a rig parameter fitted beside it adds nothing (the contact
    # form's c1 beside contact_stiffness): those orders are not tried
    for order in (o for o in form.orders if not form.spans(o) & set(parameters)):
        name = form.effect_name(order)
        if order > 1:       # the rest as fitted, the new coefficient off
            start = dict(fits[-1].values)
            start[name] = {**start.pop(form.effect_name(order - 1)), form.coefficients[order - 1].name: 0.0}
        fit = calibrate_campaign(campaign, effects + [name], parameters, start=start, evaluators=evaluators,
                                 options=options)
        other = _other_valley(form, ranked) if order == 1 and fit.whitened > policy.correct_model else None
        if other is not None:
            # short of what a correct model leaves (inside the floor's margin or not): maybe
            # another valley of the law (as forms.tier._found_at_first_order).  On C05-C07
            # (0.16.0) the best start (mu 0.068, c1 0.04) ended at 1.63 floor units with a law
            # 21 % off the truth; the drops' centre a hair apart had picked c1 0.06, and the
            # fit from it reached 0.79
            again = calibrate_campaign(campaign, effects + [name], parameters, start={**joint.values, **other},
                                       evaluators=evaluators, options=options)
            log(f"campaign forms: {name} from {other} -> whitened {again.whitened:.3g}")
            fit = again if again.whitened < fit.whitened else fit
        drops = ", ".join(f"{d['whitened']:.3g}" for d in fit.drops)
        log(f"campaign forms: {name} -> whitened {fit.whitened:.3g} (drops {drops})")
        fits.append(fit)
        if all(d["whitened"] <= policy.explained for d in fit.drops):
            break
    chosen = fits[-1]
    return {"form": form, "fits": fits, "chosen": chosen, "records": campaign.records,
            **_tests(chosen, joint, form, campaign, effects, parameters, evaluators, log)}


def _tests(chosen, joint, form, campaign, effects, parameters, evaluators, log) -> dict:
    """The nested test against the catalog's joint fit, the coefficients' intervals, and
    the consistency check again with the form."""
    policy = evaluators[0].policy
    residuals = np.concatenate([e.evaluate(m).residuals for e, m in zip(evaluators, chosen.models())])
    catalog = np.concatenate([e.evaluate(m).residuals for e, m in zip(evaluators, joint.models())])
    floor = chosen.floor
    count = floor.effective_count(residuals)
    w_with, w_without = floor.whitened(residuals), floor.whitened(catalog)
    extra = chosen.candidate.physical_size - joint.candidate.physical_size
    own = chosen.intervals.get(next(k for k in chosen.values if k.startswith(form.name)), {})
    reaches = all(d["whitened"] <= policy.explained for d in chosen.drops)
    passed = partner_claimed(count, w_without, w_with, extra, policy)
    excludes = bool(own) and all(lo > 0 or hi < 0 for lo, hi in own.values())
    checks = []
    if reaches and passed and excludes:
        log(f"campaign forms: {form.name}: consistency again, each drop refitted alone")
        fits = drop_by_drop(campaign, [k for k in chosen.values if k not in parameters], parameters,
                            evaluators=evaluators, start=chosen.values)
        checks = consistency([drop_fit(f) for f in fits], coordinate_names(fits[0].candidate.physical),
                             fits[0].z)
    return {"nested": {"count": count, "whitened_without": w_without, "whitened_with": w_with,
                       "extra_parameters": extra, "passed": passed,
                       "information_criterion": information_criterion(count, w_with, chosen.candidate.physical_size)},
            "reaches_floor": reaches, "coefficients_exclude_zero": excludes, "consistency": checks,
            "consistent": bool(checks) and not any(c["flagged"] for c in checks)}


def _select(tried, policy):
    passing = sorted((t for t in tried if t["reaches_floor"] and t["nested"]["passed"]
                      and t["coefficients_exclude_zero"] and t["consistent"]),
                     key=lambda t: t["nested"]["information_criterion"])
    if not passing:
        return None, []
    best = passing[0]
    rivals = [t for t in passing[1:] if t["nested"]["information_criterion"] - best["nested"]["information_criterion"]
              < policy.decisive]
    if rivals:
        return None, [best["form"].name] + [t["form"].name for t in rivals]
    return best, []


def _row(t) -> dict:
    return {"form": t["form"].name, "port": t["form"].port, "variable": t["form"].variable,
            "fits": [{"parameters": f.values, "whitened_error": f.whitened,
                      "drops_whitened": [d["whitened"] for d in f.drops]} for f in t["fits"]],
            "nested_test": t["nested"], "reaches_floor": t["reaches_floor"],
            "coefficients_exclude_zero": t["coefficients_exclude_zero"],
            "consistency": [{k: c.get(k) for k in ("coordinate", "drops", "chi2", "dof", "p_value", "flagged")}
                            for c in t["consistency"]], "consistent": t["consistent"]}


def _proposed(t) -> dict:
    """The law over the range the drops visited (the widest drop's), with its band."""
    form, fit = t["form"], t["chosen"]
    high = max(visited_range(form, model, record)[1] for record, model in zip(t["records"], fit.models()))
    n = fit.candidate.physical_size
    x = np.linspace(0.0, high, CURVE_POINTS)
    curve = law_curve(form, fit.candidate.physical, fit.z[:n], fit.covariance, x)
    effect = next(k for k in fit.values if k.startswith(form.name))
    law = curve["law"]
    return {"form": form.name, "effect": effect, "port": form.port, "variable": form.variable,
            "law_quantity": form.law_quantity, "basis": form.basis, "coefficients": fit.values[effect],
            "intervals": fit.intervals, "parameters": fit.values, "visited_range": [0.0, high],
            "outside_visited_range": "not constrained", "curve": curve,
            "whitened_before": t["nested"]["whitened_without"], "whitened_after": t["nested"]["whitened_with"],
            "drops_whitened": [d["whitened"] for d in fit.drops],
            "sentence": f"a {form.law_quantity.split(' (')[0]} {'growing' if law[-1] > law[0] else 'falling'} with "
                        f"{form.variable.split(' (')[0]} at the {form.port} makes the drops consistent: whitened "
                        f"{t['nested']['whitened_without']:.3g} -> {t['nested']['whitened_with']:.3g} floor units "
                        f"over all drops, no coordinate flagged"}


def campaign_form_lines(report: dict) -> list[str]:
    """The campaign forms tier in the text summary: the law in one sentence, else why not."""
    if not report:
        return []
    proposed = report.get("proposed")
    if proposed:
        return proposal_lines(proposed)
    if report.get("ambiguous"):
        return ["beyond the catalog: " + " and ".join(report["ambiguous"]) + " make the drops consistent "
                "about equally well: these drops cannot tell the laws apart; no law proposed"]
    return [f"beyond the catalog: no form built on {', '.join(report['flagged'])} reaches the floor on every "
            "drop, passes the nested test and makes the drops consistent; no law proposed"]
