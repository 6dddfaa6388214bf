"""Drop-record reader and writer: every reader rule of the format, unit conversions,
round trips, the all-or-nothing writer, and the CLI's exit status for a bad record."""
from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rotordrop import cli
from rotordrop.errors import InputError
from rotordrop.records import DropRecord, RecordError, read_record, write_record

RATE = 20000.0
GOOD_TOML = """format = "drop-record/1"
rig = "reference"

[scenario]
speed0 = 1047.2
t_fail = 0.05

[sampling]
rate = 20000.0
"""


def make_record(n=50, forces=True, seed=0, rate=RATE) -> DropRecord:
    rng = np.random.default_rng(seed)
    t = 0.01 + np.arange(n) / rate
    x = {p: rng.normal(0, 1e-4, n) for p in "AB"}
    y = {p: rng.normal(0, 1e-4, n) for p in "AB"}
    f = {c: rng.normal(0, 50, n) for c in ("Fx_A", "Fy_A", "Fx_B", "Fy_B")} if forces else {}
    return DropRecord(name="drop", t=t, x=x, y=y, speed=1000 + rng.normal(0, 1, n), rig="reference",
                      speed0=1047.2, t_fail=0.0105, rate=rate, forces=f,
                      notes={"source": "unit test", "run": 3})


def csv_text(rows=5, header="t,x_A,y_A,x_B,y_B,speed", rate=RATE, extra_cols=0):
    lines = [header]
    for i in range(rows):
        values = [repr(i / rate), "1e-05", "-2e-05", "3e-05", "4e-05", "1000.0"]
        values += ["7"] * extra_cols
        lines.append(",".join(values))
    return "\n".join(lines) + "\n"


def write_files(folder: Path, toml=GOOD_TOML, csv=None, name="rec") -> Path:
    (folder / f"{name}.toml").write_text(toml)
    if csv is not None:
        (folder / f"{name}.csv").write_text(csv)
    return folder / f"{name}.toml"


def replace_row_field(text: str, line_number: int, column: int, value: str) -> str:
    lines = text.splitlines()
    fields = lines[line_number - 1].split(",")
    fields[column] = value
    lines[line_number - 1] = ",".join(fields)
    return "\n".join(lines) + "\n"


def assert_record_error(path: Path, *fragments: str):
    with pytest.raises(RecordError) as info:
        read_record(path)
    message = str(info.value)
    assert "\n" not in message
    for fragment in fragments:
        assert fragment in message, f"{fragment!r} not in {message!r}"
    return message


# ----- round trips and conversions --------------------------------------------------------
def test_round_trip_is_bit_exact(tmp_path):
    record = make_record()
    write_record(record, tmp_path / "drop.toml")
    back = read_record(tmp_path / "drop.toml")
    assert back.name == "drop" and back.path == tmp_path / "drop.toml"
    for name, values in record.columns().items():
        assert np.array_equal(back.columns()[name], values), name
    assert (back.rig, back.speed0, back.t_fail, back.rate) == ("reference", 1047.2, 0.0105, RATE)
    assert back.notes == {"source": "unit test", "run": 3}
    assert back.extra == {}
    assert back.plane_force("A")[1] is back.forces["Fy_A"]
    assert back.duration == pytest.approx(49 / RATE)


def test_round_trip_without_forces_and_helpers(tmp_path):
    record = make_record(forces=False)
    write_record(record, tmp_path / "drop.toml")
    back = read_record(tmp_path / "drop.toml")
    assert back.forces == {} and back.mount_forces == {} and back.plane_force("B") is None
    x, y = back.plane_xy("B")
    assert np.array_equal(x, record.x["B"]) and np.array_equal(y, record.y["B"])
    assert "Fx_A" not in (tmp_path / "drop.csv").read_text().splitlines()[0]


def test_writer_relocates_a_relative_rig_path(tmp_path):
    (tmp_path / "rigs").mkdir()
    rig_file = tmp_path / "rigs" / "my_rig.toml"
    rig_file.write_text("name = 'x'\n")
    toml = GOOD_TOML.replace('rig = "reference"', 'rig = "rigs/my_rig.toml"')
    record = read_record(write_files(tmp_path, toml, csv_text()))
    assert record.rig == "rigs/my_rig.toml"
    (tmp_path / "out").mkdir()
    write_record(record, tmp_path / "out" / "copy.toml")
    copy = read_record(tmp_path / "out" / "copy.toml")
    assert (copy.path.parent / copy.rig).resolve() == rig_file.resolve()


@pytest.mark.parametrize("unit, factor", [("m", 1.0), ("mm", 1e-3), ("um", 1e-6)])
def test_position_units(tmp_path, unit, factor):
    toml = GOOD_TOML + f'\n[units]\nx_A = "{unit}"\ny_B = "{unit}"\n'
    record = read_record(write_files(tmp_path, toml, csv_text()))
    assert record.x["A"][0] == pytest.approx(1e-5 * factor, rel=1e-15)
    assert record.y["B"][0] == pytest.approx(4e-5 * factor, rel=1e-15)
    assert record.y["A"][0] == pytest.approx(-2e-5)  # unconverted columns stay SI


@pytest.mark.parametrize("unit, factor", [("rad/s", 1.0), ("rpm", 2 * math.pi / 60)])
def test_speed_units(tmp_path, unit, factor):
    toml = GOOD_TOML + f'\n[units]\nspeed = "{unit}"\n'
    record = read_record(write_files(tmp_path, toml, csv_text()))
    assert record.speed[0] == pytest.approx(1000.0 * factor)
    if unit == "rpm":  # 10,000 rpm is the reference rig's 1047.2 rad/s
        assert 10000 * factor == pytest.approx(1047.2, rel=1e-4)


def test_force_and_time_units_and_ignored_columns(tmp_path):
    header = "t,x_A,y_A,x_B,y_B,speed,Fx_A,Fy_A,temperature"
    text = csv_text(header=header, extra_cols=3)
    text = text.replace(",7\n", ",warm\n")  # an ignored column may hold anything
    toml = GOOD_TOML + '\n[units]\nt = "s"\nFx_A = "N"\nFy_A = "N"\n'
    record = read_record(write_files(tmp_path, toml, text))
    assert set(record.forces) == {"Fx_A", "Fy_A"} and record.forces["Fx_A"][0] == 7.0
    assert record.mount_forces.keys() == {"A"}
    # strict units: a unit for a column that is no record column, tests/test_strict_inputs.py


def test_reader_accepts_whitespace_crlf_and_final_blank_lines(tmp_path):
    text = csv_text().replace(",", " , ").replace("\n", "\r\n") + "\r\n\r\n"
    record = read_record(write_files(tmp_path, GOOD_TOML, text))
    assert record.n_samples == 5 and record.x["B"][2] == 3e-5


def test_explicit_data_key(tmp_path):
    (tmp_path / "samples.csv").write_text(csv_text(rows=7))
    toml = 'data = "samples.csv"\n' + GOOD_TOML
    record = read_record(write_files(tmp_path, toml))
    assert record.n_samples == 7


def test_reader_never_modifies_the_files(tmp_path):
    path = write_files(tmp_path, GOOD_TOML, csv_text())
    before = {p.name: (p.read_bytes(), p.stat().st_mtime_ns) for p in tmp_path.iterdir()}
    read_record(path)
    after = {p.name: (p.read_bytes(), p.stat().st_mtime_ns) for p in tmp_path.iterdir()}
    assert before == after


def test_reading_9000_rows_gives_every_row(tmp_path):
    write_record(make_record(n=9000), tmp_path / "big.toml")
    assert read_record(tmp_path / "big.toml").n_samples == 9000


# ----- malformed records ----------------------------------------------------------------------
MISSING_KEYS = [
    ("format", 'format = "drop-record/1"\n'),
    ("rig", 'rig = "reference"\n'),
    ("scenario.speed0", "speed0 = 1047.2\n"),
    ("scenario.t_fail", "t_fail = 0.05\n"),
    ("sampling.rate", "rate = 20000.0\n"),
]


@pytest.mark.parametrize("key, line", MISSING_KEYS)
def test_missing_key(tmp_path, key, line):
    path = write_files(tmp_path, GOOD_TOML.replace(line, ""), csv_text())
    assert_record_error(path, "rec.toml", key)


@pytest.mark.parametrize("table", ["scenario", "sampling"])
def test_missing_table(tmp_path, table):
    toml = GOOD_TOML.replace(f"[{table}]", "[other]")
    assert_record_error(write_files(tmp_path, toml, csv_text()), "rec.toml", table)


@pytest.mark.parametrize("value", ['"drop-record/2"', '"drop record"', "1"])
def test_wrong_format(tmp_path, value):
    toml = GOOD_TOML.replace('"drop-record/1"', value)
    assert_record_error(write_files(tmp_path, toml, csv_text()), "rec.toml", "format")


@pytest.mark.parametrize("entry, value", [("rate", '"fast"'), ("rate", "-20000.0"), ("rate", "0.0"),
                                          ("t_fail", "nan"), ("speed0", "true")])
def test_bad_metadata_number(tmp_path, entry, value):
    old = {"rate": "rate = 20000.0", "t_fail": "t_fail = 0.05", "speed0": "speed0 = 1047.2"}[entry]
    toml = GOOD_TOML.replace(old, f"{entry} = {value}")
    assert_record_error(write_files(tmp_path, toml, csv_text()), "rec.toml", entry)


@pytest.mark.parametrize("column", ["t", "x_A", "y_A", "x_B", "y_B", "speed"])
def test_missing_column(tmp_path, column):
    header = ",".join(c if c != column else "other" for c in "t,x_A,y_A,x_B,y_B,speed".split(","))
    assert_record_error(write_files(tmp_path, GOOD_TOML, csv_text(header=header)),
                        "rec.csv", f"'{column}'")


def test_missing_csv(tmp_path):
    assert_record_error(write_files(tmp_path, GOOD_TOML), "rec.toml", "rec.csv", "not found")


def test_missing_toml(tmp_path):
    assert_record_error(tmp_path / "nothing.toml", "nothing.toml", "not found")


def test_invalid_toml(tmp_path):
    assert_record_error(write_files(tmp_path, "format = \n", csv_text()), "rec.toml", "TOML")


@pytest.mark.parametrize("value, words", [("", "empty"), ("nan", "NaN"), ("NaN", "NaN"), ("inf", "inf"),
                                          ("-Infinity", "inf"), ("abc", "not a decimal"),
                                          ("1_000", "not a decimal"), ("1.2.3", "not a decimal"),
                                          ("1e999", "not finite"), ("\u0661", "not a decimal")])
@pytest.mark.parametrize("column_index, column", [(1, "x_A"), (5, "speed")])
def test_invalid_value_names_column_and_row(tmp_path, value, words, column_index, column):
    text = replace_row_field(csv_text(rows=6), 4, column_index, value)  # line 4 = 3rd sample
    message = assert_record_error(write_files(tmp_path, GOOD_TOML, text), "rec.csv", f"'{column}'",
                                  "row 4", words)
    assert "row 2" not in message


def test_invalid_time_value(tmp_path):
    text = replace_row_field(csv_text(rows=6), 6, 0, "")
    assert_record_error(write_files(tmp_path, GOOD_TOML, text), "rec.csv", "'t'", "row 6", "empty")


def test_non_monotonic_time(tmp_path):
    text = replace_row_field(csv_text(rows=6), 5, 0, repr(1.0 / RATE))  # back to sample 1
    assert_record_error(write_files(tmp_path, GOOD_TOML, text), "rec.csv", "'t'", "row 5",
                        "not strictly increasing")


def test_repeated_time(tmp_path):
    text = replace_row_field(csv_text(rows=6), 4, 0, repr(1.0 / RATE))
    assert_record_error(write_files(tmp_path, GOOD_TOML, text), "rec.csv", "row 4", "strictly")


def test_non_uniform_time(tmp_path):
    text = replace_row_field(csv_text(rows=6), 5, 0, repr(3.5 / RATE))
    assert_record_error(write_files(tmp_path, GOOD_TOML, text), "rec.csv", "'t'", "row 5", "non-uniform")


def test_time_step_tolerance_is_1e6_relative(tmp_path):
    ok = replace_row_field(csv_text(rows=6), 7, 0, repr((5 + 0.5e-6) / RATE))
    read_record(write_files(tmp_path, GOOD_TOML, ok))
    bad = replace_row_field(csv_text(rows=6), 7, 0, repr((5 + 3e-6) / RATE))
    assert_record_error(write_files(tmp_path, GOOD_TOML, bad), "row 7", "non-uniform")


def test_step_not_matching_rate(tmp_path):
    toml = GOOD_TOML.replace("rate = 20000.0", "rate = 10000.0")
    assert_record_error(write_files(tmp_path, toml, csv_text()), "rec.csv", "'t'", "row 3", "1/rate")


@pytest.mark.parametrize("column, unit", [("x_A", "cm"), ("speed", "Hz"), ("t", "ms"), ("Fx_B", "kN"),
                                          ("y_B", "rad/s"), ("speed", "mm")])
def test_unknown_unit(tmp_path, column, unit):
    toml = GOOD_TOML + f'\n[units]\n{column} = "{unit}"\n'
    header = "t,x_A,y_A,x_B,y_B,speed,Fx_B"
    assert_record_error(write_files(tmp_path, toml, csv_text(header=header, extra_cols=1)),
                        "rec.toml", f"units.{column}", unit)


@pytest.mark.parametrize("rig", ["no_such_rig", "rigs/missing.toml", ""])
def test_unknown_rig(tmp_path, rig):
    toml = GOOD_TOML.replace('"reference"', f'"{rig}"')
    assert_record_error(write_files(tmp_path, toml, csv_text()), "rec.toml", "rig")


def test_row_with_wrong_field_count(tmp_path):
    lines = csv_text(rows=6).splitlines()
    lines[4] += ",9"
    assert_record_error(write_files(tmp_path, GOOD_TOML, "\n".join(lines) + "\n"), "rec.csv", "row 5")


def test_blank_line_inside_data(tmp_path):
    lines = csv_text(rows=6).splitlines()
    lines.insert(3, "")
    assert_record_error(write_files(tmp_path, GOOD_TOML, "\n".join(lines) + "\n"), "rec.csv", "row 4")


@pytest.mark.parametrize("text", ["", "t,x_A,y_A,x_B,y_B,speed\n", "t,x_A,y_A,x_B,y_B,speed\n0,0,0,0,0,0\n"])
def test_too_few_rows(tmp_path, text):
    assert_record_error(write_files(tmp_path, GOOD_TOML, text), "rec.csv")


def test_duplicate_required_column(tmp_path):
    assert_record_error(write_files(tmp_path, GOOD_TOML, csv_text(header="t,x_A,y_A,x_B,y_B,x_A")),
                        "rec.csv", "x_A", "twice")


def test_record_error_is_input_error():
    assert issubclass(RecordError, InputError)


# ----- writer -----------------------------------------------------------------------------
def fail_the_second_replace(monkeypatch, message):
    """os.replace works once, then raises OSError(message): the writer dies between
    putting the first of the record's two files in place and the second."""
    real_replace = os.replace
    calls = []

    def failing_second(src, dst):
        calls.append(dst)
        if len(calls) == 2:
            raise OSError(message)
        return real_replace(src, dst)

    monkeypatch.setattr(os, "replace", failing_second)


def test_writer_is_all_or_nothing_for_a_new_record(tmp_path, monkeypatch):
    fail_the_second_replace(monkeypatch, "disk full")
    with pytest.raises(OSError, match="disk full"):
        write_record(make_record(), tmp_path / "drop.toml")
    assert list(tmp_path.iterdir()) == []  # neither file, no temporary left


def test_writer_keeps_the_old_record_when_interrupted(tmp_path, monkeypatch):
    old = make_record(seed=1)
    write_record(old, tmp_path / "drop.toml")
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    fail_the_second_replace(monkeypatch, "interrupted")
    with pytest.raises(OSError):
        write_record(make_record(seed=2, n=80), tmp_path / "drop.toml")
    monkeypatch.undo()   # the real os.replace again
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before
    assert np.array_equal(read_record(tmp_path / "drop.toml").x["A"], old.x["A"])


def test_writer_refuses_an_invalid_record(tmp_path):
    record = make_record()
    record.x["A"][3] = np.nan
    with pytest.raises(RecordError, match="x_A"):
        write_record(record, tmp_path / "drop.toml")
    record = make_record()
    record.t = record.t.copy()
    record.t[10] += 1e-6
    with pytest.raises(RecordError, match="non-uniform"):
        write_record(record, tmp_path / "drop.toml")
    assert list(tmp_path.iterdir()) == []


# ----- property tests ---------------------------------------------------------------------
finite = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False, allow_infinity=False)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data(), n=st.integers(2, 30), forces=st.booleans(),
       rate=st.sampled_from([1000.0, 20000.0, 44100.0, 1.0]),
       t0=st.floats(min_value=-1.0, max_value=10.0, allow_nan=False))
def test_random_valid_records_round_trip(tmp_path, data, n, forces, rate, t0):
    t = t0 + np.arange(n) / rate
    def column():
        return np.array(data.draw(st.lists(finite, min_size=n, max_size=n)))
    record = DropRecord(name="prop", t=t, x={"A": column(), "B": column()}, y={"A": column(), "B": column()},
                        speed=column(), rig="reference", speed0=data.draw(finite), t_fail=data.draw(finite),
                        rate=rate, forces={"Fx_B": column(), "Fy_B": column()} if forces else {},
                        notes={"text": data.draw(st.text(max_size=20))})
    write_record(record, tmp_path / "prop.toml")
    back = read_record(tmp_path / "prop.toml")
    for name, values in record.columns().items():
        assert np.array_equal(back.columns()[name], values)
    assert back.notes == record.notes and back.speed0 == record.speed0 and back.t_fail == record.t_fail


CORRUPTIONS = st.sampled_from(["", "nan", "inf", "x", "1e400", "--1", "1,2", '"', "1e", ".", "0x10"])


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_random_corruptions_raise_record_error_only(tmp_path, data):
    folder = Path(tempfile.mkdtemp(dir=tmp_path))  # hypothesis reuses tmp_path across examples
    write_record(make_record(n=8), folder / "drop.toml")
    csv_path, toml_path = folder / "drop.csv", folder / "drop.toml"
    kind = data.draw(st.sampled_from(["field", "header", "line", "toml", "truncate", "bytes"]))
    if kind in ("field", "header"):
        lines = csv_path.read_text().splitlines()
        row = 0 if kind == "header" else data.draw(st.integers(1, len(lines) - 1))
        fields = lines[row].split(",")
        col = data.draw(st.integers(0, 5))  # a required column
        fields[col] = data.draw(CORRUPTIONS) if kind == "field" else data.draw(st.sampled_from(["", "T", "x-A"]))
        lines[row] = ",".join(fields)
        csv_path.write_text("\n".join(lines) + "\n")
    elif kind == "line":
        lines = csv_path.read_text().splitlines()
        row = data.draw(st.integers(1, len(lines) - 1))
        lines[row] = data.draw(st.text(max_size=30).filter(lambda s: "\n" not in s and "\r" not in s))
        if "," in lines[row] or lines[row].strip() == "":
            lines[row] = lines[row] + ",,"  # make sure the row is malformed
        csv_path.write_text("\n".join(lines) + "\n")
    elif kind == "toml":
        text = toml_path.read_text()
        key = data.draw(st.sampled_from(["format", "rig", "speed0", "t_fail", "rate"]))
        bad = data.draw(st.sampled_from(['"zzz"', "nan", "[1, 2]", "{a = 1}", "-1.0e400", "true"]))
        lines = [f"{key} = {bad}" if ln.startswith(f"{key} =") else ln for ln in text.splitlines()]
        toml_path.write_text("\n".join(lines) + "\n")
    elif kind == "truncate":
        raw = csv_path.read_bytes()
        csv_path.write_bytes(raw[: data.draw(st.integers(0, 40))])
    else:
        raw = bytearray(csv_path.read_bytes())
        raw[data.draw(st.integers(0, len(raw) - 1))] = data.draw(st.sampled_from([0xFF, 0x00, ord("q")]))
        csv_path.write_bytes(bytes(raw))
    try:
        read_record(toml_path)
    except RecordError as err:
        assert "\n" not in str(err) and "drop." in str(err)
    # Some corruptions are still valid records (e.g. a "q" in the notes); then nothing to check.


# ----- command line ---------------------------------------------------------------------------
def test_cli_exit_2_for_a_bad_record(tmp_path, capsys):
    text = replace_row_field(csv_text(rows=6), 3, 2, "nan")
    path = write_files(tmp_path, GOOD_TOML, text)
    status = cli.main(["severity", str(path), "--json", str(tmp_path / "out.json")])
    err = capsys.readouterr().err
    assert status == 2
    assert "rec.csv" in err and "'y_A'" in err and "row 3" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "out.json").exists()


def test_cli_exit_2_for_a_missing_record(tmp_path, capsys):
    assert cli.main(["severity", str(tmp_path / "none.toml"), "--json", str(tmp_path / "o.json")]) == 2
    assert "none.toml" in capsys.readouterr().err


# ----- samples that cannot be motion ---------------------------------------------------
def test_an_absurd_sample_is_set_aside_with_a_warning_naming_file_column_and_count(tmp_path, capsys):
    source = Path(__file__).resolve().parent.parent / "rotordrop" / "data"
    clean = read_record(source / "hidden_drop.toml")
    absurd = tmp_path / "absurd.toml"
    write_record(clean, absurd)
    lines = (tmp_path / "absurd.csv").read_text().splitlines()
    header = lines[0].split(",")
    row = lines[2001].split(",")                       # a sample 0.1 s into the record, after t_fail
    row[header.index("x_A")] = "1e300"
    lines[2001] = ",".join(row)
    (tmp_path / "absurd.csv").write_text("\n".join(lines) + "\n")

    assert cli.main(["severity", str(absurd), "--json", str(tmp_path / "absurd.json")]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "warning" in err[0] and "absurd.toml" in err[0], err
    assert "x_A: 1 " in err[0] and "set aside" in err[0] and "1 position sample " in err[0]
    assert cli.main(["severity", str(source / "hidden_drop.toml"), "--json", str(tmp_path / "clean.json")]) == 0
    assert "warning" not in capsys.readouterr().err                 # a clean record says nothing
    result = json.loads((tmp_path / "absurd.json").read_text())
    reference = json.loads((tmp_path / "clean.json").read_text())
    for plane in "AB":
        assert result["planes"][plane]["D_val_a"] == pytest.approx(reference["planes"][plane]["D_val_a"], rel=1e-3)


def test_a_column_with_no_possible_sample_is_bad_input(tmp_path, capsys):
    record = read_record(Path(__file__).resolve().parent.parent / "rotordrop" / "data" / "hidden_drop.toml")
    record.y["B"] = np.full(record.n_samples, 5.0)
    write_record(record, tmp_path / "far.toml")
    assert read_record(tmp_path / "far.toml").y["B"][0] == 5.0          # the reader keeps every valid value
    assert cli.main(["severity", str(tmp_path / "far.toml"), "--json", str(tmp_path / "far.json")]) == 2
    assert "far.toml: column 'y_B': every sample" in capsys.readouterr().err
