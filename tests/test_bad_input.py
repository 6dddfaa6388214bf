"""Bad input of every kind is refused with exit status 2 and one line naming the file
and what is wrong; nothing is written.  A fuzz test covers the model reader."""
import zipfile
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rotordrop.cli import main
from rotordrop.model_file import ModelError, model_from_dict

REFERENCE_RIG = (Path(__file__).resolve().parent.parent / "rotordrop" / "rigs" / "reference.toml").read_text()


def refused(capsys, argv, *fragments):
    status = main(argv)
    err = capsys.readouterr().err.strip()
    assert status == 2, err
    assert "\n" not in err and "Traceback" not in err
    for fragment in fragments:
        assert fragment in err, err
    return err


# ----- rigs -----------------------------------------------------------------------------
@pytest.mark.parametrize("change, fragment", [
    (lambda t: t.replace("[shaft]", "[shafts]"), "unknown key 'shafts' (did you mean 'shaft'?)"),
    (lambda t: t.replace("clearance = 0.25e-3", "clearance = -0.25e-3"), "clearance"),
    (lambda t: t.replace('z = 0.560', 'z = 0.9', 1), "off the shaft"),
    (lambda t: t.replace("stiffness = 3.0e5", 'stiffness = "stiff"'), "stiffness must be a finite number"),
    (lambda t: t + "\n[[[broken", "not valid TOML"),
])
def test_malformed_rigs(tmp_path, capsys, change, fragment):
    rig = tmp_path / "bad_rig.toml"
    rig.write_text(change(REFERENCE_RIG))
    refused(capsys, ["simulate", "--rig", str(rig), "--out", str(tmp_path / "x.toml")], "bad_rig.toml", fragment)
    assert not (tmp_path / "x.toml").exists()


# ----- models ---------------------------------------------------------------------------
@pytest.mark.parametrize("text, fragment", [
    ('format = "rotordrop-model/2"', "format"),
    ('format = "rotordrop-model/1"\n[effects.no_such]\n', "unknown effect"),
    ('format = "rotordrop-model/1"\n[effects.contact_friction]\nmu = 7.0', "outside"),
    ('format = "rotordrop-model/1"\n[effects.contact_friction]\nnu = 0.1', "no parameter"),
    ('format = "rotordrop-model/1"\n[parameters]\ncontact_stiffness = "hard"', "finite number"),
    ('format = "rotordrop-model/1"\n[parameters]\nno_such_key = 1.0', "unknown rig parameter"),
    ('format = "rotordrop-model/1"\nrig = "nowhere"', "unknown rig"),
    ('format = "rotordrop-model/1"\nrotor = "wobbly"', "rotor"),
])
def test_malformed_models(tmp_path, capsys, text, fragment):
    model = tmp_path / "bad_model.toml"
    model.write_text(text)
    refused(capsys, ["simulate", "--model", str(model), "--out", str(tmp_path / "x.toml")], "bad_model.toml", fragment)


@settings(max_examples=150, deadline=None)
@given(st.dictionaries(st.sampled_from(["format", "rig", "rotor", "effects", "parameters", "name"]),
                       st.one_of(st.text(max_size=8), st.integers(), st.floats(allow_nan=True), st.booleans(),
                                 st.dictionaries(st.sampled_from(["contact_friction", "mu", "unbalance", "u",
                                                                  "contact_stiffness", "x"]),
                                                 st.one_of(st.floats(allow_nan=True), st.text(max_size=4),
                                                           st.dictionaries(st.sampled_from(["mu", "u", "phase"]),
                                                                           st.floats(allow_nan=True), max_size=2)),
                                                 max_size=3)),
                       max_size=5))
def test_model_reader_fuzz_gives_a_model_or_a_model_error(raw):
    raw.setdefault("format", "rotordrop-model/1")
    try:
        spec = model_from_dict(raw, "fuzz.toml")
    except ModelError as err:
        assert "fuzz.toml" in str(err) and "\n" not in str(err)
    else:
        spec.load_rig()


# ----- records ----------------------------------------------------------------------------
def test_malformed_record(tmp_path, capsys):
    (tmp_path / "bad.toml").write_text('format = "drop-record/1"\nrig = "reference"\n[scenario]\nspeed0 = 1.0\n'
                                       't_fail = 0.05\n[sampling]\nrate = 20000.0\n')
    (tmp_path / "bad.csv").write_text("t,x_A,y_A,x_B,y_B,speed\n0,0,0,0,0,1\n5e-05,0,nan,0,0,1\n")
    refused(capsys, ["severity", str(tmp_path / "bad.toml"), "--json", str(tmp_path / "o.json")],
            "bad.csv", "y_A", "row 3")
    assert not (tmp_path / "o.json").exists()


# ----- SSP files and FMU archives ---------------------------------------------------------
@pytest.fixture(scope="module")
def built(tmp_path_factory):
    folder = tmp_path_factory.mktemp("built")
    assert main(["build-fmus", "--out", str(folder)]) == 0
    return folder


def rewrite_zip(source: Path, target: Path, change):
    with zipfile.ZipFile(source) as zin, zipfile.ZipFile(target, "w") as zout:
        for item in zin.infolist():
            name, data = change(item.filename, zin.read(item.filename))
            if name is not None:
                zout.writestr(name, data)
        extra = change(None, None)
        if extra:
            zout.writestr(*extra)


def test_ssp_that_is_not_a_zip(tmp_path, capsys):
    (tmp_path / "drop.ssp").write_text("not a zip")
    refused(capsys, ["simulate", "--system", str(tmp_path / "drop.ssp"), "--out", str(tmp_path / "x.toml")],
            "drop.ssp")


def test_ssp_with_a_member_escaping_the_folder(built, tmp_path, capsys):
    evil = tmp_path / "evil.ssp"
    rewrite_zip(built / "drop.ssp", evil,
                lambda name, data: ("../../escaped.txt", b"x") if name is None else (name, data))
    refused(capsys, ["simulate", "--system", str(evil), "--out", str(tmp_path / "x.toml")], "evil.ssp")
    assert not (tmp_path.parent / "escaped.txt").exists()


def test_oversized_archives_are_refused(built, tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("ROTORDROP_MAX_ARCHIVE_BYTES", "100000")   # the built FMUs are larger than this
    refused(capsys, ["simulate", "--system", str(built / "drop.ssp"), "--out", str(tmp_path / "x.toml")], "drop.ssp")


def test_ssp_with_a_broken_fmu_inside(built, tmp_path, capsys):
    broken = tmp_path / "broken.ssp"
    rewrite_zip(built / "drop.ssp", broken,
                lambda name, data: (None if name is None else
                                    (name, b"garbage" if name.endswith("backup_bearing.fmu") else data)))
    refused(capsys, ["simulate", "--system", str(broken), "--out", str(tmp_path / "x.toml")], "broken.ssp")


def test_fmu_archive_escaping_its_folder_is_refused_before_extraction(built, tmp_path):
    from orchestrator.fmi import FmuArchive, FmuArchiveError
    evil = tmp_path / "evil.fmu"
    rewrite_zip(built / "amb.fmu", evil,
                lambda name, data: ("resources/../../../pwned.py", b"print(1)") if name is None else (name, data))
    with pytest.raises(FmuArchiveError, match="outside its folder"):
        FmuArchive.open(evil)
    assert not (tmp_path / "pwned.py").exists()
    notzip = tmp_path / "fake.fmu"
    notzip.write_bytes(b"MZ not an fmu")
    with pytest.raises(FmuArchiveError, match="not a zip"):
        FmuArchive.open(notzip)
