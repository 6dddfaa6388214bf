"""The forms tier (docs/forms.md): when the catalog leaves a record unexplained, propose
the missing force law at one port from the residual, by the diagnosis's own statistics.

    form = propose_form(diagnosis, evaluator, log)     # diagnose() calls it when unexplained

The method, in order:

1. The base: the catalog's best single explanation (its fit, its floor), or the
   baseline when none was fitted; and the same explanation fitted afresh from its own
   start (``forms.bases``), from which the forms that lowered the first base are
   screened and fitted again (the landscape is rough: where the catalog's fit ended
   decides where a form's local fit can go).  The nested test is always against the
   stronger of the two.
2. Screening: each form's first coefficient jointly with the base's parameters, from
   the best of tilted starts (the law pivoting about the catalog's compromise at a few
   points of the visited range; the coefficient at multiples of its typical value and on
   towards its bounds, ``forms.bases.reach``), each scored under its own floor, then one Gauss-Newton
   step and a short fit (SCREEN_EVALUATIONS); only a ranking: the best SCREENED_FITS forms that lower the
   base's whitened error, and are competitive with the best (``ranking.competitive``), are fitted further.
3. Fits, the fewest coefficients first (parsimony): each form is fitted jointly with the
   base's own parameters (a coefficient that spans a catalog candidate replaces it, as
   does a form whose law takes the base's place at its port: ``Form.replaces``), the
   catalog effect its law builds on (friction forms: ``contact_friction``'s mu) and the
   failure instant's offset; a second coefficient only when the first does not reach the
   floor.
   A limits-only form (``Form.limits_only``: the race drag) is neither screened nor
   fitted; it gets its detection limit by a scan (``forms.scan_limits``).
4. Proposal: a form is proposed only when it reaches the floor (whitened <= the policy's explained),
   passes the nested test against the base under its own floor
   (``verdict.partner_claimed``: the likelihood ratio over the dispersion beats the
   coefficients' BIC price by the policy's decisive), has every coefficient's 95 % interval
   excluding zero, and no other form comes within the policy's decisive of its information criterion
   (two ports explaining alike: the record cannot tell them apart, and nothing is proposed).
5. The shape (``forms.shape``): the proposal's next order fitted; where it reaches the
   floor too, the record tells the higher order (proposed instead), either shape (the
   band the envelope of both) or neither (no law proposed: ``shape_untold``).
6. What is reported (``forms.law``): the law as a curve with its 95 % band over the range
   the drop visited, the coefficients with their intervals, the error before and after in
   floor units, the phase where it mattered; detection limits for every form not proposed.
"""
from __future__ import annotations

import numpy as np

from ..calibrate import fit_candidate
from ..floor import information_criterion
from ..ranking import Ranked, competitive, own_floor
from ..uncertainty import parameter_uncertainty
from ..verdict import alike, partner_claimed
from ...progress import stage
from .bases import catalog_best, restarted
from .catalog import FORMS, registered
from .law import law_report, phase_of_gain, visited_range
from .scan_limits import form_limits
from .screening import gauss_newton_start, joint_of, screen
from .shape import next_order, told, untold

FORM_EVALUATIONS = 6        # least-squares evaluations of one form's joint fit
SCREENED_FITS = 2           # forms fitted after screening


def propose_form(diagnosis, evaluator, log=None, forms=FORMS, visited=visited_range) -> dict:
    """The forms tier's report for an unexplained ``diagnosis`` (its ranking and final
    model, on ``evaluator``): {"proposed": {...} or None, "tried": [...],
    "detection_limits": {...}, "ambiguous": [...]}.  ``visited(form, model, record)``:
    the range of the form's variable the drop visited (default: one simulation)."""
    log = log or (lambda text: None)
    with registered(forms):
        stage("forms: screening")
        return _tier(diagnosis, evaluator, log, forms, visited)


def _tier(diagnosis, evaluator, log, forms, visited) -> dict:
    base = catalog_best(diagnosis, evaluator)
    base_floor = base.floor or evaluator.floor_of(base.model)
    screened = _screened(base, [f for f in forms if not f.limits_only], evaluator, visited, log)
    fitted = [_fit_orders(form, base, evaluator, floor, log, z)
              for form, _, z, floor in _to_fit(screened, base, evaluator)]
    # the same explanation fitted afresh from its start (forms.bases): the forms the record
    # showed evidence for (they lowered the base) are screened and fitted from there too
    fresh = restarted(base, evaluator, getattr(diagnosis, "floor", None)) \
        if screened and not _found_at_first_order(fitted, base, evaluator) else None
    if fresh is not None:
        log(f"forms: {base.name} fitted afresh from its start -> whitened {fresh.whitened:.3g}")
        again = _screened(fresh, [entry[0] for entry in screened], evaluator, visited, log)
        fitted += [{**_fit_orders(form, fresh, evaluator, floor, log, z), "start": "its fresh refit"}
                   for form, _, z, floor in _to_fit(again, fresh, evaluator)]
    proposal, ambiguous = _select(fitted, [b for b in (base, fresh) if b is not None], evaluator, log)
    catalog_alike = _catalog_alike(diagnosis, base, evaluator)
    conditional = None
    in_series = [n for n in catalog_alike if proposal is not None and n in proposal["form"].in_series]
    if in_series:
        conditional, proposal = conditional_on(proposal, base, in_series), None
        log(f"forms: {conditional['form']} found on top of {base.name} only; {', '.join(in_series)}, in series "
            "with its port, explains the record alike: not proposed")
    shape_untold = None
    if proposal is not None:
        stage("forms: the law and its band")
        proposal["visited"] = list(visited(proposal["form"], proposal["chosen"].model, evaluator.record))
        proposal, shape_untold = _shaped(proposal, [b for b in (base, fresh) if b is not None], evaluator, log)
    # a form found (proposed, conditional on its base, or its shape untold) gets no detection limit:
    # it was seen, and a limit on top of a base that re-tuned its linear part would read as its absence
    # (a contact stiffening c2 = 1 co-simulated, conditional: |c2| < 0.40 on top of contact_stiffness)
    found = proposal["form"].name if proposal is not None else (conditional or shape_untold or {}).get("form")
    not_proposed = [f for f in forms if f.name != found]
    limits, not_constrained = form_limits(base.model, not_proposed, evaluator, base_floor)
    fitted_forms = {r["form"] for r in fitted}
    report = {"base": {"name": base.name, "whitened_error": base.whitened, "model": base.model.describe()},
              "restarted_base": None if fresh is None else {"whitened_error": fresh.whitened,
                                                            "model": fresh.model.describe()},
              "tried": [_tried_row(r) for r in fitted] + [{"form": f.name, "screened_only": True}
                                                         for f, _, _, _ in screened if f not in fitted_forms],
              "detection_limits": limits, "not_constrained": not_constrained, "ambiguous": ambiguous,
              "proposed": None,
              "explained_below": evaluator.policy.explained,
              "catalog_alike": catalog_alike, "conditional": conditional, "shape_untold": shape_untold}
    if proposal is not None:
        report["proposed"] = law_report(proposal, proposal["against"], evaluator)
    return report


def _shaped(proposal: dict, bases: list, evaluator, log) -> tuple[dict | None, dict | None]:
    """(the proposal as the record tells its shape, or None; the untold shape, or None):
    the next order fitted (``forms.shape.next_order``) and what the record tells of it
    (``shape.told``): the next order proposed in its place (and its own next tried), the
    proposal standing with the envelope of both bands, or no law proposed."""
    while True:
        shape = next_order(proposal, evaluator, FORM_EVALUATIONS)
        verdict = told(proposal, shape, evaluator)
        if shape is not None:
            log(f"forms: {shape['chosen'].name} -> whitened {shape['whitened']:.3g}: the record tells {verdict}")
        if verdict == "neither":
            return None, untold(proposal, shape)
        if verdict != "next order":
            proposal["next_order"] = shape if verdict == "either" else None
            return proposal, None
        chosen = shape["chosen"]
        nested, against = _nested(chosen, bases, evaluator)
        proposal = {**proposal, "chosen": chosen, "intervals": shape["intervals"], "covariance": shape["covariance"],
                    "nested": nested, "against": against, "excludes_zero": True,
                    "gain_phase": phase_of_gain(chosen, against, evaluator)}


def _catalog_alike(diagnosis, base, evaluator) -> list[str]:
    """The catalog explanations the diagnosis could not tell from ``base``: of those it
    lists as ambiguous, the singles whose information criterion comes within the policy's
    decisive of ``base``'s (``verdict.alike``, the test that made it undecided).  A
    diagnosis is undecided too where a pair's partner fails its nested test, and then it
    lists its top two without their being alike: the hidden-effect matrix's soft mount at
    B, read through fitted zeros, ended on the pair bb_offset + mount_stiffness (9.8 floor
    units, the partner not claimed), and the mount law found on top of the bearing offset
    (14 -> 0.76, c1 -0.80 for the truth's -0.8) was withheld as conditional on a
    mount_stiffness that alone left 35.8."""
    named = [n for n in (getattr(diagnosis, "ambiguous", None) or []) if n != base.name]
    singles = [r for r in diagnosis.ranking if r.name in named and r.kind != "joint" and np.isfinite(r.whitened)]
    if not singles:
        return []
    floor = base.floor or evaluator.floor_of(base.model)
    count = floor.effective_count(evaluator.evaluate(base.model).residuals)
    return [r.name for r in alike(base, singles, count, evaluator.policy)]


def conditional_on(proposal: dict, base, catalog_alike: list) -> dict:
    """A form that passed on top of the catalog's best, where the diagnosis found another
    catalog explanation alike that re-tunes the form's own port (``catalog_alike``: of the
    form's ``in_series``, its own linear law and the springs in series with it): not
    proposed, because its law is conditional on which of them it was added to.  On D13
    (a contact stiffening with the penetration, in series with the race and mount
    springs) the form passed on top of a recalibrated mount stiffness with a band that
    missed the true law everywhere below 8 um of penetration, while a stiffer contact
    explained the record alike: a record that cannot tell two springs in series apart
    cannot tell the law of one of them either.  An alike explanation elsewhere (D14's
    bearing offset beside its friction, both far from the floor) leaves the form's
    proposal standing: it does not re-tune the law the form departs from.
    What is kept: the form, the base, the alike explanations, its coefficients as found
    there and the errors before and after (floor units)."""
    chosen, form = proposal["chosen"], proposal["form"]
    own = chosen.candidate.parts[-1].name
    before, after = proposal["nested"]["base_whitened"], chosen.whitened
    there = ", ".join(f"{k} = {v:.3g}" for k, v in chosen.parameters.get(own, {}).items())
    sentence = (f"a law of {form.variable} at the {form.port} ({form.name}: {there} there) explains the rest on "
                f"top of {base.name} (whitened {before:.3g} -> {after:.3g}), but {' and '.join(catalog_alike)} explains "
                f"the record as well as {base.name}: this record cannot tell that law from a stiffer or softer "
                f"linear {' or '.join([base.name] + list(catalog_alike))}; no law proposed")
    return {"form": form.name, "port": form.port, "variable": form.variable,
            "on_top_of": base.name, "catalog_alike": list(catalog_alike),
            "coefficients_there": chosen.parameters.get(own, {}),
            "whitened_before": before, "whitened_after": after, "sentence": sentence}


def _found_at_first_order(fitted, base, evaluator) -> bool:
    """Whether the first start already found what a second could only repeat: a form whose
    single coefficient leaves what a correct model leaves (the policy's ``correct_model``),
    passes the nested test against ``base`` and excludes zero (the fewest coefficients
    there are).  The fresh start exists for a law the first start's local fits cannot
    reach (on D14 at 0.6.0 they ended at a wrong two-coefficient law); once one
    coefficient reaches the floor there is nothing more parsimonious to find, and on D14
    (0.7.0+) the fresh start cost 45 % of the tier's simulations to end at the same law
    (c1's interval equal to three digits).  Reaching only the explained margin is not
    enough: on D14 read through fitted zeros the first start ended in another valley of
    the same law, c1 0.015 for 0.033 at 2.43 floor units (the truth 0.75, a ridge of 5.1
    between them), under explained by 0.07, and its next order fitted a wrong curve."""
    proposal, _ = _select(fitted, [base], evaluator, lambda text: None)
    return proposal is not None and len(proposal["chosen"].candidate.parts[-1].coordinates) == 1 \
        and proposal["chosen"].whitened <= evaluator.policy.correct_model


def _to_fit(screened: list, base, evaluator) -> list:
    """The screened forms fitted in full: the best SCREENED_FITS, each only where its
    screening score is competitive with the best's (``ranking.competitive``, the catalog's
    ``fit_top`` rule: a form far behind the best after screening cannot win a fit, nor
    reach the floor to rival it).  On D14 friction vs slip (4.19 floor units after
    screening, the best 0.73) took ~55 simulations to end at 4.21."""
    best = screened[0][1] if screened else base.whitened
    return [entry for entry in screened[:SCREENED_FITS] if competitive(entry[1], best, base.whitened, evaluator.policy)]


def _screened(base, forms, evaluator, visited, log) -> list[tuple]:
    """The screening from ``base``, kept where it lowers the base's whitened error."""
    screened = screen(base, forms, evaluator, visited, log)
    for form, score, _, _ in screened:
        log(f"forms: screened {form.name} -> whitened {score:.3g} (base {base.whitened:.3g})")
    return [entry for entry in screened if entry[1] < base.whitened]


def _fit_orders(form, base, evaluator, floor, log, z_screen) -> dict:
    """The form fitted at each order until one reaches the floor (order 1 from its
    screening fit)."""
    stage(f"forms: fitting {form.name}")
    fits, z_start = [], None
    for order in form.orders:
        joint, z0 = joint_of(form, order, base)
        if order == 1:
            z0 = z_screen
        elif z_start is not None and z_start.size + 1 == z0.size:
            z0 = np.insert(z_start, joint.physical_size - 1, 0.0)   # the new coefficient off, the rest as fitted
            z0 = gauss_newton_start(joint, z0, evaluator, floor)
        fit = fit_candidate(joint, evaluator, z0, max_nfev=FORM_EVALUATIONS, weights=floor)
        floor_there, whitened = own_floor(evaluator, fit.model)
        ranked = Ranked(joint, fit.z, fit.error, fit.model, True, whitened=whitened)
        ranked.floor, ranked.fit = floor_there, fit
        fits.append(ranked)
        log(f"forms: {joint.name} -> error {fit.error:.4g} (whitened {whitened:.3g})")
        z_start = fit.z
        if whitened <= evaluator.policy.explained:
            break
        floor = floor_there
    return {"form": form, "fits": fits, "base": base}


def _nested(ranked: Ranked, bases: list, evaluator) -> tuple[dict, Ranked]:
    """(the nested test, the base it is against) of a form's fit against the catalog's
    explanation, both under the form's floor: against the stronger of ``bases`` there (the diagnosis's fit and its
    fresh refit, forms.bases), so that a start can make a form easier to find, never
    easier to claim."""
    floor = ranked.floor
    residuals = evaluator.evaluate(ranked.model).residuals
    count = floor.effective_count(residuals)
    base_whitened, against = min(((floor.whitened(evaluator.evaluate(b.model).residuals), k)
                                  for k, b in enumerate(bases)))
    extra = ranked.candidate.size - bases[against].candidate.size
    return {"count": count, "base_whitened": base_whitened, "whitened": ranked.whitened, "extra_parameters": extra,
            "against": "the diagnosis's fit" if against == 0 else "its fresh refit",
            "likelihood_ratio": count * (base_whitened ** 2 - ranked.whitened ** 2),
            "dispersion": max(1.0, ranked.whitened ** 2),
            "passed": partner_claimed(count, base_whitened, ranked.whitened, extra),
            "information_criterion": information_criterion(count, ranked.whitened, ranked.candidate.size)}, \
        bases[against]


def _select(fitted, bases, evaluator, log):
    """(the proposal or None, the names of forms that explain alike): the passing fit of
    lowest information criterion over every form and start; another form within the
    policy's decisive of it makes the record ambiguous (a form's other start is no rival)."""
    candidates = []
    for entry in fitted:
        fits = entry["fits"]
        reaching = [r for r in fits if r.whitened <= evaluator.policy.explained]
        chosen = reaching[0] if reaching else min(fits, key=lambda r: r.whitened)
        entry["chosen"] = chosen
        entry["nested"], entry["against"] = _nested(chosen, bases, evaluator)
        entry["reaches_floor"] = chosen.whitened <= evaluator.policy.explained
        if entry["reaches_floor"] and entry["nested"]["passed"]:
            intervals, covariance = parameter_uncertainty(chosen.candidate, chosen.z, evaluator, chosen.floor)
            own = intervals.get(chosen.candidate.parts[-1].name, {})
            entry["intervals"], entry["covariance"] = intervals, covariance
            entry["excludes_zero"] = bool(own) and all(lo > 0 or hi < 0 for lo, hi in own.values())
            log(f"forms: {chosen.name}: nested test passed, coefficients {own} "
                f"{'exclude' if entry['excludes_zero'] else 'do not exclude'} zero")
            if entry["excludes_zero"]:
                candidates.append(entry)
    if not candidates:
        return None, []
    candidates.sort(key=lambda e: e["nested"]["information_criterion"])
    best = candidates[0]
    rivals = [e for e in fitted if e["form"] is not best["form"] and e["reaches_floor"]
              and e["nested"]["information_criterion"] - best["nested"]["information_criterion"]
              < evaluator.policy.decisive]
    if rivals:
        return None, [best["form"].name] + list(dict.fromkeys(e["form"].name for e in rivals))
    best["gain_phase"] = phase_of_gain(best["chosen"], best["against"], evaluator)
    return best, []


def _tried_row(entry) -> dict:
    chosen = entry.get("chosen")
    return {"form": entry["form"].name, "port": entry["form"].port, "variable": entry["form"].variable,
            "started_from": entry.get("start", "the diagnosis's fit"),
            "fits": [{"name": r.name, "parameters": r.parameters, "whitened_error": r.whitened} for r in entry["fits"]],
            "reaches_floor": entry.get("reaches_floor", False),
            "nested_test": {k: v for k, v in entry.get("nested", {}).items()},
            "coefficients_exclude_zero": entry.get("excludes_zero"),
            "chosen": chosen.name if chosen is not None else None}
