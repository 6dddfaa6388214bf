"""Does one value of each shared parameter serve every drop?  (docs/campaigns.md, "The
consistency check")

Each drop is fitted alone (a campaign of one: the same fit, its own offset) and the
drops' values of each coordinate are tested against one common value: with z_i the drop's
fitted coordinate and s_i its standard error (its 95 % half-width / 1.96, the systematic
part included), the weighted mean m = sum(z_i / s_i^2) / sum(1 / s_i^2) and
chi^2 = sum((z_i - m)^2 / s_i^2), which has N - 1 degrees of freedom when one value
holds.  A coordinate is flagged when P(chi^2_{N-1} >= chi^2) < ``ALPHA``: a 1 % chance of
a false flag per coordinate when the model's form is right.  A flag says that the model's
form, not its parameters, is wrong (friction that changes with speed, say): the fit of the
campaign then averages over what differs.  The weighted trend of the value against the
drop's speed is reported with its interval, to say which way it goes.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import stats

from ..confidence import INTERVAL_Z

ALPHA = 0.01                # false-flag probability per coordinate under one common value


@dataclass
class DropFit:
    """One drop's own fit of the shared coordinates: z, their covariance, its values and
    intervals (physical), and its speed (rad/s)."""
    record: str
    speed0: float
    z: np.ndarray
    covariance: np.ndarray
    values: dict
    intervals: dict


def consistency(fits: list[DropFit], names: list[str], joint_z=None) -> list[dict]:
    """Per coordinate (``names``: ``part.parameter`` in z's order): the drops' values, the
    chi-square test of one common value, its p-value and whether it is flagged, and the
    trend against speed.  ``joint_z``: the campaign fit's coordinates, reported beside."""
    out = []
    for k, name in enumerate(names):
        z = np.array([f.z[k] for f in fits], float)
        sigma = np.array([math.sqrt(max(f.covariance[k, k], 0.0)) for f in fits], float)
        entry = {"coordinate": name, "drops": [_drop_entry(f, name) for f in fits]}
        usable = sigma > 0
        if usable.sum() < 2:
            out.append({**entry, "chi2": None, "dof": 0, "p_value": None, "flagged": False,
                        "note": "fewer than two drops pin it down"})
            continue
        w = 1.0 / sigma[usable] ** 2
        mean = float(np.sum(w * z[usable]) / np.sum(w))
        chi2 = float(np.sum(w * (z[usable] - mean) ** 2))
        dof = int(usable.sum() - 1)
        p = float(stats.chi2.sf(chi2, dof))
        entry.update({"chi2": chi2, "dof": dof, "p_value": p, "flagged": bool(p < ALPHA),
                      "weighted_mean_z": mean, "joint_z": None if joint_z is None else float(joint_z[k]),
                      "trend_with_speed": _trend([f.speed0 for f in fits], z, sigma)})
        out.append(entry)
    return out


def _drop_entry(fit: DropFit, name: str) -> dict:
    part, parameter = name.split(".", 1)
    return {"record": fit.record, "speed0": fit.speed0, "value": fit.values.get(part, {}).get(parameter),
            "interval": fit.intervals.get(part, {}).get(parameter)}


def _trend(speeds, z, sigma) -> dict | None:
    """Weighted least-squares slope of z against speed (per rad/s) and its 95 % interval."""
    speeds = np.asarray(speeds, float)
    usable = sigma > 0
    if usable.sum() < 3 or np.ptp(speeds[usable]) == 0:
        return None
    w = 1.0 / sigma[usable] ** 2
    x, y = speeds[usable], z[usable]
    xm = np.sum(w * x) / np.sum(w)
    sxx = np.sum(w * (x - xm) ** 2)
    slope = float(np.sum(w * (x - xm) * (y - np.sum(w * y) / np.sum(w))) / sxx)
    half = INTERVAL_Z / math.sqrt(sxx)
    return {"slope_z_per_rad_s": slope, "interval": [slope - half, slope + half],
            "significant": bool(abs(slope) > half)}


def coordinate_names(candidate) -> list[str]:
    """``part.parameter`` per coordinate of a physical candidate, in z's order (a
    magnitude-angle pair counts as its two Cartesian coordinates, named by its parameters)."""
    names = []
    for part, coordinates in candidate.groups():
        for c in coordinates:
            names += [f"{part}.{n}" for n in c.names][:c.size]
    return names
