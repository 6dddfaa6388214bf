"""The rotordrop FMUs in tools other than our orchestrator (issue "The FMUs in other tools").

* libcosim (through libcosimpy) runs the SSP the orchestrator writes and agrees with our
  fixed-step Jacobi master step for step, to round-off;
* fmpy's ``simulate_fmu`` runs the bearing FMU alone from an input table
  (examples/bearing_alone.py);
* a host written in C, not a Python process, loads, steps and unloads the bearing FMU
  in a clean environment, run after run (tests/c_host/);
* our FMUs work in one process beside a Python FMU built with another pythonfmu version,
  loaded before or after them.

See docs/other_tools.md for what each tool does and how.
"""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import numpy as np
import pytest

from orchestrator.coupling import CoupledSystem
from orchestrator.masters import MASTERS
from orchestrator.ssp import read_ssp, write_ssp
from rotordrop.model_file import ModelSpec
from rotordrop.rig import Scenario
from rotordrop.simulation.assembly import drop_system
from tests.fmu_driver import unpack_fmu

REPO = Path(__file__).resolve().parents[1]
STEP = 1e-5
STEP_NS = 10_000

# ----- libcosim ---------------------------------------------------------------------------

# Every port that crosses a connection plus a few probes, per component.  None of these is
# a feedthrough output: libcosim reads a component's outputs right after its fmi2DoStep,
# before the next inputs are set, while our masters read probes after setting them, so a
# feedthrough output (gap, normal_force, force_now.*) legitimately differs by one step of
# input (docs/other_tools.md).
COMPARED = {
    "rotor": ["bearing_A.x", "bearing_A.y", "bearing_A.vx", "bearing_A.vy", "bearing_A.ax", "bearing_A.ay",
              "bearing_A.effective_mass", "bearing_B.y", "amb_A.y", "amb_B.vy", "sensor_A.y", "sensor_B.x",
              "spin", "spin_angle", "energy"],
    "bearing_A": ["force.x", "force.y", "torque", "mount_force.y", "race.y", "min_gap"],
    "bearing_B": ["force.y", "mount_force.y"],
    "amb_A": ["force.y"],
    "amb_B": ["force.x", "force.y"],
}

LIBCOSIM_RUN = r"""
import json, sys
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimObserver import CosimObserver
from libcosimpy.CosimEnums import CosimVariableType
from libcosimpy.CosimLogging import log_output_level, CosimLogLevel
log_output_level(CosimLogLevel.ERROR)
ssp, step_ns, steps, compared, out = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), json.loads(sys.argv[4]), sys.argv[5]
execution = CosimExecution.from_ssp_file(ssp, step_size=step_ns)
observer = CosimObserver.create_time_series(buffer_size=steps + 10)
execution.add_observer(observer)
where = {}
for component, ports in compared.items():
    index = execution.slave_index_from_instance_name(component)
    refs = {v.name.decode(): v.reference for v in execution.slave_variables(index)}
    for port in ports:
        where[(component, port)] = (index, refs[port])
        assert observer.start_time_series(index, refs[port], CosimVariableType.REAL)
assert execution.step(steps)
result = {"time_ns": execution.status().current_time, "series": {}}
for (component, port), (index, ref) in where.items():
    # libcosim quirk (libcosimpy 0.0.6): a query from step 0 returns one sample fewer than
    # asked and never the last step (count 1 gives nothing, count n + 1 gives steps
    # 0 .. n-1); from step 1 it returns what is asked.  So read step 0 with count 2, then
    # the rest from step 1.
    t0, s0, v0 = observer.time_series_real_samples(index, ref, from_step=0, sample_count=2)
    assert list(s0) == [0], s0
    t, s, v = observer.time_series_real_samples(index, ref, from_step=1, sample_count=steps)
    result["series"][component + "|" + port] = {"time_ns": list(t0) + list(t), "step": list(s0) + list(s),
                                                "value": list(v0) + list(v)}
json.dump(result, open(out, "w"))
"""


def run_ours(system, t_end: float, probes: dict) -> tuple[np.ndarray, dict]:
    with CoupledSystem(system) as coupled:
        coupled.initialize()
        master = MASTERS["jacobi"](coupled, t_end, step_size=STEP, probes=probes)
        master.run()
        return master.probes.as_arrays()


def run_libcosim(ssp: Path, steps: int, folder: Path) -> dict:
    pytest.importorskip("libcosimpy")
    script, out = folder / "libcosim_run.py", folder / "libcosim.json"
    script.write_text(LIBCOSIM_RUN)
    # a process of its own: libcosim loads the FMUs into it, and a crash there must not
    # take the test session down
    done = subprocess.run([sys.executable, str(script), str(ssp), str(STEP_NS), str(steps), json.dumps(COMPARED),
                           str(out)], capture_output=True, text=True, timeout=600, cwd=folder)
    assert done.returncode == 0, done.stdout + done.stderr
    return json.loads(out.read_text())


def test_libcosim_runs_the_written_ssp_and_matches_our_jacobi_master(fmu_paths, tmp_path):
    # 10 ms of free fall after failure at 5 ms: the journal reaches the race and bounces
    scenario = Scenario(1047.2, 0.005, 0.015)
    steps = round(scenario.t_end / STEP)
    ssp = write_ssp(drop_system(ModelSpec(), fmu_paths, scenario), tmp_path / "drop.ssp", step_size=STEP)
    cosim = run_libcosim(ssp, steps, tmp_path)
    ours_system = read_ssp(ssp, extract_dir=tmp_path / "ours")   # the very same file for both
    times, ours = run_ours(ours_system, scenario.t_end, COMPARED)

    assert cosim["time_ns"] == steps * STEP_NS
    assert len(times) == steps + 1
    assert np.max(ours[("bearing_A", "force.y")]) > 100.0, "the scenario must contain an impact"
    differing = {}
    for (component, port), values in ours.items():
        series = cosim["series"][f"{component}|{port}"]
        assert series["step"] == list(range(steps + 1))
        # libcosim counts time in integer nanoseconds and converts by a division; our
        # Jacobi master's grid is the same correctly rounded t_n = n h
        assert np.array_equal(np.array(series["time_ns"]) / 1e9, times)
        theirs = np.array(series["value"])
        if not np.array_equal(theirs, values):
            differing[(component, port)] = np.max(np.abs(theirs - values)) / max(np.max(np.abs(values)), 1e-300)
    # bit-identical: same FMUs, same inputs at the same t and h in the same order.  (Before
    # the Jacobi master used the exact grid, its running-sum times made these differ from
    # step 3 on, by up to 4e-12 of a signal's range after the impact.)
    assert not differing, differing


# ----- each FMU alone in fmpy ----------------------------------------------------------------

def load_example(name: str):
    import importlib.util
    spec = importlib.util.spec_from_file_location(name, REPO / "examples" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_bearing_alone_in_fmpy_example(fmu_paths):
    example = load_example("bearing_alone")
    orbit = example.journal_orbit()
    result = example.run(fmu_paths["backup_bearing"], orbit, parameters=example.FRICTION)
    t = result["time"]
    assert len(t) == 1501 and t[-1] == pytest.approx(0.03)
    radius = np.hypot(np.interp(t, orbit["time"], orbit["journal.x"]), np.interp(t, orbit["time"], orbit["journal.y"]))
    # inside the clearance (race sag under its weight is ~2 um) there is no force at all
    free = radius < example.CLEARANCE - 5e-6
    assert free[:10].all() and np.all(result["normal_force"][free] == 0.0) and np.all(result["force.y"][free] == 0.0)
    # in the steady rub the normal force is the contact spring on the reported penetration
    # (the whirl is slow, so the damper adds little) and points from the race to the journal
    steady = t > 0.02
    kc = 2.0e7
    np.testing.assert_allclose(result["normal_force"][steady], -kc * result["gap"][steady], rtol=0.02)
    assert 100.0 < result["normal_force"][-1] < 250.0
    x = np.interp(t, orbit["time"], orbit["journal.x"])
    y = np.interp(t, orbit["time"], orbit["journal.y"])
    radial = (result["force.x"] * x + result["force.y"] * y) / radius
    assert np.all(radial[steady] < -0.9 * result["normal_force"][steady])   # pushes the journal inwards
    assert result["race.spin"][-1] > 50.0                                   # friction spun the race up
    assert result["race.spin"][t < 0.01].max() == 0.0


def test_amb_alone_in_fmpy_from_an_input_table(fmu_paths):
    from fmpy import simulate_fmu
    table = np.array([(0.0, -10e-6, 0.0), (0.01, -10e-6, 0.0)],
                     dtype=[("time", float), ("rotor.y", float), ("rotor.vy", float)])
    result = simulate_fmu(str(fmu_paths["amb"]), stop_time=0.01, step_size=1e-4, output_interval=1e-4,
                          input=table, start_values={"t_fail": 0.005}, output=["force.y", "next_event_time"],
                          validate=False)
    before, after = result["time"] < 0.005 - 1e-9, result["time"] > 0.005 + 1e-4
    lift, k = 42.4588, 3.0e5
    np.testing.assert_allclose(result["force.y"][before][1:], lift + k * 10e-6, rtol=1e-6)
    assert np.all(result["force.y"][after] == 0.0)
    assert result["next_event_time"][0] == 0.005


def test_rotor_alone_in_fmpy_falls_freely(fmu_paths):
    from fmpy import simulate_fmu
    result = simulate_fmu(str(fmu_paths["rotor"]), stop_time=0.01, step_size=1e-4, output_interval=1e-4,
                          start_values={"flexible": 0.0}, output=["sensor_A.y", "sensor_B.y", "spin"],
                          validate=False)
    fall = result["sensor_A.y"] - result["sensor_A.y"][0]
    np.testing.assert_allclose(fall[-1], -0.5 * 9.81 * 0.01 ** 2, rtol=1e-6)   # no forces: free fall
    assert result["spin"][-1] == pytest.approx(1047.2)                         # drive holds until t_fail


# ----- a host that is not a Python process ---------------------------------------------------

HOST_SOURCE = REPO / "tests" / "c_host" / "bearing_host.c"
CLEAN_ENVIRONMENT = {"PATH": "/usr/bin:/bin"}   # as `env -i PATH=/usr/bin:/bin`: nothing else
HOST_STEPS, HOST_STEP = 500, 2e-5
DROP_SPEED, DEPTH, SPIN = 0.05, 260e-6, 500.0  # as in bearing_host.c


def test_the_fmu_cache_key_follows_the_loader_source(tmp_path, monkeypatch):
    # an edit of the C loader must give a new cache key, so no stale binary is reused
    from fmus.loader import SOURCE
    import rotordrop.simulation.fmu_cache as cache
    before = cache.source_hash()
    copy = tmp_path / "fmus"
    import shutil
    shutil.copytree(SOURCE.parent.parent, copy, ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.setattr(cache, "PACKAGE_DIR", copy)
    assert cache.source_hash() == before
    edited = copy / "loader" / SOURCE.name
    edited.write_text(edited.read_text() + "\n/* edited */\n")
    assert cache.source_hash() != before


@pytest.fixture(scope="module")
def c_host(tmp_path_factory):
    if shutil.which("gcc") is None:
        pytest.skip("no gcc to compile the C host")
    from fmus.loader import fmi2_header_folder
    binary = tmp_path_factory.mktemp("c_host") / "bearing_host"
    subprocess.run(["gcc", "-O1", "-Wall", "-Wextra", "-Wno-unused-parameter", f"-I{fmi2_header_folder()}",
                    str(HOST_SOURCE), "-o", str(binary), "-ldl"], check=True)
    return binary


@pytest.fixture(scope="module")
def unpacked_bearing(fmu_paths, tmp_path_factory):
    return unpack_fmu(fmu_paths["backup_bearing"], tmp_path_factory.mktemp("bearing_fmu"))


def host_command(c_host, fmu) -> list[str]:
    refs = fmu["refs"]
    return [str(c_host), str(fmu["binary"]), (fmu["folder"] / "resources").as_uri(), fmu["guid"], str(HOST_STEPS),
            repr(HOST_STEP), *(str(refs[n]) for n in ("journal.y", "journal.vy", "journal.spin", "force.y",
                                                      "normal_force"))]


def parse_final(stdout: str) -> dict[str, float]:
    words = [line for line in stdout.splitlines() if line.startswith("final ")][-1].split()[1:]
    return {words[k]: float(words[k + 1]) for k in range(0, len(words), 2)}


def same_path_in_fmpy(fmu_path) -> dict[str, float]:
    """The C host's journal path, stepped through fmpy in this (Python) process."""
    from tests.fmu_driver import SingleFmu
    bearing = SingleFmu(fmu_path, "bearing_fmpy")
    try:
        peak = 0.0
        for n in range(HOST_STEPS):
            t = n * HOST_STEP
            y, vy = -DROP_SPEED * t, -DROP_SPEED
            if y < -DEPTH:
                y, vy = -DEPTH, 0.0
            bearing.set({"journal.y": y, "journal.vy": vy, "journal.spin": SPIN})
            bearing.step(HOST_STEP)
            force, normal = bearing.get("force.y", "normal_force")
            peak = max(peak, force)
        return {"force.y": force, "normal_force": normal, "peak": peak}
    finally:
        bearing.close()


def test_c_host_runs_the_bearing_fmu_in_a_clean_environment_every_time(c_host, unpacked_bearing, fmu_paths):
    expected = same_path_in_fmpy(fmu_paths["backup_bearing"])
    # quasi-static check of the physics as well: contact, race and mount springs in series
    # take the 10 um the journal is held past the clearance, less the race's sag (0.33 um)
    series = 1.0 / (1 / 2.0e7 + 1 / 1.5e8 + 1 / 5.0e7)
    assert expected["normal_force"] == pytest.approx(series * (10e-6 - 0.33e-6), rel=0.03)
    outcomes = []
    for _ in range(10):   # pythonfmu's own exit path aborted about every other run
        done = subprocess.run(host_command(c_host, unpacked_bearing), env=CLEAN_ENVIRONMENT, capture_output=True,
                              text=True, timeout=120)
        outcomes.append((done.returncode, done.stderr[-300:]))
        if done.returncode == 0:
            final = parse_final(done.stdout)
            for key, value in expected.items():
                assert final[key] == pytest.approx(value, rel=1e-9), (key, final, expected)
    assert all(code == 0 for code, _ in outcomes), outcomes


def test_c_host_ignores_python_variables_meant_for_another_python(c_host, unpacked_bearing):
    hostile = dict(CLEAN_ENVIRONMENT, PYTHONHOME="/nonexistent", PYTHONPATH="/nonexistent/site-packages")
    done = subprocess.run(host_command(c_host, unpacked_bearing), env=hostile, capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stderr
    assert parse_final(done.stdout)["normal_force"] > 100.0


def test_pythonfmu_plain_binary_cannot_be_loaded_by_a_c_host(c_host, unpacked_bearing):
    # what the loader is for: pythonfmu's own library, now packed beside it, alone
    fmu = dict(unpacked_bearing, binary=unpacked_bearing["binary"].with_name("pythonfmu_runtime.so"))
    done = subprocess.run(host_command(c_host, fmu), env=CLEAN_ENVIRONMENT, capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 2 and "undefined symbol" in done.stderr, done.stderr


# ----- beside Python FMUs built with another pythonfmu ---------------------------------------

OTHER_PYTHONFMU = "0.6.3"
DOUBLER_SCRIPT = '''
from pythonfmu import Fmi2Causality, Fmi2Slave, Real


class doubler(Fmi2Slave):
    """y = 2 u, built with pythonfmu ''' + OTHER_PYTHONFMU + '''"""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u = 0.0
        self.y = 0.0
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Real("y", causality=Fmi2Causality.output))

    def do_step(self, current_time, step_size):
        self.y = 2.0 * self.u
        return True
'''

# Runs in a fresh Python process with fmpy only, as a user's script would: the host has
# imported no pythonfmu of its own, so only the FMUs bring one.
BESIDE_RUN = r'''
import json, sys
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

def open_fmu(path, name):
    md = read_model_description(path)
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(path), modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName=name)
    refs = {v.name: v.valueReference for v in md.modelVariables}
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    return fmu, refs

order, doubler_path, bearing_path = sys.argv[1], sys.argv[2], sys.argv[3]
opened = {}
for kind in order.split(","):
    opened[kind] = open_fmu(doubler_path if kind == "doubler" else bearing_path, kind)
bearing, brefs = opened["bearing"]
out = {"doubler": [], "bearing": []}
for n in range(5):
    t = n * 1e-4
    if "doubler" in opened:
        doubler, drefs = opened["doubler"]
        doubler.setReal([drefs["u"]], [1.5 + n])
        doubler.doStep(t, 1e-4)
        out["doubler"].append(doubler.getReal([drefs["y"]])[0])
    bearing.setReal([brefs["journal.y"], brefs["journal.vy"]], [-260e-6, 0.0])   # 10 um past the clearance
    bearing.doStep(t, 1e-4)
    out["bearing"].append(bearing.getReal([brefs["normal_force"]])[0])
pythonfmu = sys.modules.get("pythonfmu")
out["pythonfmu_in_sys_modules"] = getattr(pythonfmu, "__version__", None)
for fmu, _ in opened.values():
    fmu.terminate()
    fmu.freeInstance()
print("RESULT " + json.dumps(out))
'''


@pytest.fixture(scope="module")
def other_pythonfmu_fmu(tmp_path_factory):
    """A tiny FMU built with pythonfmu 0.6.3, installed into a private folder."""
    folder = tmp_path_factory.mktemp("pythonfmu_" + OTHER_PYTHONFMU.replace(".", "_"))
    target = folder / "site"
    installed = subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--target",
                                str(target), f"pythonfmu=={OTHER_PYTHONFMU}"], capture_output=True, text=True,
                               timeout=300)
    if installed.returncode != 0:
        pytest.skip(f"pythonfmu {OTHER_PYTHONFMU} cannot be installed here: {installed.stderr.strip()[-300:]}")
    script = folder / "doubler.py"
    script.write_text(DOUBLER_SCRIPT)
    environment = dict(os.environ, PYTHONPATH=str(target))
    built = subprocess.run([sys.executable, "-c", "import sys, pythonfmu; from pythonfmu.builder import FmuBuilder; "
                            "assert pythonfmu.__version__ == sys.argv[3], pythonfmu.__version__; "
                            "FmuBuilder.build_FMU(sys.argv[1], dest=sys.argv[2])",
                            str(script), str(folder), OTHER_PYTHONFMU], env=environment, capture_output=True,
                           text=True, timeout=300, cwd=folder)
    assert built.returncode == 0, built.stderr
    return folder / "doubler.fmu"


def run_beside(order, doubler_fmu, bearing_fmu, folder) -> dict:
    script = folder / "beside.py"
    script.write_text(BESIDE_RUN)
    done = subprocess.run([sys.executable, str(script), order, str(doubler_fmu), str(bearing_fmu)],
                          capture_output=True, text=True, timeout=300, cwd=folder)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-3000:]
    return json.loads([x for x in done.stdout.splitlines() if x.startswith("RESULT ")][-1][len("RESULT "):])


@pytest.mark.parametrize("order", ["doubler,bearing", "bearing,doubler"])
def test_our_fmu_works_beside_a_python_fmu_of_another_pythonfmu_version(order, other_pythonfmu_fmu, fmu_paths,
                                                                          tmp_path):
    alone = run_beside("bearing", other_pythonfmu_fmu, fmu_paths["backup_bearing"], tmp_path)
    result = run_beside(order, other_pythonfmu_fmu, fmu_paths["backup_bearing"], tmp_path)
    assert result["doubler"] == [3.0, 5.0, 7.0, 9.0, 11.0]
    assert result["bearing"] == alone["bearing"] and max(alone["bearing"]) > 100.0
    # our FMUs bring no `pythonfmu` module: the only one in the process is the other FMU's
    assert result["pythonfmu_in_sys_modules"] == OTHER_PYTHONFMU
    assert alone["pythonfmu_in_sys_modules"] is None


# ----- build without a C compiler -------------------------------------------------------------

def test_without_gcc_the_build_warns_and_keeps_pythonfmus_binary(tmp_path, monkeypatch):
    from fmus.build import build_fmus
    import fmus.loader
    monkeypatch.setattr(fmus.loader.shutil, "which", lambda name: None)
    with pytest.warns(RuntimeWarning, match="only Python hosts can load: no C compiler"):
        paths = build_fmus(tmp_path)
    with zipfile.ZipFile(paths["backup_bearing"]) as z:
        names = z.namelist()
        binary = z.read("binaries/linux64/rotordrop_backup_bearing.so")
    assert "binaries/linux64/pythonfmu_runtime.so" not in names
    assert b"_Py_NoneStruct" in binary             # pythonfmu's library, with its unresolved libpython symbols
    from tests.fmu_driver import SingleFmu         # and it still works in a Python host
    bearing = SingleFmu(paths["backup_bearing"], "plain")
    try:
        bearing.set({"journal.y": -260e-6})
        bearing.step(1e-5)
        assert bearing.get("normal_force") > 0.0
    finally:
        bearing.close()
