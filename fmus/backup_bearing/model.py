"""Backup (touchdown) bearing physics: contact with friction, inner race + balls + cage,
outer race + mount (docs/spec/physics.md section 3 and the ``contact_friction`` / ``bb_offset``
effects of section 4).

Three inline mass-spring-damper systems from rotor to ground::

    journal --contact (k_c, c_c, mu)--> inner race m_b --(k_b, c_b)--> mount m_mt --(k_mt, c_mt)--> anchor o

Frames: x horizontal, y vertical up, gravity along -y; spin positive counter-clockwise
about +z.  All quantities SI.

Coupling over a communication step [t, t+h]: the journal's motion inside the step is
modelled as the host predicts it (position, velocity, acceleration at t, see
``JournalPrediction``), optionally corrected by the journal's *effective mass*: the
contact force's change within the step then decelerates the predicted journal as it
would a free mass.  The bearing returns the *mean* force and torque over the step
(impulse / h), so that a host that holds them constant transfers the exact impulse.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..motion import PlanarMotion
from ..stiff_integrator import AutonomousSystem, IntegrationStats, integrate
from . import terms as bearing_terms
from .forms import (contact_form, contact_rate_form, friction_form, has_contact_form, has_contact_rate_form,
                    has_friction_form, has_mount_form, has_race_drag_form, mount_coefficients, mount_form,
                    mount_form_energy, race_drag_form)
from .parameters import BackupBearingParameters

FRICTION_SLIP_SCALE = 1e-3   # m/s, regularisation of Coulomb friction (docs/spec/physics.md)
RACE_DRAG_SPIN_SCALE = 0.1   # rad/s, regularisation of the race's Coulomb drag
MOUNT_FORCE_TOLERANCE = 0.5  # N: absolute accuracy asked of the load-cell force (at DEFAULT_RTOL)
DEFAULT_RTOL = 1e-4

# state layout: inner race (0-3), mount (4-7), race spin (8), journal (9-12), impulses (13-15)
XB, YB, VXB, VYB, XM, YM, VXM, VYM, WB, XJ, YJ, VXJ, VYJ, IX, IY, IT = range(16)
N_PHYSICAL = 9  # the bearing's own states; the rest live only inside one step
# rows and columns of the Jacobian that the contact force touches
CONTACT_ROWS = [VXB, VYB, WB, VXJ, VYJ, IX, IY, IT]
CONTACT_COLUMNS = [XJ, YJ, VXJ, VYJ, XB, YB, VXB, VYB, WB]
CONTACT_ROWS_IX = np.ix_(CONTACT_ROWS, CONTACT_COLUMNS)


@dataclass
class JournalPrediction(PlanarMotion):
    """The journal's motion over the coming step, as the host predicts it at its start.
    ``effective_mass`` (kg) > 0 lets the contact force's change inside the step act on
    the predicted journal; 0 (or inf) means the prediction is followed as given."""
    spin: float = 0.0             # rad/s
    effective_mass: float = 0.0   # kg


@dataclass
class ContactState:
    """Instantaneous contact quantities (forces on the rotor / journal)."""
    gap: float = 0.0            # clearance - |r_j - r_b|, m (negative: penetration)
    normal_force: float = 0.0   # F_n >= 0, N
    force_x: float = 0.0        # total contact force on the journal, N
    force_y: float = 0.0
    torque: float = 0.0         # friction torque on the rotor spin, N m
    slip: float = 0.0           # slip velocity s, m/s


@dataclass
class StepResult:
    mean_force_x: float
    mean_force_y: float
    mean_torque: float
    contact: ContactState        # at the end of the step
    min_gap: float               # smallest gap seen at the integrator's points, m
    predicted_journal: tuple     # (x, y) of the in-step journal prediction at the step end, m


@dataclass
class BackupBearing:
    """One backup bearing.  ``state`` holds [x_b, y_b, vx_b, vy_b, x_m, y_m, vx_m, vy_m,
    omega_b] (m, m/s, rad/s); ``next_internal_step`` (s) is the error control's proposal
    and is part of the state for exact save/restore.  ``terms``: physics plugins
    (``fmus.physics_terms.BoundTerm``, only those switched on) acting on the journal, the
    race or the mount; with none, the physics is exactly the plain one."""
    params: BackupBearingParameters = field(default_factory=BackupBearingParameters)
    rtol: float = DEFAULT_RTOL
    state: np.ndarray = None
    next_internal_step: float = 1e-5
    stats: IntegrationStats = field(default_factory=IntegrationStats)
    terms: tuple = ()

    def __post_init__(self):
        if self.state is None:
            self.state = self.equilibrium_state()
        self._prepare()
        self._terms = bearing_terms.by_location(self.terms)   # location -> bound terms

    # ----- set-up -----------------------------------------------------------------------
    def _prepare(self):
        """Cache the constant linear part of the Jacobian and the tolerance vector."""
        p = self.params
        jac = np.zeros((16, 16))
        for pos, vel, other_pos, other_vel, m in ((XB, VXB, XM, VXM, p.inner_mass),
                                                  (YB, VYB, YM, VYM, p.inner_mass)):
            jac[pos, vel] = 1.0
            jac[vel, pos] = -p.bearing_stiffness / m
            jac[vel, vel] = -p.bearing_damping / m
            jac[vel, other_pos] = p.bearing_stiffness / m
            jac[vel, other_vel] = p.bearing_damping / m
        for pos, vel, race_pos, race_vel in ((XM, VXM, XB, VXB), (YM, VYM, YB, VYB)):
            m = p.mount_mass
            jac[pos, vel] = 1.0
            jac[vel, race_pos] = p.bearing_stiffness / m
            jac[vel, race_vel] = p.bearing_damping / m
            jac[vel, pos] = -(p.bearing_stiffness + p.mount_stiffness) / m
            jac[vel, vel] = -(p.bearing_damping + p.mount_damping) / m
        jac[XJ, VXJ] = jac[YJ, VYJ] = 1.0
        self._linear_jacobian = jac
        # how the contact (force x, force y, torque on the journal) enters each of
        # CONTACT_ROWS; the journal-proxy rows (3, 4) get 1/m_eff at each step
        self._contact_row_weights = np.array([
            [-1.0 / p.inner_mass, 0.0, 0.0], [0.0, -1.0 / p.inner_mass, 0.0],
            [0.0, 0.0, -p.bore_radius / p.journal_radius / p.inner_race_inertia],
            [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
        # race and mount deflections are ~1e-6 m: their tolerance is set by the load-cell
        # force it makes (k_mt * 1e-8 m = 0.5 N, a quarter of the rig's 2 N sensor noise);
        # the journal proxy's by the clearance.  A velocity's tolerance is its position's
        # times the subsystem's natural frequency: an error of that size moves the
        # position by its tolerance within one oscillation (the energy-norm scaling)
        # all absolute tolerances scale with rtol (defaults at rtol = 1e-4), so one
        # number tightens the whole integration for a convergence study
        scale = self.rtol / DEFAULT_RTOL
        race_tol = scale * MOUNT_FORCE_TOLERANCE / p.mount_stiffness
        journal_tol = scale * 1e-4 * p.clearance
        race_rate = math.sqrt(p.bearing_stiffness / p.inner_mass)
        mount_rate = math.sqrt((p.bearing_stiffness + p.mount_stiffness) / p.mount_mass)
        contact_rate = math.sqrt(p.contact_stiffness / max(p.inner_mass, 1e-12))
        self._atol = np.array([race_tol] * 2 + [race_tol * race_rate] * 2
                              + [race_tol] * 2 + [race_tol * mount_rate] * 2 + [1e-3]
                              + [journal_tol] * 2 + [journal_tol * contact_rate] * 2
                              + [math.inf] * 3)
        # the impulses are integrals of a force that is a function of the controlled
        # states, so their error is bounded by those states'; they are not controlled

    def equilibrium_state(self) -> np.ndarray:
        """Static equilibrium under gravity with no contact (docs/spec/physics.md section 3),
        the mount's spring with its form's linear part (forms.py: k_mt (1 + c1) along y; the
        stiffening's share of a sag under a um is left out)."""
        p = self.params
        linear_y = p.mount_stiffness * (1.0 + mount_coefficients(p, 1)[0])
        mount_y = p.anchor_y - (p.inner_mass + p.mount_mass) * p.gravity / linear_y
        race_y = mount_y - p.inner_mass * p.gravity / p.bearing_stiffness
        state = np.zeros(N_PHYSICAL)
        state[[XB, XM]] = p.anchor_x
        state[YB], state[YM] = race_y, mount_y
        return state

    # ----- physics ----------------------------------------------------------------------
    def contact(self, state: np.ndarray, journal_x, journal_y, journal_vx, journal_vy,
                spin) -> ContactState:
        """Contact force law of docs/spec/physics.md section 3 (normal) and 4 (contact_friction), plus
        the journal terms of physics plugins (in force_x, force_y; not in normal_force,
        so friction sees the plain normal force only)."""
        if self._terms["journal"]:
            return bearing_terms.with_journal_terms(self, state, journal_x, journal_y, journal_vx, journal_vy, spin)
        return self.plain_contact(state, journal_x, journal_y, journal_vx, journal_vy, spin)

    def plain_contact(self, state: np.ndarray, journal_x, journal_y, journal_vx, journal_vy,
                      spin) -> ContactState:
        p = self.params
        dx, dy = journal_x - state[XB], journal_y - state[YB]
        distance = math.hypot(dx, dy)
        gap = p.clearance - distance
        if gap >= 0.0:
            return ContactState(gap=gap)
        nx, ny = dx / distance, dy / distance
        dvx, dvy = journal_vx - state[VXB], journal_vy - state[VYB]
        rate = dvx * nx + dvy * ny        # the penetration's rate delta', m/s
        normal = p.contact_stiffness * (-gap) + p.contact_damping * rate
        if has_contact_form(p):          # forms.py: zero coefficients leave the plain law untouched
            normal += contact_form(p, -gap)[0]
        if has_contact_rate_form(p):     # forms.py: the damping's own law in the rate
            normal += contact_rate_form(p, rate)[0]
        if normal <= 0.0:
            return ContactState(gap=gap)
        tx, ty = -ny, nx
        slip = dvx * tx + dvy * ty + spin * p.journal_radius - state[WB] * p.bore_radius
        mu = friction_form(p, normal, slip)[0] if has_friction_form(p) else p.friction_coefficient
        friction = -mu * normal * math.tanh(slip / FRICTION_SLIP_SCALE)
        return ContactState(gap=gap, normal_force=normal,
                            force_x=-normal * nx + friction * tx,
                            force_y=-normal * ny + friction * ty,
                            torque=p.journal_radius * friction, slip=slip)

    def race_derivatives(self, y: np.ndarray, contact: ContactState) -> list[float]:
        """Time derivatives of the 9 bearing states for a given contact (section 3)."""
        p = self.params
        race_fx, race_fy = -contact.force_x, -contact.force_y
        race_torque = -p.bore_radius / p.journal_radius * contact.torque
        bx = p.bearing_stiffness * (y[XB] - y[XM]) + p.bearing_damping * (y[VXB] - y[VXM])
        by = p.bearing_stiffness * (y[YB] - y[YM]) + p.bearing_damping * (y[VYB] - y[VYM])
        mx = p.mount_stiffness * (y[XM] - p.anchor_x) + p.mount_damping * y[VXM]
        my = p.mount_stiffness * (y[YM] - p.anchor_y) + p.mount_damping * y[VYM]
        if has_mount_form(p):           # forms.py: the mount's spring re-tuned, stiffening
            mx += mount_form(p, y[XM] - p.anchor_x, 0)[0]
            my += mount_form(p, y[YM] - p.anchor_y, 1)[0]
        drag = (p.inner_race_drag_torque * math.tanh(y[WB] / RACE_DRAG_SPIN_SCALE)
                + p.inner_race_viscous_drag * y[WB])
        if has_race_drag_form(p):        # forms.py: the drag's own law in the race spin
            drag += race_drag_form(p, y[WB], math.tanh(y[WB] / RACE_DRAG_SPIN_SCALE), 0.0)[0]
        if self._terms["race"] or self._terms["mount"]:   # plugin forces from ground on race, mount
            (rx, ry), (gx, gy) = bearing_terms.body_forces(self, y)
            race_fx, race_fy, mx, my = race_fx + rx, race_fy + ry, mx - gx, my - gy
        return [y[VXB], y[VYB], (race_fx - bx) / p.inner_mass, (race_fy - by) / p.inner_mass - p.gravity,
                y[VXM], y[VYM], (bx - mx) / p.mount_mass, (by - my) / p.mount_mass - p.gravity,
                (race_torque - drag) / p.inner_race_inertia]

    def _step_rhs(self, y: np.ndarray, prediction: JournalPrediction, contact_force_0):
        c = self.contact(y, y[XJ], y[YJ], y[VXJ], y[VYJ], prediction.spin)
        journal_ax, journal_ay = prediction.ax, prediction.ay
        if prediction.effective_mass > 0.0 and math.isfinite(prediction.effective_mass):
            journal_ax += (c.force_x - contact_force_0[0]) / prediction.effective_mass
            journal_ay += (c.force_y - contact_force_0[1]) / prediction.effective_mass
        return np.array(self.race_derivatives(y, c)
                        + [y[VXJ], y[VYJ], journal_ax, journal_ay, c.force_x, c.force_y, c.torque])

    def _contact_jacobian(self, y: np.ndarray, spin: float):
        """d(force_x, force_y, torque on the journal)/d(r_j, v_j, omega_b) as a 3x5 array
        (columns x_j, y_j, vx_j, vy_j, omega_b; r_b, v_b enter with the opposite sign),
        or None out of contact.  Analytic and scalar: a finite-difference Jacobian would
        cost 16 extra evaluations a step and numpy's small-array calls cost more than
        the arithmetic here."""
        p = self.params
        dx, dy = y[XJ] - y[XB], y[YJ] - y[YB]
        distance = math.hypot(dx, dy)
        if distance <= p.clearance:
            return None
        nx, ny = dx / distance, dy / distance
        tx, ty = -ny, nx
        dvx, dvy = y[VXJ] - y[VXB], y[VYJ] - y[VYB]
        kc, cc = p.contact_stiffness, p.contact_damping
        rate = dvx * nx + dvy * ny
        normal = kc * (distance - p.clearance) + cc * rate
        if has_contact_form(p):
            extra, slope = contact_form(p, distance - p.clearance)
            normal, kc = normal + extra, kc + slope     # kc: d(normal)/d(penetration) from here on
        if has_contact_rate_form(p):
            extra, slope = contact_rate_form(p, rate)
            normal, cc = normal + extra, cc + slope     # cc: d(normal)/d(rate) from here on, c_c (1 + c1 + 2 c2 |w|)
        if normal <= 0.0:
            return None
        # dn/dr = P/d with P = I - n n^T;  dt/dr = R P/d with R the +90 degree rotation
        pxx, pxy, pyy = (1 - nx * nx) / distance, -nx * ny / distance, (1 - ny * ny) / distance
        txx, txy, tyx, tyy = -pxy, -pyy, pxx, pxy          # rows of R P / d
        dN_dx = kc * nx + cc * (dvx * pxx + dvy * pxy)
        dN_dy = kc * ny + cc * (dvx * pxy + dvy * pyy)
        slip = dvx * tx + dvy * ty + spin * p.journal_radius - y[WB] * p.bore_radius
        th = math.tanh(slip / FRICTION_SLIP_SCALE)
        mu, dmu_dn, dmu_ds = friction_form(p, normal, slip) if has_friction_form(p) else \
            (p.friction_coefficient, 0.0, 0.0)
        friction = -mu * normal * th
        dF_dN = -mu * th
        dF_ds = -mu * normal * (1.0 - th * th) / FRICTION_SLIP_SCALE
        if dmu_dn != 0.0 or dmu_ds != 0.0:
            dF_dN -= normal * dmu_dn * th
            dF_ds -= normal * th * dmu_ds
        ds_dx = dvx * txx + dvy * tyx
        ds_dy = dvx * txy + dvy * tyy
        fric = (dF_dN * dN_dx + dF_ds * ds_dx, dF_dN * dN_dy + dF_ds * ds_dy,
                dF_dN * cc * nx + dF_ds * tx, dF_dN * cc * ny + dF_ds * ty,
                dF_ds * -p.bore_radius)
        dN = (dN_dx, dN_dy, cc * nx, cc * ny, 0.0)
        # force on journal: -N n + friction t
        dn = ((pxx, pxy, 0.0, 0.0, 0.0), (pxy, pyy, 0.0, 0.0, 0.0))
        dt = ((txx, txy, 0.0, 0.0, 0.0), (tyx, tyy, 0.0, 0.0, 0.0))
        block = np.empty((3, 5))
        for col in range(5):
            block[0, col] = -nx * dN[col] - normal * dn[0][col] + tx * fric[col] + friction * dt[0][col]
            block[1, col] = -ny * dN[col] - normal * dn[1][col] + ty * fric[col] + friction * dt[1][col]
            block[2, col] = p.journal_radius * fric[col]
        return block

    def _step_jacobian(self, y: np.ndarray, prediction: JournalPrediction):
        p = self.params
        jac = self._linear_jacobian.copy()
        drag_slope = (p.inner_race_drag_torque / RACE_DRAG_SPIN_SCALE
                      * (1.0 - math.tanh(y[WB] / RACE_DRAG_SPIN_SCALE) ** 2) + p.inner_race_viscous_drag)
        if has_race_drag_form(p):
            th = math.tanh(y[WB] / RACE_DRAG_SPIN_SCALE)
            drag_slope += race_drag_form(p, y[WB], th, (1.0 - th * th) / RACE_DRAG_SPIN_SCALE)[1]
        jac[WB, WB] = -drag_slope / p.inner_race_inertia
        if has_mount_form(p):
            jac[VXM, XM] -= mount_form(p, y[XM] - p.anchor_x, 0)[1] / p.mount_mass
            jac[VYM, YM] -= mount_form(p, y[YM] - p.anchor_y, 1)[1] / p.mount_mass
        if self.terms:
            bearing_terms.add_term_jacobian(self, jac, y, prediction)
        contact_block = self._contact_jacobian(y, prediction.spin)
        if contact_block is None:
            return jac
        # the contact force and torque act on the race (opposite sign), on the journal
        # proxy (through its effective mass) and feed the impulses: one outer product
        # of the rows' weights and the contact block's gradient, added in one go
        gradient = np.concatenate([contact_block[:, :4], -contact_block[:, :4], contact_block[:, 4:]], axis=1)
        inverse_mass = 1.0 / prediction.effective_mass if prediction.effective_mass > 0.0 else 0.0
        weights = self._contact_row_weights.copy()
        weights[3, 0] = weights[4, 1] = inverse_mass
        jac[CONTACT_ROWS_IX] += weights @ gradient
        return jac

    def _lagged_jacobian(self, prediction: JournalPrediction):
        """A Jacobian for one communication step, re-evaluated only when the contact
        opens or closes.  ROS2 is a W-method: second order with any approximation of
        the Jacobian, so within a step the one of its first internal step serves; only
        the switching contact terms must be current for the stiffness to stay damped."""
        cache = {}

        def jacobian(y):
            in_contact = math.hypot(y[XJ] - y[XB], y[YJ] - y[YB]) > self.params.clearance
            if cache.get("in_contact") is not in_contact:
                cache["in_contact"], cache["matrix"] = in_contact, self._step_jacobian(y, prediction)
            return cache["matrix"]
        return jacobian

    # ----- time stepping ----------------------------------------------------------------
    def step(self, h: float, prediction: JournalPrediction) -> StepResult:
        """Advance the bearing by h (s) with the journal predicted over the step."""
        y0 = np.concatenate([self.state, [prediction.x, prediction.y, prediction.vx,
                                          prediction.vy, 0.0, 0.0, 0.0]])
        c0 = self.contact(self.state, prediction.x, prediction.y, prediction.vx,
                          prediction.vy, prediction.spin)
        force_0 = (c0.force_x, c0.force_y)
        system = AutonomousSystem(lambda y: self._step_rhs(y, prediction, force_0), self._lagged_jacobian(prediction))
        y1, self.next_internal_step = integrate(system, y0, h, self.next_internal_step, self.rtol, self._atol,
                                                stats=self.stats)
        self.state = y1[:N_PHYSICAL].copy()
        end_contact = self.contact(self.state, y1[XJ], y1[YJ], y1[VXJ], y1[VYJ], prediction.spin)
        return StepResult(mean_force_x=y1[IX] / h, mean_force_y=y1[IY] / h, mean_torque=y1[IT] / h,
                          contact=end_contact, min_gap=min(c0.gap, end_contact.gap),
                          predicted_journal=(y1[XJ], y1[YJ]))

    # ----- state for FMU save/restore ---------------------------------------------------
    def get_state(self):
        return (self.state.copy(), self.next_internal_step)

    def set_state(self, saved):
        state, self.next_internal_step = saved
        self.state = state.copy()

    # ----- outputs ----------------------------------------------------------------------
    def mount_force(self) -> tuple[float, float]:
        """Load-cell force F_mount = k_mt (r_m - o) + c_mt v_m, N (docs/spec/physics.md section 3)."""
        p, s = self.params, self.state
        fx = p.mount_stiffness * (s[XM] - p.anchor_x) + p.mount_damping * s[VXM]
        fy = p.mount_stiffness * (s[YM] - p.anchor_y) + p.mount_damping * s[VYM]
        if has_mount_form(p):
            fx, fy = fx + mount_form(p, s[XM] - p.anchor_x, 0)[0], fy + mount_form(p, s[YM] - p.anchor_y, 1)[0]
        return fx, fy

    def energy(self, journal_x: float | None = None, journal_y: float | None = None) -> float:
        """Kinetic + elastic + gravitational energy of the race, mount and race spin, J
        (gravity potential zero at y = 0), plus the contact spring's 1/2 k_c delta^2 when
        the journal position is given."""
        p, s = self.params, self.state
        contact = 0.0
        if journal_x is not None:
            penetration = math.hypot(journal_x - s[XB], journal_y - s[YB]) - p.clearance
            contact = 0.5 * p.contact_stiffness * penetration ** 2 if penetration > 0 else 0.0
        kinetic = 0.5 * p.inner_mass * (s[VXB] ** 2 + s[VYB] ** 2) \
            + 0.5 * p.mount_mass * (s[VXM] ** 2 + s[VYM] ** 2) + 0.5 * p.inner_race_inertia * s[WB] ** 2
        elastic = 0.5 * p.bearing_stiffness * ((s[XB] - s[XM]) ** 2 + (s[YB] - s[YM]) ** 2) \
            + 0.5 * p.mount_stiffness * ((s[XM] - p.anchor_x) ** 2 + (s[YM] - p.anchor_y) ** 2)
        gravity = p.gravity * (p.inner_mass * s[YB] + p.mount_mass * s[YM])
        if has_mount_form(p):
            elastic += mount_form_energy(p, s[XM] - p.anchor_x, 0) + mount_form_energy(p, s[YM] - p.anchor_y, 1)
        return kinetic + elastic + gravity + contact
