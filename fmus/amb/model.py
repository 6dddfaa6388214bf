"""Active magnetic bearing physics (docs/spec/physics.md section 2 and the ``amb_decay`` and
``amb_negative_stiffness`` effects of section 4), one bearing, both axes.

Before the failure instant the AMB is a spring-damper to the stator plus a static lift:
``F = F_lift - k u - c u'``.  At ``t_fail`` it fails: the force vanishes instantly
(baseline), or decays as ``exp(-(t - t_fail)/tau)`` (``amb_decay``), and the residual bias
flux may add a destabilising ``+k_neg u`` (``amb_negative_stiffness``).

The residual form (docs/forms.md, "AMB after failure"): a share w of the AMB's own law
that is left after the failure, a smooth function of the time since it,

    F += w(tau) (F_lift - k u - c u'),   w(tau) = (1 - tau)^2 (c1 + c2 tau) for 0 <= tau < 1, else 0,
    tau = (t - t_fail) / RESIDUAL_TIME,

zero at zero coefficients (the parameters ``residual_c1``, ``residual_c2``; the plain law
then runs untouched, bit for bit), gone RESIDUAL_TIME after the failure with its slope
(so a step across that instant loses nothing to the quadrature).  c1 is the share left at
the failure instant; c2 bends the fade (c2 = 2 c1 is the smooth step 1 - 3 tau^2 + 2 tau^3).

The AMB has no states; over a communication step it returns the exact mean of its
force along the predicted rotor motion ``u(s) = u0 + v0 s + a0 s^2/2``, so that a host
holding the force over the step transfers the right impulse.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields

from ..motion import PlanarMotion
from ..ranges import Range, check_ranges, finite, instant, non_negative, positive

# Gauss-Legendre 3-point rule on [0, 1]: exact for the quintic polynomials met here
# (lift/spring/damper along a quadratic) and accurate to ~1e-9 for the decay factor.
_GAUSS_NODES = (0.5 - math.sqrt(15.0) / 10.0, 0.5, 0.5 + math.sqrt(15.0) / 10.0)
_GAUSS_WEIGHTS = (5.0 / 18.0, 8.0 / 18.0, 5.0 / 18.0)
RESIDUAL_TIME = 0.02     # s: the residual form's time scale (a fall to the backup bearings takes ~7 ms)
RESIDUAL_LIMIT = 10.0    # a residual share beyond this is no correction of a failed AMB


# docs/decisions.md, "Never silently wrong": a levitating AMB has a positive stiffness (with 0
# the rotor's static equilibrium on its AMBs is singular); damping, decay time and the
# residual negative stiffness's magnitude must not be negative.
RANGES = {"stiffness": positive("N/m"), "damping": non_negative("N.s/m"), "lift_x": finite("N"),
          "lift_y": finite("N"), "t_fail": instant("s"), "decay_time": non_negative("s"),
          "negative_stiffness": non_negative("N/m"), "residual_c1": Range(-RESIDUAL_LIMIT, RESIDUAL_LIMIT, "1"),
          "residual_c2": Range(-RESIDUAL_LIMIT, RESIDUAL_LIMIT, "1")}


@dataclass
class AmbParameters:
    stiffness: float = 3.0e5         # k_amb, N/m per axis
    damping: float = 600.0           # c_amb, N s/m per axis
    lift_x: float = 0.0              # static lift F_lift, N (reference rig: half its weight)
    lift_y: float = 42.45877290581794
    t_fail: float = 0.05             # failure instant, s
    decay_time: float = 0.0          # tau of amb_decay, s; 0 = instant failure (effect off)
    negative_stiffness: float = 0.0  # k_neg of amb_negative_stiffness, N/m; 0 = off
    residual_c1: float = 0.0         # the residual form's w(tau) = (1 - tau)^2 (c1 + c2 tau), 1; 0 = off
    residual_c2: float = 0.0

    def __post_init__(self):
        check_ranges(self, RANGES, "AMB: ")

    @classmethod
    def names(cls) -> list[str]:
        return [f.name for f in fields(cls)]


def has_residual_form(p: AmbParameters) -> bool:
    return p.residual_c1 != 0.0 or p.residual_c2 != 0.0


def residual_share(p: AmbParameters, since_failure: float) -> float:
    """w(tau), the share of the AMB's own law left ``since_failure`` s after it failed."""
    tau = since_failure / RESIDUAL_TIME
    if tau >= 1.0:
        return 0.0
    rest = 1.0 - tau
    return rest * rest * (p.residual_c1 + p.residual_c2 * tau)


class RotorMotion(PlanarMotion):
    """Rotor displacement at the AMB node and its derivatives at the start of a step."""


class Amb:
    def __init__(self, params: AmbParameters | None = None):
        self.params = params or AmbParameters()

    def force(self, t: float, x: float, y: float, vx: float, vy: float) -> tuple[float, float]:
        """AMB force on the rotor at time t (s) for displacement (m) and velocity (m/s)."""
        p = self.params
        fx = p.lift_x - p.stiffness * x - p.damping * vx
        fy = p.lift_y - p.stiffness * y - p.damping * vy
        if t < p.t_fail:
            return fx, fy
        own_x, own_y = fx, fy
        if p.decay_time > 0.0:
            factor = math.exp(-(t - p.t_fail) / p.decay_time)
            fx, fy = fx * factor, fy * factor
        else:
            fx = fy = 0.0
        if has_residual_form(p):         # zero coefficients leave the plain law untouched
            share = residual_share(p, t - p.t_fail)
            fx, fy = fx + share * own_x, fy + share * own_y
        return fx + p.negative_stiffness * x, fy + p.negative_stiffness * y

    def mean_force(self, t: float, h: float, motion: RotorMotion) -> tuple[float, float]:
        """Mean force over [t, t+h] along the predicted motion.  A step must not straddle
        t_fail (the host is told the event time via ``next_event_time``)."""
        mean_x = mean_y = 0.0
        for node, weight in zip(_GAUSS_NODES, _GAUSS_WEIGHTS):
            s = node * h
            fx, fy = self.force(t + s, *motion.position_at(s), *motion.velocity_at(s))
            mean_x += weight * fx
            mean_y += weight * fy
        return mean_x, mean_y

    def get_state(self):
        return None   # stateless

    def set_state(self, saved):
        pass

    def next_event_time(self, t: float) -> float:
        """The next instant where the force law changes discontinuously, s (inf: none)."""
        return self.params.t_fail if t < self.params.t_fail else math.inf
