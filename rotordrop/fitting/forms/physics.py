"""The generic force-law forms at the backup bearing's ports, as physics terms
(fmus/physics_terms.py; docs/forms.md).

This file is a *physics file*: it is packed into the backup-bearing FMU's resources and
runs there, so it imports nothing of rotordrop.  Each term is a correction to one port's
law as a low-order polynomial in a scaled local variable, with no constant term: at zero
coefficients (the terms' ``off``) the term is not evaluated and the FMU runs the plain
physics bit for bit.

* ``form_friction_load``:  mu(F_n) = mu + c1 x + c2 x^2,  x = F_n / LOAD_SCALE;
* ``form_friction_slip``:  mu(|s|) = mu + c1 u + c2 u^2,  u = |s| / SLIP_SCALE;
* ``form_contact``: F_n(delta) = k_c delta + c_c delta' + k_c PENETRATION_SCALE (c1 x + c2 x^2),
  x = delta / PENETRATION_SCALE (the correction never pulls: F_n stays >= 0);
* ``form_mount``: a force from ground on the mount, per axis, -MOUNT_FORCE_SCALE c3 u^3,
  u = displacement / MOUNT_SCALE (odd in the displacement: a mount that stiffens as it
  compresses; beside the mount spring, so the load cell reads the spring only).

The friction corrections act on the plain normal force k_c delta + c_c delta' with the
plain friction's regularisation tanh(s / FRICTION_SLIP_SCALE), along the tangent, with
its torque on the rotor spin (and the reaction on the race spin).
"""
from __future__ import annotations

import math

from fmus.physics_terms import PhysicsTerm, TermParameter

FRICTION_SLIP_SCALE = 1e-3   # m/s: the plain friction's regularisation (fmus/backup_bearing/model.py)
LOAD_SCALE = 100.0           # N: the friction-vs-load form's variable x = F_n / LOAD_SCALE
SLIP_SCALE = 10.0            # m/s: the friction-vs-slip form's u = |s| / SLIP_SCALE (R_j Omega ~ 15 m/s)
PENETRATION_SCALE = 1e-5     # m: the contact form's x = delta / PENETRATION_SCALE (penetrations ~1e-5 m)
MOUNT_SCALE = 5e-6           # m: the mount form's u = displacement / MOUNT_SCALE (300 N / 5e7 N/m = 6e-6 m)
MOUNT_FORCE_SCALE = 250.0    # N: the mount form's force scale (k_mt MOUNT_SCALE of the reference rig)


def _polynomial(params, x: float) -> float:
    """c1 x + c2 x^2 (+ c3 x^3): the forms' basis, zero at zero coefficients."""
    return sum(params.get(f"c{k}", 0.0) * x ** k for k in (1, 2, 3))


def _extra_friction(state, extra_mu: float):
    """A friction coefficient's correction acting on the plain normal force: the force on
    the journal along t = (-n_y, n_x) and its torque on the rotor spin."""
    friction = -extra_mu * state.normal_force * math.tanh(state.slip / FRICTION_SLIP_SCALE)
    return -friction * state.ny, friction * state.nx, state.journal_radius * friction


def friction_load(state, params):
    if state.normal_force <= 0.0:
        return 0.0, 0.0, 0.0
    return _extra_friction(state, _polynomial(params, state.normal_force / LOAD_SCALE))


def friction_slip(state, params):
    if state.normal_force <= 0.0:
        return 0.0, 0.0, 0.0
    return _extra_friction(state, _polynomial(params, abs(state.slip) / SLIP_SCALE))


def contact(state, params):
    if state.penetration <= 0.0:
        return 0.0, 0.0
    extra = state.contact_stiffness * PENETRATION_SCALE * _polynomial(params, state.penetration / PENETRATION_SCALE)
    extra = max(extra, -state.normal_force)          # a contact pushes, never pulls
    return -extra * state.nx, -extra * state.ny


def mount(state, params):
    c3 = params["c3"]
    return (-MOUNT_FORCE_SCALE * c3 * (state.x / MOUNT_SCALE) ** 3,
            -MOUNT_FORCE_SCALE * c3 * (state.y / MOUNT_SCALE) ** 3)


def _coefficients(*names, unit="1"):
    return tuple(TermParameter(n, unit, 0.0, f"coefficient {n} of the form's polynomial") for n in names)


PHYSICS_TERMS = [
    PhysicsTerm("form_friction_load", "journal", _coefficients("c1", "c2"), friction_load,
                "friction coefficient correction c1 x + c2 x^2, x = F_n / 100 N"),
    PhysicsTerm("form_friction_slip", "journal", _coefficients("c1", "c2"), friction_slip,
                "friction coefficient correction c1 u + c2 u^2, u = |s| / 10 m/s"),
    PhysicsTerm("form_contact", "journal", _coefficients("c1", "c2"), contact,
                "contact normal force correction k_c 1e-5 m (c1 x + c2 x^2), x = delta / 1e-5 m"),
    PhysicsTerm("form_mount", "mount", _coefficients("c3"), mount,
                "mount force correction -250 N c3 u^3 per axis, u = displacement / 5e-6 m"),
]
