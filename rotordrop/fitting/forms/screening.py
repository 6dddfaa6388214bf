"""The forms tier's screening (docs/forms.md, "The selection", step 1): each form's first
coefficient, jointly with the base's parameters, from the best of its starts (tilted about
the catalog's compromise, and on towards its bounds), each scored under its own floor, then
one Gauss-Newton step and a short fit.  Only a ranking: ``forms.tier`` fits the best and
makes the nested test.  Also the joint candidate of a form on a base (``joint_of``), which
the tier's fits and ``forms.shape`` start from."""
from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numpy as np

from ..calibrate import effect_candidate, fit_candidate, joint_candidate
from ..ranking import Ranked, competitive, own_floor
from ..uncertainty import whitened_jacobian
from .bases import TILTS, reach, tilt_pivots, tilt_share
from .catalog import Form

SCREEN_EVALUATIONS = 5      # least-squares evaluations of a form's screening fit
SCREEN_STARTS = 3           # short fits per form, from its best starts
SIDE_BY_SIDE = 6            # screening starts whose floors are measured at once (the pool stays busy)


def parts_of(form: Form, order: int, base: Ranked) -> tuple[list, np.ndarray]:
    """The joint candidate's parts (the base's, the companion's, the form's) and the
    physical z to start from (the base's fit, the companion at the model's value, the
    form off).  The base's effect is left out where the form's law takes its place
    (``Form.spans``, ``Form.replaces``): an AMB residual fitted on top of ``amb_decay``
    keeps the decay's exponential share beside its own and stalls there (a co-simulated
    drop with 30 % of the AMB's force left at the failure: amb_decay 6.39, the form on
    top of it 6.32 floor units; benchmarks/forms_matrix.py)."""
    model = base.candidate.base
    replaced = form.spans(order) | set(form.replaces)
    parts, z = [], []
    if base.candidate.physical_size and base.name not in replaced:
        parts.append(base.candidate)
        z.append(base.candidate.physical_z(base.z))
    if form.companion and base.name != form.companion:
        companion = effect_candidate(model, form.companion)
        values = model.effects.get(form.companion)
        parts.append(companion)
        z.append(companion.to_z(values) if values else companion.physical_z(companion.off_z()))
    own = effect_candidate(model, form.effect_name(order))
    parts.append(own)
    z.append(own.physical_z(own.off_z()))
    return parts, np.concatenate(z) if z else np.zeros(0)


def joint_of(form, order, base):
    parts, z_physical = parts_of(form, order, base)
    joint = joint_candidate(base.candidate.base, parts, with_offset=True)
    return joint, joint.timed_z(z_physical, base.candidate.offset(base.z))


def screen(base, forms, evaluator, visited, log=None) -> list[tuple]:
    """Each form's first coefficient from the best of its tilted starts
    (``tilted_starts``, about several pivots), each scored under its own floor, then one
    Gauss-Newton step and a short fit (SCREEN_EVALUATIONS) jointly with the base's
    parameters under that floor: [(form, whitened, z, floor)], best first.  Only a
    ranking: the nested test is the proposal's.  Not under the base's floor: it holds the
    base's own unpredictability (the chaotic bouncing of a wrong law, measured by its
    nudged twin), under which the true law's neighbourhood on D14 scores 13.8 against the
    base's 4.9 (under its own floor 1.4); nor under noise and allowance alone, which
    penalise the true law's own chaotic part and ranked a local minimum above it.

    A form none of whose starts lowers the base's whitened error is fitted from its best
    start near the catalog's fit (``_starts``) only, and only if one Gauss-Newton step from
    there lowers the score (else its
    entry is that start, which ``_screened`` then drops): on D14 three of five forms ended
    their three short fits exactly at the base (the form off), about 80 simulations each,
    40 % of the tier's time on forms it could not keep; friction vs slip, whose best start
    was the base too, still gets its one fit (it lowered the base, 4.89 -> 4.24).

    A form whose starts lower the base is fitted from its best start; the landscape is
    rough, so its next best starts (up to SCREEN_STARTS in all) get short fits too, but
    only where its first is competitive with the best form's first (``ranking.competitive``,
    the catalog screening's rule): each short fit costs ~35 simulations with a bearing
    offset's four coordinates beside it, and a 0.4 s drop with a mount stiffening at one
    bearing had six forms lowering the base, 630 of its tier's 1200 simulations on
    forms ranked behind the one it proposed."""
    first = [_first_screen(form, base, evaluator, visited, log) for form in forms]
    scores = [entry["best"][1] for entry in first if entry["best"] is not None]
    best_score = min(scores) if scores else base.whitened
    out = []
    for entry in first:
        best = entry["best"]
        if entry["rough"] and best is not None and competitive(best[1], best_score, base.whitened, evaluator.policy):
            with ThreadPoolExecutor(SCREEN_STARTS - 1) as threads:      # side by side
                fits = list(threads.map(entry["fit_from"], entry["order"][1:SCREEN_STARTS]))
            for fit in fits:                                         # the first best, in the starts' order
                if fit[1] < best[1]:
                    best = fit
        if best is not None:
            out.append(best)
    return sorted(out, key=lambda entry: entry[1])


def _first_screen(form, base, evaluator, visited, log) -> dict:
    """One form's starts scored and its first short fit: {"best": (form, whitened, z,
    floor) or None, "rough": whether its starts lowered the base (its next best starts
    may be fitted too), "order": the finite starts, best first, "fit_from": a short fit
    from the k-th start}."""
    joint, z0 = joint_of(form, 1, base)
    starts, near = _starts(form, joint, z0, list(visited(form, base.model, evaluator.record)))
    for z in starts:
        evaluator.submit(joint.model(z))                                  # side by side
    with ThreadPoolExecutor(min(len(starts), SIDE_BY_SIDE)) as threads:  # the floors too
        scored = list(threads.map(lambda z: _own_floor_score(joint.model(z), evaluator), starts))
    order = [k for k in np.argsort([score for score, _ in scored]) if np.isfinite(scored[k][0])]
    if order and log is not None:
        log(f"forms: {form.name}: best of {len(starts)} starts whitened {scored[order[0]][0]:.3g}")

    def fit_from(k):
        floor = scored[k][1]
        return _short_fit(form, joint, gauss_newton_start(joint, starts[k], evaluator, floor), evaluator, floor)

    lowering = bool(order) and scored[order[0]][0] < base.whitened
    best = None
    if order and not lowering:
        k = next((k for k in order if k < near), order[0])   # the best near the catalog's fit
        z_start = gauss_newton_start(joint, starts[k], evaluator, scored[k][1])
        if np.array_equal(z_start, starts[k]):                   # not even the linearised step helps
            best = (form, scored[k][0], starts[k], scored[k][1])
        else:
            best = _short_fit(form, joint, z_start, evaluator, scored[k][1])
    elif lowering:
        best = fit_from(order[0])
    return {"best": best, "rough": lowering, "order": order, "fit_from": fit_from}


def _starts(form, joint, z0, span) -> tuple[list, int]:
    """(the screening's starts, how many of them come first as *near* the catalog's fit):
    z0 and the tilts about each pivot (the load-weighted mean, the middle and two thirds of
    ``span``, the visited range), then the coefficient on towards its bounds (the rest of
    its ``reach``) about the weighted pivot alone (each start costs its floor: D14's tier
    took 919 simulations with the reach about all three pivots, 750 with the tilts alone).
    A far start earns a fit only by lowering the base by itself: one that does not is no
    direction a step from the catalog's fit should take (a far start that scored best of
    those that did not lower the base took the AMB residual's one Gauss-Newton step, which
    went nowhere, where the best tilt's step had led to the truth: forms matrix, seed 12)."""
    first = form.coefficients[0]
    tilts = [tilt * first.typical for tilt in TILTS]
    weighted = span[2] if len(span) > 2 else 0.5 * span[1]
    near = [z0] + [z for pivot in tilt_pivots(weighted, span[1])
                   for z in tilted_starts(form, joint, z0, pivot / form.scale, tilts)[1:]]
    far = tilted_starts(form, joint, z0, weighted / form.scale, reach(first)[len(TILTS):])[1:]
    near = list({tuple(np.round(z, 12)): z for z in near}.values())   # a form with no constant: one set
    kept = {tuple(np.round(z, 12)) for z in near}
    far = [z for z in far if tuple(np.round(z, 12)) not in kept]
    return near + far, len(near)


def _short_fit(form, joint, z_start, evaluator, floor) -> tuple:
    """(form, whitened under its own floor, z, that floor) of a screening fit from ``z_start``."""
    fit = fit_candidate(joint, evaluator, z_start, max_nfev=SCREEN_EVALUATIONS, weights=floor)
    own = _own_floor_score(fit.model, evaluator)
    return form, own[0], fit.z, own[1]


def _own_floor_score(model, evaluator):
    """(whitened error under the model's own floor, that floor), inf where it fails."""
    if evaluator.evaluate(model).failed is not None:
        return float("inf"), None
    floor, whitened = own_floor(evaluator, model)
    return whitened, floor


def tilted_starts(form: Form, joint, z0, pivot: float, values) -> list[np.ndarray]:
    """z0 and the form's first coefficient at each of ``values`` (a part of its ``reach``:
    TILTS x its typical value, then on towards its bounds), the law kept at ``pivot`` (in
    the form's scaled variable) where the form builds on a catalog constant (friction's mu): the catalog's
    fit is a compromise of the law over the range, so a tilted law pivots about a point
    inside it (which one depends on where the record weighs the law most: the
    load-weighted mean, the middle, two thirds of the range)."""
    start = joint.values(z0)
    own = form.effect_name(1)
    first = form.coefficients[0]
    lo, hi = joint.bounds()
    starts = [np.asarray(z0, float)]
    for value in values:
        moved = {name: dict(v) for name, v in start.items()}
        moved[own][first.name] = value
        if form.companion and form.companion in moved:
            constant = next(iter(moved[form.companion]))
            moved[form.companion][constant] -= tilt_share(first, value, pivot)
        try:
            z = joint.to_z(moved, joint.offset(z0))
        except (ValueError, ArithmeticError):
            continue
        starts.append(np.clip(z, lo, hi))
    return starts


def gauss_newton_start(candidate, z0, evaluator, floor) -> np.ndarray:
    """One Gauss-Newton step from z0 (clipped into the bounds), if it lowers the whitened
    error: the bounded trust-region fit creeps along a coordinate near its bound (the
    base's friction coefficient, a new coefficient from zero), so it starts where the
    linearised problem's minimum is."""
    z0 = np.asarray(z0, float)
    lo, hi = candidate.bounds()
    jacobian = whitened_jacobian(candidate, evaluator, z0, floor)
    r0 = evaluator.objective(evaluator.evaluate(candidate.model(z0)), floor)
    step = -np.linalg.lstsq(jacobian, r0, rcond=None)[0]
    z1 = np.clip(z0 + step, lo + 1e-6 * (hi - lo), hi - 1e-6 * (hi - lo))
    score0 = evaluator.score(evaluator.evaluate(candidate.model(z0)), floor)
    score1 = evaluator.score(evaluator.evaluate(candidate.model(z1)), floor)
    return z1 if score1 < score0 else z0
