"""Master algorithms against the monolithic reference (issue: orchestrator).

A short drop is used: the AMBs fail at 5 ms, the rotor falls through the clearance in
~7 ms and bounces; up to 25 ms the motion is deterministic (physics.md section 7), so
sample-by-sample agreement is the right measure.
"""
import math

import numpy as np
import pytest

from orchestrator.coupling import CoupledSystem
from orchestrator.masters import GaussSeidelMaster
from orchestrator.run import run_system
from rotordrop.model_file import ModelSpec
from rotordrop.rig import Scenario
from rotordrop.simulation import DropAssembly, simulate
from rotordrop.simulation.assembly import drop_system
from rotordrop.simulation.monolithic import MonolithicOptions, simulate_monolithic

SHORT_DROP = Scenario(speed0=1047.2, t_fail=0.005, t_end=0.025)
CLEARANCE = 0.25e-3


@pytest.fixture(scope="module")
def reference():
    return simulate_monolithic(scenario=SHORT_DROP, options=MonolithicOptions(rtol=1e-10))


def max_deviation(result, reference) -> float:
    after = reference.t >= SHORT_DROP.t_fail
    return max(np.max(np.abs(result.positions[p][i][after] - reference.positions[p][i][after]))
               for p in "AB" for i in (0, 1))


def test_the_drop_really_impacts(reference):
    y = reference.positions["A"][1]
    assert y.min() < -CLEARANCE   # the journal reaches the race, so impacts are tested


def test_jacobi_converges_at_first_order(fmu_paths, reference):
    steps = (2e-5, 1e-5, 5e-6)
    errors = [max_deviation(simulate(scenario=SHORT_DROP, master="jacobi", step_size=h, fmu_paths=fmu_paths),
                            reference) for h in steps]
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all((orders > 0.7) & (orders < 1.4)), (errors, orders)
    assert errors[-1] < 0.01 * CLEARANCE


TIGHT_BEARINGS = {"bearing_A": {"relative_tolerance": 1e-7}, "bearing_B": {"relative_tolerance": 1e-7}}


def test_gauss_seidel_converges_at_second_order(fmu_paths, reference):
    """With the bearings' own integration tight, the coupling error shows its order."""
    tight = DropAssembly(fmu_overrides=TIGHT_BEARINGS)
    coarse, fine = (max_deviation(simulate(scenario=SHORT_DROP, master="gauss-seidel", step_size=h,
                                           fmu_paths=fmu_paths, assembly=tight), reference)
                    for h in (4e-5, 2e-5))
    assert coarse / fine > 2 ** 1.7, (coarse, fine)   # second order or better
    assert fine < 0.001 * CLEARANCE


def test_adaptive_error_follows_its_tolerance(fmu_paths, reference):
    tolerances = (4e-7, 1e-7, 2.5e-8)
    # the controller itself, without the drop's CONTACT_MAX_STEP bound (it would set the steps)
    errors = [max_deviation(simulate(scenario=SHORT_DROP, tolerance=tol, fmu_paths=fmu_paths, max_step=1e-3),
                            reference) for tol in tolerances]
    assert errors[0] > errors[1] > errors[2], errors
    for tol, err in zip(tolerances, errors):
        assert err < 10 * tol, (tol, err)   # the global error is a few times the per-step defect


def test_adaptive_steps_small_through_impacts_large_in_flight_and_never_over_an_onset(fmu_paths):
    # the controller itself, without the drop's CONTACT_MAX_STEP bound
    result = simulate(scenario=Scenario(1047.2, 0.005, 0.03), fmu_paths=fmu_paths, max_step=1e-3)
    t = result.step_times
    steps = np.diff(t)
    levitated = t[1:] < 0.005
    assert np.max(steps[levitated]) == pytest.approx(1e-3)          # max_step while levitated
    for plane in "AB":
        gap = result.step_values[(f"bearing_{plane}", "gap")]
        onsets = np.flatnonzero((gap[:-1] > 0) & (gap[1:] <= 0))
        assert len(onsets) >= 2                                       # several impacts happen
        assert np.all(-gap[onsets + 1] <= 2e-8 + 1e-15)               # landed on the onset
        in_contact = gap[1:] < 0
        contact_median = np.median(steps[in_contact])
        assert contact_median < 1e-4                                 # small steps in contact
        assert np.min(steps[onsets]) < 1e-6                          # tiny ones to land on onsets
    # in free fall the released shaft rings (its sag relaxes at 261 Hz and up), so the
    # journal is not a pure parabola; steps still grow well beyond those in contact
    free_fall = (t[1:] > 0.0055) & (t[1:] < 0.0105)
    assert np.median(steps[free_fall]) > 2 * contact_median


def test_rollback_restores_every_fmu_exactly(fmu_paths):
    model = ModelSpec().with_effect("contact_friction", {"mu": 0.1})
    description = drop_system(model, fmu_paths, Scenario(1047.2, 0.001, 0.05))   # t_fail > 0 (Scenario)
    probes = {"rotor": ["bearing_A.x", "bearing_A.y", "spin"], "bearing_A": ["race.spin", "mount_force.y"]}
    with CoupledSystem(description) as system:
        system.initialize()
        master = GaussSeidelMaster(system, 0.05, step_size=2e-5, probes=probes)
        while master.t < 0.0095:   # into the first impact
            master.step()
        t_saved = master.t
        saved = system.save()
        for _ in range(30):
            master.step()
        first = np.array(master.probes.rows[-30:])
        system.restore(saved, t_saved)
        master.t = t_saved
        for _ in range(30):
            master.step()
        second = np.array(master.probes.rows[-30:])
        system.free(saved)
    assert np.array_equal(first, second)
    assert not np.array_equal(first[0], first[-1])


def test_energy_balance_of_an_undamped_drop(fmu_paths):
    """No damping anywhere and no friction: rotor + bearings (+ contact springs) keep
    their energy through free fall and impacts."""
    undamped = ModelSpec().with_parameters({"contact_damping": 0.0, "bearing_damping": 0.0,
                                            "mount_damping": 0.0, "damping_beta": 0.0})
    result = simulate(undamped, Scenario(1047.2, 0.001, 0.021), tolerance=2.5e-8, fmu_paths=fmu_paths)
    values = result.step_values
    total = values[("rotor", "energy")] + values[("bearing_A", "energy")] + values[("bearing_B", "energy")]
    kinetic = values[("rotor", "lateral_kinetic_energy")]
    assert np.any(values[("bearing_A", "gap")] < 0)        # it did impact
    drift = np.max(np.abs(total - total[0]))
    assert drift < 0.01 * np.max(kinetic), (drift, np.max(kinetic))


def test_modal_reduction_changes_station_orbits_negligibly():
    """The reduced rotor (modes below 10 kHz) against the full FE model, both in the
    monolithic reference: the station orbits differ by well under 1 % of the clearance."""
    scenario = Scenario(1047.2, 0.005, 0.02)
    options = MonolithicOptions(rtol=1e-9)
    reduced = simulate_monolithic(scenario=scenario, options=options)
    full = simulate_monolithic(scenario=scenario, options=options, overrides={"rotor": {"mode_cutoff": 1e9}})
    after = reduced.t >= scenario.t_fail
    deviation = max(np.max(np.abs(reduced.positions[p][i][after] - full.positions[p][i][after]))
                    for p in "AB" for i in (0, 1))
    assert deviation < 0.002 * CLEARANCE, deviation * 1e6


def test_unknown_master_is_refused(fmu_paths):
    with pytest.raises(ValueError, match="unknown master"):
        simulate(scenario=SHORT_DROP, master="euler", fmu_paths=fmu_paths)


def test_masters_document_their_order():
    from orchestrator.masters import MASTERS
    for cls in MASTERS.values():
        module = __import__(cls.__module__, fromlist=["x"])
        assert "Error behaviour" in (module.__doc__ or ""), cls.__name__
    assert math.isclose(SHORT_DROP.t_end - SHORT_DROP.t_fail, 0.02)


def test_dense_output_reads_the_rotor_at_every_output_instant(fmu_paths):
    """With output_interval the rotor (it holds its forces over a step, a zero-order hold)
    is stepped in pieces ending on the output instants, and read there; the bearings,
    which predict the journal inside a step, are not cut.  Cutting the rotor's steps
    leaves the trajectory as it was: the same physics, integrated in pieces."""
    interval = 5e-5
    system = drop_system(ModelSpec(), fmu_paths, SHORT_DROP)
    probes = {"rotor": ["sensor_A.y"], "bearing_A": ["gap"]}
    plain = run_system(system, probes)
    dense = run_system(system, probes, output_interval=interval)
    t_rotor, y_rotor = dense.dense[("rotor", "sensor_A.y")]
    t_bearing, _ = dense.dense[("bearing_A", "gap")]
    instants = np.arange(1, int(SHORT_DROP.t_end / interval)) * interval
    assert np.any(np.diff(dense.times) > 2 * interval)                   # there are long steps to cut
    assert np.all(np.min(np.abs(t_rotor[:, None] - instants[None, :]), axis=0) < 1e-12)
    assert np.array_equal(t_bearing, dense.times)                        # the bearings are not cut
    assert np.all(np.diff(t_rotor) >= 0)
    # the same trajectory (linearly interpolated onto the plain run's step ends), to well
    # below the master's own error at its tolerance (0.57 um against the monolithic
    # reference, docs/masters.md) and the sensor noise (1 um)
    assert np.max(np.abs(np.interp(plain.times, t_rotor, y_rotor) - plain.columns[("rotor", "sensor_A.y")])) < 0.1e-6


def test_dense_output_refuses_a_non_positive_interval(fmu_paths):
    with pytest.raises(ValueError, match="output_interval"):
        simulate(scenario=SHORT_DROP, fmu_paths=fmu_paths, output_interval=0.0)
