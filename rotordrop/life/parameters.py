"""The bearing's parameters as trends see them: physical values, one per coordinate of a
fit's candidate, with their covariance carried over from the fit's dimensionless z by the
coordinates' Jacobian (docs/life.md, "What drifts").

A coordinate with one name (friction's mu, a rig parameter) trends in its physical value:
a rig parameter's z is its log-ratio to the model it was fitted from, which moves from
drop to drop (each starts from the previous one), so only the value compares across
drops.  A coordinate of several names (a magnitude with its angle) trends in its z.
"""
from __future__ import annotations

import numpy as np

from ..campaign.calibrate import physical_candidate
from ..errors import InputError

STEP = 1e-6                # z step of the Jacobian's central difference


def coordinate_slices(candidate) -> list[tuple[str, object, slice]]:
    """(part name, coordinate, its slice of z) of a physical candidate, in z's order."""
    out, start = [], 0
    for part, coordinates in candidate.groups():
        if part == "t_fail_offset":
            continue
        for c in coordinates:
            out.append((part, c, slice(start, start + c.size)))
            start += c.size
    return out


def names_of(candidate) -> list[str]:
    """``part.parameter`` of every trend variable (``part.zK`` for a multi-name coordinate)."""
    names = []
    for part, c, where in coordinate_slices(candidate):
        if c.size == 1 and len(c.names) == 1:
            names.append(f"{part}.{c.names[0]}")
        else:
            names += [f"{part}.z{k}" for k in range(c.size)]
    return names


def physical_vector(candidate, z) -> np.ndarray:
    z, out = np.asarray(z, float), []
    for part, c, where in coordinate_slices(candidate):
        if c.size == 1 and len(c.names) == 1:
            out.append(float(c.values(list(z[where]))[c.names[0]]))
        else:
            out += list(z[where])
    return np.array(out, float)


def jacobian(candidate, z) -> np.ndarray:
    """d(physical vector)/dz at z (a central difference per coordinate)."""
    z = np.asarray(z, float)
    size = len(physical_vector(candidate, z))
    out = np.zeros((size, z.size))
    for k in range(z.size):
        h = np.zeros(z.size)
        h[k] = STEP
        out[:, k] = (physical_vector(candidate, z + h) - physical_vector(candidate, z - h)) / (2 * STEP)
    return out


def physical_covariance(candidate, z, covariance_z) -> np.ndarray:
    j = jacobian(candidate, z)
    return j @ np.asarray(covariance_z, float) @ j.T


def to_z(candidate, vector) -> np.ndarray:
    """The candidate's z of a physical vector (the inverse of ``physical_vector``)."""
    vector, out = list(np.asarray(vector, float)), []
    for part, c, where in coordinate_slices(candidate):
        if c.size == 1 and len(c.names) == 1:
            out += list(c.to_z({c.names[0]: vector.pop(0)}))
        else:
            out += [vector.pop(0) for _ in range(c.size)]
    return np.array(out, float)


def values_dict(candidate, vector) -> dict:
    """part -> {parameter: value} of a physical vector (a multi-name coordinate through z)."""
    return candidate.values(to_z(candidate, vector)) if candidate.parts else \
        {candidate.name: candidate.values(to_z(candidate, vector))}


def model_with(base, effects, parameters, vector):
    """``base`` with the set's (``effects``, rig ``parameters``) physical ``vector``;
    InputError where a value lies outside its coordinate's range (never clipped)."""
    candidate = physical_candidate(base, effects, parameters)
    z = to_z(candidate, vector)
    reached = physical_vector(candidate, z)
    if not np.allclose(reached, vector, rtol=1e-9, atol=0.0):   # a coordinate clips at its bound
        outside = [f"{name} {v:.4g}" for name, v, r in zip(names_of(candidate), vector, reached)
                   if not np.isclose(r, v, rtol=1e-9, atol=0.0)]
        raise InputError(f"{', '.join(outside)} outside the parameter's range")
    return candidate.model(z)
