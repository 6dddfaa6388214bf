"""``rotordrop rig check`` and ``rig show`` (docs/rig_commands.md): a rig that cannot be
built is refused with exit 2 and its key named; the numbers are held to physics (mass and
centre of gravity by hand, lift in force and moment balance, the AMB springs unloaded at
rest, Euler-Bernoulli free-free frequencies, a rigid rotor on two springs, ROSS, the
rotor FMU's own initial equilibrium); the page carries the pictures and the numbers."""
import copy
import json
import math
import re
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from fmus.rotor.model import RotorModel, RotorParameters
from rotordrop.analysis.rig_summary import (campbell, check_rig, mass_and_centre, rotor_fe_of, shaft_outline,
                                            summarize)
from rotordrop.cli import main
from rotordrop.rig import Rig, RigError, load_rig, rig_from_dict

REFERENCE_TEXT = (Path(__file__).resolve().parent.parent / "rotordrop" / "rigs" / "reference.toml").read_text()
ROSS_FILE = Path(__file__).parent / "data" / "ross_reference.json"
JSON_KEYS = {"rig", "mass_kg", "centre_of_gravity_z_m", "lift_n", "static_sag_m", "free_free_hz", "levitated_hz"}


def rig_with(**changes) -> Rig:
    """The reference rig with some raw values changed: {"table.key": value} or
    {"disk0.z": value} for the first disk."""
    raw = copy.deepcopy(load_rig("reference").raw)
    for key, value in changes.items():
        table, name = key.split(".")
        if table.startswith("disk"):
            raw["disk"][int(table[4:])][name] = value
        else:
            raw[table][name] = value
    return rig_from_dict(raw, "edited.toml")


def check_json(tmp_path, rig_text: str | None = None) -> dict:
    rig = "reference"
    if rig_text is not None:
        rig = tmp_path / "rig.toml"
        rig.write_text(rig_text)
    out = tmp_path / "check.json"
    assert main(["rig", "check", str(rig), "--json", str(out)]) == 0
    return json.loads(out.read_text())


# ----- refused rigs ------------------------------------------------------------------------------
AMB_B = '[[amb]]\nname = "B"\nz = 0.480'
BEARING_A = '[[backup_bearing]]\nname = "A"\nz = 0.040'
EXTRA_DISKS = "".join(f'\n[[disk]]\nname = "extra{k}"\nz = 0.2\nmass = 0.1\nIp = 1e-5\nId = 1e-5\n' for k in range(2))


@pytest.mark.parametrize("change, fragments", [
    (lambda t: t.replace('name = "B"\nz = 0.560', 'name = "B"\nz = 0.7', 1), ["[[backup_bearing]] B", "off the shaft"]),
    (lambda t: t.replace("mass = 3.9952", "mass = -3.9952"), ["[[disk]] flywheel", "mass"]),
    (lambda t: t.replace(BEARING_A, BEARING_A.replace("0.040", "0.120")), ["[[backup_bearing]] A", "[[amb]] A", "node"]),
    (lambda t: t.replace(AMB_B, AMB_B.replace("0.480", "0.120")), ["[[amb]] B", "[[amb]] A", "node"]),
    (lambda t: t.replace("clearance = 0.25e-3", "clearance = 0.0"), ["clearance must be positive"]),
    (lambda t: t.replace("clearance = 0.25e-3", "clearance = -1e-4"), ["clearance"]),
    (lambda t: t.replace("stiffness = 3.0e5", "stiffness = 0.0"), ["[amb_model].stiffness must be positive"]),
    (lambda t: t.replace("rho = 7850.0", "rho = 0.0"), ["[material].rho must be positive"]),
    (lambda t: t.replace("nu = 0.3 ", "nu = 0.7 "), ["[material].nu"]),
    (lambda t: t + "\n[[[broken", ["not valid TOML"]),
])
def test_rig_check_refuses_a_rig_that_cannot_be_built(tmp_path, capsys, change, fragments):
    changed = change(REFERENCE_TEXT)
    assert changed != REFERENCE_TEXT
    rig = tmp_path / "bad_rig.toml"
    rig.write_text(changed)
    out = tmp_path / "check.json"
    status = main(["rig", "check", str(rig), "--json", str(out)])
    err = capsys.readouterr().err.strip()
    assert status == 2, err
    assert "\n" not in err and "Traceback" not in err and "bad_rig.toml" in err
    for fragment in fragments:
        assert fragment in err, err
    assert not out.exists()


def test_rig_show_refuses_the_same_and_writes_nothing(tmp_path, capsys):
    rig = tmp_path / "bad_rig.toml"
    rig.write_text(REFERENCE_TEXT.replace(BEARING_A, BEARING_A.replace("0.040", "0.120")))
    assert main(["rig", "show", str(rig), "--out", str(tmp_path / "page")]) == 2
    assert "[[backup_bearing]] A" in capsys.readouterr().err
    assert not (tmp_path / "page").exists()


def test_a_missing_rig_file_is_bad_input(tmp_path, capsys):
    assert main(["rig", "check", str(tmp_path / "nowhere.toml")]) == 2
    assert "nowhere.toml" in capsys.readouterr().err


def test_a_disk_and_a_sensor_may_share_a_node_with_a_bearing():
    """The reference rig: sleeves at the AMBs, sensors at the backup bearings."""
    check_rig(rig_with(**{"disk1.z": 0.04}))


# ----- the numbers ----------------------------------------------------------------------------
def test_check_json_has_the_contract_keys(tmp_path, capsys):
    data = check_json(tmp_path)
    assert JSON_KEYS <= set(data) and data["rig"] == "reference"
    assert len(data["free_free_hz"]) == 6 and len(data["levitated_hz"]) == 6
    assert set(data["lift_n"]) == {"A", "B"}
    assert {"amb_A", "amb_B", "backup_bearing_A", "backup_bearing_B", "sensor_A", "sensor_B"} <= set(data["static_sag_m"])
    printed = capsys.readouterr().out
    assert "8.6562 kg" in printed and "levitated" in printed


def test_mass_centre_and_lift_by_hand(tmp_path):
    """Flywheel moved off centre: mass = rho A L + disks, the centre from the moments,
    the lift carries the weight in force and in moment."""
    text = REFERENCE_TEXT.replace("z = 0.300", "z = 0.220")
    data = check_json(tmp_path, text)
    rig = load_rig(tmp_path / "rig.toml")
    shaft = rig.material.rho * math.pi * rig.shaft.diameter ** 2 / 4 * rig.shaft.length
    mass = shaft + sum(d.mass for d in rig.disks)
    centre = (shaft * rig.shaft.length / 2 + sum(d.mass * d.z for d in rig.disks)) / mass
    assert data["mass_kg"] == pytest.approx(mass, rel=1e-9)
    assert data["mass_kg"] == pytest.approx(rig.rotor_mass, rel=1e-9)
    assert data["centre_of_gravity_z_m"] == pytest.approx(centre, rel=1e-9)
    assert centre < 0.29
    lift = data["lift_n"]
    weight = mass * rig.gravity
    assert lift["A"] + lift["B"] == pytest.approx(weight, rel=1e-9)
    z = {a.name: a.z for a in rig.ambs}
    assert lift["A"] * z["A"] + lift["B"] * z["B"] == pytest.approx(weight * centre, rel=1e-9)
    assert lift["A"] > lift["B"]
    assert lift == pytest.approx(rig.amb_lift(), rel=1e-9)


def test_mass_and_centre_from_the_outline_agree_with_the_fe_model():
    rig = rig_with(**{"disk0.z": 0.25})
    shaft_mass = shaft_moment = 0.0
    for z0, z1, outer, inner in shaft_outline(rig):
        m = rig.material.rho * math.pi / 4 * (outer ** 2 - inner ** 2) * (z1 - z0)
        shaft_mass += m
        shaft_moment += m * (z0 + z1) / 2
    mass = shaft_mass + sum(d.mass for d in rig.disks)
    fe_mass, fe_centre = mass_and_centre(rotor_fe_of(rig))
    assert fe_mass == pytest.approx(mass, rel=1e-9)
    assert fe_centre == pytest.approx((shaft_moment + sum(d.mass * d.z for d in rig.disks)) / mass, rel=1e-9)


def rotor_model_of(rig) -> RotorModel:
    """The rotor FMU's physics, flexible, as the drop assembly parameterises it."""
    geometry = rig.rotor_geometry()
    return RotorModel(RotorParameters(
        sections=geometry.sections, damping_beta=rig.shaft.damping_beta, disks=geometry.disks,
        bearing_z=tuple(s.z for s in rig.backup_bearings), amb_z=tuple(s.z for s in rig.ambs),
        sensor_z=tuple(s.z for s in rig.sensors), load_z=rig.load_station_z, flexible=True,
        gravity=rig.gravity, support_stiffness=rig.amb_model.stiffness))


def test_the_adapter_builds_the_rotor_fmus_fe_model():
    rig = rig_with(**{"disk0.z": 0.22})
    ours, fmu = rotor_fe_of(rig), rotor_model_of(rig).fe
    assert np.array_equal(ours.node_z, fmu.node_z)
    for name in ("M", "K", "G", "C", "planar_gravity_per_g"):
        assert np.array_equal(getattr(ours, name), getattr(fmu, name)), name


def test_static_sag_is_the_rotor_fmus_initial_equilibrium():
    """At rest on the AMBs the lift carries the weight, so the AMB springs are
    undeflected; the overhangs rise, the flywheel sags.  The rotor FMU's modal basis
    (modes to 10 kHz) gives the same sensor readings to 2.5e-4 (tolerance 1e-3)."""
    rig = rig_with(**{"disk0.z": 0.22})
    sag = summarize(rig).static_sag_m
    for name in ("amb_A", "amb_B"):
        assert abs(sag[name][1]) < 1e-15
    assert sag["disk_flywheel"][1] < -1e-6 and sag["sensor_A"][1] > 1e-6
    rotor = rotor_model_of(rig)
    fmu = rotor._sensor_shapes @ rotor.state[:rotor.n_coordinates]     # x_A, y_A, x_B, y_B
    ours = [*sag["sensor_A"], *sag["sensor_B"]]
    assert np.allclose(fmu, ours, rtol=1e-3, atol=1e-12)
    assert rotor.support_lift()[[1, 3]] == pytest.approx(list(summarize(rig).lift_n.values()), rel=1e-9)


def test_free_free_frequencies_of_a_slender_uniform_beam(tmp_path):
    """Massless disks, a 2 mm shaft (shear and rotary inertia below 1e-4): Euler-Bernoulli
    free-free beam, omega = (beta L)^2 sqrt(EI / (rho A L^4)).  The mesh (elements <= 45
    mm) leaves < 2.5e-3 on the sixth mode, < 2e-4 on the first three."""
    text = REFERENCE_TEXT.replace("diameter = 0.030", "diameter = 0.002")
    text = re.sub(r"^(mass|Ip|Id) = .*$", r"\1 = 0.0", text, flags=re.MULTILINE)
    assert text.count("mass = 0.0") == 3
    data = check_json(tmp_path, text)
    E, rho, L, d = 2.1e11, 7850.0, 0.6, 0.002
    beta_l = np.array([4.730041, 7.853205, 10.995608, 14.137165, 17.278760, 20.420352])
    closed = beta_l ** 2 * math.sqrt(E * (math.pi * d ** 4 / 64) / (rho * math.pi * d ** 2 / 4 * L ** 4)) / (2 * math.pi)
    assert np.allclose(data["free_free_hz"][:3], closed[:3], rtol=2e-4)
    assert np.allclose(data["free_free_hz"], closed, rtol=3e-3)


def test_levitated_rigid_rotor_on_two_springs():
    """A shaft 1e4 times stiffer: the two lowest levitated modes are those of a rigid
    body on two springs k, y and tilt about the centre: det(K - w^2 M) = 0 with
    M = diag(m, J), K = k [[2, a1 + a2], [a1 + a2, a1^2 + a2^2]] (a_i from the centre)."""
    rig = rig_with(**{"disk0.z": 0.22, "material.E": 2.1e15})
    s = summarize(rig)
    k = rig.amb_model.stiffness
    shaft = rig.material.rho * math.pi * rig.shaft.diameter ** 2 / 4 * rig.shaft.length
    m, c = s.mass_kg, s.centre_of_gravity_z_m
    J = (shaft * (rig.shaft.length ** 2 / 12 + rig.shaft.diameter ** 2 / 16) + shaft * (rig.shaft.length / 2 - c) ** 2
         + sum(d.Id + d.mass * (d.z - c) ** 2 for d in rig.disks))
    a = np.array([amb.z - c for amb in rig.ambs])
    K = k * np.array([[2.0, a.sum()], [a.sum(), (a ** 2).sum()]])
    closed = np.sqrt(np.linalg.eigvals(np.linalg.solve(np.diag([m, J]), K)).real)
    assert s.levitated_hz[:2] == pytest.approx(sorted(closed / (2 * math.pi)), rel=1e-4)


def test_levitated_frequencies_rise_with_amb_stiffness():
    soft, stiff = (summarize(rig_with(**{"amb_model.stiffness": k})).levitated_hz for k in (3e5, 6e5))
    assert all(b > a for a, b in zip(soft, stiff))
    assert stiff[0] / soft[0] == pytest.approx(math.sqrt(2), rel=0.02)     # nearly rigid: w ~ sqrt(k)
    free = summarize(rig_with(**{"amb_model.stiffness": 3e5})).free_free_hz
    assert all(lev >= ff for lev, ff in zip(soft[2:], free))   # springs only stiffen: interlacing


def test_reference_frequencies_agree_with_ross(tmp_path):
    """tests/data/ross_reference.json: undamped, standstill, each x/y pair once."""
    ross = json.loads(ROSS_FILE.read_text())["cases"]
    data = check_json(tmp_path)
    for key, ours in (("amb_supported/beta=0/speed=0", data["levitated_hz"]),
                      ("free_free/beta=0/speed=0", data["free_free_hz"])):
        pairs = [row[1] / (2 * math.pi) for row in ross[key]["frequencies"]]
        assert np.allclose(pairs[0::2], pairs[1::2], rtol=1e-9)
        distinct = pairs[0::2]
        assert np.allclose(ours[:len(distinct)], distinct, rtol=1e-3)


def test_campbell_lines_split_with_speed_and_cross_the_1x_line():
    rig = load_rig("reference")
    data = campbell(rig)
    assert data.speed_rad_s[-1] == pytest.approx(1.2 * rig.scenario.speed0)
    assert np.allclose(data.forward_hz[0], data.backward_hz[0], rtol=1e-6)
    # the conical mode: gyroscopic stiffening forward, softening backward
    assert data.forward_hz[-1, 1] > 1.1 * data.forward_hz[0, 1] and data.backward_hz[-1, 1] < 0.95 * data.backward_hz[0, 1]
    forward = [c for c in data.critical_speeds if c["direction"] == "forward"]
    assert [c["mode"] for c in forward] == [1, 2]
    for c in forward:
        line = np.interp(c["speed_rad_s"], data.speed_rad_s, data.forward_hz[:, c["mode"] - 1])
        assert line == pytest.approx(c["speed_rad_s"] / (2 * math.pi), rel=1e-3)
        assert c["rpm"] == pytest.approx(c["speed_rad_s"] * 30 / math.pi)
        assert c["margin"] == pytest.approx(1 - c["speed_rad_s"] / rig.scenario.speed0)
    # the operating speed lies on the grid (1/1.2 of the range): its row is that grid row
    on_grid = int(round((len(data.speed_rad_s) - 1) / 1.2))
    assert np.allclose(data.operating_forward_hz, data.forward_hz[on_grid], rtol=1e-9)
    assert np.allclose(data.operating_backward_hz, data.backward_hz[on_grid], rtol=1e-9)


# ----- the page ---------------------------------------------------------------------------
def test_rig_show_writes_a_page_with_the_pictures_and_numbers(tmp_path, capsys):
    out = tmp_path / "page"
    assert main(["rig", "show", "reference", "--out", str(out)]) == 0
    page = (out / "rig.html").read_text()
    assert page.count("data:image/png;base64,") == 3
    for alt in ("rotor half-section", "mode shapes", "Campbell diagram"):
        assert f'alt="{alt}"' in page
    summary = summarize(load_rig("reference"))
    for number in (summary.mass_kg, summary.levitated_hz[0], summary.levitated_hz[5], summary.free_free_hz[0],
                   summary.lift_n["A"]):
        assert f"<td>{number:.4g}</td>" in page
    assert "critical speed" in page and "rpm" in page
    assert sorted(p.name for p in tmp_path.iterdir()) == ["page"]    # no staging folder left
    assert main(["rig", "show", "reference", "--out", str(out / "rig.html")]) == 2   # a file is no folder


def test_the_half_section_shows_a_bore_where_a_section_is_hollow():
    """The drawing reads shaft_outline, so a stepped, hollow shaft is drawn as such."""
    from matplotlib.patches import Rectangle   # matplotlib only for the drawing tests
    from rotordrop.output.rig_view import draw_rotor, plt

    rig = load_rig("reference")
    sections = [(0.0, 0.16, 0.03, 0.0), (0.16, 0.44, 0.05, 0.03), (0.44, 0.6, 0.03, 0.0)]
    shaft = SimpleNamespace(length=0.6, diameter=0.03, damping_beta=1e-5,
                            sections=[SimpleNamespace(z_start=a, z_end=b, outer_diameter=do, inner_diameter=di)
                                      for a, b, do, di in sections])
    fig, ax = plt.subplots()
    draw_rotor(ax, SimpleNamespace(**{**rig.__dict__, "shaft": shaft}))
    white = [p for p in ax.patches if isinstance(p, Rectangle) and p.get_facecolor()[:3] == (1.0, 1.0, 1.0)
             and p.get_width() == pytest.approx(280.0)]
    plt.close(fig)
    assert [(p.get_y(), p.get_height()) for p in white] == [(pytest.approx(-15.0), pytest.approx(30.0))]


# ----- stepped, hollow rigs (docs/rigs.md) --------------------------------------------------------
STEPPED_TEXT = (Path(load_rig("stepped").source)).read_text()


def test_rig_check_takes_any_number_of_disks(tmp_path):
    """Disks are a list of any length: two more on the reference rotor add their mass."""
    rig_file = tmp_path / "six_disks.toml"
    rig_file.write_text(REFERENCE_TEXT + EXTRA_DISKS)
    out = tmp_path / "check.json"
    assert main(["rig", "check", str(rig_file), "--json", str(out)]) == 0
    reference = tmp_path / "reference.json"
    assert main(["rig", "check", "reference", "--json", str(reference)]) == 0
    added = json.loads(out.read_text())["mass_kg"] - json.loads(reference.read_text())["mass_kg"]
    assert added == pytest.approx(0.2, rel=1e-9)


def test_rig_check_refuses_a_section_whose_bore_is_not_inside_it(tmp_path, capsys):
    text = STEPPED_TEXT.replace("inner_diameter = 0.040", "inner_diameter = 0.060", 1)
    assert text != STEPPED_TEXT
    rig_file = tmp_path / "bored_through.toml"
    rig_file.write_text(text)
    assert main(["rig", "check", str(rig_file)]) == 2
    err = capsys.readouterr().err
    assert "bored_through.toml" in err and "inner_diameter" in err


def test_rig_check_of_the_stepped_rotor_gives_rosss_frequencies(tmp_path):
    """The shipped stepped, hollow rig (its hub's axial offset removed: ROSS's disks have
    none): free-free and levitated frequencies of ``rig check --json`` against ROSS
    (tests/data/ross_stepped.json, benchmarks/ross_reference.py) to 0.1 %."""
    text = "\n".join(line for line in STEPPED_TEXT.splitlines() if not line.strip().startswith("offset"))
    rig_file = tmp_path / "stepped_no_offset.toml"
    rig_file.write_text(text)
    out = tmp_path / "check.json"
    assert main(["rig", "check", str(rig_file), "--json", str(out)]) == 0
    ours = json.loads(out.read_text())
    cases = json.loads((Path(__file__).parent / "data" / "ross_stepped.json").read_text())["cases"]

    def ross_hz(case):
        values = []
        for row in sorted(r[1] for r in cases[case]["frequencies"] if r[1] > 1.0):   # rigid-body modes out
            if not values or row > values[-1] * (1 + 1e-7):
                values.append(row)
        return np.array(values[:6]) / (2 * math.pi)
    assert np.allclose(ours["free_free_hz"], ross_hz("free_free/beta=0/speed=0"), rtol=1e-3)
    assert np.allclose(ours["levitated_hz"], ross_hz("amb_supported/beta=0/speed=0"), rtol=1e-3)
