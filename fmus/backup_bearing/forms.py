"""The forms built into the backup bearing (rotordrop/fitting/forms, docs/forms.md): corrections
to the contact's force laws as low-order polynomials in a scaled local variable, zero at
zero coefficients (the FMU parameters ``friction_load_c1`` ...; the plain law then runs
untouched, bit for bit).  The same laws as the physics terms of rotordrop/fitting/forms/physics.py,
built in so that a proposed law runs in the native FMU at full speed.

* friction vs load:  mu(F_n) = mu + c1 x + c2 x^2,  x = F_n / LOAD_SCALE (F_n the whole normal force);
* friction vs slip:  mu(|s|) = mu + c1 u + c2 u^2,  u = |s| / SLIP_SCALE;
* contact vs penetration: F_n = k_c delta + c_c delta' + k_c PENETRATION_SCALE (c1 x + c2 x^2),
  x = delta / PENETRATION_SCALE (a contact whose total is <= 0 exerts no force);
* mount vs displacement, each axis: k_mt u + c_mt u' + MOUNT_FORCE_SCALE c3 (u / MOUNT_SCALE)^3
  (odd: a mount that stiffens as it compresses; the load cell reads it, it is the mount's spring).
"""
from __future__ import annotations

LOAD_SCALE = 100.0           # N
SLIP_SCALE = 10.0            # m/s
PENETRATION_SCALE = 1e-5     # m
MOUNT_SCALE = 5e-6           # m (300 N / 5e7 N/m = 6e-6 m)
MOUNT_FORCE_SCALE = 250.0    # N (k_mt MOUNT_SCALE of the reference rig)
COEFFICIENTS = ("friction_load_c1", "friction_load_c2", "friction_slip_c1", "friction_slip_c2",
                "contact_form_c1", "contact_form_c2", "mount_form_c3")


def has_contact_form(p) -> bool:
    return p.contact_form_c1 != 0.0 or p.contact_form_c2 != 0.0


def has_friction_form(p) -> bool:
    return p.friction_load_c1 != 0.0 or p.friction_load_c2 != 0.0 or p.friction_slip_c1 != 0.0 \
        or p.friction_slip_c2 != 0.0


def contact_form(p, penetration: float) -> tuple[float, float]:
    """(the normal force's correction, N; its derivative in the penetration, N/m)."""
    x = penetration / PENETRATION_SCALE
    force = p.contact_stiffness * PENETRATION_SCALE * (p.contact_form_c1 * x + p.contact_form_c2 * x * x)
    slope = p.contact_stiffness * (p.contact_form_c1 + 2.0 * p.contact_form_c2 * x)
    return force, slope


def friction_form(p, normal: float, slip: float) -> tuple[float, float, float]:
    """(mu at this normal force and slip; d mu / d F_n, 1/N; d mu / d s, s/m)."""
    x = normal / LOAD_SCALE
    u = abs(slip) / SLIP_SCALE
    mu = p.friction_coefficient + (p.friction_load_c1 * x + p.friction_load_c2 * x * x) \
        + (p.friction_slip_c1 * u + p.friction_slip_c2 * u * u)
    dmu_dn = (p.friction_load_c1 + 2.0 * p.friction_load_c2 * x) / LOAD_SCALE
    sign = 1.0 if slip > 0.0 else -1.0 if slip < 0.0 else 0.0
    dmu_ds = sign * (p.friction_slip_c1 + 2.0 * p.friction_slip_c2 * u) / SLIP_SCALE
    return mu, dmu_dn, dmu_ds


def mount_form(p, displacement: float) -> tuple[float, float]:
    """(the mount force's correction along one axis, N; its derivative, N/m)."""
    u = displacement / MOUNT_SCALE
    return MOUNT_FORCE_SCALE * p.mount_form_c3 * u * u * u, 3.0 * MOUNT_FORCE_SCALE * p.mount_form_c3 * u * u / MOUNT_SCALE


def mount_form_energy(p, displacement: float) -> float:
    """The correction's potential along one axis, J (its force's integral from 0)."""
    u = displacement / MOUNT_SCALE
    return 0.25 * MOUNT_FORCE_SCALE * p.mount_form_c3 * MOUNT_SCALE * u ** 4
