"""Reference whirl frequencies of the shipped rotors from ROSS (ross-rotordynamics).

ROSS is NOT a project dependency: it is used only here, to produce the independent numbers
in tests/data/ross_reference.json (the reference rig, tests/test_rotor_fe.py) and
tests/data/ross_stepped.json (the stepped, hollow rig, tests/test_rotor_geometry.py).  It
needs plotly < 6 (ROSS 2.3 imports a plotly template that plotly 7 rejects); run it in a
separate virtual environment::

    python -m venv /tmp/rossenv
    /tmp/rossenv/bin/pip install ross-rotordynamics "plotly<6"
    /tmp/rossenv/bin/python benchmarks/ross_reference.py

The rotors are read from the rig files shipped in the package (rotordrop/rigs/*.toml)
with tomllib only, so the script does not need rotordrop installed.  The mesh is built
here independently with the rule of docs/rigs.md: nodes at both ends, every section edge
and every station, each interval split into equal elements no longer than the rig's
max_element_length (default 0.05 m).  Each element is a ROSS ShaftElement with the inner
and outer diameter (idl/odl) and material of its section, Timoshenko with shear, rotary
inertia and gyroscopics, and ROSS's Cowper shear coefficient of a hollow circle
(shear_method_calc="cowper"), the same form as fmus/rotor/fe.py's.

ROSS's DiskElement has no axial offset of the disk's centre of mass: a rig disk's
``offset`` is dropped here (the stepped rig's coupling hub has 5 mm), and the test that
reads the figures drops it too; tests/test_rotor_geometry.py checks offsets separately.
"""
from __future__ import annotations

import json
import math
import sys
import tomllib
from pathlib import Path

import numpy as np
import ross as rs

ROOT = Path(__file__).resolve().parents[1]
RIGS = {"reference": (ROOT / "tests" / "data" / "ross_reference.json", 8),   # rig: output, frequencies kept
        "stepped": (ROOT / "tests" / "data" / "ross_stepped.json", 16)}
SPEEDS = (0.0, 1047.2)           # rad/s
MAX_ELEMENT_LENGTH = 0.05        # m, when the rig's [shaft] does not set max_element_length
# A free-free rotor has zero (rigid-body) roots; ROSS returns the lowest eigenvalues, so
# ask for enough of them and drop frequencies below this, rad/s.
RIGID_BODY_CUTOFF = 1.0
# Overdamped roots (C = beta K overdamps the high shaft modes; gyroscopic coupling gives
# them a small imaginary part) are not whirl frequencies: drop damping ratios above this.
MAX_DAMPING_RATIO = 0.95


def sections(rig: dict) -> list[dict]:
    """The shaft's sections, end to end from z = 0: z0, z1, odl, idl (m), E, nu, rho."""
    shaft, base = rig["shaft"], rig["material"]
    entries = shaft.get("section") or [{"length": shaft["length"], "outer_diameter": shaft["diameter"]}]
    out, z = [], 0.0
    for entry in entries:
        out.append({"z0": z, "z1": z + entry["length"], "odl": entry["outer_diameter"],
                    "idl": entry.get("inner_diameter", 0.0),
                    **{k: entry.get(k, base[k]) for k in ("E", "nu", "rho")}})
        z += entry["length"]
    return out


def mesh(length: float, stations: list[float], max_element_length: float) -> np.ndarray:
    key_points = sorted({0.0, length, *(round(z, 12) for z in stations)})
    nodes = [0.0]
    for start, end in zip(key_points[:-1], key_points[1:]):
        count = max(1, math.ceil(round((end - start) / max_element_length, 9)))
        nodes += [start + (end - start) * k / count for k in range(1, count + 1)]
    return np.array(nodes)


def build_rotor(rig: dict, node_z: np.ndarray, beta: float, amb_stiffness: float | None):
    parts = sections(rig)
    materials = {}

    def material_of(part):
        key = (part["E"], part["nu"], part["rho"])
        if key not in materials:
            materials[key] = rs.Material(name=f"rig_material_{len(materials)}", rho=part["rho"], E=part["E"],
                                         G_s=part["E"] / (2 * (1 + part["nu"])))
        return materials[key]

    shaft = []
    for i, (z0, z1) in enumerate(zip(node_z[:-1], node_z[1:])):
        middle = (z0 + z1) / 2
        part = next(p for p in parts if p["z0"] <= middle <= p["z1"])
        shaft.append(rs.ShaftElement(L=float(z1 - z0), idl=part["idl"], odl=part["odl"], material=material_of(part),
                                     n=i, shear_effects=True, rotary_inertia=True, gyroscopic=True,
                                     shear_method_calc="cowper", beta=beta))

    def node_at(z):
        return int(np.argmin(np.abs(node_z - z)))

    disks = [rs.DiskElement(n=node_at(d["z"]), m=d["mass"], Id=d["Id"], Ip=d["Ip"])
             for d in rig["disk"]]
    # ROSS needs bearing elements; free-free is two zero-stiffness bearings.
    stiffness = amb_stiffness or 0.0
    bearings = [rs.BearingElement(n=node_at(a["z"]), kxx=stiffness, kyy=stiffness, cxx=0.0)
                for a in rig["amb"]]
    return rs.Rotor(shaft, disks, bearings)


def frequencies(rotor, speed: float, count: int) -> list[list]:
    # many roots: the overdamped ones and the axial/torsional ones take places among the lowest
    modal = rotor.run_modal(speed, num_modes=120, sparse=False)
    directions = modal.whirl_direction()
    rows = []
    for wd, wn, direction in zip(modal.wd, modal.wn, directions):
        damping_ratio = math.sqrt(max(0.0, 1.0 - (wd / wn) ** 2)) if wn > 0 else 1.0
        # ROSS carries axial and torsional DOF too; their modes have whirl direction
        # 'None' and are not part of the lateral model compared here.
        lateral = str(direction).lower() != "none"
        if wd > RIGID_BODY_CUTOFF and damping_ratio < MAX_DAMPING_RATIO and lateral:
            rows.append([float(wd), float(wn), str(direction).lower()])
    return rows[:count]


def main() -> None:
    for name, (output, count) in RIGS.items():
        write_reference(name, output, count)


def write_reference(name: str, output: Path, count: int) -> None:
    rig_file = ROOT / "rotordrop" / "rigs" / f"{name}.toml"
    rig = tomllib.loads(rig_file.read_text())
    parts = sections(rig)
    edges = [p["z0"] for p in parts[1:]]
    stations = [s["z"] for table in ("disk", "amb", "backup_bearing", "sensor") for s in rig[table]]
    node_z = mesh(parts[-1]["z1"], stations + edges, rig["shaft"].get("max_element_length", MAX_ELEMENT_LENGTH))
    amb_stiffness = rig["amb_model"]["stiffness"]
    result = {
        "generated_by": f"{Path(sys.executable).name} benchmarks/ross_reference.py "
                        "(in a venv with: pip install ross-rotordynamics 'plotly<6')",
        "ross_version": rs.__version__,
        "rig_file": f"rotordrop/rigs/{name}.toml",
        "node_z": node_z.tolist(),
        "amb_stiffness_per_axis": amb_stiffness,
        "columns": ["damped frequency |Im lambda| rad/s", "undamped natural frequency |lambda| rad/s",
                    "ROSS whirl direction"],
        "cases": {},
    }
    for beta in (0.0, rig["shaft"]["damping_beta"]):
        for support, stiffness in (("free_free", None), ("amb_supported", amb_stiffness)):
            rotor = build_rotor(rig, node_z, beta, stiffness)
            for speed in SPEEDS:
                key = f"{support}/beta={beta:g}/speed={speed:g}"
                result["cases"][key] = {"support": support, "damping_beta": beta, "speed": speed,
                                        "frequencies": frequencies(rotor, speed, count)}
                print(key, [round(row[0], 3) for row in result["cases"][key]["frequencies"]])
    if any(d.get("offset", 0.0) for d in rig["disk"]):
        result["disk_offsets"] = "dropped: ROSS's DiskElement has none (each disk at its node z)"
    output.parent.mkdir(parents=True, exist_ok=True)
    output.write_text(json.dumps(result, indent=1) + "\n")
    print(f"wrote {output}")


if __name__ == "__main__":
    main()
