"""The plug-in points, each used from outside the package: a master algorithm, a severity
indicator, a record format (and the MATLAB reader), a measurement effect."""
import json
from pathlib import Path

from dataclasses import replace

import numpy as np
import pytest
import scipy.io

from orchestrator.masters import MASTERS
from rotordrop.analysis import severity
from rotordrop.cli import main
from rotordrop.effects import CATALOG, Effect, EffectParameter, register_effect
from rotordrop.fitting.calibrate import calibrate
from rotordrop.fitting.diagnose import candidates_for
from rotordrop.fitting.floor import VARIANTS
from rotordrop.model_file import ModelSpec
from rotordrop.records import READERS, DropRecord, RecordFormat, read_record, register_reader
from rotordrop.simulation import scenario_for, simulate, simulate_record
from rotordrop.chain.instruments import Instruments, TrueMotion, measurement_effects, measure

DATA = Path(__file__).resolve().parent.parent / "rotordrop" / "data"


# ----- masters --------------------------------------------------------------------------
MASTER_PLUGIN = '''
from orchestrator.masters import GaussSeidelMaster, register_master


@register_master
class CoarseGaussSeidel(GaussSeidelMaster):
    """Gauss-Seidel at a fixed 40 us step, whatever step it is given."""
    name = "coarse-gauss-seidel"

    def __init__(self, system, t_end, step_size=4e-5, probes=None, order=None):
        super().__init__(system, t_end, 4e-5, probes, order)
'''


def test_a_registered_master_runs_from_the_command_line(tmp_path, fmu_paths, capsys):
    plugin = tmp_path / "my_master.py"
    plugin.write_text(MASTER_PLUGIN)
    out = tmp_path / "drop.toml"
    try:
        assert main(["simulate", "--plugin", str(plugin), "--master", "coarse-gauss-seidel", "--t-fail", "0.002",
                     "--t-end", "0.006", "--out", str(out)]) == 0, capsys.readouterr().err
    finally:
        MASTERS.pop("coarse-gauss-seidel", None)
    assert read_record(out).n_samples == 121


def test_an_unknown_master_is_bad_input(tmp_path, capsys):
    assert main(["simulate", "--master", "no-such-master", "--out", str(tmp_path / "x.toml")]) == 2
    err = capsys.readouterr().err.strip()
    assert "unknown master 'no-such-master'" in err and "adaptive" in err and "\n" not in err
    assert not (tmp_path / "x.toml").exists()


# ----- severity indicators --------------------------------------------------------------
def largest_radius(drop):
    """The largest journal radius per plane over the span, in clearances."""
    inside = drop.t >= drop.t_fail
    return {p: float(np.max(np.hypot(est.x[inside], est.y[inside]))) / drop.clearance
            for p, est in drop.trajectories.items()}


def test_a_registered_indicator_is_in_the_severity_json(tmp_path):
    severity.register_indicator("largest_radius", largest_radius)
    try:
        assert main(["severity", str(DATA / "hidden_drop.toml"), "--json", str(tmp_path / "s.json")]) == 0
    finally:
        del severity.INDICATORS["largest_radius"]
    result = json.loads((tmp_path / "s.json").read_text())
    assert set(result["largest_radius"]) == {"A", "B"} and 0.8 < result["largest_radius"]["A"] < 1.5
    assert list(result)[-2:] == ["largest_radius", "method"]
    with pytest.raises(severity.SeverityError, match="already exists"):
        severity.register_indicator("planes", largest_radius)


# ----- record formats -------------------------------------------------------------------
def write_mat_drop(tmp_path, record: DropRecord) -> Path:
    """``record`` as a MATLAB drop: positions in um under BBSim-like names, told apart by
    a mapping file."""
    names = {"t": "time", "x_A": "XA", "y_A": "YA", "x_B": "XB", "y_B": "YB", "speed": "Omega"}
    columns = record.columns()
    scipy.io.savemat(tmp_path / "drop.mat", {names.get(c, c): columns[c] * (1e6 if c[0] in "xy" else 1.0)
                                             for c in columns})
    lines = ['format = "rotordrop-mat-mapping/1"', f'rig = "{record.rig}"', "[scenario]",
             f"speed0 = {record.speed0!r}", f"t_fail = {record.t_fail!r}", "[sampling]", f"rate = {record.rate!r}",
             "[columns]", *[f'{c} = "{v}"' for c, v in names.items()],
             "[units]", *[f'{c} = "um"' for c in ("x_A", "y_A", "x_B", "y_B")]]
    (tmp_path / "drop.mapping.toml").write_text("\n".join(lines) + "\n")
    return tmp_path / "drop.mat"


def test_a_matlab_drop_with_its_mapping_reads_as_the_same_record(tmp_path):
    record = read_record(DATA / "hidden_drop.toml")
    mat = read_record(write_mat_drop(tmp_path, record))
    assert mat.n_samples == record.n_samples and mat.rate == record.rate and mat.t_fail == record.t_fail
    for p in "AB":
        assert np.allclose(mat.x[p], record.x[p], rtol=1e-12, atol=1e-18)
    assert np.array_equal(mat.speed, record.speed) and set(mat.forces) == set(record.forces)


def test_severity_of_a_matlab_drop_equals_that_of_its_csv_record(tmp_path):
    record = read_record(DATA / "hidden_drop.toml")
    positions = {f"{axis}_{p}": getattr(record, axis)[p] * 1e6 for axis in "xy" for p in "AB"}   # um
    scipy.io.savemat(tmp_path / "drop.mat", {"t": record.t, "speed": record.speed, **positions,
                                             "units": {column: "um" for column in positions}, "rig": "reference",
                                             "speed0": record.speed0, "t_fail": record.t_fail})   # no mapping file
    assert main(["severity", str(tmp_path / "drop.mat"), "--json", str(tmp_path / "mat.json")]) == 0
    assert main(["severity", str(DATA / "hidden_drop.toml"), "--json", str(tmp_path / "csv.json")]) == 0
    from_mat, from_csv = (json.loads((tmp_path / f"{n}.json").read_text()) for n in ("mat", "csv"))
    for p in "AB":
        assert from_mat["planes"][p]["D_val_a"] == pytest.approx(from_csv["planes"][p]["D_val_a"], rel=1e-9)


def test_a_matlab_drop_missing_a_channel_is_bad_input(tmp_path, capsys):
    record = read_record(DATA / "hidden_drop.toml")
    mat = write_mat_drop(tmp_path, record)
    variables = {k: v for k, v in scipy.io.loadmat(mat).items() if not k.startswith("__") and k != "YB"}
    scipy.io.savemat(mat, variables)
    assert main(["severity", str(mat), "--json", str(tmp_path / "s.json")]) == 2
    err = capsys.readouterr().err.strip()
    assert "drop.mat: no variable 'YB' for column 'y_B'" in err and "\n" not in err


def test_a_user_record_format_is_read_through_the_registry(tmp_path):
    def read_npz(path):
        data = np.load(path)
        return DropRecord(name=path.stem, t=data["t"], x={"A": data["xa"], "B": data["xb"]},
                          y={"A": data["ya"], "B": data["yb"]}, speed=data["w"], rig="reference",
                          speed0=float(data["w"][0]), t_fail=0.05, rate=20000.0, path=path)
    record = read_record(DATA / "hidden_drop.toml")
    np.savez(tmp_path / "drop.npz", t=record.t, xa=record.x["A"], ya=record.y["A"], xb=record.x["B"],
             yb=record.y["B"], w=record.speed)
    register_reader(RecordFormat("npz-drop/1", (".npz",), read_npz))
    try:
        back = read_record(tmp_path / "drop.npz")
    finally:
        del READERS["npz-drop/1"]
    assert np.array_equal(back.x["B"], record.x["B"]) and back.name == "drop"


# ----- measurement effects ----------------------------------------------------------------
def scale_plane_a(values, readings):
    """Plane A's sensors read (1 + g) times the position (a gain error)."""
    readings.x["A"] = readings.x["A"] * (1.0 + values["g"])
    readings.y["A"] = readings.y["A"] * (1.0 + values["g"])


SENSOR_GAIN = Effect("sensor_gain_A", "plane A's position sensors read (1 + g) times the motion",
                     (EffectParameter("g", "1", -0.2, 0.2, 0.0, 0.05),), lambda values: {}, kind="measurement",
                     measure=scale_plane_a)


@pytest.fixture
def sensor_gain():
    register_effect(SENSOR_GAIN)
    yield SENSOR_GAIN
    del CATALOG["sensor_gain_A"]


def test_a_user_measurement_effect_changes_only_the_readings(sensor_gain, fmu_paths):
    model = ModelSpec().with_effect("sensor_gain_A", {"g": 0.1})
    scenario = scenario_for(model, t_end=0.055)
    result = simulate(model, scenario)
    plain = simulate(ModelSpec(), scenario)
    assert np.array_equal(result.positions["A"][0], plain.positions["A"][0])    # the physics is untouched
    measured = measure(TrueMotion.of(result, with_forces=False),
                       Instruments("reference", scenario.speed0, scenario.t_fail, 20000.0), measurement_effects(model))
    assert np.allclose(measured.x["A"], 1.1 * result.positions["A"][0], rtol=1e-12, atol=0)
    assert np.array_equal(measured.x["B"], result.positions["B"][0])


def test_a_user_measurement_effect_is_diagnosed_and_calibrated_like_sensor_runout(sensor_gain, fmu_paths):
    assert "sensor_gain_A" in [c.name for c in candidates_for(ModelSpec(), parameters=())]
    truth = ModelSpec().with_effect("sensor_gain_A", {"g": 0.08})
    record = simulate_record(truth, scenario_for(truth, t_end=0.08), noise=True, seed=3, name="gain")
    # a gain plugin beside the gains every comparison profiles is the same parameter twice: the
    # record states the chain's gains as known, so the plugin's is the one fitted
    record = replace(record, measurement={**(record.measurement or {}), "gain_tolerance": 0.0})
    fit = calibrate(record, ModelSpec(), effect="sensor_gain_A", workers=1)
    assert fit.values["sensor_gain_A"]["g"] == pytest.approx(0.08, abs=0.01)
    assert fit.error < fit.error_before
    # re-measured from one simulation of the physics at the logged failure instant (the fall
    # laid onto the record's from it), one at the instant found, and the floor's reruns of
    # that same physical model (a tighter tolerance and the nudged twin): never per guess
    assert fit.simulations == 2 + len(VARIANTS)
    low, high = fit.intervals["sensor_gain_A"]["g"]
    assert low <= 0.08 <= high


def always_some_friction(values):
    return {"bearing_A": {"friction_coefficient": values["mu"]}, "bearing_B": {"friction_coefficient": values["mu"]}}


def test_an_effect_on_in_the_baseline_is_switched_off_by_name_like_rotor_flexibility(tmp_path):
    from rotordrop.model_file import read_model, write_model
    from rotordrop.simulation.assembly import component_parameters
    register_effect(Effect("residual_friction", "the bearings always rub a little",
                           (EffectParameter("mu", "1", 0.0, 0.6, 0.0, 0.02),), always_some_friction,
                           in_baseline=True))
    try:
        model = ModelSpec()
        assert model.has_effect("residual_friction") and model.has_effect("rotor_flexibility")
        rig = model.load_rig()
        scenario = scenario_for(model)
        assert component_parameters(rig, model, scenario)["bearing_A"]["friction_coefficient"] == 0.02
        bare = model.without_effect("residual_friction").without_effect("rotor_flexibility")
        assert not bare.has_effect("residual_friction") and bare.rigid
        assert bare.describe() == "rig reference, rigid rotor, without residual_friction"
        parameters = component_parameters(rig, bare, scenario)
        assert parameters["bearing_A"].get("friction_coefficient", 0.0) == 0.0 and parameters["rotor"]["flexible"] == 0.0
        write_model(bare, tmp_path / "bare.toml")
        assert read_model(tmp_path / "bare.toml").without == bare.without
        assert bare.with_effect("rotor_flexibility").describe() == "rig reference, flexible rotor, without residual_friction"
    finally:
        del CATALOG["residual_friction"]
