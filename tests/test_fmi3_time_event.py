"""The AMB's failure instant t_fail as an FMI 3.0 time event, tried from outside through
fmpy's FMI 3.0 API by hosts that do not step onto it by themselves (docs/other_tools.md,
"Time events"): a host on a grid that t_fail is not on, allowing early return, is returned
early onto t_fail (with event handling asked for in event mode) and nothing is rolled
back; its values are the FMI 2.0 twin's stepped onto t_fail by its next_event_time
output, to the bit.  A host whose intermediate-update callback declines gets the full
step, as it asked.  fmpy's own FMI 3.0 co-simulation loop (``simulate_fmu``, which as
Reference-FMUs' fmusim reads no nextEventTime and relies on early return) lands on t_fail.
The host that steps onto nextEventTime itself is tests/test_fmi3.py's."""
from __future__ import annotations

import numpy as np
import pytest
from fmpy import simulate_fmu

from tests.native_fixtures import LoggedFmu
from tests.test_fmi3 import Fmu3
from tests.test_native_fmus import AMB_OUTPUTS, journal_sequence

T_FAIL = 0.01234   # s: not on the hosts' 1 ms grid
GRID = 1e-3        # s
N_STEPS = 20


def rotor_inputs(n: int) -> list[dict]:
    """The rotor's motion at the AMB node, one set per step (the replays' fall and rub)."""
    _, journal = journal_sequence(n)
    return [{f"rotor.{axis}": journal[f"journal.{axis}"][k] for axis in ("x", "y", "vx", "vy", "ax", "ay")}
            for k in range(n)]


def twin_step(twin: LoggedFmu, grid_point: float, lands: bool) -> float:
    """The FMI 2.0 twin's step towards ``grid_point``: onto its next_event_time output
    first if ``lands`` (the masters' way, h = t_event - t), else the whole way."""
    upcoming = twin.get(["next_event_time"])[0]
    if lands and twin.t + 1e-12 < upcoming < grid_point:
        return upcoming - twin.t
    return grid_point - twin.t


def run_on_the_grid(fmu: Fmu3, twin: LoggedFmu, twin_lands: bool):
    """Step ``fmu`` to each grid point as a host would, entering event mode where it asks,
    and the FMI 2.0 ``twin`` beside it (``twin_step``).  The rows of outputs of both, and
    what fmi3UpdateDiscreteStates announced at each event mode."""
    inputs, rows3, rows2 = rotor_inputs(2 * N_STEPS), [], []
    announced = [fmu.discrete[4:]]
    twin.t = 0.0
    for k in range(N_STEPS):
        grid_point = (k + 1) * GRID
        while fmu.t < grid_point - 1e-15:
            values = inputs[len(rows3)]
            fmu.set(values)
            twin.set(values)
            h = twin_step(twin, grid_point, twin_lands)
            fmu.step(grid_point - fmu.t)
            twin.step(h)
            assert fmu.t == twin.t   # both ended at the same instant
            rows3.append(fmu.get(AMB_OUTPUTS))
            rows2.append(twin.get(AMB_OUTPUTS))
            if fmu.returns[-1][0]:   # eventHandlingNeeded
                fmu.fmu.enterEventMode()
                fmu.discrete = fmu.fmu.updateDiscreteStates()
                fmu.fmu.enterStepMode()
                announced.append(fmu.discrete[4:])
    return np.array(rows3), np.array(rows2), announced


@pytest.fixture
def twin(native_fmus):
    fmu = LoggedFmu(native_fmus["amb"], "fmi2", {"t_fail": T_FAIL}, logging=False)
    yield fmu
    fmu.close()


def test_a_host_stepping_past_t_fail_is_returned_early_onto_it(fmi3_fmus, twin):
    fmu = Fmu3(fmi3_fmus["amb"], "past", {"t_fail": T_FAIL}, early_return=True, event_mode=True)
    try:
        rows3, rows2, announced = run_on_the_grid(fmu, twin, twin_lands=True)
    finally:
        fmu.close()
    early = [(k, last) for k, (_, returned, last) in enumerate(fmu.returns) if returned]
    assert early == [(12, pytest.approx(T_FAIL, abs=1e-15))]   # the one step that would pass it ended on it
    assert [k for k, (event, _, _) in enumerate(fmu.returns) if event] == [12]   # and asked for event mode
    assert announced == [(True, T_FAIL), (False, 0.0)]   # t_fail ahead, then nothing
    assert len(fmu.returns) == N_STEPS + 1   # no step taken twice: no rollback
    assert np.array_equal(rows3, rows2)   # the FMI 2.0 twin stepped onto t_fail, to the bit
    assert any("returned early at the time event" in m for m in fmu.messages)
    force = rows3[:, AMB_OUTPUTS.index("force.y")]
    assert force[12] != force[13]   # the force law changed at t_fail, between the two steps


def test_a_host_declining_the_early_return_gets_the_full_step(fmi3_fmus, twin):
    fmu = Fmu3(fmi3_fmus["amb"], "declines", {"t_fail": T_FAIL}, early_return=True, event_mode=True,
               answer_early_return=False)
    try:
        rows3, rows2, announced = run_on_the_grid(fmu, twin, twin_lands=False)
    finally:
        fmu.close()
    assert fmu.asked == [pytest.approx(T_FAIL, abs=1e-15)]   # asked once, at t_fail
    assert not any(returned for _, returned, _ in fmu.returns) and len(fmu.returns) == N_STEPS
    assert [k for k, (event, _, _) in enumerate(fmu.returns) if event] == [12]   # the event, met in that step
    assert announced == [(True, T_FAIL), (False, 0.0)]
    assert np.array_equal(rows3, rows2)   # the twin's step across t_fail, as asked


@pytest.mark.parametrize("early_return_allowed", [True, False])
def test_fmpys_fmi3_simulation_loop_lands_on_t_fail_with_early_return(early_return_allowed, fmi3_fmus, native_fmus):
    result = simulate_fmu(str(fmi3_fmus["amb"]), fmi_type="CoSimulation", start_values={"t_fail": T_FAIL},
                          stop_time=N_STEPS * GRID, output_interval=GRID, use_event_mode=True,
                          early_return_allowed=early_return_allowed, output=["force.y", "next_event_time"])
    times, first = np.unique(result["time"], return_index=True)   # an event's instant is sampled twice
    assert (np.min(np.abs(times - T_FAIL)) <= 1e-15) == early_return_allowed
    twin = LoggedFmu(native_fmus["amb"], "fmi2", {"t_fail": T_FAIL}, logging=False)
    try:
        twin.t, forces = 0.0, [twin.get(["force.y"])[0]]
        for end in times[1:]:
            twin.step(end - twin.t)
            forces.append(twin.get(["force.y"])[0])
    finally:
        twin.close()
    assert np.array_equal(result["force.y"][first], np.array(forces))   # the FMI 2.0 twin on the same steps
    after = times >= T_FAIL - 1e-15
    assert np.all(result["next_event_time"][first][~after] == T_FAIL)
    assert np.all(result["next_event_time"][first][after] == 1e300)
