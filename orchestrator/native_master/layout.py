"""One table, two faces: the structures, enumerations and constants that the compiled
master loop (master_loop.c) and its ctypes face (loop.py) share.

``header()`` writes them as the C header ``master_layout.h``, generated when the loop
is built (build.py; its text is part of the build's cache key); ``ctypes_structures()``
and the ``IntEnum`` classes below are the same table for Python.  Neither face restates
the other: a field added here is in both, in the same place.  The step-control
constants come from ``orchestrator.masters.step_control`` (the Python adaptive master's
own table), ``EVENT_EPSILON`` from ``orchestrator.masters.base`` and ``EVENT_ITERATIONS``
from ``orchestrator.fmi3``.
"""
from __future__ import annotations

import ctypes
from dataclasses import dataclass
from enum import IntEnum

from ..fmi3 import EVENT_ITERATIONS
from ..masters.base import EVENT_EPSILON
from ..masters.step_control import STEP_CONSTANTS

HEADER_NAME = "master_layout.h"


@dataclass(frozen=True)
class Field:
    c_type: str        # as declared in C: "int", "double", "long", "const char *", a struct name, a pointer
    name: str
    comment: str = ""


@dataclass(frozen=True)
class Struct:
    name: str
    comment: str
    fields: tuple[Field, ...]


@dataclass(frozen=True)
class Enum:
    name: str          # the Python IntEnum's name (C's enum is anonymous)
    comment: str
    members: tuple[tuple[str, int], ...]


@dataclass(frozen=True)
class FmiCall:
    """One FMI function the loop calls an instance through: its ``CALL_`` number, the
    Unit field holding its pointer, its FMI 2.0 and 3.0 names, and the method of the
    Python instance (orchestrator.fmi, fmi3) that calls it (None: the function's name)."""
    enum: str
    unit_field: str
    fmi2: str
    fmi3: str
    method: str | None = None


def _fields(c_type: str, *names: str, comment: str = "") -> tuple[Field, ...]:
    return tuple(Field(c_type, name, comment) for name in names)


ENUMS = (
    Enum("MasterKind", "the built-in masters the loop ports", (("JACOBI", 0), ("GAUSS_SEIDEL", 1), ("ADAPTIVE", 2))),
    Enum("RunStatus", "what master_run returns", (("RUN_DONE", 0), ("RUN_CHUNK", 1), ("RUN_NEED_GRID", 2),
                                                  ("RUN_FAILED", -1))),
    Enum("FailureCode", "Failure.code", (("FAIL_NONE", 0), ("FAIL_CALL", 1), ("FAIL_DISCARD", 2),
                                         ("FAIL_NOT_FINITE", 3), ("FAIL_STEP_TOO_SMALL", 4), ("FAIL_REJECTIONS", 5),
                                         ("FAIL_LOAD", 6), ("FAIL_MEMORY", 7), ("FAIL_TERMINATE", 8),
                                         ("FAIL_EVENT_ITERATION", 9))),
)

FMI_CALLS = (   # in the order of their CALL_ numbers
    FmiCall("CALL_DO_STEP", "do_step", "fmi2DoStep", "fmi3DoStep"),
    FmiCall("CALL_GET_REAL", "get_real", "fmi2GetReal", "fmi3GetFloat64"),
    FmiCall("CALL_SET_REAL", "set_real", "fmi2SetReal", "fmi3SetFloat64"),
    FmiCall("CALL_GET_STATE", "get_state", "fmi2GetFMUstate", "fmi3GetFMUState", "getFMUState"),
    FmiCall("CALL_SET_STATE", "set_state", "fmi2SetFMUstate", "fmi3SetFMUState", "setFMUState"),
    FmiCall("CALL_FREE_STATE", "free_state", "fmi2FreeFMUstate", "fmi3FreeFMUState", "freeFMUState"),
    # FMI 3.0 event mode only (no FMI 2.0 co-simulation counterpart: "")
    FmiCall("CALL_ENTER_EVENT_MODE", "enter_event_mode", "", "fmi3EnterEventMode", "enterEventMode"),
    FmiCall("CALL_UPDATE_DISCRETE_STATES", "update_discrete_states", "", "fmi3UpdateDiscreteStates",
            "updateDiscreteStates"),
    FmiCall("CALL_ENTER_STEP_MODE", "enter_step_mode", "", "fmi3EnterStepMode", "enterStepMode"),
)

STRUCTS = (
    Struct("Group", "a list of value references and its buffer (a Python ValueGroup)", (
        Field("int", "size"), Field("const fmi2ValueReference *", "references"), Field("double *", "values"))),
    Struct("Unit", "one FMU instance", (
        Field("const char *", "library_path", "the FMU's shared library"),
        Field("void *", "component", "its fmi2Component or fmi3Instance (instantiated by the host)"),
        Field("int", "fmi_version", "2 or 3: which functions the library is called through"),
        Field("int", "returned_early", "FMI 3.0: the last step ended early, at time"),
        Field("int", "event_mode", "FMI 3.0: instantiated with eventModeUsed (Fmi3Instance.uses_event_mode)"),
        *_fields("double", "next_event_time", "saved_next_event_time",
                 comment="s, FMI 3.0: its nextEventTime (inf: none), and at the saved state"),
        Field("double", "time", "s, the instance's time as the Python FmuInstance keeps it"),
        Field("int", "pieced", "stepped in pieces ending on the output instants (dense output)"),
        Field("int", "probe_offset", "where its probes start in a recorded row"),
        *_fields("Group", "inputs", "outputs", "probes", "predicted", "gap", "event"),
        Field("const long *", "predicted_index", "indices into inputs of the predicted inputs"),
        # set by master_load: the version's functions, called through master_loop.c's
        # wrappers, which give both versions one signature
        Field("void *", "library"),
        *_fields("void *", *(call.unit_field for call in FMI_CALLS), comment="FMI_FUNCTIONS[version - 2][CALL_...]"),
        Field("void *", "saved", "fmi2FMUstate or fmi3FMUState"),
        Field("double *", "saved_inputs"),
        Field("double", "fmi_seconds", "s spent in this FMU's FMI calls (with Master.timing)"))),
    Struct("Route", "values[target_index[i]] of target = outputs[source_index[i]] of source", (
        *_fields("int", "source", "target", "size"), *_fields("const long *", "source_index", "target_index"))),
    Struct("Failure", "why master_run returned RUN_FAILED", (
        *_fields("int", "code", "unit", "call", "status", "index"), *_fields("double", "t", "h", "time"))),
    Struct("Master", "the loop's whole state: the master's options, its units, what a chunk records", (
        *_fields("int", "kind", "n_units", "n_order", "n_routes"),
        Field("Unit *", "units"),
        Field("const int *", "order", "Gauss-Seidel / adaptive stepping order"),
        Field("Route *", "routes"),
        *_fields("double", "t", "t_end", "step_size"),
        *_fields("double", "tolerance", "onset_tolerance", "min_step", "max_step", comment="StepControl"),
        Field("int", "max_rejections", "StepControl"),
        Field("int", "sweep", "adaptive: some FMU may return early (AdaptiveMaster._returning_early)"),
        Field("double", "output_interval", "s; 0: no dense output"),
        Field("int", "timing", "measure the time spent inside the FMUs (Unit.fmi_seconds)"),
        Field("const double *", "grid", "Jacobi's exact grid: grid[j] = t_anchor + (grid_base + j) h, "
                                        "correctly rounded by the host"),
        *_fields("long", "grid_base", "grid_size", "steps_from_anchor"),
        Field("int", "anchor_moved", "the grid restarts at anchor (the host recomputes it)"),
        Field("double", "anchor"),
        *_fields("long", "accepted", "rejected", "rejected_at_onset", "fmu_steps", "early_returns",
                 comment="statistics"),
        *_fields("double", "smallest_step", "largest_step", comment="statistics"),
        # what a chunk records: rows of the probes after each accepted step, and dense points
        *_fields("int", "row_width", "dense_width"),
        *_fields("long", "rows_capacity", "n_rows", "dense_capacity", "n_dense", "n_pending"),
        *_fields("double *", "row_times", "rows", "dense_times", "dense_values"),
        Field("int *", "dense_units"),
        Field("Failure", "failure"))),
)

MasterKind, RunStatus, FailureCode = (IntEnum(e.name, dict(e.members)) for e in ENUMS)
FmiCallNumber = IntEnum("FmiCallNumber", {call.enum: number for number, call in enumerate(FMI_CALLS)})

_SCALARS = {"int": ctypes.c_int, "long": ctypes.c_long, "double": ctypes.c_double, "const char *": ctypes.c_char_p}


def _c_double(value: float) -> str:
    text = repr(float(value))   # "0.9", "2.0", "1e-12": C parses it back to the same double
    return f"({text})" if value < 0 else text


def header() -> str:
    """The text of master_layout.h."""
    lines = ["/* Generated by orchestrator/native_master/layout.py (orchestrator/masters/step_control.py,",
             " * orchestrator/masters/base.py): do not edit. */",
             "#ifndef ORCHESTRATOR_MASTER_LAYOUT_H", "#define ORCHESTRATOR_MASTER_LAYOUT_H", "",
             '#include "fmi2Functions.h"', "",
             f"#define EVENT_EPSILON {_c_double(EVENT_EPSILON)}   /* s, orchestrator.masters.base */",
             f"#define EVENT_ITERATIONS {EVENT_ITERATIONS}   /* fmi3UpdateDiscreteStates calls at one instant, "
             "orchestrator.fmi3 */"]
    lines += [f"#define {name} {_c_double(value)}   /* {why} */" for name, value, why in STEP_CONSTANTS.c_macros()]
    for enum in ENUMS:
        members = ", ".join(f"{name} = {value}" for name, value in enum.members)
        lines += ["", f"enum {{ {members} }};   /* {enum.name}: {enum.comment} */"]
    calls = ", ".join(f"{call.enum} = {number}" for number, call in enumerate(FMI_CALLS))
    lines += ["", f"enum {{ {calls} }};   /* FmiCallNumber: Failure.call */",
              "", "/* the functions of each FMI version (2, 3), by CALL_ number */",
              f"static const char *const FMI_FUNCTIONS[2][{len(FMI_CALLS)}] = {{",
              "    {" + ", ".join(f'"{call.fmi2}"' for call in FMI_CALLS) + "},",
              "    {" + ", ".join(f'"{call.fmi3}"' for call in FMI_CALLS) + "}};"]
    for struct in STRUCTS:
        lines += ["", f"typedef struct {{   /* {struct.comment} */"]
        said = ""
        for f in struct.fields:
            pointer = f.c_type.endswith("*")
            declaration = f"{f.c_type}{f.name}" if pointer else f"{f.c_type} {f.name}"
            new_comment = f.comment and f.comment != said   # a group's comment once, on its first field
            lines.append(f"    {declaration};" + (f"   /* {f.comment} */" if new_comment else ""))
            said = f.comment
        lines.append(f"}} {struct.name};")
    return "\n".join(lines + ["", "#endif", ""])


def ctypes_structures() -> dict[str, type[ctypes.Structure]]:
    """{name: ctypes.Structure} of every struct of the table, laid out as C lays it out."""
    made: dict[str, type[ctypes.Structure]] = {}
    for struct in STRUCTS:
        fields = []
        for f in struct.fields:
            if f.c_type in made:
                kind = made[f.c_type]
            elif f.c_type in _SCALARS:
                kind = _SCALARS[f.c_type]
            elif f.c_type.endswith("*"):
                kind = ctypes.c_void_p
            else:
                raise ValueError(f"{struct.name}.{f.name}: no ctypes type for C type {f.c_type!r}")
            fields.append((f.name, kind))
        made[struct.name] = type(struct.name, (ctypes.Structure,), {"_fields_": fields, "__doc__": struct.comment})
    return made


def python_calls(fmi_version: int) -> list[tuple[str, str]]:
    """By CALL_ number: (the method the Python master goes through, the FMI function)."""
    names = [call.fmi2 if fmi_version == 2 else call.fmi3 for call in FMI_CALLS]
    return [(call.method or name, name) for call, name in zip(FMI_CALLS, names)]
