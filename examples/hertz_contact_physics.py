"""Physics file: a Hertzian (nonlinear) contact law between journal and inner race,
F_n = k_h delta^1.5 along the contact normal, on top of the rig's linear contact
k_c delta + c_c delta'.  Packed into the backup-bearing FMU's resources by
``rotordrop build-fmus --plugin examples/hertz_contact.py`` (or automatically, when a model
switches the ``hertz_contact`` effect on); it imports nothing of rotordrop.

A ball or a curved journal against a race stiffens as the contact area grows with the
load: no linear k_c can give both the soft resting contact and the stiff impact.
"""
from fmus.physics_terms import PhysicsTerm, TermParameter


def hertz_force(state, params):
    """Force on the journal, N: k_h delta^1.5 towards the race centre while penetrating."""
    delta = state.penetration
    if delta <= 0.0:
        return 0.0, 0.0
    normal = params["k_h"] * delta ** 1.5
    return -normal * state.nx, -normal * state.ny


PHYSICS_TERMS = [PhysicsTerm(
    "hertz", "journal",
    (TermParameter("k_h", "N/m1.5", 0.0, "Hertzian contact stiffness k_h, F_n = k_h delta^1.5"),),
    hertz_force, "Hertzian contact between journal and inner race")]
