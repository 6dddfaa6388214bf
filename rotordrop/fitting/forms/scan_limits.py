"""Detection limits by a scan, for the forms the tier reports but never fits (``Form.limits_only``,
docs/forms.md, "Inner-race drag").

The inner race's drag is the case: under Coulomb friction the journal feels mu F_n along
the slip whatever the race spins at, so while the journal slips on the race (most of a
drop) the race's drag changes only the race's own spin, which is not measured; it shows
only in when the slip ends.  Its residual is not linear in the coefficient (it saturates
once the drag delays the race's catching up past the record's end), so the linearised
bound of ``fitting.limits`` (one probe step from zero) can exclude a drag the record
does not exclude: on a full co-simulated drop made with c1 = 4 the error falls from zero
to c1 = 2 and is flat from 2 to 8.

So each coefficient is scanned, alone, over its range (SCAN_MULTIPLES x its typical value, about
clipped to its bounds) on top of the base, under the base's floor, and a value is
excluded only when the likelihood-ratio statistic n_eff (W(c)^2 - W_base^2) / max(1, W_base^2)
exceeds z95^2 (3.84, one coefficient): the nested test's statistic of ``verdict.partner_claimed``
at the 95 % level.  The bound on each side is the first excluded value scanned; where no
value is excluded the bound is the coefficient's range, and the form is "not constrained
by this record" (on the other side a value may be excluded: a smaller drag than the
catalog's).  The base's other parameters are held (a conditional limit: refitting
them could only widen it).
"""
from __future__ import annotations

import numpy as np

from ..calibrate import effect_candidate
from ..limits import detection_limits

SCAN_MULTIPLES = (-2.0, -1.0, 1.0, 4.0, 16.0)   # x the coefficient's typical value


def scan_values(coefficient) -> list[float]:
    """The scanned values of one coefficient, each side outward from zero, clipped to its bounds."""
    values = {float(np.clip(m * coefficient.typical, coefficient.lower, coefficient.upper)) for m in SCAN_MULTIPLES}
    values.discard(0.0)
    return sorted(values, key=abs)


def scan_limits(form, model, evaluator, floor) -> tuple[dict, bool]:
    """({effect: {coefficient: 95 % bound}}, whether no coefficient is constrained: every
    bound its range's end, nothing excluded on the side that sets it) of ``form`` at its highest order on top of ``model`` under
    ``floor``.  The scan's simulations are submitted together."""
    base = evaluator.evaluate(model)
    if base.failed is not None:
        return {}, False
    name = form.effect_name(max(form.orders))
    zero = {c.name: 0.0 for c in form.coefficients}
    jobs = [(c, v, evaluator.submit(model.with_effect(name, {**zero, c.name: v})))
            for c in form.coefficients for v in scan_values(c)]
    count = floor.effective_count(base.residuals)
    w0 = floor.whitened(base.residuals)
    threshold = evaluator.policy.interval_z ** 2
    bounds, constrained = {}, False
    for c in form.coefficients:
        reach = {1.0: (max(c.upper, 0.0), False), -1.0: (abs(min(c.lower, 0.0)), False)}   # unexcluded: the range
        for side in (1.0, -1.0):
            for coefficient, value, future in jobs:
                if coefficient is not c or np.sign(value) != side:
                    continue
                evaluation = future.result()
                w = float("inf") if evaluation.failed is not None else floor.whitened(evaluation.residuals)
                if count * (w ** 2 - w0 ** 2) / max(1.0, w0 ** 2) > threshold:
                    reach[side] = (abs(value), True)
                    break                                                   # outward: the first excluded
        bound, excluded = max(reach.values())
        bounds[c.name] = bound
        constrained = constrained or excluded
    return {name: bounds}, not constrained


def form_limits(model, forms, evaluator, floor) -> tuple[dict, list]:
    """(95 % detection limits of each of ``forms``, at its highest order on top of ``model``;
    the limits-only forms this record does not constrain at all).  A limits-only form's
    limit is its scan's (``scan_limits``: its residual is not linear in its size), the
    others' the linearised one of ``fitting.limits``."""
    candidates = [effect_candidate(model, f.effect_name(max(f.orders))) for f in forms if not f.limits_only]
    limits = detection_limits(model, candidates, evaluator, floor)
    not_constrained = []
    for form in (f for f in forms if f.limits_only):
        bounds, unconstrained = scan_limits(form, model, evaluator, floor)
        limits.update(bounds)
        if unconstrained:
            not_constrained.append(form.effect_name(max(form.orders)))
    return limits, not_constrained
