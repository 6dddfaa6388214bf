"""Where the forms tier starts (docs/forms.md, "The selection"): the catalog's best single
explanation as the diagnosis left it, and the same explanation fitted afresh from its own
start.

Why two: the landscape of a drop with a wrong force law is rough (a friction law changes
the bouncing regime: on D14, (mu, c1) = (0.100, 0.033) leaves 0.8 floor units and (0.102,
0.040) leaves 21), so where the catalog's fit ends decides where the form's local fits
can go.  The diagnosis's own fit is the most polished constant (under the floor of its
own chaotic bouncing, after polish and a pair's refit); a fresh fit of the same candidate
from its start under the baseline's floor ends at another compromise of the same law.
The tier runs from both and keeps what the same statistics prefer (the nested test is
always against the better of the two, the strongest catalog explanation).
"""
from __future__ import annotations

import numpy as np

from ..calibrate import fit_candidate, offset_candidate, start_of
from ..ranking import Ranked, own_floor

RESTART_EVALUATIONS = 10     # least-squares evaluations of the fresh fit (a calibration's budget)
TILTS = (-2.0, -1.0, 0.5, 1.0, 1.5, 2.0, 3.0)   # starts, x a coefficient's typical (screening, shape, campaign)
LADDER_RATIO = 2.5           # beyond the tilts, each start this far from the last, towards a bound
INSIDE_BOUND = 0.9           # the last start on a side, as a fraction of that bound


def reach(coefficient) -> list[float]:
    """The values a coefficient's starts take (forms.screening's, forms.shape's next
    order): TILTS x its typical value, then on towards each bound, LADDER_RATIO apart, the
    last at INSIDE_BOUND of it.  The typical is a probe's step, small beside the range a
    law may need: a mount at bearing B at a fifth of its stiffness (c1 = -0.8, the hidden
    matrix) lay beyond the tilts' -0.4 .. 0.6, and the tier proposed nothing; a mount
    stiffening (c3 = 1 against a typical of 0.05) beyond the tilts' 0.15."""
    values = [tilt * coefficient.typical for tilt in TILTS]
    for bound in (coefficient.upper, coefficient.lower):
        last = max(values) if bound > 0 else min(values)
        if bound == 0 or last * bound <= 0:
            continue
        while abs(last) < INSIDE_BOUND * abs(bound):
            last = last * LADDER_RATIO
            if abs(last) >= INSIDE_BOUND * abs(bound):
                last = INSIDE_BOUND * bound
            values.append(last)
    return values


def tilt_pivots(weighted: float, top: float) -> list[float]:
    """The points a tilted law pivots about (forms.screening, campaign.forms), in the units
    given: ``weighted`` (where the record weighs the law most, its contacts' load-weighted
    mean), the middle and two thirds of the visited range's ``top``.  The catalog's fit is
    a compromise of the law over the range, so which point it holds depends on the drop."""
    return sorted({weighted, 0.5 * top, 0.7 * top})


def tilt_share(coefficient, value: float, pivot: float) -> float:
    """What the coefficient c_k at ``value`` adds to the law at ``pivot`` (in the form's
    scaled variable), value pivot^k: a tilted start takes it off the catalog constant the
    form builds on, so that the law keeps its value there (forms.screening, campaign.forms)."""
    return value * pivot ** int(coefficient.name[1:])


def catalog_best(diagnosis, evaluator) -> Ranked:
    """The catalog's best fitted single (not a pair), else the baseline itself."""
    for r in diagnosis.ranking:
        if r.fitted and r.kind != "joint" and r.candidate.physical_size > 0 and np.isfinite(r.whitened):
            return r
    model = diagnosis.final_model
    floor, whitened = own_floor(evaluator, model)
    candidate = offset_candidate(model)
    base = Ranked(candidate, candidate.off_z(), diagnosis.final_error, model, True, whitened=whitened)
    base.floor = floor
    return base


def start_z(candidate) -> np.ndarray:
    """The candidate's own start, as a calibration starts it: an effect at the model's
    values, else its typical ones; a rig parameter at the model's value; the failure
    instant at the model's."""
    model = candidate.base
    return candidate.to_z(start_of(candidate, model), model.t_fail_offset)


def restarted(base: Ranked, evaluator, weights=None) -> Ranked | None:
    """``base``'s candidate fitted afresh from its start (``start_z``) under ``weights``
    (the baseline's floor: what a first calibration weighs by), scored under its own
    floor; None when there is nothing to refit, or when it ends where ``base`` is as far
    as the record can tell: the two models' residuals differ by less than one floor unit
    (RMS, under ``base``'s floor), so the forms would start from the same point."""
    candidate = base.candidate
    if candidate.physical_size == 0 or candidate.kind not in ("effect", "parameter"):
        return None
    fit = fit_candidate(candidate, evaluator, start_z(candidate), max_nfev=RESTART_EVALUATIONS,
                        weights=weights if weights is not None else evaluator.weights)
    there, here = evaluator.evaluate(base.model), evaluator.evaluate(fit.model)
    if here.failed is not None:
        return None
    floor = base.floor or evaluator.floor_of(base.model)
    if floor.whitened(here.residuals - there.residuals) < 1.0:
        return None
    floor, whitened = own_floor(evaluator, fit.model)
    fresh = Ranked(candidate, fit.z, fit.error, fit.model, True, whitened=whitened)
    fresh.floor, fresh.fit = floor, fit
    return fresh
