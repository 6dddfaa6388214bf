"""An FMU that fails (raises, returns NaN, discards a step) gets a clear error naming
the instance and the simulation time, and every instance of the system is freed."""
import textwrap
from pathlib import Path

import pytest

from orchestrator.coupling import CoupledSystem
from orchestrator.fmi import FmuError
from orchestrator.masters import GaussSeidelMaster, JacobiMaster
from orchestrator.masters.base import FmuStepDiscarded
from orchestrator.system import Component, Connection, SystemDescription

FAULTY = textwrap.dedent('''
    import math
    from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


    class RotordropFaultTest(Fmi2Slave):
        """Passes u to y; from t_fault on, misbehaves as ``mode`` says."""

        def __init__(self, **kwargs):
            super().__init__(**kwargs)
            self.u, self.y, self.mode, self.t_fault = 0.0, 0.0, 0.0, 1.0
            self.register_variable(Real("u", causality=Fmi2Causality.input))
            self.register_variable(Real("y", causality=Fmi2Causality.output))
            for name in ("mode", "t_fault"):
                self.register_variable(Real(name, causality=Fmi2Causality.parameter,
                                            variability=Fmi2Variability.tunable))

        def do_step(self, t, h):
            failing = t + h > self.t_fault
            if failing and self.mode == 1:
                raise RuntimeError("injected exception")
            if failing and self.mode == 3:
                return False
            self.y = math.nan if failing and self.mode == 2 else self.u + 1.0
            return True
''')


@pytest.fixture(scope="module")
def faulty_fmu(tmp_path_factory):
    from pythonfmu import FmuBuilder
    folder = tmp_path_factory.mktemp("faulty")
    script = folder / "rotordrop_fault_test.py"
    script.write_text(FAULTY)
    return FmuBuilder.build_FMU(script, dest=folder)


def system(fmu, mode):
    components = [Component("healthy", "faulty", {"mode": 0.0}),
                  Component("sick", "faulty", {"mode": float(mode), "t_fault": 0.0105})]
    connections = [Connection("healthy", "y", "sick", "u"), Connection("sick", "y", "healthy", "u")]
    return SystemDescription("faults", components, connections, {"faulty": fmu}, 0.0, 0.1)


@pytest.mark.parametrize("master", [JacobiMaster, GaussSeidelMaster])
@pytest.mark.parametrize("mode, error, text", [
    (2, FmuError, "not finite"),
    (3, FmuStepDiscarded, "discarded"),
])
def test_a_failing_fmu_is_named_with_the_time_and_everything_is_freed(faulty_fmu, master, mode, error, text):
    coupled = CoupledSystem(system(faulty_fmu, mode))
    instances = list(coupled.instances.values())
    with pytest.raises(error) as caught:
        with coupled:
            coupled.initialize()
            master(coupled, 0.1, step_size=1e-3).run()
    message = str(caught.value)
    assert "sick" in message and "healthy" not in message
    assert "t = 0.01" in message                      # the step from 10 ms to 11 ms failed
    assert text in message   # what went wrong, in the FMU's own words where it said any
    assert coupled.instances == {}
    assert all(not inst._instantiated for inst in instances)


def test_a_healthy_system_runs_to_the_end(faulty_fmu):
    with CoupledSystem(system(faulty_fmu, 0)) as coupled:
        coupled.initialize()
        run = JacobiMaster(coupled, 0.02, step_size=1e-3, probes={"sick": ["y"]}).run()
        times, columns = run.probes.as_arrays()
    assert times[-1] == pytest.approx(0.02)
    assert columns[("sick", "y")][-1] > 5   # the two instances kept adding one each step


RAISING = """
import os
import sys
sys.path.insert(0, os.getcwd())
from orchestrator.coupling import CoupledSystem
from orchestrator.fmi import FmuError
from orchestrator.masters import JacobiMaster
from tests.test_faults import system
coupled = CoupledSystem(system(sys.argv[1], 1))
instances = list(coupled.instances.values())
try:
    with coupled:
        coupled.initialize()
        JacobiMaster(coupled, 0.1, step_size=1e-3).run()
except FmuError as err:
    print("ERROR", err, flush=True)
print("FREED", all(not i._instantiated for i in instances) and coupled.instances == {}, flush=True)
"""


def test_an_fmu_that_raises_is_named_with_the_time_and_freed(faulty_fmu, tmp_path):
    """In its own process: pythonfmu 0.7.0 releases a raising FMU's Python objects twice
    (once on the exception, again in fmi2FreeInstance), which corrupts the interpreter
    for whatever runs after it.  Our FMUs never raise into it (fmi_face.py)."""
    import subprocess
    import sys
    script = tmp_path / "raising.py"
    script.write_text(RAISING)
    root = Path(__file__).resolve().parent.parent
    done = subprocess.run([sys.executable, str(script), str(faulty_fmu)], capture_output=True, text=True,
                          cwd=root, timeout=120)
    error = next(line for line in done.stdout.splitlines() if line.startswith("ERROR"))
    assert "sick:" in error and "t = 0.01" in error and "injected exception" in error
    assert "FREED True" in done.stdout


def test_our_fmu_failing_inside_reports_and_leaves_the_process_healthy(fmu_paths):
    """A failure inside one of our FMUs (here: a bearing given a zero inner-race mass
    past the rig's checks refuses it at initialisation) is a discarded step naming the
    instance and the time, with the FMU's own reason; the interpreter stays sound (a full
    garbage collection afterwards)."""
    import gc

    from rotordrop.model_file import ModelSpec
    from rotordrop.rig import Scenario
    from rotordrop.simulation import DropAssembly, simulate
    with pytest.raises((FmuError, FmuStepDiscarded)) as caught:
        simulate(ModelSpec(), Scenario(1047.2, 0.001, 0.01), fmu_paths=fmu_paths,
                 assembly=DropAssembly(fmu_overrides={"bearing_A": {"inner_mass": 0.0}}))
    message = str(caught.value)
    assert "bearing_A" in message and "t = 0 s" in message
    assert "initialisation failed" in message
    assert "inner_mass = 0.0: must be positive" in message   # the FMU's own reason, from its log
    gc.collect()
