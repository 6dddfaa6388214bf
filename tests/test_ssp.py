"""The SSP layer: write -> read round trips (bit-identical parameters), what a generic XML
reader finds in the SSD, one clear SspError per kind of broken file, refusal of
zip-slip and oversized archives, the all-or-nothing writer, and libcosim loading what
is written (its SSP reader and its native OspSystemStructure.xml)."""
from __future__ import annotations

import json
import math
import shutil
import struct
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path
from xml.etree import ElementTree

import pytest

from fmus.build import build_fmus
from orchestrator.ssp import (NS_SSC, NS_SSD, NS_SSV, SSD_NAME, SspError, read_ssp, write_osp_system_structure,
                              write_ssd, write_ssp)
from orchestrator.system import Component, Connection, SystemDescription
from rotordrop.errors import InputError

NS = {"ssd": NS_SSD, "ssc": NS_SSC, "ssv": NS_SSV}


@pytest.fixture(scope="session")
def fmu_paths(tmp_path_factory):
    """Built once per session with fmus.build (deliberately overrides conftest's cached
    fixture of the same name: these tests only need fresh FMUs, no cache)."""
    return build_fmus(tmp_path_factory.mktemp("ssp_fmus"))


def make_system(fmu_paths, **overrides) -> SystemDescription:
    components = [
        Component("rotor", "rotor", {"speed0": 1047.2, "t_fail": 0.05}),
        Component("bearing_A", "backup_bearing", {"friction_coefficient": 0.1}),
        Component("bearing_B", "backup_bearing", {"friction_coefficient": 0.1, "clearance": 2.5e-4}),
        Component("amb_A", "amb", {"lift_y": 42.46}),
        Component("amb_B", "amb", {"lift_y": 42.46}),
    ]
    connections = []
    for side in "AB":
        bearing, amb = f"bearing_{side}", f"amb_{side}"
        for q in ("x", "y", "vx", "vy", "ax", "ay", "effective_mass"):
            connections.append(Connection("rotor", f"{bearing}.{q}", bearing, f"journal.{q}"))
        connections.append(Connection("rotor", "spin", bearing, "journal.spin"))
        connections.append(Connection(bearing, "force.x", "rotor", f"{bearing}.force_x"))
        connections.append(Connection(bearing, "force.y", "rotor", f"{bearing}.force_y"))
        connections.append(Connection(bearing, "torque", "rotor", f"{bearing}.torque"))
        for q in ("x", "y", "vx", "vy", "ax", "ay"):
            connections.append(Connection("rotor", f"{amb}.{q}", amb, f"rotor.{q}"))
        connections.append(Connection(amb, "force.x", "rotor", f"{amb}.force_x"))
        connections.append(Connection(amb, "force.y", "rotor", f"{amb}.force_y"))
    fields = dict(name="drop_test", components=components, connections=connections, fmu_paths=dict(fmu_paths),
                  start_time=0.0, stop_time=0.45,
                  annotations={"measurement": {"noise_m": 1e-7, "channels": ["sensor_A.x", "sensor_A.y"]},
                               "note": "ünïcode & <xml> chars"})
    fields.update(overrides)
    return SystemDescription(**fields)


@pytest.fixture(scope="session")
def good_ssp(fmu_paths, tmp_path_factory):
    return write_ssp(make_system(fmu_paths), tmp_path_factory.mktemp("ssp_good") / "drop.ssp")


def bits(x) -> bytes:
    return struct.pack("<d", float(x))


def assert_same_system(read, original):
    assert read.name == original.name
    assert [c.name for c in read.components] == [c.name for c in original.components]
    for a, b in zip(read.components, original.components):
        assert a.fmu == b.fmu
        assert a.parameters.keys() == b.parameters.keys()
        for key in a.parameters:
            assert bits(a.parameters[key]) == bits(b.parameters[key]), (a.name, key)
    assert read.connections == original.connections
    assert bits(read.start_time) == bits(original.start_time)
    assert bits(read.stop_time) == bits(original.stop_time)
    assert read.annotations == original.annotations
    assert set(read.fmu_paths) == set(original.fmu_paths)
    for kind, path in read.fmu_paths.items():
        assert Path(path).read_bytes() == Path(original.fmu_paths[kind]).read_bytes()


# ----- round trips ------------------------------------------------------------------

def test_round_trip_is_equal(good_ssp, fmu_paths, tmp_path):
    system = read_ssp(good_ssp, extract_dir=tmp_path / "x")
    assert_same_system(system, make_system(fmu_paths))
    for path in system.fmu_paths.values():
        assert Path(path).is_relative_to(tmp_path / "x")


def test_round_trip_is_bit_identical_for_awkward_floats(fmu_paths, tmp_path):
    awkward = {"speed0": 0.1 + 0.2, "t_fail": 1 / 3, "unbalance": 5e-324, "side_load_x": -0.0,
               "side_load_y": 1.7976931348623157e308, "windage": float("inf"), "damping_beta": float("nan"),
               "gravity": 9.810000000000002}
    system = make_system(fmu_paths, start_time=1e-17, stop_time=0.1 + 0.35)
    system.components[0].parameters = awkward
    system.components[3].parameters = {"lift_y": 42.45877290581794, "negative_stiffness": -1e5}
    read = read_ssp(write_ssp(system, tmp_path / "awkward.ssp"), extract_dir=tmp_path / "x")
    assert_same_system(read, system)
    assert math.copysign(1.0, read.components[0].parameters["side_load_x"]) == -1.0


def test_numpy_floats_are_written_as_plain_numbers(fmu_paths, tmp_path):
    np = pytest.importorskip("numpy")
    system = make_system(fmu_paths)
    system.components[0].parameters = {"speed0": np.float64(1047.2)}
    read = read_ssp(write_ssp(system, tmp_path / "np.ssp"), extract_dir=tmp_path / "x")
    assert read.components[0].parameters == {"speed0": 1047.2}


def test_empty_annotations_and_no_parameters(fmu_paths, tmp_path):
    system = make_system(fmu_paths, annotations={})
    for c in system.components:
        c.parameters = {}
    assert_same_system(read_ssp(write_ssp(system, tmp_path / "bare.ssp"), extract_dir=tmp_path / "x"), system)


def test_reads_plain_ssd_next_to_its_fmus(good_ssp, fmu_paths, tmp_path):
    with zipfile.ZipFile(good_ssp) as archive:
        archive.extractall(tmp_path / "unpacked")
    ssd = tmp_path / "unpacked" / SSD_NAME
    system = read_ssp(ssd)
    assert_same_system(system, make_system(fmu_paths))
    assert system.fmu_paths["rotor"] == (tmp_path / "unpacked" / "resources" / "rotor.fmu").resolve()
    # an unpacked SSP folder reads the same
    assert_same_system(read_ssp(tmp_path / "unpacked"), make_system(fmu_paths))


def test_write_ssd_copies_fmus_beside_it(fmu_paths, tmp_path):
    system = make_system(fmu_paths)
    ssd = write_ssd(system, tmp_path / "plain" / "drop.ssd")
    assert (tmp_path / "plain" / "resources" / "amb.fmu").is_file()
    assert_same_system(read_ssp(ssd), system)


def test_temporary_extraction_when_no_dir_given(good_ssp, fmu_paths, tmp_path, monkeypatch):
    import tempfile
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))     # keep the test's temp folder tidy
    system = read_ssp(good_ssp)
    assert all(Path(p).is_file() and Path(p).is_relative_to(tmp_path) for p in system.fmu_paths.values())
    assert_same_system(system, make_system(fmu_paths))


def test_overwrites_atomically_and_leaves_no_partial_file(fmu_paths, tmp_path):
    target = tmp_path / "drop.ssp"
    target.write_bytes(b"old contents")
    write_ssp(make_system(fmu_paths), target)
    assert zipfile.is_zipfile(target)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["drop.ssp"]


def test_failed_write_keeps_the_old_file(fmu_paths, tmp_path):
    target = tmp_path / "drop.ssp"
    target.write_bytes(b"old contents")
    system = make_system(fmu_paths)
    system.components[1].parameters["no_such_parameter"] = 1.0
    with pytest.raises(SspError) as info:
        write_ssp(system, target)
    assert str(target) in str(info.value) and "no_such_parameter" in str(info.value)
    assert target.read_bytes() == b"old contents"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["drop.ssp"]


def test_write_refuses_unserialisable_annotations(fmu_paths, tmp_path):
    with pytest.raises(SspError, match="JSON"):
        write_ssp(make_system(fmu_paths, annotations={"x": object()}), tmp_path / "a.ssp")
    assert not list(tmp_path.iterdir())


# ----- what a generic XML reader finds ------------------------------------------------

def test_ssd_holds_parameter_values_a_generic_xml_reader_finds(good_ssp):
    with zipfile.ZipFile(good_ssp) as archive:
        names = archive.namelist()
        root = ElementTree.fromstring(archive.read(SSD_NAME))
    assert set(names) == {SSD_NAME, "resources/rotor.fmu", "resources/backup_bearing.fmu", "resources/amb.fmu"}
    assert root.tag == f"{{{NS_SSD}}}SystemStructureDescription" and root.get("version") == "1.0"
    bearing = root.find("ssd:System/ssd:Elements/ssd:Component[@name='bearing_A']", NS)
    assert bearing.get("source") == "resources/backup_bearing.fmu"
    assert bearing.get("type") == "application/x-fmu-sharedlibrary"
    value = bearing.find("ssd:ParameterBindings/ssd:ParameterBinding/ssd:ParameterValues/ssv:ParameterSet"
                         "/ssv:Parameters/ssv:Parameter[@name='friction_coefficient']/ssv:Real", NS)
    assert value.get("value") == "0.1"
    amb = root.find("ssd:System/ssd:Elements/ssd:Component[@name='amb_A']", NS)
    lift = amb.find(".//ssv:Parameter[@name='lift_y']/ssv:Real", NS)
    assert float(lift.get("value")) == 42.46
    # connectors with kinds, types and units, the units defined
    journal_x = bearing.find("ssd:Connectors/ssd:Connector[@name='journal.x']", NS)
    assert journal_x.get("kind") == "input" and journal_x.find("ssc:Real", NS).get("unit") == "m"
    force = bearing.find("ssd:Connectors/ssd:Connector[@name='force.x']", NS)
    assert force.get("kind") == "output" and force.find("ssc:Real", NS).get("unit") == "N"
    assert bearing.find("ssd:Connectors/ssd:Connector[@name='friction_coefficient']", NS).get("kind") == "parameter"
    newton = root.find("ssd:Units/ssc:Unit[@name='N']/ssc:BaseUnit", NS)
    assert (newton.get("kg"), newton.get("m"), newton.get("s")) == ("1", "1", "-2")
    connection = root.find("ssd:System/ssd:Connections/ssd:Connection[@startElement='bearing_A']"
                           "[@startConnector='force.x']", NS)
    assert (connection.get("endElement"), connection.get("endConnector")) == ("rotor", "bearing_A.force_x")
    experiment = root.find("ssd:DefaultExperiment", NS)
    assert (experiment.get("startTime"), experiment.get("stopTime")) == ("0.0", "0.45")
    annotation = root.find("ssd:Annotations/ssc:Annotation[@type='org.rotordrop.annotations']", NS)
    assert json.loads("".join(annotation.itertext()))["measurement"]["noise_m"] == 1e-7
    # libcosim's fixed-step annotation, from the FMUs' default experiment
    algorithm = experiment.find("ssd:Annotations/ssc:Annotation[@type='com.opensimulationplatform']"
                                "/osp:Algorithm/osp:FixedStepAlgorithm",
                                {**NS, "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations"})
    assert algorithm.get("baseStepSize") == "2e-05"


def test_step_size_annotation_can_be_left_out(fmu_paths, tmp_path):
    path = write_ssp(make_system(fmu_paths), tmp_path / "plain.ssp", step_size=False)
    with zipfile.ZipFile(path) as archive:
        assert b"opensimulationplatform" not in archive.read(SSD_NAME)


def test_fmpy_ssp_reader_validates_against_the_ssp_1_0_schema(fmu_paths, tmp_path):
    """fmpy ships the normative SSP 1.0 XSDs; its reader validates the SSD against them."""
    pytest.importorskip("lxml")
    from fmpy.ssp.ssd import read_ssd
    system = make_system(fmu_paths)
    system.components[0].parameters.update({"windage": float("inf"), "side_load_x": -0.0, "unbalance": 5e-324})
    description = read_ssd(str(write_ssp(system, tmp_path / "drop.ssp")), validate=True)
    elements = {e.name: e for e in description.system.elements}
    assert list(elements) == ["rotor", "bearing_A", "bearing_B", "amb_A", "amb_B"]
    parameters = {p.name: p.value for p in elements["bearing_B"].parameterBindings[0].parameterValues[0].parameters}
    assert parameters == {"friction_coefficient": "0.1", "clearance": "0.00025"}
    assert len(description.system.connections) == len(system.connections)


# ----- broken files: one clear SspError each ------------------------------------------

def rewrite(good: Path, out: Path, ssd=None, drop=(), add=()) -> Path:
    """A copy of the good archive with the SSD text transformed and members dropped/added."""
    with zipfile.ZipFile(good) as src, zipfile.ZipFile(out, "w") as dst:
        for info in src.infolist():
            if info.filename in drop:
                continue
            data = src.read(info)
            if info.filename == SSD_NAME and ssd is not None:
                data = ssd(data.decode()).encode()
            dst.writestr(info, data)
        for name, data in add:
            dst.writestr(name, data)
    return out


def replace(old, new):
    def edit(text):
        assert old in text, old
        return text.replace(old, new, 1)
    return edit


BEARING_A_OPEN = '<ssd:Component name="bearing_A"'
BROKEN = {
    "malformed_xml": (dict(ssd=lambda t: t[: len(t) // 2]), "malformed XML"),
    "wrong_root": (dict(ssd=lambda t: '<?xml version="1.0"?>\n<Model/>'), "root element is Model"),
    "no_system": (dict(ssd=lambda t: t.split("<ssd:System ")[0] + "</ssd:SystemStructureDescription>"),
                  "has no ssd:System"),
    "bad_version": (dict(ssd=replace('version="1.0" name="drop_test"', 'version="9.9" name="drop_test"')),
                    "unsupported SSP version"),
    "unknown_component_in_connection": (
        dict(ssd=replace('startElement="bearing_A" startConnector="force.x"',
                         'startElement="ghost" startConnector="force.x"')), "unknown component 'ghost'"),
    "connector_not_declared": (
        dict(ssd=replace('<ssd:Connector name="force.x" kind="output">', '<ssd:Connector name="gap_bis" '
                         'kind="output" dummy="">')), "is not a variable of FMU"),
    "dangling_connection": (
        dict(ssd=replace('startElement="bearing_A" startConnector="force.x"',
                         'startElement="bearing_A" startConnector="force.z"')),
        "component bearing_A declares no connector 'force.z'"),
    "connector_kind_wrong": (dict(ssd=replace('<ssd:Connector name="force.x" kind="output">',
                                              '<ssd:Connector name="force.x" kind="input">')),
                             "has kind 'input' but FMU"),
    "connector_unit_wrong": (dict(ssd=lambda t: t.replace(
        '<ssd:Connector name="journal.x" kind="input">\n            <ssc:Real unit="m" />',
        '<ssd:Connector name="journal.x" kind="input">\n            <ssc:Real unit="mm" />', 1)),
        "has unit 'mm' but 'm'"),
    "reversed_connection": (
        dict(ssd=replace('startElement="bearing_A" startConnector="force.x" endElement="rotor" '
                         'endConnector="bearing_A.force_x"',
                         'startElement="rotor" startConnector="bearing_A.force_x" endElement="bearing_A" '
                         'endConnector="force.x"')), "start connector has kind 'input', not output"),
    "input_connected_twice": (
        dict(ssd=replace('startElement="bearing_A" startConnector="force.y" endElement="rotor" '
                         'endConnector="bearing_A.force_y"',
                         'startElement="bearing_A" startConnector="force.y" endElement="rotor" '
                         'endConnector="bearing_A.force_x"')), "connected twice"),
    "system_level_connection": (dict(ssd=replace('startElement="bearing_A" startConnector="force.x"',
                                                 'startConnector="force.x"')), "no startElement"),
    "linear_transformation": (
        dict(ssd=replace('endConnector="bearing_A.force_x" />',
                         'endConnector="bearing_A.force_x"><ssc:LinearTransformation factor="2" />'
                         '</ssd:Connection>')), "ssc:LinearTransformation is not supported"),
    "missing_fmu_resource": (dict(drop={"resources/amb.fmu"}), "file 'resources/amb.fmu' is missing"),
    "fmu_resource_not_an_fmu": (dict(drop={"resources/amb.fmu"}, add=[("resources/amb.fmu", b"not a zip")]),
                                "is not a readable FMU"),
    "parameter_for_unknown_connector": (
        dict(ssd=replace('<ssv:Parameter name="friction_coefficient">', '<ssv:Parameter name="no_such">')),
        "parameter 'no_such' binds no declared connector"),
    "parameter_for_an_input": (
        dict(ssd=replace('<ssv:Parameter name="friction_coefficient">', '<ssv:Parameter name="journal.x">')),
        "binds a connector of kind 'input'"),
    "parameter_value_not_a_number": (dict(ssd=replace('<ssv:Real value="0.1" />', '<ssv:Real value="zero" />')),
                                     "bad value 'zero'"),
    "parameter_value_missing": (dict(ssd=replace('<ssv:Real value="0.1" />', '<ssv:Real />')), "bad value None"),
    "parameter_source_missing": (dict(ssd=replace('<ssd:ParameterBinding>', '<ssd:ParameterBinding '
                                                  'source="resources/params.ssv">')),
                                 "file 'resources/params.ssv' is missing"),
    "component_source_escapes": (dict(ssd=replace('source="resources/amb.fmu"', 'source="../amb.fmu"')),
                                 "points outside the SSP"),
    "component_source_absolute": (dict(ssd=replace('source="resources/amb.fmu"', 'source="/tmp/amb.fmu"')),
                                  "not a relative path"),
    "component_source_encoded_escape": (dict(ssd=replace('source="resources/amb.fmu"',
                                                         'source="resources/%2E%2E/%2E%2E/amb.fmu"')),
                                        "points outside the SSP"),
    "component_source_encoded_absolute": (dict(ssd=replace('source="resources/amb.fmu"',
                                                           'source="%2Ftmp%2Famb.fmu"')), "not a relative path"),
    "component_source_uri": (dict(ssd=replace('source="resources/amb.fmu"', 'source="http://x/amb.fmu"')),
                             "is a URI"),
    "nested_system": (dict(ssd=replace(BEARING_A_OPEN, '<ssd:System name="inner" />' + BEARING_A_OPEN)),
                      "nested system 'inner' is not supported"),
    "duplicate_component": (dict(ssd=replace('<ssd:Component name="bearing_B"', '<ssd:Component name="bearing_A"')),
                            "component bearing_A is declared twice"),
    "bad_stop_time": (dict(ssd=replace('stopTime="0.45"', 'stopTime="soon"')), "stopTime='soon' is not a number"),
    "stop_before_start": (dict(ssd=replace('stopTime="0.45"', 'stopTime="-1.0"')), "are not a time span"),
    "bad_annotation_json": (dict(ssd=replace('"measurement"', '"measurement" oops')), "not valid JSON"),
    "entity_expansion": (dict(ssd=lambda t: t.replace(
        '<?xml version="1.0" encoding="UTF-8"?>',
        '<?xml version="1.0"?><!DOCTYPE x [<!ENTITY a "aaaaaaaaaa"><!ENTITY b "&a;&a;&a;&a;">]>', 1)),
        "DTDs and entity declarations are not allowed"),
}


@pytest.mark.parametrize("case", sorted(BROKEN))
def test_broken_ssp_is_a_clear_one_line_error(case, good_ssp, tmp_path):
    changes, expected = BROKEN[case]
    broken = rewrite(good_ssp, tmp_path / f"{case}.ssp", **changes)
    with pytest.raises(SspError) as info:
        read_ssp(broken, extract_dir=tmp_path / "x")
    message = str(info.value)
    assert isinstance(info.value, InputError)
    assert message.startswith(str(broken) + ":"), message
    assert "\n" not in message
    assert expected in message, message


def test_not_a_zip(tmp_path):
    path = tmp_path / "text.ssp"
    path.write_text("hello")
    with pytest.raises(SspError, match=rf"^{path}: not a zip archive"):
        read_ssp(path)


def test_zip_without_ssd(tmp_path):
    path = tmp_path / "empty.ssp"
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr("resources/readme.txt", "nothing")
    with pytest.raises(SspError, match=rf"^{path}: the archive holds no SystemStructure.ssd"):
        read_ssp(path)


def test_missing_file(tmp_path):
    with pytest.raises(SspError, match="no such file"):
        read_ssp(tmp_path / "absent.ssp")


def test_plain_ssd_with_missing_fmu(good_ssp, tmp_path):
    with zipfile.ZipFile(good_ssp) as archive:
        (tmp_path / "lonely.ssd").write_bytes(archive.read(SSD_NAME))
    with pytest.raises(SspError, match=rf"^{tmp_path / 'lonely.ssd'}: component rotor: FMU resource: file "
                                       r"'resources/rotor.fmu' is missing"):
        read_ssp(tmp_path / "lonely.ssd")


def test_plain_ssd_malformed(tmp_path):
    (tmp_path / "bad.ssd").write_text("<ssd:SystemStructureDescription")
    with pytest.raises(SspError, match=rf"^{tmp_path / 'bad.ssd'}: malformed XML"):
        read_ssp(tmp_path / "bad.ssd")


@pytest.mark.parametrize("member", ["../evil.txt", "resources/../../evil.txt", "/tmp/rotordrop_evil.txt",
                                    "C:/evil.txt", "resources\\..\\..\\evil.txt"])
def test_zip_slip_is_refused(member, good_ssp, tmp_path):
    broken = rewrite(good_ssp, tmp_path / "slip.ssp", add=[(member, b"pwned")])
    extract = tmp_path / "deep" / "x"
    with pytest.raises(SspError, match="escapes the extraction folder") as info:
        read_ssp(broken, extract_dir=extract)
    assert str(broken) in str(info.value)
    assert not (tmp_path / "deep" / "evil.txt").exists() and not (tmp_path / "evil.txt").exists()
    assert not Path("/tmp/rotordrop_evil.txt").exists()
    assert not extract.exists() or not any(extract.iterdir())   # refused before anything was written


def test_oversized_archive_is_refused(good_ssp, tmp_path):
    with pytest.raises(SspError, match=r"unpacks to \d+ bytes, over the limit of 100000 bytes") as info:
        read_ssp(good_ssp, extract_dir=tmp_path / "x", max_uncompressed_bytes=100_000)
    assert str(good_ssp) in str(info.value)
    assert not (tmp_path / "x").exists() or not any((tmp_path / "x").iterdir())


def test_zip_bomb_style_member_is_refused_by_the_default_limit(tmp_path):
    path = tmp_path / "bomb.ssp"
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.writestr(SSD_NAME, "<x/>")
        archive.writestr("resources/zeros.bin", b"\0" * (3 << 20))
    with pytest.raises(SspError, match="over the limit"):
        read_ssp(path, max_uncompressed_bytes=2 << 20)


def test_temporary_folder_is_removed_on_error(good_ssp, tmp_path, monkeypatch):
    import tempfile
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    broken = rewrite(good_ssp, tmp_path / "broken.ssp", drop={"resources/amb.fmu"})
    with pytest.raises(SspError):
        read_ssp(broken)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["broken.ssp"]


def test_external_parameter_file_is_read(good_ssp, fmu_paths, tmp_path):
    """OMSimulator writes parameter values to resources/*.ssv: that form is read too."""
    ssv = textwrap.dedent(f"""\
        <?xml version="1.0" encoding="UTF-8"?>
        <ssv:ParameterSet xmlns:ssv="{NS_SSV}" version="1.0" name="external">
          <ssv:Parameters>
            <ssv:Parameter name="friction_coefficient"><ssv:Real value="0.25"/></ssv:Parameter>
          </ssv:Parameters>
        </ssv:ParameterSet>
        """)

    def edit(text):
        start = text.index("<ssd:ParameterBindings>", text.index(BEARING_A_OPEN))
        end = text.index("</ssd:ParameterBindings>", start)
        return (text[:start] + '<ssd:ParameterBindings><ssd:ParameterBinding source="resources/bearing.ssv"/>'
                + text[end:])
    path = rewrite(good_ssp, tmp_path / "ext.ssp", ssd=edit, add=[("resources/bearing.ssv", ssv)])
    system = read_ssp(path, extract_dir=tmp_path / "x")
    assert system.component("bearing_A").parameters == {"friction_coefficient": 0.25}


# ----- libcosim reads what is written -----------------------------------------------

LIBCOSIM_SCRIPT = r"""
import sys
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimObserver import CosimObserver
from libcosimpy.CosimEnums import CosimVariableType
from libcosimpy.CosimLogging import log_output_level, CosimLogLevel
from libcosimpy._internal import get_last_error_message
log_output_level(CosimLogLevel.ERROR)
kind, path = sys.argv[1], sys.argv[2]
try:
    if kind == "osp":
        execution = CosimExecution.from_osp_config_file(path)
    else:
        execution = CosimExecution.from_ssp_file(path)   # step from the OSP annotation
except AssertionError:
    print("LOAD FAILED:", get_last_error_message())
    sys.exit(3)
# a time-series observer of one parameter: a last-value observer would read every
# variable in initialization mode, which these FMUs' live outputs do not support yet
observer = CosimObserver.create_time_series()
execution.add_observer(observer)
assert execution.num_slaves() == 5, execution.num_slaves()
index = execution.slave_index_from_instance_name("bearing_A")
reference = {v.name.decode(): v.reference for v in execution.slave_variables(index)}["friction_coefficient"]
assert observer.start_time_series(index, reference, CosimVariableType.REAL)
assert execution.step(3), get_last_error_message()
value = observer.time_series_real_samples(index, reference, from_step=1, sample_count=3)[2][-1]
print("TIME", execution.status().current_time, "FRICTION", repr(value))
"""


def run_libcosim(kind, path, tmp_path):
    pytest.importorskip("libcosimpy")
    script = tmp_path / "libcosim_probe.py"
    script.write_text(LIBCOSIM_SCRIPT)
    done = subprocess.run([sys.executable, str(script), kind, str(path)], capture_output=True, text=True,
                          timeout=120, cwd=tmp_path)
    if done.returncode == 3:
        pytest.fail(done.stdout.strip())
    assert done.returncode == 0, done.stdout + done.stderr
    line = [x for x in done.stdout.splitlines() if x.startswith("TIME")][-1].split()
    return int(line[1]), float(line[3])


def test_libcosim_loads_and_steps_the_ssp(fmu_paths, tmp_path):
    system = make_system(fmu_paths)
    system.component("bearing_A").parameters["friction_coefficient"] = 0.125
    path = write_ssp(system, tmp_path / "drop.ssp", step_size=1e-5)
    time_ns, friction = run_libcosim("ssp", path, tmp_path)
    assert time_ns == 30_000                 # 3 steps of 1e-5 s
    assert friction == 0.125                 # the inline parameter set was applied


def test_libcosim_loads_and_steps_the_osp_system_structure(fmu_paths, tmp_path):
    folder = tmp_path / "fm us"                       # sources are percent-encoded URI references
    folder.mkdir()
    copies = {kind: Path(shutil.copy(path, folder)) for kind, path in fmu_paths.items()}
    system = make_system(copies)
    system.component("bearing_A").parameters["friction_coefficient"] = 0.375
    path = write_osp_system_structure(system, tmp_path / "osp" / "OspSystemStructure.xml", step_size=1e-5)
    root = ElementTree.parse(path).getroot()
    osp = "{http://opensimulationplatform.com/MSMI/OSPSystemStructure}"
    assert root.tag == f"{osp}OspSystemStructure" and root.get("version") == "0.1"
    assert root.find(f"{osp}Simulators/{osp}Simulator[@name='rotor']").get("source") == "../fm%20us/rotor.fmu"
    assert len(root.findall(f"{osp}Connections/{osp}VariableConnection")) == len(system.connections)
    time_ns, friction = run_libcosim("osp", path, tmp_path)
    assert time_ns == 30_000
    assert friction == 0.375
