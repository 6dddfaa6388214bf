"""Build tests/c_fmu/point_mass.c into an FMU (FMI 2.0 co-simulation, linux64): a
native FMU that is not part of the drop system, for the compiled master loop's tests."""
from __future__ import annotations

import subprocess
import zipfile
from pathlib import Path

import fmpy

SOURCE = Path(__file__).resolve().parents[1] / "c_fmu" / "point_mass.c"
IDENTIFIER = "point_mass"
# (name, causality, start) in value-reference order, as the C source's enum
VARIABLES = [("mass", "parameter", 1.0), ("gravity", "parameter", 9.81), ("mode", "parameter", 0.0),
             ("t_fault", "parameter", 1.0),
             ("force_a.x", "input", 0.0), ("force_a.y", "input", 0.0), ("force_b.x", "input", 0.0),
             ("force_b.y", "input", 0.0),
             ("x", "output", None), ("y", "output", None), ("vx", "output", None), ("vy", "output", None),
             ("ax", "output", None), ("ay", "output", None), ("effective_mass", "output", None)]


def model_description() -> str:
    variables = []
    for reference, (name, causality, start) in enumerate(VARIABLES):
        variability = ' variability="fixed"' if causality == "parameter" else ""
        initial = f'<Real start="{start!r}"/>' if start is not None else "<Real/>"
        variables.append(f'<ScalarVariable name="{name}" valueReference="{reference}" causality="{causality}"'
                         f'{variability}>{initial}</ScalarVariable>')
    outputs = "".join(f'<Unknown index="{k + 1}"/>' for k, v in enumerate(VARIABLES) if v[1] == "output")
    return ('<?xml version="1.0" encoding="UTF-8"?>\n'
            '<fmiModelDescription fmiVersion="2.0" modelName="point_mass" guid="{point-mass-test}" '
            'generationTool="rotordrop tests (C)" numberOfEventIndicators="0">'
            f'<CoSimulation modelIdentifier="{IDENTIFIER}" canHandleVariableCommunicationStepSize="true" '
            'canGetAndSetFMUstate="true"/>'
            f'<ModelVariables>{"".join(variables)}</ModelVariables>'
            f'<ModelStructure><Outputs>{outputs}</Outputs></ModelStructure></fmiModelDescription>\n')


def build_point_mass_fmu(folder: Path) -> Path:
    library = folder / f"{IDENTIFIER}.so"
    headers = Path(fmpy.__file__).resolve().parent / "c-code"
    subprocess.run(["gcc", "-shared", "-fPIC", "-O2", "-std=c99", f"-I{headers}", str(SOURCE), "-o", str(library),
                    "-lm"], check=True, capture_output=True)
    path = folder / "point_mass.fmu"
    with zipfile.ZipFile(path, "w") as fmu:
        fmu.writestr("modelDescription.xml", model_description())
        fmu.write(library, f"binaries/linux64/{IDENTIFIER}.so")
    return path
