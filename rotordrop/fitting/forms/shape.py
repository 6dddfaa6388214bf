"""The band of a proposed law that carries the basis's next order (docs/forms.md, "The
shape of a law the record cannot tell").

The tier proposes the fewest coefficients that reach the floor (parsimony), and its 95 %
band is that fit's: the band of a law *in that basis*.  Where the next order reaches the
floor too, the record cannot tell the two shapes apart, and the lower order's band alone
claims a shape the record never showed: a mount stiffening at one bearing (c3 = 1,
co-simulated) reached the floor as that mount's linear re-tuning (c1 = 0.73 [0.42, 1.04]),
a secant of the true law over the displacements visited, 72 % off it near zero where the
band said +-20 %.  So the next order is fitted from the best of the proposal with its new
coefficient off, tilted and reaching into its range (one Gauss-Newton step from each, the
tier's budget), and where it reaches the floor too the reported band is the envelope of
both orders' bands; the proposed law and its coefficients stay the lower order's.
"""
from __future__ import annotations

import numpy as np

from ..calibrate import fit_candidate
from ..ranking import own_floor
from ..uncertainty import parameter_uncertainty
from .bases import TILTS


RANGE_FRACTIONS = (0.25, 0.5, 1.0)    # of a new coefficient's upper bound, beside the tilts


def next_order(entry: dict, joint_of, evaluator, budget: int, start_of) -> dict | None:
    """The proposal's form fitted at the next order from ``entry["chosen"]`` (``joint_of(form,
    order, base)``: the tier's joint candidate and start; ``start_of(joint, z, floor)``: its
    Gauss-Newton start), as {"candidate", "z", "covariance", "whitened", "order"} where it
    reaches the floor, else None (the highest order already, or the next does not reach it)."""
    form, chosen = entry["form"], entry["chosen"]
    order = len(chosen.parameters[chosen.candidate.parts[-1].name])
    if order >= len(form.coefficients):
        return None
    joint, z0 = joint_of(form, order + 1, entry["base"])
    z = np.asarray(chosen.z, float)
    if z.size + 1 == z0.size:       # else a coefficient that spans the base replaced it: the tier's own start
        z0 = np.insert(z, joint.physical_size - 1, 0.0)   # the new coefficient off, the rest as fitted
    fit = fit_candidate(joint, evaluator, _best_start(joint, z0, form.coefficients[order], evaluator, chosen.floor,
                                                      start_of), max_nfev=budget, weights=chosen.floor)
    floor, whitened = own_floor(evaluator, fit.model)
    if not whitened <= evaluator.policy.explained:
        return None
    _, covariance = parameter_uncertainty(joint, fit.z, evaluator, floor)
    return {"candidate": joint, "z": fit.z, "covariance": covariance, "whitened": whitened, "order": order + 1}


def _best_start(joint, z0, coefficient, evaluator, floor, start_of):
    """The new coefficient off, at each of the tier's TILTS x its typical value and at
    RANGE_FRACTIONS of its upper bound (a strong curvature: the typical is a screening's
    probe, a small one), the rest re-tuned by one Gauss-Newton step from each: the
    lowest-scoring.  From the proposal alone, or from the tilts alone, the fit stayed where
    the first order was (a mount stiffening, c3 = 1 against a typical of 0.05: its second
    order ended beside the linear secant, the true law outside both bands)."""
    own = joint.parts[-1].name
    starts = [z0]
    reach = [tilt * coefficient.typical for tilt in TILTS] + [f * coefficient.upper for f in RANGE_FRACTIONS]
    for value in reach:
        values = {name: dict(v) for name, v in joint.values(z0).items()}
        values[own][coefficient.name] = value
        try:
            starts.append(np.clip(joint.to_z(values, joint.offset(z0)), *joint.bounds()))
        except (ValueError, ArithmeticError):
            continue
    stepped = [start_of(joint, z, floor) for z in starts]
    scores = [evaluator.score(evaluator.evaluate(joint.model(z)), floor) for z in stepped]
    return stepped[int(np.argmin(scores))]


def widened(curve: dict, other: dict) -> dict:
    """``curve``'s band widened to hold ``other``'s (the envelope), its law unchanged."""
    out = dict(curve)
    out["low"] = list(map(float, np.minimum(curve["low"], other["low"])))
    out["high"] = list(map(float, np.maximum(curve["high"], other["high"])))
    return out
