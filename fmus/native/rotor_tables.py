"""The native rotor's reduced model, generated as C tables (``rotor_tables.h``/``.c``).

C has no symmetric eigensolver without LAPACK, so the modal reduction stays in Python:
``fmus.rotor.model.RotorModel`` builds the FE model and its basis, and this module
writes the resulting reduced matrices as exact C literals (``repr`` of each double), for
both variants of ``rotor_flexibility`` (index 0 the rigid rotor, 1 the flexible one).
The native rotor then integrates the linear modal system (fmus/native/c/rotor_model.c).

What the reduction depends on is fixed per build (``STRUCTURAL_PARAMETERS``: the
geometry, the mesh, the mode cutoff and the stations): the tables record those values
and the FMU refuses, at initialisation, a parameter set to another value.  Everything
else stays a parameter: the damping (the reduced damping is beta times a table), gravity
(the loads are tables per unit g), the spin, the AMB support stiffness of the initial
equilibrium (solved in C), unbalance, side load, windage.
"""
from __future__ import annotations

import hashlib
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from fmus.rotor.geometry import REFERENCE_GEOMETRY, RotorGeometry
from fmus.rotor.parameters import RotorParameters

if TYPE_CHECKING:   # annotations only: importing the model costs scipy.linalg
    from fmus.rotor.model import RotorModel

# FMU parameter: RotorParameters field (and index into a tuple field)
STRUCTURAL_PARAMETERS = {
    "max_element_length": ("max_element_length", None), "mode_cutoff": ("mode_cutoff", None),
    "load_z": ("load_z", None),
    "bearing_A.z": ("bearing_z", 0), "bearing_B.z": ("bearing_z", 1),
    "amb_A.z": ("amb_z", 0), "amb_B.z": ("amb_z", 1),
    "sensor_A.z": ("sensor_z", 0), "sensor_B.z": ("sensor_z", 1)}
# one table of each variant (RotorModel.reduced_system's keys): (C name, what it is); row-major
VARIANT_TABLES = (
    ("stiffness_term", "n x n: -M_r^-1 K_r, 1/s^2"),
    ("damping_per_beta", "n x n: -M_r^-1 K_r for C_r = beta K_r (zero for the rigid rotor), 1/s^2"),
    ("gyroscopic_term", "n x n: -M_r^-1 G_r, per rad/s of spin"),
    ("gravity_per_g", "n: M_r^-1 B^T f_gravity per m/s^2 of g"),
    ("input_term", "n x 8: M_r^-1 B^T at the station force rows (bearing A, B, AMB A, B; x, y)"),
    ("load_term", "n x 2: M_r^-1 B^T at the load node (x, y)"),
    ("station_shapes", "8 x n: station displacement per modal coordinate"),
    ("sensor_shapes", "4 x n: sensor-plane displacement per modal coordinate (A x, y, B x, y)"),
    ("inverse_mass", "n x n: M_r^-1 (the initial equilibrium)"),
    ("mass_reduced", "n x n: B^T M B (kinetic energy)"),
    ("stiffness_reduced", "n x n: B^T K B (strain energy)"),
    ("gravity_modal_per_g", "n: B^T f_gravity per m/s^2 of g (gravitational energy)"),
    ("effective_mass", "8: 1 / instantaneous compliance at each station row, kg"))
# the nonzero entries of stiffness_term (diagonal in modal coordinates, zero on the
# rigid-body modes) by their columns, row by row, and those of the rate matrix
# D + Omega G (dense for the flexible rotor's modes; the rigid rotor's couples each
# plane with the other only) by runs of adjacent rows, column by column: the C
# derivative skips the exact zeros, which changes no sum, and accumulates by columns,
# which keeps each element's sum in the row loop's order without its chain of
# dependent additions (docs/rotor.md, "The derivative by columns")
PATTERN_TABLES = (
    ("stiffness_start", "n + 1: row i's entries are stiffness_column[start[i] .. start[i + 1])"),
    ("stiffness_column", "the column of each nonzero entry of stiffness_term"),
    ("rate_start", "n + 1: column j's runs are rate_first/rate_length[start[j] .. start[j + 1])"),
    ("rate_first", "the first row of each run of entries nonzero in damping_per_beta or gyroscopic_term"),
    ("rate_length", "the number of rows of each run"))


def nonzero_columns(matrix: np.ndarray, name: str) -> dict[str, list[int]]:
    """Row starts and columns of the nonzeros of a (n x n) matrix, as the tables
    ``{name}_start`` and ``{name}_column``."""
    start, columns = [0], []
    for row in np.asarray(matrix, dtype=float):
        columns += [int(j) for j in np.flatnonzero(row != 0.0)]
        start.append(len(columns))
    return {f"{name}_start": start, f"{name}_column": columns}


def nonzero_runs(matrix: np.ndarray, name: str) -> dict[str, list[int]]:
    """Row starts, first columns and lengths of the runs of adjacent nonzeros in each
    row of a (n x n) matrix, as the tables ``{name}_start``, ``{name}_first``,
    ``{name}_length`` (of its transpose: the runs of rows in each column)."""
    start, first, length = [0], [], []
    for row in np.asarray(matrix, dtype=float):
        for column in np.flatnonzero(row != 0.0):
            if first and len(first) > start[-1] and first[-1] + length[-1] == column:
                length[-1] += 1
            else:
                first.append(int(column))
                length.append(1)
        start.append(len(first))
    return {f"{name}_start": start, f"{name}_first": first, f"{name}_length": length}


def patterns(arrays: dict[str, np.ndarray]) -> dict[str, list[int]]:
    """PATTERN_TABLES of a variant's reduced system (RotorModel.reduced_system)."""
    rate = (np.asarray(arrays["damping_per_beta"]) != 0.0) | (np.asarray(arrays["gyroscopic_term"]) != 0.0)
    return {**nonzero_columns(arrays["stiffness_term"], "stiffness"), **nonzero_runs(rate.T, "rate")}


def _int_literal(values: list[int]) -> str:
    return "{" + ", ".join(str(v) for v in (values or [0])) + "}"   # C has no empty initialiser


def structural_values(parameters: dict | None = None) -> dict[str, float]:
    """The structural FMU parameters' values: those in ``parameters`` (rotor FMU
    parameters, any subset), the rest at RotorParameters' defaults."""
    defaults = RotorParameters()
    values = {}
    for port, (field, index) in STRUCTURAL_PARAMETERS.items():
        default = getattr(defaults, field)
        values[port] = float((parameters or {}).get(port, default if index is None else default[index]))
    return values


def structure_digest(geometry: RotorGeometry | None, parameters: dict | None = None) -> str:
    """A short digest of what a native rotor build depends on (its cache key)."""
    geometry = geometry or REFERENCE_GEOMETRY
    text = geometry.digest() + repr(sorted(structural_values(parameters).items()))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def reduced_models(geometry: RotorGeometry | None, parameters: dict | None = None) -> list[RotorModel]:
    """The rigid and the flexible RotorModel of the build (index 0 rigid, 1 flexible)."""
    geometry = geometry or REFERENCE_GEOMETRY
    base = RotorParameters(sections=geometry.sections, disks=geometry.disks)
    values = structural_values(parameters)
    tuples: dict[str, list] = {}
    scalars = {}
    for port, (field, index) in STRUCTURAL_PARAMETERS.items():
        if index is None:
            scalars[field] = values[port]
        else:
            tuples.setdefault(field, list(getattr(base, field)))[index] = values[port]
    base = replace(base, **scalars, **{k: tuple(v) for k, v in tuples.items()})
    from fmus.rotor.model import RotorModel   # the FE model and scipy.linalg: only when a build reduces it
    return [RotorModel(replace(base, flexible=flexible)) for flexible in (False, True)]


def _literal(array: np.ndarray) -> str:
    values = [repr(float(v)) for v in np.asarray(array, dtype=float).ravel()]
    lines = [", ".join(values[k:k + 4]) for k in range(0, len(values), 4)]
    return "{\n    " + ",\n    ".join(lines) + "}"


def tables_header(models: list[RotorModel]) -> str:
    sizes = [m.n_coordinates for m in models]
    return "\n".join([
        "/* Generated by fmus/native/rotor_tables.py (the modal reduction of fmus/rotor/model.py): do not edit. */",
        "#ifndef ROTORDROP_ROTOR_TABLES_H", "#define ROTORDROP_ROTOR_TABLES_H", "",
        f"#define ROTOR_N_MAX {max(sizes)}   /* modal coordinates of the larger variant */",
        f"#define ROTOR_N_STRUCTURAL {len(STRUCTURAL_PARAMETERS)}", "",
        "typedef struct {", "    int n;   /* modal coordinates */",
        *[f"    const double* {name};   /* {text} */" for name, text in VARIANT_TABLES],
        *[f"    const int* {name};   /* {text} */" for name, text in PATTERN_TABLES],
        "} RotorTables;", "",
        "extern const RotorTables ROTOR_VARIANTS[2];   /* 0: rigid rotor, 1: flexible rotor */",
        "extern const double ROTOR_POLAR_INERTIA;   /* J_p, kg m^2 */",
        "extern const double ROTOR_SUPPORT_LIFT_PER_G[4];   /* static AMB lift (Fx_A, Fy_A, Fx_B, Fy_B) per m/s^2, N */",
        "extern const char* const ROTOR_STRUCTURAL_NAME[ROTOR_N_STRUCTURAL];   /* FMU parameters fixed by the build */",
        "extern const double ROTOR_STRUCTURAL_VALUE[ROTOR_N_STRUCTURAL];", "", "#endif", ""])


def tables_source(models: list[RotorModel], parameters: dict | None = None) -> str:
    lines = ["/* Generated by fmus/native/rotor_tables.py (the modal reduction of fmus/rotor/model.py): do not edit. */",
             '#include "rotor_tables.h"', ""]
    for variant, model in zip(("rigid", "flexible"), models):
        arrays = model.reduced_system()
        lines += [f"static const double {variant}_{name}[] = {_literal(arrays[name])};" for name, _ in VARIANT_TABLES]
        pattern = patterns(arrays)
        lines += [f"static const int {variant}_{name}[] = {_int_literal(pattern[name])};" for name, _ in PATTERN_TABLES]
    lines.append("")
    lines.append("const RotorTables ROTOR_VARIANTS[2] = {")
    for variant, model in zip(("rigid", "flexible"), models):
        members = ", ".join(f"{variant}_{name}" for name, _ in (*VARIANT_TABLES, *PATTERN_TABLES))
        lines.append(f"    {{{model.n_coordinates}, {members}}},")
    lines.append("};")
    values = structural_values(parameters)
    flexible = models[1]
    lift_per_g = flexible.support_lift() / flexible.params.gravity   # the lift is linear in g
    lines += ["", f"const double ROTOR_POLAR_INERTIA = {float(flexible.fe.polar_inertia)!r};",
              f"const double ROTOR_SUPPORT_LIFT_PER_G[4] = {_literal(lift_per_g)};",
              "const char* const ROTOR_STRUCTURAL_NAME[ROTOR_N_STRUCTURAL] = {"
              + ", ".join(f'"{name}"' for name in values) + "};",
              f"const double ROTOR_STRUCTURAL_VALUE[ROTOR_N_STRUCTURAL] = {_literal(list(values.values()))};", ""]
    return "\n".join(lines)


@dataclass(frozen=True)
class RotorBuild:
    """What a native rotor is reduced for: a geometry (default the reference rig's) and
    the structural FMU parameters (``STRUCTURAL_PARAMETERS``; any subset, the rest at
    their defaults)."""
    geometry: RotorGeometry | None = None
    parameters: tuple = ()   # ((FMU parameter, value), ...): hashable

    @classmethod
    def of(cls, geometry: RotorGeometry | None = None, parameters: dict | None = None) -> "RotorBuild":
        values = structural_values(parameters)
        return cls(geometry or REFERENCE_GEOMETRY, tuple(sorted(values.items())))

    def digest(self) -> str:
        return structure_digest(self.geometry, dict(self.parameters))

    def files(self) -> dict[str, str]:
        """The generated C files: {name: text}."""
        models = reduced_models(self.geometry, dict(self.parameters))
        return {"rotor_tables.h": tables_header(models), "rotor_tables.c": tables_source(models, dict(self.parameters))}
