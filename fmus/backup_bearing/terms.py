"""The physics plugins' terms inside the backup bearing (fmus/physics_terms.py): their
forces in the contact and the race/mount equations, and their Jacobian columns for the
bearing's stiff integrator.  Only called when a term is switched on, so the plain
bearing's hot path is unchanged."""
from __future__ import annotations

import math
from dataclasses import replace

from ..physics_terms import (POSITION_STEP, VELOCITY_STEP, KIND_LOCATIONS, BodyState, JournalState, RaceGeometry,
                             force_gradient, total_force, total_journal_load)

# state indices of the bearing (model.py's layout), repeated here to avoid an import circle
XB, YB, VXB, VYB, XM, YM, VXM, VYM, WB, XJ, YJ, VXJ, VYJ, IX, IY, IT = range(16)
SPIN_STEP = 1e-3   # rad/s: finite-difference step of a journal term's race-spin column


def by_location(bound_terms) -> dict:
    located = {loc: () for loc in KIND_LOCATIONS["backup_bearing"]}
    for bound in bound_terms:
        located[bound.term.acts_on] += (bound,)
    return located


def journal_load(bearing, dx, dy, dvx, dvy, spin, race_spin) -> tuple[float, float, float]:
    """The journal terms' force on the journal, N, and torque on the rotor spin, N m, for a
    journal-minus-race motion."""
    p = bearing.params
    geometry = RaceGeometry(p.clearance, p.journal_radius, p.bore_radius, p.contact_stiffness, p.contact_damping)
    state = JournalState(dx, dy, dvx, dvy, spin, race_spin, geometry)
    return total_journal_load(bearing._terms["journal"], state)


def with_journal_terms(bearing, state, journal_x, journal_y, journal_vx, journal_vy, spin):
    """The plain contact with the journal terms' force (on the journal) and torque (on the
    rotor spin; the race spin gets its reaction through ``race_derivatives``) added."""
    contact = bearing.plain_contact(state, journal_x, journal_y, journal_vx, journal_vy, spin)
    fx, fy, torque = journal_load(bearing, journal_x - state[XB], journal_y - state[YB],
                                  journal_vx - state[VXB], journal_vy - state[VYB], spin, state[WB])
    return replace(contact, force_x=contact.force_x + fx, force_y=contact.force_y + fy,
                   torque=contact.torque + torque)


def _race_force(bearing, x, y, vx, vy):
    p = bearing.params
    return total_force(bearing._terms["race"], BodyState(x - p.anchor_x, y - p.anchor_y, vx, vy))


def _mount_force(bearing, x, y, vx, vy):
    p = bearing.params
    return total_force(bearing._terms["mount"], BodyState(x - p.anchor_x, y - p.anchor_y, vx, vy))


def body_forces(bearing, y):
    """((race fx, fy), (mount fx, fy)): the race and mount terms' forces from ground, N."""
    return (_race_force(bearing, y[XB], y[YB], y[VXB], y[VYB]),
            _mount_force(bearing, y[XM], y[YM], y[VXM], y[VYM]))


def add_term_jacobian(bearing, jac, y, prediction) -> None:
    """Add the terms' Jacobian (forward differences, 4 evaluations per located group) to
    the step Jacobian ``jac`` in place."""
    p = bearing.params
    located = bearing._terms
    if located["journal"]:
        _add_journal_jacobian(bearing, jac, y, prediction)
    for location, force, (px, py, pvx, pvy), mass in (("race", _race_force, (XB, YB, VXB, VYB), p.inner_mass),
                                                      ("mount", _mount_force, (XM, YM, VXM, VYM), p.mount_mass)):
        if not located[location]:
            continue
        columns = force_gradient(lambda *point, f=force: f(bearing, *point), (y[px], y[py], y[pvx], y[pvy]))
        for col, (dfx, dfy) in zip((px, py, pvx, pvy), columns):
            jac[pvx, col] += dfx / mass
            jac[pvy, col] += dfy / mass


def _journal_columns(bearing, y, spin) -> list[tuple[float, float, float]]:
    """Forward-difference columns d(fx, fy, torque)/d(dx, dy, dvx, dvy, race spin) of the
    journal terms (5 evaluations besides the point)."""
    point = [y[XJ] - y[XB], y[YJ] - y[YB], y[VXJ] - y[VXB], y[VYJ] - y[VYB], y[WB]]
    base = journal_load(bearing, *point[:4], spin, point[4])
    columns = []
    for i, step in enumerate((POSITION_STEP, POSITION_STEP, VELOCITY_STEP, VELOCITY_STEP, SPIN_STEP)):
        moved = list(point)
        moved[i] += step
        load = journal_load(bearing, *moved[:4], spin, moved[4])
        columns.append(tuple((a - b) / step for a, b in zip(load, base)))
    return columns


def _add_journal_jacobian(bearing, jac, y, prediction) -> None:
    """The journal terms' columns in the step Jacobian: the force on the race (opposite),
    the journal proxy (through its effective mass) and the impulses; the torque on the
    race spin (-bore/journal radius of it) and its impulse."""
    p = bearing.params
    m_eff = prediction.effective_mass
    inverse_mass = 1.0 / m_eff if m_eff > 0.0 and math.isfinite(m_eff) else 0.0
    race_spin_weight = -p.bore_radius / p.journal_radius / p.inner_race_inertia
    columns = _journal_columns(bearing, y, prediction.spin)
    pairs = ((XJ, XB), (YJ, YB), (VXJ, VXB), (VYJ, VYB), (WB, None))
    for (journal_col, race_col), (dfx, dfy, dtq) in zip(pairs, columns):
        for row, weight in ((VXB, -dfx / p.inner_mass), (VYB, -dfy / p.inner_mass),
                            (VXJ, dfx * inverse_mass), (VYJ, dfy * inverse_mass), (IX, dfx), (IY, dfy),
                            (WB, race_spin_weight * dtq), (IT, dtq)):
            jac[row, journal_col] += weight
            if race_col is not None:
                jac[row, race_col] -= weight
