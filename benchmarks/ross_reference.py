"""Reference whirl frequencies of the reference rotor from ROSS (ross-rotordynamics).

ROSS is NOT a project dependency: it is used only here, to produce the independent numbers
in tests/data/ross_reference.json that tests/test_rotor_fe.py compares against.  It
needs plotly < 6 (ROSS 2.3 imports a plotly template that plotly 7 rejects); run it in a
separate virtual environment::

    python -m venv /tmp/rossenv
    /tmp/rossenv/bin/pip install ross-rotordynamics "plotly<6"
    /tmp/rossenv/bin/python benchmarks/ross_reference.py

The rotor is read from the rig file shipped in the package (rotordrop/rigs/reference.toml)
with tomllib only, so the script does not need rotordrop installed.  The mesh is built
here independently with the rule of physics.md: nodes at both ends and every station, each
interval split into equal elements no longer than 0.05 m.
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
RIG_FILE = ROOT / "rotordrop" / "rigs" / "reference.toml"
OUTPUT = ROOT / "tests" / "data" / "ross_reference.json"
SPEEDS = (0.0, 1047.2)           # rad/s
MAX_ELEMENT_LENGTH = 0.05        # m
N_FREQUENCIES = 8
# A free-free rotor has zero (rigid-body) roots; ROSS returns the lowest eigenvalues, so
# ask for enough of them and drop frequencies below this, rad/s.
RIGID_BODY_CUTOFF = 1.0
# Overdamped roots (C = beta K overdamps the high shaft modes; gyroscopic coupling gives
# them a small imaginary part) are not whirl frequencies: drop damping ratios above this.
MAX_DAMPING_RATIO = 0.95


def mesh(length: float, stations: list[float]) -> np.ndarray:
    key_points = sorted({0.0, length, *stations})
    nodes = [0.0]
    for start, end in zip(key_points[:-1], key_points[1:]):
        count = max(1, math.ceil(round((end - start) / MAX_ELEMENT_LENGTH, 9)))
        nodes += [start + (end - start) * k / count for k in range(1, count + 1)]
    return np.array(nodes)


def build_rotor(rig: dict, node_z: np.ndarray, beta: float, amb_stiffness: float | None):
    material = rig["material"]
    steel = rs.Material(name="rig_steel", rho=material["rho"], E=material["E"],
                        G_s=material["E"] / (2 * (1 + material["nu"])))
    diameter = rig["shaft"]["diameter"]
    shaft = [rs.ShaftElement(L=float(length), idl=0.0, odl=diameter, material=steel, n=i,
                             shear_effects=True, rotary_inertia=True, gyroscopic=True,
                             shear_method_calc="cowper", beta=beta)
             for i, length in enumerate(np.diff(node_z))]

    def node_at(z):
        return int(np.argmin(np.abs(node_z - z)))

    disks = [rs.DiskElement(n=node_at(d["z"]), m=d["mass"], Id=d["Id"], Ip=d["Ip"])
             for d in rig["disk"]]
    # ROSS needs bearing elements; free-free is two zero-stiffness bearings.
    stiffness = amb_stiffness or 0.0
    bearings = [rs.BearingElement(n=node_at(a["z"]), kxx=stiffness, kyy=stiffness, cxx=0.0)
                for a in rig["amb"]]
    return rs.Rotor(shaft, disks, bearings)


def frequencies(rotor, speed: float) -> list[list]:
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
    return rows[:N_FREQUENCIES]


def main() -> None:
    rig = tomllib.loads(RIG_FILE.read_text())
    stations = [s["z"] for table in ("disk", "amb", "backup_bearing", "sensor") for s in rig[table]]
    node_z = mesh(rig["shaft"]["length"], stations)
    amb_stiffness = rig["amb_model"]["stiffness"]
    result = {
        "generated_by": f"{Path(sys.executable).name} benchmarks/ross_reference.py "
                        "(in a venv with: pip install ross-rotordynamics 'plotly<6')",
        "ross_version": rs.__version__,
        "rig_file": "rotordrop/rigs/reference.toml",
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
                                        "frequencies": frequencies(rotor, speed)}
                print(key, [round(row[0], 3) for row in result["cases"][key]["frequencies"]])
    OUTPUT.parent.mkdir(parents=True, exist_ok=True)
    OUTPUT.write_text(json.dumps(result, indent=1) + "\n")
    print(f"wrote {OUTPUT}")


if __name__ == "__main__":
    main()
