"""Physics file: a seal rub at the flywheel (z = 0.3 m, the reference rig's load node).
When the rotor's radial displacement there exceeds the seal clearance c_s, the seal
pushes back with k_s (r - c_s) and rubs with Coulomb friction mu_s on its radius R_S: a
tangential force against the surface speed and a drag torque on the spin (after t_fail).
Packed into rotor.fmu; imports nothing of rotordrop.
"""
import math

from fmus.physics_terms import PhysicsTerm, TermParameter

R_S = 0.05             # m, the seal's radius on the flywheel
SLIP_SCALE = 1e-3      # m/s, regularisation of the Coulomb friction (as the bearings')


def seal_rub(state, params):
    """(fx, fy) on the flywheel node, N, and the torque on the spin, N m."""
    r = math.hypot(state.x, state.y)
    excess = r - params["c_s"]
    if params["k_s"] == 0.0 or excess <= 0.0:
        return 0.0, 0.0, 0.0
    nx, ny = state.x / r, state.y / r
    normal = params["k_s"] * excess
    friction = params["mu_s"] * normal * math.tanh(state.spin * R_S / SLIP_SCALE)
    # friction on the rotor surface opposes its speed (tangent +90 degrees for spin > 0)
    return -normal * nx + friction * ny, -normal * ny - friction * nx, -friction * R_S


PHYSICS_TERMS = [PhysicsTerm(
    "seal", "rotor_node",
    (TermParameter("k_s", "N/m", 0.0, "seal contact stiffness"),
     TermParameter("c_s", "m", 0.0, "seal radial clearance at the flywheel"),
     TermParameter("mu_s", "1", 0.0, "seal friction coefficient")),
    seal_rub, "seal rub at the flywheel", z=0.3)]
