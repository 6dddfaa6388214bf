"""Backup-bearing physics (physics.md section 3 and contact_friction), on the plain class."""
import math

import numpy as np
import pytest

from fmus.backup_bearing.model import (IT, IX, IY, N_PHYSICAL, VXB, VXJ, VYB, WB, XB, XJ, YB, YJ,
                                       BackupBearing, BackupBearingParameters, JournalPrediction)
from fmus.stiff_integrator import AutonomousSystem, integrate

PARAMS = BackupBearingParameters()


def bearing(**changes):
    return BackupBearing(BackupBearingParameters(**{**PARAMS.__dict__, **changes}))


def test_equilibrium_is_static_and_carries_the_bearing_weight():
    b = bearing()
    no_contact = b.contact(b.state, 0.0, b.state[YB], 0.0, 0.0, 0.0)
    derivatives = b.race_derivatives(b.state, no_contact)
    assert np.allclose(derivatives, 0.0, atol=1e-9)
    assert b.mount_force()[1] == pytest.approx(-(PARAMS.inner_mass + PARAMS.mount_mass) * PARAMS.gravity, rel=1e-12)


@pytest.mark.parametrize("angle", np.linspace(0, 2 * math.pi, 7))
def test_no_force_inside_the_clearance(angle):
    b = bearing()
    r = 0.999 * PARAMS.clearance
    c = b.contact(b.state, b.state[XB] + r * math.cos(angle), b.state[YB] + r * math.sin(angle), 0.3, -0.2, 1000.0)
    assert (c.normal_force, c.force_x, c.force_y, c.torque) == (0.0, 0.0, 0.0, 0.0)
    assert c.gap == pytest.approx(0.001 * PARAMS.clearance)


def test_normal_force_law_and_direction():
    b = bearing()
    penetration, approach = 7e-6, 0.05
    angle = 0.7   # contact direction n from race to journal
    n = np.array([math.cos(angle), math.sin(angle)])
    position = np.array([b.state[XB], b.state[YB]]) + (PARAMS.clearance + penetration) * n
    velocity = approach * n   # journal moving outwards into the race
    c = b.contact(b.state, *position, *velocity, 0.0)
    expected = PARAMS.contact_stiffness * penetration + PARAMS.contact_damping * approach
    assert c.normal_force == pytest.approx(expected, rel=1e-12)
    assert np.allclose([c.force_x, c.force_y], -expected * n, rtol=1e-12)   # pushes the journal back
    assert c.gap == pytest.approx(-penetration, rel=1e-9)


def test_contact_is_compression_only():
    b = bearing()
    position = (b.state[XB], b.state[YB] - PARAMS.clearance - 1e-6)   # penetrating at the bottom
    separating = b.contact(b.state, *position, 0.0, +0.1, 0.0)        # moving up fast, out of the race
    assert separating.normal_force == 0.0 and separating.force_y == 0.0


def test_friction_force_and_torques_have_the_spec_signs():
    mu, spin = 0.2, 500.0
    b = bearing(friction_coefficient=mu)
    # journal at the bottom of the race: n = (0, -1), so t = (-n_y, n_x) = (1, 0)
    c = b.contact(b.state, b.state[XB], b.state[YB] - PARAMS.clearance - 5e-6, 0.0, 0.0, spin)
    slip = spin * PARAMS.journal_radius   # race at rest
    friction = -mu * c.normal_force * math.tanh(slip / 1e-3)
    assert c.slip == pytest.approx(slip)
    assert c.force_x == pytest.approx(friction * 1.0, rel=1e-12)   # F_t t on the rotor: drags it to -x
    assert c.torque == pytest.approx(PARAMS.journal_radius * friction, rel=1e-12)   # brakes the rotor
    race_spin_rate = b.race_derivatives(b.state, c)[WB]
    expected_rate = (-PARAMS.bore_radius * friction - PARAMS.inner_race_drag_torque * math.tanh(0.0)) / PARAMS.inner_race_inertia
    assert race_spin_rate == pytest.approx(expected_rate, rel=1e-12)
    assert race_spin_rate > 0   # the race is spun up in the rotor's sense


def test_analytic_jacobian_matches_finite_differences():
    b = bearing(friction_coefficient=0.15)
    prediction = JournalPrediction(spin=900.0, effective_mass=0.4)
    y = np.concatenate([b.state, np.zeros(7)])
    y[XJ], y[YJ] = 3e-5, b.state[YB] - PARAMS.clearance - 4e-6
    y[VXJ], y[VXB + 0], y[WB] = 0.02, 0.01, 40.0
    force_0 = (10.0, 20.0)
    analytic = b._step_jacobian(y, prediction)
    numeric = np.zeros_like(analytic)
    for i in range(y.size):
        h = 1e-10 if i in (XB, YB, XJ, YJ, 4, 5) else 1e-7
        e = np.zeros(y.size)
        e[i] = h
        numeric[:, i] = (b._step_rhs(y + e, prediction, force_0) - b._step_rhs(y - e, prediction, force_0)) / (2 * h)
    scale = np.max(np.abs(analytic))
    assert np.max(np.abs(analytic - numeric)) < 1e-6 * scale


def test_ros2_is_second_order_and_l_stable():
    # y' = A y with a stiff and a smooth mode: error falls as h^2; the stiff mode is damped
    a = np.array([[-1e6, 0.0], [0.0, -3.0]])
    exact = np.array([0.0, math.exp(-3.0 * 0.1)])
    errors = []
    for n in (10, 20, 40, 80):
        y = np.array([1.0, 1.0])
        h = 0.1 / n
        from fmus.stiff_integrator import ros2_step
        for _ in range(n):
            y, _ = ros2_step(lambda v: a @ v, lambda v: a, y, h)
        errors.append(abs(y[1] - exact[1]))
        assert abs(y[0]) < 1e-6   # L-stable: the stiff mode does not ring
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(np.abs(orders - 2.0) < 0.15), orders


def test_error_control_meets_its_tolerance():
    a = np.array([[0.0, 1.0], [-(2 * math.pi * 50) ** 2, -1.0]])   # a 50 Hz oscillator
    y0 = np.array([1.0, 0.0])
    y, _ = integrate(AutonomousSystem(lambda v: a @ v, lambda v: a), y0, 0.02, 1e-5, 1e-6, 1e-9)
    from scipy.linalg import expm
    exact = expm(a * 0.02) @ y0
    assert abs(y[0] - exact[0]) < 1e-3   # rtol 1e-6 per step, ~300 steps: well inside 1e-3


def test_step_returns_the_exact_mean_force_of_a_held_penetration():
    """A journal held still in the race: the bearing settles on the series spring of
    contact, bearing and mount, and the mean force over a long step is that spring's."""
    b = bearing()
    delta0 = 10e-6
    y_journal = b.state[YB] - PARAMS.clearance - delta0
    for _ in range(400):   # 20 ms: the internal modes (>1 kHz, damped) have settled
        result = b.step(5e-5, JournalPrediction(x=0.0, y=y_journal))
    series = 1.0 / (1 / PARAMS.contact_stiffness + 1 / PARAMS.bearing_stiffness + 1 / PARAMS.mount_stiffness)
    assert result.mean_force_y == pytest.approx(series * delta0, rel=1e-4)
    assert result.contact.normal_force == pytest.approx(series * delta0, rel=1e-4)
    # the load cell reads the contact load plus the bearing's own weight
    weight = (PARAMS.inner_mass + PARAMS.mount_mass) * PARAMS.gravity
    assert b.mount_force()[1] == pytest.approx(-(series * delta0) - weight, rel=1e-4)


def test_step_impulse_equals_the_integral_of_the_force():
    """The mean force over a step is impulse / h: check against fine sub-steps."""
    def run(substeps):
        b = bearing(friction_coefficient=0.1)
        prediction = JournalPrediction(x=0.0, y=b.state[YB] - PARAMS.clearance + 1e-6, vy=-0.1, spin=800.0)
        total, h = 0.0, 2e-4 / substeps
        for k in range(substeps):
            p = JournalPrediction(x=0.0, y=prediction.y + prediction.vy * k * h, vy=prediction.vy, spin=800.0)
            total += b.step(h, p).mean_force_y * h
        return total
    # the impulse is not error-controlled itself: it inherits the states' rtol of 1e-4
    # per internal step, over the ~10 internal steps of the long step
    assert run(1) == pytest.approx(run(20), rel=5e-4)


def test_state_layout_is_nine_physical_states():
    assert N_PHYSICAL == 9 and (IX, IY, IT) == (13, 14, 15) and VYB == 3
