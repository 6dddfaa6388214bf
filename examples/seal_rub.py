"""--plugin file: the ``seal_rub`` effect, a seal at the flywheel that the falling rotor
rubs (its physics: seal_rub_physics.py, packed into rotor.fmu).

    rotordrop simulate --plugin examples/seal_rub.py --effect seal_rub:k_s=2e6,c_s=2.2e-4,mu_s=0.2 ...
"""
from pathlib import Path

from rotordrop.effects import Effect, EffectParameter, register_effect

PHYSICS = Path(__file__).resolve().with_name("seal_rub_physics.py")


def seal_parameters(values):
    return {"rotor": {f"seal.{name}": value for name, value in values.items()}}


register_effect(Effect(
    "seal_rub", "the rotor rubs a seal at the flywheel (radial spring and Coulomb friction)",
    (EffectParameter("k_s", "N/m", 1e4, 1e8, 0.0, 1e6, scale="log"),
     EffectParameter("c_s", "m", 5e-5, 1e-3, 0.0, 2.2e-4),
     EffectParameter("mu_s", "1", 0.0, 0.5, 0.0, 0.1)),
    seal_parameters, physics=(PHYSICS,)))
