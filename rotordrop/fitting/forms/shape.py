"""The band of a proposed law that carries the basis's next order (docs/forms.md, "The
shape of a law the record cannot tell").

The tier proposes the fewest coefficients that reach the floor (parsimony), and its 95 %
band is that fit's: the band of a law *in that basis*.  Where the next order reaches the
floor too, the record cannot tell the two shapes apart, and the lower order's band alone
claims a shape the record never showed: a mount stiffening at one bearing (c3 = 1,
co-simulated) reached the floor as that mount's linear re-tuning (c1 = 0.73 [0.42, 1.04]),
a secant of the true law over the displacements visited, 72 % off it near zero where the
band said +-20 %.  So the next order is fitted from the best of the proposal with its new
coefficient off, and at each value of its reach (``forms.bases.reach``: tilted, then on
towards its bounds) with the law's other coefficients re-solved so that the law over the
visited range stays the proposal's (one Gauss-Newton step from each, the tier's budget),
and where it reaches the floor too the reported band is the envelope of both orders'
bands; the proposed law and its coefficients stay the lower order's.
"""
from __future__ import annotations

import numpy as np

from ..calibrate import fit_candidate
from ..ranking import own_floor
from ..uncertainty import parameter_uncertainty
from .bases import reach
from .screening import gauss_newton_start, joint_of

LAW_POINTS = 25          # points of the visited range where a start's law is kept the proposal's


def next_order(entry: dict, evaluator, budget: int) -> dict | None:
    """The proposal's form fitted at the next order from ``entry["chosen"]`` (the tier's
    joint candidate on ``entry["base"]``, over ``entry["visited"]``), as {"candidate", "z",
    "covariance", "whitened", "order"} where it reaches the floor, else None (the highest
    order already, or the next does not reach it)."""
    form, chosen = entry["form"], entry["chosen"]
    order = len(chosen.parameters[chosen.candidate.parts[-1].name])
    if order >= len(form.coefficients):
        return None
    joint, z0 = joint_of(form, order + 1, entry["base"])
    z = np.asarray(chosen.z, float)
    if z.size + 1 == z0.size:       # else a coefficient that spans the base replaced it: the tier's own start
        z0 = np.insert(z, joint.physical_size - 1, 0.0)   # the new coefficient off, the rest as fitted
    law = _Law(form, joint, np.linspace(0.0, float(entry["visited"][1]), LAW_POINTS))
    fit = fit_candidate(joint, evaluator, _best_start(law, z0, form.coefficients[order], evaluator, chosen.floor),
                        max_nfev=budget, weights=chosen.floor)
    floor, whitened = own_floor(evaluator, fit.model)
    if not whitened <= evaluator.policy.explained:
        return None
    _, covariance = parameter_uncertainty(joint, fit.z, evaluator, floor)
    return {"candidate": joint, "z": fit.z, "covariance": covariance, "whitened": whitened, "order": order + 1}


class _Law:
    """The law of ``form`` at ``x`` (the visited range) as a function of the joint
    candidate's values: linear in the form's coefficients and the companion's constant."""

    def __init__(self, form, joint, x):
        self.form, self.joint, self.x = form, joint, x
        self.own = joint.parts[-1].name

    def at(self, values: dict, offset: float) -> np.ndarray:
        return self.form.law(self.joint.model(self.joint.to_z(values, offset)), self.x)

    def free(self, values: dict, new: str) -> list[tuple[str, str, float]]:
        """(part, name, step) of what a start re-solves: the form's other coefficients and
        the constant of the catalog effect it builds on."""
        out = [(self.own, c.name, c.typical) for c in self.form.coefficients if c.name in values[self.own]
               and c.name != new]
        companion = values.get(self.form.companion) if self.form.companion else None
        if companion:
            constant = next(iter(companion))
            out.append((self.form.companion, constant, 0.1 * max(abs(companion[constant]), 0.01)))
        return out

    def start(self, z0, coefficient, value: float) -> np.ndarray:
        """z0 with ``coefficient`` at ``value`` and the law's other coefficients re-solved
        (least squares over x) so that the law stays z0's where the drop went: a strong
        curvature started on top of the lower order's secant (c3 = 1 beside c1 = 0.69)
        is a law far stiffer than the record, from which one Gauss-Newton step does not
        come back (the next order ended beside the secant, seed 12 of the forms matrix)."""
        offset = self.joint.offset(z0)
        values = {name: dict(v) for name, v in self.joint.values(z0).items()}
        target = self.at(values, offset)
        values[self.own][coefficient.name] = value
        free = self.free(values, coefficient.name)
        if free and self.x[-1] > 0:
            here = self.at(values, offset)
            columns = []
            for part, name, step in free:
                moved = {n: dict(v) for n, v in values.items()}
                moved[part][name] += step
                columns.append((self.at(moved, offset) - here) / step)
            scale = max(float(np.max(np.abs(target))), 1e-300)
            delta = np.linalg.lstsq(np.array(columns).T / scale, (target - here) / scale, rcond=None)[0]
            for (part, name, _), d in zip(free, delta):
                values[part][name] += float(d)
        return np.clip(self.joint.to_z(values, offset), *self.joint.bounds())


def _best_start(law: _Law, z0, coefficient, evaluator, floor):
    """The new coefficient off, and at each value of its ``reach`` with the law kept
    (``_Law.start``), the rest re-tuned by one Gauss-Newton step from each: the
    lowest-scoring.  From the proposal alone, or from the tilts alone, the fit stayed where
    the first order was (a mount stiffening, c3 = 1 against a typical of 0.05: its second
    order ended beside the linear secant, the true law outside both bands)."""
    joint = law.joint
    starts = [z0]
    for value in reach(coefficient):
        try:
            starts.append(law.start(z0, coefficient, value))
        except (ValueError, ArithmeticError, np.linalg.LinAlgError):
            continue
    stepped = [gauss_newton_start(joint, z, evaluator, floor) for z in starts]
    scores = [evaluator.score(evaluator.evaluate(joint.model(z)), floor) for z in stepped]
    return stepped[int(np.argmin(scores))]


def widened(curve: dict, other: dict) -> dict:
    """``curve``'s band widened to hold ``other``'s (the envelope), its law unchanged."""
    out = dict(curve)
    out["low"] = list(map(float, np.minimum(curve["low"], other["low"])))
    out["high"] = list(map(float, np.maximum(curve["high"], other["high"])))
    return out
