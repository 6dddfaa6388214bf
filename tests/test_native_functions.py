"""The native physics (fmus/native/c) held to the Python models, function by function,
through ctypes: the contact law, the step's right-hand side and Jacobian at 10^4 random
states (no contact, contact with F_n <= 0, in contact; friction on and off; effective
mass on and off), the AMB force law, and whole bearing steps with their step counts."""
from __future__ import annotations

import ctypes
import math

import numpy as np
import pytest
import scipy.linalg

from fmus.amb.model import Amb, AmbParameters, RotorMotion
from fmus.backup_bearing.model import (VXJ, VYJ, XB, XJ, YB, YJ, BackupBearing, BackupBearingParameters,
                                       JournalPrediction)
from tests.native_bindings import AmbParameters as CAmbParameters
from tests.native_bindings import LuFactors, NativeBearing, Parameters, Prediction
from tests.native_bindings import RotorMotion as CRotorMotion

RTOL = 1e-12
SAMPLES = 10_000
CONTACT_FIELDS = ("gap", "normal_force", "force_x", "force_y", "torque", "slip")
# spread of the random states about the bearing's equilibrium: race and mount positions
# (m), velocities (m/s), race spin (rad/s)
STATE_SPREAD = np.array([1e-5, 1e-5, 0.1, 0.1, 1e-6, 1e-6, 0.05, 0.05, 300.0])


def random_states(model: BackupBearing, rng, n: int):
    """(16-state vector, prediction, contact force at the step start) samples: the journal
    at 0.8 to 1.15 clearances from the race, so a third lands in contact, and with fast
    enough velocities that the contact damper often pulls (F_n <= 0)."""
    p = model.params
    for k in range(n):
        y = np.zeros(16)
        y[:9] = model.state + rng.normal(size=9) * STATE_SPREAD
        radius, angle = p.clearance * rng.uniform(0.8, 1.15), rng.uniform(0.0, 2 * math.pi)
        y[XJ], y[YJ] = y[XB] + radius * math.cos(angle), y[YB] + radius * math.sin(angle)
        y[VXJ], y[VYJ] = rng.normal(size=2) * 0.5
        prediction = JournalPrediction(y[XJ], y[YJ], y[VXJ], y[VYJ], *(rng.normal(size=2) * 100.0),
                                       spin=rng.uniform(-1100.0, 1100.0), effective_mass=(0.0, 2.5)[k % 2])
        yield y, prediction, tuple(rng.normal(size=2) * 100.0)


def relative_error(native: np.ndarray, python: np.ndarray, scale: np.ndarray | None = None) -> float:
    scale = np.abs(python) if scale is None else scale
    error = np.abs(native - python)
    return float(np.max(np.where(error == 0.0, 0.0, error / np.maximum(scale, 1e-300))))


# the forms built into the bearing (fmus/backup_bearing/forms.py, docs/forms.md), all on
FORMS = {"friction_coefficient": 0.1, "friction_load_c1": 0.03, "friction_load_c2": 0.01, "friction_slip_c1": 0.02,
         "friction_slip_c2": -0.005, "contact_form_c1": -0.3, "contact_form_c2": 0.05, "mount_form_c1": -0.2, "mount_form_c3": 0.4,
         "race_drag_c1": 0.8, "race_drag_c2": -0.3,
         "mount_x_form_c1": 0.15, "mount_x_form_c3": -0.1, "mount_y_form_c1": -0.25, "mount_y_form_c3": 0.3,
         "contact_rate_c1": 0.3, "contact_rate_c2": 0.5}


@pytest.fixture(scope="module", params=[{}, {"friction_coefficient": 0.15}, FORMS],
                ids=["no_friction", "friction", "forms"])
def sampled(request, native_bearing_lib):
    """Python and native contact, RHS and Jacobian at SAMPLES random states."""
    params = BackupBearingParameters(**request.param)
    model, c_params, lib = BackupBearing(params), Parameters.of(params), native_bearing_lib
    out = {"kind": [], "contact": ([], []), "slip_scale": [], "rhs": ([], []), "jacobian": ([], []),
           "params": params}
    for y, prediction, force0 in random_states(model, np.random.default_rng(11), SAMPLES):
        c_prediction = Prediction.of(prediction)
        contact = model.contact(y, y[XJ], y[YJ], y[VXJ], y[VYJ], prediction.spin)
        native = lib.bearing_contact(ctypes.byref(c_params), y, y[XJ], y[YJ], y[VXJ], y[VYJ], prediction.spin)
        out["kind"].append("free" if contact.gap >= 0 else "pulling" if contact.normal_force == 0 else "pressing")
        out["contact"][0].append([getattr(contact, f) for f in CONTACT_FIELDS])
        out["contact"][1].append([getattr(native, f) for f in CONTACT_FIELDS])
        # the slip is a difference of terms: its round-off is relative to theirs
        out["slip_scale"].append(np.sum(np.abs(y[VXJ:VYJ + 1] - y[2:4])) + abs(prediction.spin * params.journal_radius)
                                 + abs(y[8] * params.bore_radius))
        rhs = np.zeros(16)
        lib.bearing_step_rhs(ctypes.byref(c_params), y, ctypes.byref(c_prediction), force0[0], force0[1], rhs)
        out["rhs"][0].append(model._step_rhs(y, prediction, force0))
        out["rhs"][1].append(rhs)
        jacobian = np.zeros(256)
        lib.bearing_step_jacobian(ctypes.byref(c_params), y, ctypes.byref(c_prediction), jacobian)
        out["jacobian"][0].append(model._step_jacobian(y, prediction).ravel())
        out["jacobian"][1].append(jacobian)
    for key in ("contact", "rhs", "jacobian"):
        out[key] = tuple(np.array(a) for a in out[key])
    out["kind"] = np.array(out["kind"])
    return out


def test_the_samples_cover_every_contact_case(sampled):
    kinds = sampled["kind"]
    for kind in ("free", "pulling", "pressing"):
        assert np.sum(kinds == kind) > 1000, (kind, np.unique(kinds, return_counts=True))


def test_contact_law_matches_python(sampled):
    python, native = sampled["contact"]
    fields = list(CONTACT_FIELDS)
    # the gap is clearance - distance: its round-off is relative to the clearance
    gap = fields.index("gap")
    assert relative_error(native[:, gap], python[:, gap], np.full(len(python), sampled["params"].clearance)) < RTOL
    slip = fields.index("slip")
    assert relative_error(native[:, slip], python[:, slip], np.array(sampled["slip_scale"])) < RTOL
    for name in ("normal_force", "force_x", "force_y", "torque"):
        k = fields.index(name)
        assert relative_error(native[:, k], python[:, k]) < RTOL, name
    free = sampled["kind"] != "pressing"
    assert np.all(native[free][:, 1:5] == 0.0)          # no force without compression
    pressing = ~free
    assert np.all(native[pressing][:, 1] > 0.0)
    if sampled["params"].friction_coefficient == 0.0:
        assert np.all(native[:, fields.index("torque")] == 0.0)
    else:
        assert np.mean(native[pressing][:, fields.index("torque")] != 0.0) > 0.99


def test_step_rhs_matches_python(sampled):
    python, native = sampled["rhs"]
    assert relative_error(native, python) < RTOL


def test_step_jacobian_matches_python(sampled):
    python, native = sampled["jacobian"]
    assert relative_error(native, python) < RTOL
    # with the effective mass on, the journal rows see the contact (odd samples)
    pressing = sampled["kind"] == "pressing"
    journal_row = 11 * 16 + 9   # d(ax_j)/d(x_j)
    with_mass = pressing & (np.arange(SAMPLES) % 2 == 1)
    without_mass = np.arange(SAMPLES) % 2 == 0
    assert np.all(native[with_mass, journal_row] != 0.0) and np.all(native[without_mass, journal_row] == 0.0)


def test_the_sparse_lu_is_lapacks_on_the_bearings_iteration_matrices(sampled, native_bearing_lib):
    """ros2.c's LU visits only the nonzeros of I - gamma h J: on the sampled Jacobians
    (free, pulling and pressing contacts) it pivots as LAPACK's dgetrf does, its factors
    and solutions agree with LAPACK's to round-off, and a dense-pattern matrix (every
    entry nonzero) is solved as well as a sparse one."""
    lib, rng = native_bearing_lib, np.random.default_rng(5)
    gamma = 1.0 + 1.0 / math.sqrt(2.0)
    jacobians = sampled["jacobian"][1][::50]
    matrices = [np.eye(16) - gamma * rng.uniform(1e-7, 1e-4) * j.reshape(16, 16) for j in jacobians]
    matrices.append(rng.normal(size=(16, 16)))
    worst_factor = worst_solution = 0.0
    for matrix in matrices:
        factors = LuFactors()
        factors.a[:] = matrix.ravel()
        assert lib.lu_factor(ctypes.byref(factors), 16) == 0
        lu, pivots = scipy.linalg.lu_factor(matrix)
        assert list(factors.pivots) == list(pivots)
        native = np.array(factors.a[:]).reshape(16, 16)
        worst_factor = max(worst_factor, np.max(np.abs(native - lu)) / np.max(np.abs(lu)))
        rhs = rng.normal(size=16)
        solution = rhs.copy()
        lib.lu_solve(ctypes.byref(factors), solution)
        expected = np.linalg.solve(matrix, rhs)
        worst_solution = max(worst_solution, np.max(np.abs(solution - expected)) / np.max(np.abs(expected)))
        # the kept pattern is the factors' nonzeros, in increasing column order
        for row in range(16):
            lower = list(factors.lower_column[row][:factors.lower_count[row]])
            upper = list(factors.upper_column[row][:factors.upper_count[row]])
            assert lower == [k for k in range(row) if native[row, k] != 0.0]
            assert upper == [k for k in range(row + 1, 16) if native[row, k] != 0.0]
    assert worst_factor < 1e-13 and worst_solution < 1e-10, (worst_factor, worst_solution)


@pytest.mark.parametrize("values, effective_mass", [({}, 0.0), ({"friction_coefficient": 0.15}, 0.0), ({}, 2.5),
                                                    ({"friction_coefficient": 0.15}, 2.5), (FORMS, 2.5)])
def test_bearing_steps_match_python_with_the_same_internal_steps(native_bearing_lib, values, effective_mass):
    # a journal pressed 12 um into the race and whirling: contact all along, friction
    # spins the race up; steps of 10 to 80 us
    params = BackupBearingParameters(**values)
    python, native = BackupBearing(params), NativeBearing(native_bearing_lib, params, 1e-4)
    rng = np.random.default_rng(5)
    t, worst = 0.0, 0.0
    for _ in range(300):
        h = rng.uniform(1e-5, 8e-5)
        angle, radius, rate = 3000.0 * t, 262e-6, 3000.0
        prediction = JournalPrediction(radius * math.cos(angle), radius * math.sin(angle) - 2e-6,
                                       -radius * rate * math.sin(angle), radius * rate * math.cos(angle),
                                       -radius * rate ** 2 * math.cos(angle), -radius * rate ** 2 * math.sin(angle),
                                       spin=900.0, effective_mass=effective_mass)
        a, b = python.step(h, prediction), native.step(h, prediction)
        assert native.stats.steps == python.stats.steps and native.stats.rejected == python.stats.rejected
        worst = max(worst, abs(a.mean_force_y - b.mean_force_y) / 500.0)
        t += h
    assert worst < 1e-9
    np.testing.assert_allclose(native.state, python.state, rtol=1e-9, atol=1e-15)
    assert native.bearing.next_internal_step == pytest.approx(python.next_internal_step, rel=1e-9)


def test_amb_force_law_matches_python(native_amb_lib):
    rng = np.random.default_rng(3)
    lib = native_amb_lib
    # the last two: the residual form on (fmus/amb/model.py, docs/forms.md)
    for decay, k_neg, c1, c2 in ((0.0, 0.0, 0.0, 0.0), (2e-3, 0.0, 0.0, 0.0), (0.0, 4e4, 0.0, 0.0),
                                 (2e-3, 4e4, 0.0, 0.0), (0.0, 0.0, 0.4, -0.3), (2e-3, 4e4, -0.2, 0.9)):
        params = AmbParameters(decay_time=decay, negative_stiffness=k_neg, residual_c1=c1, residual_c2=c2)
        amb, c_params = Amb(params), CAmbParameters(*(getattr(params, n) for n, _ in CAmbParameters._fields_))
        for _ in range(2000):
            t, h = rng.uniform(0.0, 0.1), rng.uniform(1e-6, 1e-4)
            motion = RotorMotion(*(rng.normal(size=6) * [1e-4, 1e-4, 0.1, 0.1, 100.0, 100.0]))
            fx, fy, mx, my = (ctypes.c_double() for _ in range(4))
            lib.amb_force(ctypes.byref(c_params), t, motion.x, motion.y, motion.vx, motion.vy, ctypes.byref(fx),
                          ctypes.byref(fy))
            assert (fx.value, fy.value) == amb.force(t, motion.x, motion.y, motion.vx, motion.vy)
            c_motion = CRotorMotion(*(getattr(motion, n) for n, _ in CRotorMotion._fields_))
            lib.amb_mean_force(ctypes.byref(c_params), t, h, ctypes.byref(c_motion), ctypes.byref(mx),
                               ctypes.byref(my))
            expected = amb.mean_force(t, h, motion)
            assert mx.value == pytest.approx(expected[0], rel=RTOL, abs=1e-12)
            assert my.value == pytest.approx(expected[1], rel=RTOL, abs=1e-12)
            assert lib.amb_next_event_time(ctypes.byref(c_params), t) == amb.next_event_time(t)
