"""``rotordrop import``: DAQ files of four formats, written by tests/helpers/import_examples
from one drop (20 ms of D01), each give back that drop to round-off; a trigger channel
gives t_fail within a sample; a clock that is not uniform and missing values are refused
with their place, or mended on request (and said in the notes); every bad input is exit 2,
one line naming the file and the channel or row, and no file written.  The shipped
tests/data/import/ files are what the writer makes."""
import json
from pathlib import Path

import h5py
import numpy as np
import pytest
import scipy.io
import tomli_w
import tomllib

from rotordrop.cli import main
from rotordrop.records import import_record, read_record
from tests.helpers.import_examples import source_drop, write_examples

SHIPPED = Path(__file__).resolve().parent / "data" / "import"
FORMATS = ("csv", "hdf5", "tdms", "mat")


@pytest.fixture(scope="module")
def drop():
    return source_drop()     # (SI columns, t_fail, rate)


@pytest.fixture()
def examples(tmp_path):
    return write_examples(tmp_path / "daq")


def imported(capsys, tmp_path, argv, name="drop"):
    out = tmp_path / f"{name}.toml"
    status = main(["import", *map(str, argv), "--out", str(out)])
    captured = capsys.readouterr()
    assert status == 0, captured.err
    return read_record(out), captured.out


def refused(capsys, tmp_path, argv, *fragments):
    before = set(tmp_path.rglob("*"))
    status = main(["import", *map(str, argv), "--out", str(tmp_path / "refused.toml")])
    err = capsys.readouterr().err.strip()
    assert status == 2, err
    assert "\n" not in err and "Traceback" not in err
    for fragment in fragments:
        assert fragment in err, err
    assert set(tmp_path.rglob("*")) == before    # nothing written, not even a temporary file
    return err


def assert_same_drop(record, drop, t_fail_tolerance=0.0):
    columns, t_fail, rate = drop
    got = record.columns()
    for name, values in got.items():
        scale = np.max(np.abs(columns[name]))
        np.testing.assert_allclose(values, columns[name], rtol=0, atol=1e-12 * scale, err_msg=name)
    assert set(got) <= set(columns)
    assert record.rate == pytest.approx(rate, rel=1e-9)
    assert abs(record.t_fail - t_fail) <= t_fail_tolerance + 1e-15


@pytest.mark.parametrize("kind", FORMATS)
def test_each_format_gives_back_the_drop(capsys, tmp_path, examples, drop, kind):
    data, column_map = examples[kind]
    record, _ = imported(capsys, tmp_path, [data, "--map", column_map])
    # a trigger is an edge between two samples: t_fail is found within one sample
    assert_same_drop(record, drop, t_fail_tolerance=1.0 / drop[2])
    assert record.rig == "reference"
    assert len(record.forces) == {"csv": 0, "hdf5": 4, "tdms": 0, "mat": 1}[kind]
    assert "t_fail" in record.notes and data.name in record.notes["source"]


@pytest.mark.parametrize("kind", ("csv", "tdms"))
def test_the_trigger_gives_t_fail_within_a_sample_and_says_so(capsys, tmp_path, examples, drop, kind):
    record, out = imported(capsys, tmp_path, [examples[kind][0], "--map", examples[kind][1]])
    dt = 1.0 / drop[2]
    assert 0 < drop[1] - record.t_fail <= dt     # the enable line is low from the sample at t_fail on
    assert "trigger channel" in record.notes["t_fail"] and "AMB enable" in record.notes["t_fail"]
    assert "t_fail: trigger channel" in out


def test_a_trigger_that_never_crosses_is_refused(capsys, tmp_path, examples):
    data, column_map = examples["csv"]       # the enable line only falls
    refused(capsys, tmp_path, [data, "--map", column_map, "--edge", "rising"],
            "bench_export.csv", "'AMB enable (V)'", "never crosses 2.5 on a rising edge")
    refused(capsys, tmp_path, [data, "--map", column_map, "--threshold", "7"], "never crosses 7")


def test_t_fail_given_wins_and_is_noted(capsys, tmp_path, examples):
    data, column_map = examples["csv"]
    record, _ = imported(capsys, tmp_path, [data, "--map", column_map, "--t-fail", "0.0421"])
    assert record.t_fail == 0.0421 and "given" in record.notes["t_fail"]


def test_mat_without_a_map_follows_the_mat_readers_rules(capsys, tmp_path, examples, drop):
    data, _ = examples["mat"]                 # bbsim.mapping.toml beside it
    record, _ = imported(capsys, tmp_path, [data])
    assert_same_drop(record, drop)
    direct = read_record(data)                # the existing reader, same file
    for name, values in direct.columns().items():
        np.testing.assert_array_equal(record.columns()[name], values)


def test_without_a_map_names_are_guessed_and_said(capsys, tmp_path, examples, drop):
    data, _ = examples["csv"]
    record, out = imported(capsys, tmp_path, [data, "--rig", "reference", "--sign", "y_A=-1", "--sign", "y_B=-1",
                                              "--save-map", tmp_path / "campaign.toml"])
    assert_same_drop(record, drop, t_fail_tolerance=1.0 / drop[2])
    assert "guessed: x_A = 'Sensor A-X (mm)' in mm" in out and "guessed: speed = 'RPM' in rpm" in out
    assert "guessed: trigger = 'AMB enable (V)'" in out
    # the saved map imports the next file of the campaign without flags or guesses
    again, out = imported(capsys, tmp_path, [data, "--map", tmp_path / "campaign.toml"], name="again")
    assert "guessed" not in out
    for name, values in record.columns().items():
        np.testing.assert_array_equal(again.columns()[name], values)
    assert again.t_fail == record.t_fail


def test_flags_alone_and_the_sign_convention(capsys, tmp_path, examples, drop):
    """Without the sign flip the y sensors point down: the imported y is the mirror image."""
    data, _ = examples["csv"]
    flags = [data, "--rig", "reference", "--t-fail", "0.05", "--channel", "t=Time [s]", "--channel", "speed=RPM"]
    for plane in "AB":
        flags += ["--channel", f"x_{plane}=Sensor {plane}-X", "--channel", f"y_{plane}=Sensor {plane}-Y",
                  "--unit", f"x_{plane}=mm", "--unit", f"y_{plane}=mm"]
    record, _ = imported(capsys, tmp_path, flags)
    np.testing.assert_allclose(record.y["A"], -drop[0]["y_A"], rtol=1e-12)
    np.testing.assert_allclose(record.x["B"], drop[0]["x_B"], rtol=1e-12)


def test_tdms_channels_timed_by_their_own_waveform_properties(capsys, tmp_path, examples, drop):
    record, _ = imported(capsys, tmp_path, [examples["tdms"][0], "--map", examples["tdms"][1]])
    assert record.t[0] == drop[0]["t"][0] and "t =" not in record.notes["channels"]


def test_hdf5_datasets_timed_by_their_attributes(capsys, tmp_path, examples, drop):
    """No time dataset: the datasets' wf_start_offset / wf_increment attributes time them."""
    data, column_map = examples["hdf5"]
    with h5py.File(data, "a") as handle:
        t = handle["drop/time"][()]
        del handle["drop/time"]
        for name in ("speed", "sensors/x_A", "sensors/y_A", "sensors/x_B", "sensors/y_B"):
            handle[f"drop/{name}"].attrs.update({"wf_start_offset": t[0], "wf_increment": 1.0 / drop[2]})
    record, _ = imported(capsys, tmp_path, [data, "--map", _map_without(column_map, tmp_path, "t")])
    assert_same_drop(record, drop)


def test_text_layout_is_detected_or_given(capsys, tmp_path, examples, drop):
    """The same samples as a plain comma file with one header line, and with the layout
    given by flags: the same record."""
    data, column_map = examples["csv"]
    lines = data.read_text().splitlines()[3:]
    plain = tmp_path / "plain.txt"
    plain.write_text("\n".join(line.replace(",", ".").replace(";", ",") for line in lines) + "\n")
    record, _ = imported(capsys, tmp_path, [plain, "--map", column_map])
    assert_same_drop(record, drop, t_fail_tolerance=1.0 / drop[2])
    given, _ = imported(capsys, tmp_path, [data, "--map", column_map, "--delimiter", ";", "--decimal", ",",
                                           "--header-line", "4"], name="given")
    np.testing.assert_array_equal(given.x["A"], record.x["A"])


# ----- clock and missing values ------------------------------------------------------------
def _csv_without_rows(data: Path, rows: range, tmp_path: Path) -> Path:
    lines = data.read_text().splitlines()
    kept = [line for number, line in enumerate(lines, start=1) if number not in rows]
    path = tmp_path / "gappy.csv"
    path.write_text("\n".join(kept) + "\n")
    return path


def test_a_dropped_block_is_refused_with_its_size_and_place(capsys, tmp_path, examples):
    data, column_map = examples["csv"]
    gappy = _csv_without_rows(data, range(105, 108), tmp_path)   # 3 samples lost after line 104
    refused(capsys, tmp_path, [gappy, "--map", column_map], "gappy.csv", "'Time [s]'", "clock not uniform",
            "a gap of 3 missing samples", "row 105", "--resample")


def test_jitter_is_refused_and_resample_puts_it_on_a_grid(capsys, tmp_path, examples, drop):
    data, column_map = examples["csv"]
    lines = data.read_text().splitlines()
    fields = lines[200].split(";")                       # line 201: a late time stamp
    fields[0] = repr(float(fields[0].replace(",", ".")) + 1e-5).replace(".", ",")
    lines[200] = ";".join(fields)
    jittery = tmp_path / "jittery.csv"
    jittery.write_text("\n".join(lines) + "\n")
    refused(capsys, tmp_path, [jittery, "--map", column_map], "jittery.csv", "jitter", "row 201")
    record, out = imported(capsys, tmp_path, [jittery, "--map", column_map, "--resample"])
    steps = np.diff(record.t)
    assert np.all(np.abs(steps * record.rate - 1) < 1e-9)
    assert "resampled" in record.notes and "resampled" in out
    assert record.n_samples == drop[0]["t"].size
    untouched = np.abs(record.t - drop[0]["t"][196]) > 3 / drop[2]   # away from the late sample: as it was
    np.testing.assert_allclose(record.x["A"][untouched], drop[0]["x_A"][untouched], rtol=0, atol=1e-15)


def test_nan_rows_are_refused_with_the_row_or_dropped(capsys, tmp_path, examples, drop):
    data, column_map = examples["csv"]
    lines = data.read_text().splitlines()
    fields = lines[99].split(";")
    fields[2] = "NaN"                                        # line 100, Sensor A-Y
    lines[99] = ";".join(fields)
    holey = tmp_path / "holey.csv"
    holey.write_text("\n".join(lines) + "\n")
    refused(capsys, tmp_path, [holey, "--map", column_map], "holey.csv", "row 100", "'Sensor A-Y (mm)'",
            "--drop-nan")
    # left out, the row is a one-sample gap in the clock: refused again unless resampled
    refused(capsys, tmp_path, [holey, "--map", column_map, "--drop-nan"], "a gap of 1 missing samples")
    record, _ = imported(capsys, tmp_path, [holey, "--map", column_map, "--drop-nan", "--resample"])
    assert "1 rows with a missing value left out" in record.notes["dropped_rows"]
    assert record.n_samples == drop[0]["t"].size and np.isfinite(record.y["A"]).all()


# ----- bad input --------------------------------------------------------------------------
def _edited_map(column_map: Path, tmp_path: Path, old: str, new: str) -> Path:
    text = column_map.read_text()
    assert old in text
    path = tmp_path / "edited.map.toml"
    path.write_text(text.replace(old, new, 1))
    return path


def test_a_missing_column_is_refused(capsys, tmp_path, examples):
    data, column_map = examples["csv"]
    edited = _edited_map(column_map, tmp_path, '"Sensor B-X"', '"Sensor C-X"')
    refused(capsys, tmp_path, [data, "--map", edited], "bench_export.csv", "no channel 'Sensor C-X'")


@pytest.mark.parametrize("kind", FORMATS)
def test_an_unknown_unit_is_refused_naming_the_channel(capsys, tmp_path, examples, kind):
    data, column_map = examples[kind]
    text = tomllib.loads(column_map.read_text())
    entry = text["channels"]["x_A"]
    text["channels"]["x_A"] = {"column": entry if isinstance(entry, str) else entry["column"], "unit": "furlong"}
    edited = tmp_path / "edited.map.toml"
    edited.write_text(tomli_w.dumps(text))
    refused(capsys, tmp_path, [data, "--map", edited], "edited.map.toml", "(x_A)", "unknown unit 'furlong'")


def test_a_channel_shorter_than_the_others_is_refused(capsys, tmp_path, examples):
    data, column_map = examples["hdf5"]
    with h5py.File(data, "a") as handle:
        short = handle["drop/sensors/y_B"][:-5]
        del handle["drop/sensors/y_B"]
        handle["drop/sensors/y_B"] = short
    refused(capsys, tmp_path, [data, "--map", column_map], "acquisition.h5", "'drop/sensors/y_B' (y_B) has 395 samples",
            "the others 400")


def test_a_non_numeric_cell_is_refused_with_its_row(capsys, tmp_path, examples):
    data, column_map = examples["csv"]
    lines = data.read_text().splitlines()
    fields = lines[250].split(";")
    fields[1] = "12,3x"                                      # line 251, Sensor A-X
    lines[250] = ";".join(fields)
    data.write_text("\n".join(lines) + "\n")
    refused(capsys, tmp_path, [data, "--map", column_map], "bench_export.csv", "row 251",
            "'Sensor A-X (mm)'", "'12,3x' is not a number")


@pytest.mark.parametrize("name, fragment", [("bad.tdms", "no TDMS channels"), ("bad.h5", "not a readable HDF5 file"),
                                            ("bad.mat", "not a readable MATLAB file")])
def test_a_file_that_is_not_of_its_format_is_refused(capsys, tmp_path, name, fragment):
    (tmp_path / name).write_text("garbage\n")
    refused(capsys, tmp_path, [tmp_path / name, "--rig", "reference"], name, fragment)


def test_a_missing_hdf5_path_or_tdms_channel_is_refused(capsys, tmp_path, examples):
    data, column_map = examples["hdf5"]
    edited = _edited_map(column_map, tmp_path, '"drop/sensors/x_B"', '"drop/sensor/x_B"')
    refused(capsys, tmp_path, [data, "--map", edited], "acquisition.h5", "no HDF5 dataset 'drop/sensor/x_B'")
    data, column_map = examples["tdms"]
    edited = _edited_map(column_map, tmp_path, '"Drop/Sensor B-Y"', '"Drop/Sensor B-Z"')
    refused(capsys, tmp_path, [data, "--map", edited], "labview.tdms", "no TDMS channel 'Drop/Sensor B-Z'")


def _map_without(column_map: Path, tmp_path: Path, column: str) -> Path:
    table = tomllib.loads(column_map.read_text())
    del table["channels"][column]
    path = tmp_path / "edited.map.toml"
    path.write_text(tomli_w.dumps(table))
    return path


def test_a_required_column_the_map_leaves_out_is_refused(capsys, tmp_path, examples):
    data, column_map = examples["hdf5"]
    refused(capsys, tmp_path, [data, "--map", _map_without(column_map, tmp_path, "speed")], "edited.map.toml",
            "no channel for record column 'speed'")


@pytest.mark.parametrize("old, new, fragment", [
    ('format = "rotordrop-import-map/1"', 'format = "rotordrop-import-map/9"', "key 'format'"),
    ('sign = -1', 'sign = -2', "'channels.y_A.sign' must be 1 or -1"),
    ('edge = "falling"', 'edge = "down"', "edge must be one of"),
    ('format = "rotordrop-import-map/1"', 'format = "rotordrop-import-map/1"\nt_fail = 0.05',
     "t_fail or [trigger], not both"),
])
def test_a_malformed_map_is_refused(capsys, tmp_path, examples, old, new, fragment):
    data, column_map = examples["csv"]
    refused(capsys, tmp_path, [data, "--map", _edited_map(column_map, tmp_path, old, new)], "edited.map.toml",
            fragment)


# ----- the other commands read DAQ files through a map -------------------------------------
def test_severity_reads_a_daq_file_given_a_map(capsys, tmp_path, examples):
    data, column_map = examples["tdms"]
    assert main(["import", str(data), "--map", str(column_map), "--out", str(tmp_path / "drop.toml")]) == 0
    assert main(["severity", str(tmp_path / "drop.toml"), "--json", str(tmp_path / "a.json")]) == 0
    assert main(["severity", str(data), "--map", str(column_map), "--json", str(tmp_path / "b.json")]) == 0
    a, b = (json.loads((tmp_path / f"{n}.json").read_text()) for n in "ab")
    assert a["planes"] == b["planes"] and a["t_fail"] == b["t_fail"]
    alone = tmp_path / "alone" / data.name                     # no map beside it: refused
    alone.parent.mkdir()
    alone.write_bytes(data.read_bytes())
    capsys.readouterr()
    assert main(["severity", str(alone), "--json", str(tmp_path / "c.json")]) == 2
    assert "labview.tdms: a tdms-drop/1 file is read through a column map: give --map" in capsys.readouterr().err


def test_read_record_takes_the_map_beside_the_file(tmp_path, examples, drop):
    data, column_map = examples["hdf5"]
    assert column_map.name == "acquisition.map.toml"          # NAME.map.toml beside NAME.h5
    assert_same_drop(read_record(data), drop)
    assert_same_drop(import_record(data, column_map), drop)


# ----- the shipped examples -----------------------------------------------------------------
@pytest.mark.parametrize("kind", FORMATS)
def test_the_shipped_examples_are_what_the_writer_makes(examples, kind):
    data, column_map = examples[kind]
    shipped = import_record(SHIPPED / data.name, SHIPPED / column_map.name)
    fresh = import_record(data, column_map)
    for name, values in fresh.columns().items():
        np.testing.assert_array_equal(shipped.columns()[name], values)
    assert shipped.t_fail == fresh.t_fail
    assert (SHIPPED / data.name).stat().st_size < 200_000


def test_compare_reads_a_daq_file_given_a_map(capsys, tmp_path, examples):
    """compare on the CSV through its map and on the record imported from it: the same
    comparison (the record is the same drop, the simulation the same scenario)."""
    data, column_map = examples["csv"]
    assert main(["import", str(data), "--map", str(column_map), "--out", str(tmp_path / "drop.toml")]) == 0
    assert main(["compare", str(tmp_path / "drop.toml"), "--json", str(tmp_path / "a.json")]) == 0
    assert main(["compare", str(data), "--map", str(column_map), "--json", str(tmp_path / "b.json")]) == 0
    a, b = (json.loads((tmp_path / f"{n}.json").read_text()) for n in "ab")
    assert a["error"] == pytest.approx(b["error"], rel=1e-9) and a["error"] > 0
    assert a["windows"] == b["windows"]


def test_a_rig_file_is_found_from_the_map_and_written_relative_to_the_record(capsys, tmp_path, examples, drop):
    data, column_map = examples["csv"]
    rigs = tmp_path / "rigs"
    rigs.mkdir()
    (rigs / "bench.toml").write_text((Path(__file__).parent.parent / "rotordrop" / "rigs" / "reference.toml")
                                     .read_text())
    edited = _edited_map(column_map, tmp_path, 'rig = "reference"', 'rig = "rigs/bench.toml"')   # beside the map
    (tmp_path / "records").mkdir()
    status = main(["import", str(data), "--map", str(edited), "--out", str(tmp_path / "records" / "d.toml"),
                   "--save-map", str(tmp_path / "records" / "saved.map.toml")])
    assert status == 0, capsys.readouterr().err
    record = read_record(tmp_path / "records" / "d.toml")
    assert record.rig == "../rigs/bench.toml"
    assert tomllib.loads((tmp_path / "records" / "saved.map.toml").read_text())["rig"] == "../rigs/bench.toml"
    refused(capsys, tmp_path, [data, "--map", column_map, "--save-map", tmp_path / "nowhere" / "m.toml"],
            "nowhere", "does not exist")


def test_a_matlab_v73_file_is_read_as_hdf5(capsys, tmp_path, examples, drop):
    """MATLAB -v7.3 writes HDF5 (scipy cannot read it): its variables are datasets at the root,
    stored as 1 x N matrices."""
    _, column_map = examples["mat"]
    variables = scipy.io.loadmat(examples["mat"][0], squeeze_me=True)
    data = tmp_path / "v73.mat"
    with h5py.File(data, "w") as handle:
        for name, values in variables.items():
            if not name.startswith("__"):
                handle[name] = np.atleast_2d(values)
    record, _ = imported(capsys, tmp_path, [data, "--map", column_map])
    assert_same_drop(record, drop)
    assert "MATLAB v7.3" in record.notes["source"]


def test_diagnose_and_a_drop_records_csv_are_pointed_to_the_map(capsys, tmp_path, examples):
    data, column_map = examples["hdf5"]
    edited = _edited_map(column_map, tmp_path, '"drop/sensors/x_B"', '"drop/sensors/x_Q"')
    status = main(["diagnose", str(data), "--map", str(edited), "--json", str(tmp_path / "d.json")])
    assert status == 2 and "no HDF5 dataset 'drop/sensors/x_Q'" in capsys.readouterr().err
    assert main(["import", str(data), "--map", str(column_map), "--out", str(tmp_path / "rec.toml")]) == 0
    capsys.readouterr()
    assert main(["severity", str(tmp_path / "rec.csv"), "--json", str(tmp_path / "s.json")]) == 2
    assert "or read the record rec.toml whose data this is" in capsys.readouterr().err
