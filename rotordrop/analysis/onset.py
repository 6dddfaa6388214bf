"""The failure instant seen in the data: how far a simulated drop must be shifted in time
to fall when the measured one falls (docs/diagnosis.md, "The failure instant").

A rig logs a trigger (an amplifier's enable line, a controller flag), not the instant the
AMB force goes: the physical failure comes some latency after the logged ``t_fail``.
Before the failure the rotor levitates, quasi-static, so shifting a simulation in time
by s is, to first order, the same as failing it s later.  The fall itself (the shaft's
elastic release, then gravity) is the template: the shift that lays the model's fall
onto the record's, over the positions from a little before the earliest failure allowed
to a few milliseconds after the latest, is the estimate of the offset.  Using the
model's own fall as the template matters: a flexible rotor released by its AMBs springs
back faster than gravity alone, and an AMB whose force decays has a softer start; the
same template applied to both records makes the estimate consistent for each model.

    shift = onset_shift(record, simulated)      # s: simulated falls `shift` too early
    aligned = shifted(simulated, shift.value)
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..planes import POSITION_COLUMNS
from ..chain.model import MAX_OFFSET
from ..records import DropRecord

FALL_SPAN = 6e-3             # s: the fall compared, after the latest failure allowed
GRID_STEP = 2.5e-5           # s: the coarse grid of trial shifts, refined parabolically


@dataclass(frozen=True)
class OnsetShift:
    """``value``: the shift (s) to add to the simulated drop's failure instant so that it
    falls with the record; ``sigma``: its standard error under white noise of the
    record's level (s), from the curvature of the misfit; ``misfit``: RMS misfit at the
    best shift (m)."""
    value: float
    sigma: float
    misfit: float


def _channels(record: DropRecord) -> list[np.ndarray]:
    return [np.asarray(record.x[p] if axis == "x" else record.y[p], float)
            for axis, p in (c.split("_") for c in POSITION_COLUMNS)]


def _span(record: DropRecord, max_offset: float) -> np.ndarray:
    t = record.t
    return (t >= record.t_fail - max_offset - 1e-3) & (t <= record.t_fail + max_offset + FALL_SPAN)


def _misfit(t: np.ndarray, measured: list[np.ndarray], simulated: list[np.ndarray], sim_t: np.ndarray,
            shift: float) -> float:
    """Sum of squares over the channels of measured - simulated(t - shift), each channel's
    mean difference removed (a static offset is not a failure instant)."""
    total = 0.0
    for m, s in zip(measured, simulated):
        d = m - np.interp(t - shift, sim_t, s)
        total += float(np.sum((d - d.mean()) ** 2))
    return total


def onset_shift(record: DropRecord, simulated: DropRecord, noise_sigma: float | None = None,
                max_offset: float = MAX_OFFSET) -> OnsetShift:
    """The time shift (s, within +- ``max_offset``) that lays ``simulated``'s fall onto
    ``record``'s; both share the logged t_fail.  ``noise_sigma``: the record's position
    noise std (m), for the standard error (default: from the misfit itself)."""
    mask = _span(record, max_offset)
    t = record.t[mask]
    measured = [c[mask] for c in _channels(record)]
    sim_channels = _channels(simulated)
    grid = np.arange(-max_offset, max_offset + 0.5 * GRID_STEP, GRID_STEP)
    costs = np.array([_misfit(t, measured, sim_channels, simulated.t, s) for s in grid])
    k = int(np.argmin(costs))
    best, curvature = float(grid[k]), 0.0
    if 0 < k < grid.size - 1:
        # the minimum of the parabola through the best grid point and its neighbours, then
        # the curvature there from a finer three-point stencil
        a, b, c = costs[k - 1], costs[k], costs[k + 1]
        denominator = a - 2 * b + c
        if denominator > 0:
            best = float(grid[k] + 0.5 * GRID_STEP * (a - c) / denominator)
        h = 0.1 * GRID_STEP
        around = [_misfit(t, measured, sim_channels, simulated.t, best + d) for d in (-h, 0.0, h)]
        curvature = (around[0] - 2 * around[1] + around[2]) / h ** 2
    cost = _misfit(t, measured, sim_channels, simulated.t, best)
    n = sum(m.size for m in measured)
    variance = noise_sigma ** 2 if noise_sigma is not None else cost / max(n - len(measured) - 1, 1)
    # least squares: var(shift) = 2 sigma^2 / (d^2 SSE / ds^2)
    sigma = float(np.sqrt(2.0 * variance / curvature)) if curvature > 0 else float("inf")
    return OnsetShift(best, sigma, float(np.sqrt(cost / max(n, 1))))


def shifted(record: DropRecord, shift: float) -> DropRecord:
    """``record`` with every channel delayed by ``shift`` s (read at t - shift; held at the
    ends), its logged t_fail unchanged: a simulation that fails ``shift`` later, to first
    order (the rotor levitates quasi-statically before the failure)."""
    if shift == 0.0:
        return record
    t = record.t

    def delay(values):
        return np.interp(t - shift, t, np.asarray(values, float))
    return replace(record, x={p: delay(v) for p, v in record.x.items()}, y={p: delay(v) for p, v in record.y.items()},
                   speed=delay(record.speed), forces={k: delay(v) for k, v in record.forces.items()})
