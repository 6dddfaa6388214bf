"""Fit coordinates: physical parameters <-> dimensionless z of order one, chosen so that
the residual is as smooth in z as it can be made (the rules are in
``rotordrop.fitting.calibrate``'s module doc)."""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from ..chain.model import MAX_OFFSET
from ..effects import Effect, EffectParameter
from ..errors import InputError
from .policy import DEFAULT_POLICY

DEFAULT_RATIO = DEFAULT_POLICY.parameter_ratio   # rig parameters are fitted within nominal x/÷ this
SCAN_POINTS = 4              # global scan: points per log-scaled coordinate ...
SCAN_FRACTIONS = (1 / 12, 1 / 6, 1 / 3, 2 / 3)   # ... fractions of a linear range, per side
SCAN_ANGLES = 6              # ... angles per magnitude-angle pair
LOG_DECADES_BELOW = 3.0      # a log parameter whose lower bound is 0 starts 3 decades below typical
PINNED = DEFAULT_POLICY.pinned   # a coordinate within this share of its range of a bound is pinned there
OFFSET_STEP = 2.5e-4         # s: one unit of the failure-instant coordinate (the default diff_step: 7.5 us,
                             # a seventh of a sample at 20 kHz; the fall moves smoothly with it)


class CalibrationError(InputError):
    """A calibration request is invalid (unknown effect, parameter, bad bounds)."""


# ----- coordinates: parameters <-> dimensionless z --------------------------------------
class Coordinate:
    """One or two fit coordinates z for one or two physical parameters."""
    names: tuple[str, ...]

    size = 1

    def bounds(self) -> list[tuple[float, float]]:
        raise NotImplementedError

    def values(self, z) -> dict:
        raise NotImplementedError

    def to_z(self, values: dict) -> list[float]:
        raise NotImplementedError

    def off_z(self) -> list[float]:
        """z where the parameter is (nearly) off: the unchanged model."""
        raise NotImplementedError

    def probe_z(self) -> list[list[float]]:
        """Two screening values of z for a 1-D fit (the off point is the third)."""
        raise NotImplementedError

    def single_probe(self) -> list[float]:
        """The screening value of z when the candidate has several coordinates."""
        raise NotImplementedError

    def scan_z(self) -> list[list[float]]:
        """Points of the global scan over the coordinate's whole range (the off point is
        evaluated anyway): log-spaced where the scale is log, both signs where signed."""
        raise NotImplementedError

    def pinned(self, z, share: float = PINNED) -> list[bool]:
        """Per coordinate: is z at a bound of the parameter's plausible range (within
        ``share`` of it: the policy's ``pinned``)?  A bound that is the effect's off value does not count (there the
        effect is simply off); an angle has none."""
        raise NotImplementedError


def _near(value: float, bound: float, span: float, share: float) -> bool:
    return abs(value - bound) <= share * span


class LinearCoordinate(Coordinate):
    def __init__(self, p: EffectParameter):
        self.p, self.names = p, (p.name,)
        self.step = abs(p.typical - p.off) or (p.upper - p.lower) / 20.0
        self.one_sided = p.off <= p.lower

    def bounds(self):
        return [((self.p.lower - self.p.off) / self.step, (self.p.upper - self.p.off) / self.step)]

    def values(self, z):
        return {self.p.name: float(np.clip(self.p.off + self.step * z[0], self.p.lower, self.p.upper))}

    def to_z(self, values):
        return [(values[self.p.name] - self.p.off) / self.step]

    def off_z(self):
        return [0.0]

    def probe_z(self):
        lo, hi = self.bounds()[0]
        if lo <= -0.5 and hi >= 0.5:                 # room on both sides of off
            return [[max(-1.0, lo)], [min(1.0, hi)]]
        if hi > 0:
            return [[min(1.0, hi)], [min(2.0, hi)]]
        return [[max(-1.0, lo)], [max(-2.0, lo)]]

    def single_probe(self):
        return self.probe_z()[-1] if self.bounds()[0][0] <= -0.5 <= 0.5 <= self.bounds()[0][1] else self.probe_z()[0]

    def pinned(self, z, share=PINNED):
        if self.p.periodic:
            return [False]
        lo, hi = self.bounds()[0]
        return [(_near(z[0], lo, hi - lo, share) and not self.one_sided) or _near(z[0], hi, hi - lo, share)]

    def scan_z(self, fractions=None):
        """``fractions`` (default SCAN_FRACTIONS, a factor-2 progression up to 2/3) of the
        range on each side of off that has room: a parameter off at 0 with a range of 0.6
        scans 0.05, 0.1, 0.2, 0.4."""
        lo, hi = self.bounds()[0]
        return [[side * f] for side in (hi, lo) if abs(side) > 1e-12 for f in (fractions or SCAN_FRACTIONS)]


class LogCoordinate(Coordinate):
    def __init__(self, p: EffectParameter):
        self.p, self.names = p, (p.name,)
        self.floor = p.lower if p.lower > 0 else p.typical * 10 ** -LOG_DECADES_BELOW

    def bounds(self):
        return [(math.log10(self.floor / self.p.typical), math.log10(self.p.upper / self.p.typical))]

    def values(self, z):
        lo, hi = self.bounds()[0]
        return {self.p.name: float(self.p.typical * 10 ** float(np.clip(z[0], lo, hi)))}

    def to_z(self, values):
        value = values[self.p.name]
        return [math.log10(max(value, self.floor) / self.p.typical)]

    def off_z(self):
        lo, hi = self.bounds()[0]
        if self.p.off > 0:          # an effect switched off at a finite value (e.g. a factor of 1)
            return [float(np.clip(math.log10(self.p.off / self.p.typical), lo, hi))]
        return [lo]

    def probe_z(self):
        """The typical value and one decade further from off."""
        lo, hi = self.bounds()[0]
        far = min(1.0, hi) if self.off_z()[0] < 0 else max(-1.0, lo)
        return [[0.0], [far]]

    def single_probe(self):
        return [0.0]

    def pinned(self, z, share=PINNED):
        lo, hi = self.bounds()[0]
        real_floor = self.p.lower > 0 and self.p.lower != self.p.off   # not the artificial floor, not off
        return [(_near(z[0], lo, hi - lo, share) and real_floor) or _near(z[0], hi, hi - lo, share)]

    def scan_z(self):
        """Evenly spaced decades strictly inside the range."""
        lo, hi = self.bounds()[0]
        return [[float(z)] for z in np.linspace(lo, hi, SCAN_POINTS + 2)[1:-1]]


class PolarCoordinate(Coordinate):
    """A magnitude and its angle as Cartesian z = (m/step)(cos a, sin a)."""
    size = 2

    def __init__(self, magnitude: EffectParameter, angle: EffectParameter):
        self.m, self.a, self.names = magnitude, angle, (magnitude.name, angle.name)
        self.step = magnitude.typical if magnitude.typical > 0 else magnitude.upper / 20.0

    def bounds(self):
        limit = self.m.upper / self.step
        return [(-limit, limit), (-limit, limit)]

    def values(self, z):
        magnitude = min(math.hypot(z[0], z[1]) * self.step, self.m.upper)
        angle = math.atan2(z[1], z[0]) if magnitude > 0 else self.a.off
        return {self.m.name: float(max(magnitude, self.m.lower)), self.a.name: float(angle)}

    def to_z(self, values):
        r = values[self.m.name] / self.step
        return [r * math.cos(values[self.a.name]), r * math.sin(values[self.a.name])]

    def off_z(self):
        return [0.0, 0.0]

    def probe_z(self):
        return [[1.0, 0.0], [0.0, 1.0]]

    def pinned(self, z, share=PINNED):
        limit = self.bounds()[0][1]
        return [math.hypot(z[0], z[1]) >= (1.0 - share) * limit, False]   # the magnitude at its upper bound

    def scan_z(self):
        """SCAN_ANGLES angles at the typical magnitude and at 4x it."""
        angles = 2 * np.pi * np.arange(SCAN_ANGLES) / SCAN_ANGLES
        return [[r * float(np.cos(a)), r * float(np.sin(a))] for r in (1.0, 4.0) for a in angles]


class RigCoordinate(Coordinate):
    def __init__(self, key: str, nominal: float, ratio: float = DEFAULT_RATIO):
        if nominal <= 0:
            raise CalibrationError(f"rig parameter {key} = {nominal} cannot be fitted in log scale (must be > 0)")
        self.key, self.nominal, self.ratio, self.names = key, nominal, ratio, (key,)

    def bounds(self):
        return [(-1.0, 1.0)]

    def values(self, z):
        return {self.key: float(self.nominal * self.ratio ** float(np.clip(z[0], -1.0, 1.0)))}

    def to_z(self, values):
        return [math.log(values[self.key] / self.nominal) / math.log(self.ratio)]

    def off_z(self):
        return [0.0]

    def probe_z(self):
        return [[-0.5], [0.5]]

    def single_probe(self):
        return [0.5]

    def pinned(self, z, share=PINNED):
        return [abs(z[0]) >= 1.0 - 2 * share]   # at nominal x/÷ ratio: the range is [-1, 1]

    def scan_z(self):
        return [[-1.0], [-0.5], [0.5], [1.0]]


class OffsetCoordinate(Coordinate):
    """The failure instant's offset from the record's logged t_fail (s), a nuisance of every
    fit (docs/diagnosis.md, "The failure instant"): value = OFFSET_STEP z, within
    +- analysis.onset.MAX_OFFSET."""
    names = ("t_fail_offset",)

    def bounds(self):
        return [(-MAX_OFFSET / OFFSET_STEP, MAX_OFFSET / OFFSET_STEP)]

    def values(self, z):
        lo, hi = self.bounds()[0]
        return {"t_fail_offset": float(OFFSET_STEP * np.clip(z[0], lo, hi))}

    def to_z(self, values):
        return [values["t_fail_offset"] / OFFSET_STEP]

    def off_z(self):
        return [0.0]

    def pinned(self, z, share=PINNED):
        lo, hi = self.bounds()[0]
        return [_near(z[0], lo, hi - lo, share) or _near(z[0], hi, hi - lo, share)]


OFFSET = OffsetCoordinate()


def effect_coordinates(effect: Effect) -> list[Coordinate]:
    """Fit coordinates of an effect's parameters (see the module doc)."""
    coords, params, i = [], list(effect.parameters), 0
    while i < len(params):
        p = params[i]
        nxt = params[i + 1] if i + 1 < len(params) else None
        if not p.periodic and nxt is not None and nxt.periodic and p.lower >= 0:
            coords.append(PolarCoordinate(p, nxt))
            i += 2
            continue
        if p.periodic:   # an angle without a magnitude: fitted linearly over its range
            coords.append(LinearCoordinate(replace(p, off=p.typical)))
        elif p.scale == "log" or (p.off <= p.lower and p.typical > 0 and p.upper >= 10 * p.typical):
            coords.append(LogCoordinate(p))
        else:
            coords.append(LinearCoordinate(p))
        i += 1
    return coords
