"""The forms built into the backup bearing (rotordrop/fitting/forms, docs/forms.md): corrections
to the contact's force laws as low-order polynomials in a scaled local variable, zero at
zero coefficients (the FMU parameters ``friction_load_c1`` ...; the plain law then runs
untouched, bit for bit).  The same laws as the physics terms of rotordrop/fitting/forms/physics.py,
built in so that a proposed law runs in the native FMU at full speed.

* friction vs load:  mu(F_n) = mu + c1 x + c2 x^2,  x = F_n / LOAD_SCALE (F_n the whole normal force);
* friction vs slip:  mu(|s|) = mu + c1 u + c2 u^2,  u = |s| / SLIP_SCALE;
* contact vs penetration: F_n = k_c delta + c_c delta' + k_c PENETRATION_SCALE (c1 x + c2 x^2),
  x = delta / PENETRATION_SCALE (a contact whose total is <= 0 exerts no force);
* contact vs the penetration's rate: F_n = k_c delta + c_c delta' + c_c RATE_SCALE (c1 w + c2 w |w|),
  w = delta' / RATE_SCALE: the contact's damping re-tuned (c1: c_c (1 + c1)) and a damping
  growing with the impact speed (c2: a quadratic damper, odd in the rate, so that with
  c1, c2 >= 0 its power c_c RATE_SCALE (c1 w + c2 w |w|) delta' is never negative: it only
  dissipates); as for the plain law, a contact whose total is <= 0 exerts no force.
  RATE_SCALE = 0.1 m/s is the hardest impact's speed on the reference rig, rounded up (a
  0.45 s drop at 10,000 rpm, the journal's radial speed just before each contact: the first
  impact at 0.063 m/s, where the free fall over the clearance would give sqrt(2 g c) = 0.070
  m/s, the second, with the whirl's share, at 0.080 m/s, the later ones at 0.01 .. 0.05 m/s,
  the rolling contact at ~0.001 m/s), so |w| <= ~1 over a drop and a coefficient of order
  0.1 .. 1 changes the damping force by its own size at the hard impacts;
* mount vs displacement, each axis: k_mt u + c_mt u' + k_mt c1 u + MOUNT_FORCE_SCALE c3 (u / MOUNT_SCALE)^3
  (odd: a mount stiffer or softer than the rig's, c1, that stiffens as it compresses, c3; set on
  one bearing's FMU, a law of that bearing's mount alone; the load cell reads it, it is the
  mount's spring);
* inner-race drag vs race spin: T_d tanh(w_b / 0.1 rad/s) + b_ir w_b
  + RACE_DRAG_TORQUE_SCALE tanh(w_b / 0.1 rad/s) (c1 v + c2 v^2), v = |w_b| / RACE_SPIN_SCALE
  (a drag growing, or falling, with the spin beyond the Coulomb and viscous parts; always
  against the spin, with the same regularisation as the Coulomb drag).
"""
from __future__ import annotations

LOAD_SCALE = 100.0           # N
SLIP_SCALE = 10.0            # m/s
PENETRATION_SCALE = 1e-5     # m
MOUNT_SCALE = 5e-6           # m (300 N / 5e7 N/m = 6e-6 m)
MOUNT_FORCE_SCALE = 250.0    # N (k_mt MOUNT_SCALE of the reference rig)
RACE_SPIN_SCALE = 1000.0     # rad/s (the race spins up to ~1030 rad/s at 10,000 rpm)
RACE_DRAG_TORQUE_SCALE = 0.005   # N m (the reference rig's Coulomb drag T_d)
RATE_SCALE = 0.1             # m/s (the reference rig's impacts reach 0.06 .. 0.08 m/s; the module doc)
COEFFICIENTS = ("friction_load_c1", "friction_load_c2", "friction_slip_c1", "friction_slip_c2",
                "contact_form_c1", "contact_form_c2", "mount_form_c1", "mount_form_c3", "race_drag_c1", "race_drag_c2",
                "mount_x_form_c1", "mount_x_form_c3", "mount_y_form_c1", "mount_y_form_c3",
                "contact_rate_c1", "contact_rate_c2")


def has_contact_form(p) -> bool:
    return p.contact_form_c1 != 0.0 or p.contact_form_c2 != 0.0


def has_contact_rate_form(p) -> bool:
    return p.contact_rate_c1 != 0.0 or p.contact_rate_c2 != 0.0


def contact_rate_form(p, rate: float) -> tuple[float, float]:
    """(the normal force's correction in the penetration's rate ``rate`` = delta' (m/s), N;
    its derivative in the rate, N s/m: c_c (c1 + 2 c2 |w|))."""
    w = rate / RATE_SCALE
    force = p.contact_damping * RATE_SCALE * (p.contact_rate_c1 * w + p.contact_rate_c2 * w * abs(w))
    slope = p.contact_damping * (p.contact_rate_c1 + 2.0 * p.contact_rate_c2 * abs(w))
    return force, slope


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


def has_mount_form(p) -> bool:
    return p.mount_form_c1 != 0.0 or p.mount_form_c3 != 0.0 or p.mount_x_form_c1 != 0.0 \
        or p.mount_x_form_c3 != 0.0 or p.mount_y_form_c1 != 0.0 or p.mount_y_form_c3 != 0.0


def mount_coefficients(p, axis: int) -> tuple[float, float]:
    """(c1, c3) of the mount's form along ``axis`` (0: x, 1: y): both axes' plus that axis's own."""
    if axis == 0:
        return p.mount_form_c1 + p.mount_x_form_c1, p.mount_form_c3 + p.mount_x_form_c3
    return p.mount_form_c1 + p.mount_y_form_c1, p.mount_form_c3 + p.mount_y_form_c3


def mount_form(p, displacement: float, axis: int) -> tuple[float, float]:
    """(the mount force's correction along ``axis`` (0: x, 1: y), N; its derivative, N/m)."""
    c1, c3 = mount_coefficients(p, axis)
    u = displacement / MOUNT_SCALE
    linear = p.mount_stiffness * c1
    return linear * displacement + MOUNT_FORCE_SCALE * c3 * u * u * u, \
        linear + 3.0 * MOUNT_FORCE_SCALE * c3 * u * u / MOUNT_SCALE


def mount_form_energy(p, displacement: float, axis: int) -> float:
    """The correction's potential along ``axis``, J (its force's integral from 0)."""
    c1, c3 = mount_coefficients(p, axis)
    u = displacement / MOUNT_SCALE
    return 0.5 * p.mount_stiffness * c1 * displacement ** 2 + 0.25 * MOUNT_FORCE_SCALE * c3 * MOUNT_SCALE * u ** 4


def has_race_drag_form(p) -> bool:
    return p.race_drag_c1 != 0.0 or p.race_drag_c2 != 0.0


def race_drag_form(p, spin: float, regularised_sign: float, sign_slope: float) -> tuple[float, float]:
    """(the race drag torque's correction, N m; its derivative in the race spin, N m s).
    ``regularised_sign`` = tanh(spin / RACE_DRAG_SPIN_SCALE) and ``sign_slope`` its
    derivative (1/(rad/s)): the Coulomb drag's own, so the correction changes sign with it."""
    v = abs(spin) / RACE_SPIN_SCALE
    shape = p.race_drag_c1 * v + p.race_drag_c2 * v * v
    sign = 1.0 if spin > 0.0 else -1.0 if spin < 0.0 else 0.0
    shape_slope = sign * (p.race_drag_c1 + 2.0 * p.race_drag_c2 * v) / RACE_SPIN_SCALE
    return (RACE_DRAG_TORQUE_SCALE * regularised_sign * shape,
            RACE_DRAG_TORQUE_SCALE * (sign_slope * shape + regularised_sign * shape_slope))
