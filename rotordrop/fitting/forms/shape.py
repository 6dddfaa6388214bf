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
and where it reaches the floor too, what the record says of the shape decides
(``told``):

* the next order passes the nested test against the proposal (under its own floor): the
  record tells the higher order, which is proposed in its place;
* else, the proposal's law lies inside the next order's band over the visited range: the
  record cannot tell the two shapes apart, and the reported band is the envelope of both
  orders' bands, the proposed law and its coefficients the lower order's;
* else the next order's band excludes the proposal's law, and no test claims the next
  order: the record tells neither shape, and no law is proposed (``untold``: the port and
  variable found, both orders' fits).  On a 0.4 s drop with a mount stiffening at bearing
  B (c3 = 1) the secant c1 = 0.60 [0.39, 1.00] reached the floor (1.01), the second order
  too (0.92, ending at c1 = 0.52, c3 = 0.38, short of the truth's 0.85), and the envelope
  of both bands missed the true law by up to 59 % (the forms matrix, 0.11.0).
"""
from __future__ import annotations

import numpy as np

from ..calibrate import fit_candidate
from ..ranking import Ranked, own_floor
from ..uncertainty import parameter_uncertainty
from ..verdict import partner_claimed
from .bases import reach
from .law import CURVE_POINTS, law_curve
from .screening import gauss_newton_start, joint_of

LAW_POINTS = 25          # points of the visited range where a start's law is kept the proposal's


def next_order(entry: dict, evaluator, budget: int) -> dict | None:
    """The proposal's form fitted at the next order from ``entry["chosen"]`` (the tier's
    joint candidate on ``entry["base"]``, over ``entry["visited"]``), as {"chosen" (its
    Ranked fit, with its floor), "candidate", "z", "covariance", "intervals", "whitened",
    "order"} where it reaches the floor, else None (the highest order already, or the next
    does not reach it)."""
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
    intervals, covariance = parameter_uncertainty(joint, fit.z, evaluator, floor)
    chosen = Ranked(joint, fit.z, fit.error, fit.model, True, whitened=whitened)
    chosen.floor, chosen.fit = floor, fit
    return {"chosen": chosen, "candidate": joint, "z": fit.z, "covariance": covariance, "intervals": intervals,
            "whitened": whitened, "order": order + 1}


def told(entry: dict, shape: dict | None, evaluator) -> str:
    """What the record tells of the proposal's shape, given its next order ``shape``
    (``next_order``): "its own" (no next order reaches the floor), "next order" (it passes
    the nested test against the proposal under its own floor, and its new coefficient's
    interval excludes zero), "either" (the proposal's law inside the next order's band over
    the visited range: the envelope) or "neither" (the next order's band excludes the
    proposal's law, and no test claims it)."""
    if shape is None:
        return "its own"
    higher, lower = shape["chosen"], entry["chosen"]
    residuals = evaluator.evaluate(higher.model).residuals
    count = higher.floor.effective_count(residuals)
    lower_there = higher.floor.whitened(evaluator.evaluate(lower.model).residuals)
    own = shape["intervals"].get(higher.candidate.parts[-1].name, {})
    newest = list(own.values())[-1] if own else (0.0, 0.0)
    if partner_claimed(count, lower_there, higher.whitened, 1, evaluator.policy) and (newest[0] > 0 or newest[1] < 0):
        return "next order"
    x = np.linspace(*list(entry["visited"])[:2], CURVE_POINTS)
    law = np.asarray(law_curve(entry["form"], lower.candidate, lower.z, entry["covariance"], x)["law"])
    band = law_curve(entry["form"], shape["candidate"], shape["z"], shape["covariance"], x)
    inside = (np.asarray(band["low"]) <= law) & (law <= np.asarray(band["high"]))
    return "either" if bool(np.all(inside)) else "neither"


def untold(entry: dict, shape: dict) -> dict:
    """A law found at a port whose shape the record does not tell (``told``: "neither"):
    not proposed.  What is kept: the form, the base, each order's coefficients and
    whitened error, and a sentence for the summary."""
    form, base = entry["form"], entry["against"]
    orders = []
    for chosen in (entry["chosen"], shape["chosen"]):
        own = chosen.candidate.parts[-1].name
        orders.append({"order": len(chosen.parameters[own]), "coefficients": chosen.parameters[own],
                       "whitened": chosen.whitened})
    said = "; ".join(f"order {o['order']} (" + ", ".join(f"{k} = {v:.3g}" for k, v in o["coefficients"].items())
                     + f") {o['whitened']:.3g}" for o in orders)
    sentence = (f"a law of {form.variable} at the {form.port} ({form.name}) explains the rest on top of "
                f"{base.name} (whitened {entry['nested']['base_whitened']:.3g} -> {orders[0]['whitened']:.3g}), "
                f"but this record cannot tell its shape: {said} floor units, the higher order's band excludes "
                f"the lower's law and no test claims the higher; no law proposed")
    return {"form": form.name, "port": form.port, "variable": form.variable, "on_top_of": base.name,
            "orders": orders, "visited_range": list(entry["visited"])[:2],
            "whitened_before": entry["nested"]["base_whitened"], "sentence": sentence}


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
