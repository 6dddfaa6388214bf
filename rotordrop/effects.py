"""The catalog of named physical effects (docs/spec/physics.md section 4).

Each effect names its parameters with unit, bounds for calibration, the off value and a
typical value (a starting point for a fit), and says where it lives: which FMU
parameters it sets (``fmu_parameters``), or, for a measurement effect, how it changes
what the sensors read (``measure``, applied by ``rotordrop.chain.instruments``).
An effect ``in_baseline`` is on in a rig's baseline model (the flexible rotor); a model
switches it off by name like any other.  The physical signature of each
is described in docs/effects.md.  User-defined effects register here too
(``register_effect``), so diagnosis and calibration consider them without any change to
this module.  An effect that brings physics no FMU parameter can express names its physics
files (``physics``, fmus/physics_terms.py): they are packed into the FMUs it runs with, and
its ``fmu_parameters`` set the terms' parameters ``<term>.<parameter>``.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from fmus.physics_terms import PhysicsTermError, load_term_file

from .errors import InputError
from .files import nearest


class EffectError(InputError):
    pass


@dataclass(frozen=True)
class EffectParameter:
    name: str
    unit: str
    lower: float
    upper: float
    off: float
    typical: float
    scale: str = "linear"   # "log" for parameters spanning decades (fits in log space)
    periodic: bool = False  # an angle: any value is allowed, fitted modulo 2 pi


@dataclass(frozen=True)
class Effect:
    """A physical effect.  ``fmu_parameters(values)`` maps the effect's parameter values
    to ``{component role: {FMU parameter: value}}`` with roles rotor, bearing_A,
    bearing_B, amb_A, amb_B.  A ``measurement`` effect sets no FMU parameter; its
    ``measure(values, readings)`` changes the sensors' readings in place
    (``rotordrop.chain.instruments.Readings``: positions x, y per plane in m, speed
    in rad/s, forces in N, with the true time t and rotor angle), so a fit re-measures a
    kept simulation instead of simulating again."""
    name: str
    description: str
    parameters: tuple[EffectParameter, ...]
    fmu_parameters: Callable[[dict], dict] = field(compare=False)
    kind: str = "parametric"    # "parametric", "structural" or "measurement"
    measure: Callable[[dict, object], None] | None = field(default=None, compare=False)
    in_baseline: bool = False   # on in a rig's baseline model
    physics: tuple = ()         # physics files (fmus.physics_terms) packed into its FMUs, absolute paths
    zero_is_plain: bool = False  # every parameter 0 runs the model without it bit for bit (the forms built
                                 # into the FMUs): a simulation's cache key leaves it out there

    def __post_init__(self):
        object.__setattr__(self, "physics", tuple(str(Path(p).resolve()) for p in self.physics))

    def parameter(self, name: str) -> EffectParameter:
        for p in self.parameters:
            if p.name == name:
                return p
        raise EffectError(f"effect {self.name!r} has no parameter {name!r} "
                          f"({nearest(name, [q.name for q in self.parameters])})")

    def complete(self, values: dict) -> dict:
        """The effect's parameter values with the unspecified ones at their typical value;
        unknown names and values outside the bounds are errors."""
        result = {}
        for p in self.parameters:
            value = float(values.get(p.name, p.typical))
            if not p.periodic and not p.lower <= value <= p.upper:
                raise EffectError(f"effect {self.name}: {p.name} = {value} outside [{p.lower}, {p.upper}] {p.unit}")
            result[p.name] = value
        for name in values:
            self.parameter(name)
        return result


def _both(role_prefix: str, mapping: dict) -> dict:
    return {f"{role_prefix}_A": dict(mapping), f"{role_prefix}_B": dict(mapping)}


CATALOG: dict[str, Effect] = {}


def register_effect(effect: Effect) -> Effect:
    """Add an effect to the catalog (user-defined effects included); its physics files must
    load (their terms are checked here, not first inside an FMU)."""
    for path in effect.physics:
        try:
            load_term_file(path)
        except (OSError, PhysicsTermError, SyntaxError) as err:
            raise EffectError(f"effect {effect.name!r}: physics file {path}: {err}") from None
    if effect.name in CATALOG and CATALOG[effect.name] != effect:
        raise EffectError(f"an effect named {effect.name!r} is already registered")
    CATALOG[effect.name] = effect
    return effect


def get_effect(name: str) -> Effect:
    try:
        return CATALOG[name]
    except KeyError:
        raise EffectError(f"unknown effect {name!r} ({nearest(name, sorted(CATALOG))})") from None


register_effect(Effect(
    "contact_friction", "Coulomb friction at the journal-race contact",
    (EffectParameter("mu", "1", 0.0, 0.6, 0.0, 0.1),),
    lambda v: _both("bearing", {"friction_coefficient": v["mu"]})))
register_effect(Effect(
    "amb_decay", "AMB force decays exponentially after t_fail instead of vanishing",
    (EffectParameter("tau", "s", 1e-4, 0.1, 0.0, 5e-3, scale="log"),),
    lambda v: _both("amb", {"decay_time": v["tau"]})))
register_effect(Effect(
    "amb_negative_stiffness", "residual bias flux pulls the rotor off centre after t_fail",
    (EffectParameter("k_neg", "N/m", 0.0, 2e5, 0.0, 2e4),),
    lambda v: _both("amb", {"negative_stiffness": v["k_neg"]})))
register_effect(Effect(
    "unbalance", "rotating unbalance force at the flywheel node",
    (EffectParameter("u", "kg.m", 0.0, 1e-3, 0.0, 2e-5, scale="log"),
     EffectParameter("phase", "rad", -3.141592653589793, 3.141592653589793, 0.0, 0.0, periodic=True)),
    lambda v: {"rotor": {"unbalance": v["u"], "unbalance_phase": v["phase"]}}))
register_effect(Effect(
    "bb_offset", "backup-bearing housing anchors off the sensor axis",
    tuple(EffectParameter(n, "m", -2e-4, 2e-4, 0.0, 0.0) for n in ("dx_A", "dy_A", "dx_B", "dy_B")),
    lambda v: {"bearing_A": {"anchor_x": v["dx_A"], "anchor_y": v["dy_A"]},
               "bearing_B": {"anchor_x": v["dx_B"], "anchor_y": v["dy_B"]}}))
register_effect(Effect(
    "side_load", "constant force on the flywheel node (process load, magnetic pull)",
    (EffectParameter("Fx", "N", -200.0, 200.0, 0.0, 0.0), EffectParameter("Fy", "N", -200.0, 200.0, 0.0, 0.0)),
    lambda v: {"rotor": {"side_load_x": v["Fx"], "side_load_y": v["Fy"]}}))
register_effect(Effect(
    "windage", "spin drag torque -b_w Omega after t_fail",
    (EffectParameter("b_w", "N.m.s", 0.0, 1e-3, 0.0, 1e-5),),
    lambda v: {"rotor": {"windage": v["b_w"]}}))


def add_runout(values: dict, readings) -> None:
    """Runout adds ``r (cos(phi + phase), sin(phi + phase))`` (m) to a plane's position
    reading, phi the rotor angle (rad)."""
    for plane in readings.x:
        radius, phase = values.get(f"r_{plane}", 0.0), values.get(f"phase_{plane}", 0.0)
        readings.x[plane] = readings.x[plane] + radius * np.cos(readings.angle + phase)
        readings.y[plane] = readings.y[plane] + radius * np.sin(readings.angle + phase)


register_effect(Effect(
    "sensor_runout", "position sensors read a once-per-revolution runout",
    tuple(EffectParameter(n, u, lo, hi, 0.0, 0.0, periodic=(u == "rad"))
          for n, u, lo, hi in (("r_A", "m", 0.0, 5e-5), ("phase_A", "rad", -3.141592653589793, 3.141592653589793),
                               ("r_B", "m", 0.0, 5e-5), ("phase_B", "rad", -3.141592653589793, 3.141592653589793))),
    lambda v: {}, kind="measurement", measure=add_runout))
register_effect(Effect(
    "rotor_flexibility", "flexible FE rotor instead of the rigid one", (),
    lambda v: {"rotor": {"flexible": 1.0}}, kind="structural", in_baseline=True))
