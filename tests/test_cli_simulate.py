"""`rotordrop simulate` and `rotordrop build-fmus` per the CLI contract."""
import math
import zipfile

import numpy as np
import pytest

from rotordrop.cli import main
from rotordrop.records import read_record


def test_simulate_writes_a_record_with_the_rigs_noise(tmp_path, fmu_paths):
    out = tmp_path / "drop.toml"
    assert main(["simulate", "--t-end", "0.06", "--noise", "--seed", "4", "--out", str(out)]) == 0
    record = read_record(out)
    assert record.rate == 20000.0 and record.t_fail == 0.05 and record.speed0 == 1047.2
    assert record.t[-1] == pytest.approx(0.06)
    levitated = record.t < 0.045
    # while levitated the rotor is still: what the sensors show is their noise
    assert np.std(np.diff(record.x["A"][levitated])) / math.sqrt(2) == pytest.approx(1e-6, rel=0.1)
    assert np.std(record.speed[levitated]) == pytest.approx(0.5, rel=0.1)
    assert set(record.forces) == {"Fx_A", "Fy_A", "Fx_B", "Fy_B"}
    again = tmp_path / "again.toml"
    main(["simulate", "--t-end", "0.06", "--noise", "--seed", "4", "--out", str(again)])
    assert np.array_equal(read_record(again).x["A"], record.x["A"])   # the seed fixes the noise


def test_sensor_runout_is_a_once_per_revolution_reading(tmp_path, fmu_paths):
    out = tmp_path / "runout.toml"
    assert main(["simulate", "--t-end", "0.06", "--t-fail", "0.05", "--effect", "sensor_runout:r_A=5e-6,phase_A=0.5",
                 "--out", str(out)]) == 0
    record = read_record(out)
    levitated = record.t < 0.05           # the rotor is still: the reading is the runout
    x = record.x["A"][levitated]
    expected = 5e-6 * np.cos(1047.2 * record.t[levitated] + 0.5)
    assert np.max(np.abs((x - x.mean()) - (expected - expected.mean()))) < 2e-8
    assert np.ptp(record.x["B"][levitated]) < 1e-8    # plane B has no runout (its 5 um would show)


@pytest.mark.parametrize("args, message", [
    (["--effect", "no_such_effect"], "unknown effect"),
    (["--effect", "contact_friction:mu=abc"], "not a number"),
    (["--effect", "contact_friction:mu=9"], "outside"),
    (["--t-end", "0.01"], "t_fail"),
    (["--rig", "nowhere"], "unknown rig"),
])
def test_simulate_refuses_bad_input_with_exit_2(tmp_path, capsys, args, message):
    assert main(["simulate", *args, "--out", str(tmp_path / "x.toml")]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and "\n" not in err and "Traceback" not in err
    assert not list(tmp_path.iterdir())   # nothing written


def test_simulate_refuses_a_missing_output_folder(tmp_path, capsys):
    assert main(["simulate", "--out", str(tmp_path / "missing" / "x.toml")]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_build_fmus_writes_three_fmus_and_the_ssp(tmp_path):
    assert main(["build-fmus", "--out", str(tmp_path)]) == 0
    for name in ("rotor.fmu", "backup_bearing.fmu", "amb.fmu", "drop.ssp"):
        assert zipfile.is_zipfile(tmp_path / name), name
    from orchestrator.ssp import read_ssp
    system = read_ssp(tmp_path / "drop.ssp", tmp_path / "unpacked")
    assert {c.name for c in system.components} == {"rotor", "bearing_A", "bearing_B", "amb_A", "amb_B"}
    assert system.component("amb_A").parameters["lift_y"] == pytest.approx(42.45877290581794)
