"""--plugin file: the ``hertz_contact`` effect, a Hertzian contact law F_n = k_h delta^1.5
at both backup bearings on top of the rig's linear contact (its physics:
hertz_contact_physics.py, packed into the bearing FMUs).

    rotordrop simulate --plugin examples/hertz_contact.py --effect hertz_contact:k_h=3e10 ...
    rotordrop diagnose drop.toml --plugin examples/hertz_contact.py

Magnitude: the rig's k_c = 2e7 N/m gives 200 N at delta = 10 um; k_h = 6.3e9 N/m^1.5 gives
as much there (k_h = k_c / sqrt(delta); a steel point contact has k_h ~ 2e10).  The
bounds 1e8..1e12 span a term 60 times weaker to 160 times stronger than the linear
contact at 10 um (the Hertz law's share grows with sqrt(delta)).  The top decade is there because up to
k_h ~ 6e10 a recalibrated linear contact_stiffness absorbs the law on 50-100 ms records,
so the case the linear catalog cannot explain (tests/test_physics_plugins.py, 4e11)
must lie inside the bounds; typical 3e9 is where a fit starts.
"""
from pathlib import Path

from rotordrop.effects import Effect, EffectParameter, register_effect

PHYSICS = Path(__file__).resolve().with_name("hertz_contact_physics.py")


def hertz_parameters(values):
    """k_h -> the term's FMU parameter hertz.k_h on both bearings."""
    return {role: {"hertz.k_h": values["k_h"]} for role in ("bearing_A", "bearing_B")}


register_effect(Effect(
    "hertz_contact", "Hertzian contact F_n = k_h delta^1.5 between journal and race, beside the linear one",
    (EffectParameter("k_h", "N/m1.5", 1e8, 1e12, 0.0, 3e9, scale="log"),),
    hertz_parameters, physics=(PHYSICS,)))
