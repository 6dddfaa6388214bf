"""One port table, two faces: the native FMUs' modelDescription.xml and their C port
header (``model_ports.h``, ``model_ports.c``) are generated from the port declarations
of the Python faces (``setup()`` in fmus/backup_bearing/fmu.py and fmus/amb/fmu.py).

The model description is the Python FMU's (pythonfmu's ``to_xml`` completed by
``fmus.build.complete_model_description``: units, UnitDefinitions, ModelStructure,
default experiment), with what differs for a compiled FMU: the GUID, the generation
tool, ``needsExecutionTool="false"`` and the ``<SourceFiles>`` list.  The GUID is a hash
of the port table and the C sources, so a changed interface or port is a new GUID and
the binary refuses a model description of another build.
"""
from __future__ import annotations

import hashlib
import math
import re
import uuid
from pathlib import Path
from xml.etree import ElementTree

from fmus.build import complete_model_description, face_class
from fmus.parameter_ranges import parameter_ranges

from .rotor_tables import RotorBuild

C_DIR = Path(__file__).resolve().parent / "c"
FMI_VERSIONS = (2, 3)
FACE_SOURCES = {2: ("fmi2_face.c", "face_common.c"), 3: ("fmi3_face.c", "fmi3_state.c", "face_common.c")}
FACE_HEADERS = {2: ("face_common.h",), 3: ("face_common.h", "fmi3_face.h", "model_events.h")}   # one face per version
COMMON_HEADERS = ("component.h", "model_ports.h")
NATIVE_KINDS = {   # FMU kind: (its C sources, its C headers), besides the common ones
    "backup_bearing": (("bearing_face.c", "bearing_model.c", "bearing_step.c", "ros2.c"),
                       ("bearing_model.h", "ros2.h")),
    "amb": (("amb_face.c", "amb_model.c"), ("amb_model.h",)),
    "rotor": (("rotor_face.c", "rotor_model.c", "rotor_tables.c"), ("rotor_model.h", "rotor_tables.h")),
}
GENERATED = ("model_ports.h", "model_ports.c", "model_events.h", "rotor_tables.h", "rotor_tables.c")   # rotor_tables.py: the reduction
GENERATION_TOOL = "rotordrop fmus/native (C)"
# an FMU kind whose step may end early at an onset (FMI 3.0): (output holding the smallest
# value over the last step, feedthrough output of its value now, location tolerance in its
# unit); the onset is where it falls through zero.  The bearing's: 10 nm, half the
# adaptive master's onset_tolerance (2e-8 m), the penetration it accepts at an onset
ONSET_INDICATORS = {"backup_bearing": ("min_gap", "gap", 1e-8)}
# an output so named holds the next scheduled instant where the FMU's equations jump (the
# AMB's t_fail), NO_TIME_EVENT when none is coming (fmus/amb/fmu.py's convention); the
# FMI 3.0 face returns it from fmi3UpdateDiscreteStates as a time event (nextEventTime).
# A predicted contact onset is no time event (the bearing has no such output): it is a
# state event, located by early return (ONSET_INDICATORS)
TIME_EVENT_OUTPUT = "next_event_time"
NO_TIME_EVENT = 1e300
# s: an instant this close to the current time has been reached (the masters' EVENT_EPSILON,
# orchestrator/masters/base.py), so that a host that lands on it by t + (t_event - t), an
# ulp short, is not sent on a sliver of a step
TIME_EVENT_RESOLUTION = 1e-12
CAUSALITY_CODES = {"parameter": "p", "input": "i", "output": "o"}
CO_SIMULATION = {"needsExecutionTool": "false", "canHandleVariableCommunicationStepSize": "true",
                 "canInterpolateInputs": "false", "canBeInstantiatedOnlyOncePerProcess": "false",
                 "canGetAndSetFMUstate": "true", "canSerializeFMUstate": "true",
                 "canNotUseMemoryManagementFunctions": "true"}


def check_kind(kind: str) -> None:
    if kind not in NATIVE_KINDS:
        raise ValueError(f"no native build of {kind!r}; native kinds: {', '.join(NATIVE_KINDS)}")


def face(kind: str):
    check_kind(kind)
    return face_class(kind)(instance_name="describe")


def check_fmi_version(fmi_version: int) -> None:
    if fmi_version not in FMI_VERSIONS:
        raise ValueError(f"no FMI {fmi_version} face; FMI versions: {', '.join(map(str, FMI_VERSIONS))}")


def sources(kind: str, fmi_version: int = 2) -> list[str]:
    """The .c files of an FMU kind (what <SourceFiles> lists) for its FMI version's face."""
    check_kind(kind)
    check_fmi_version(fmi_version)
    return [*FACE_SOURCES[fmi_version], "model_ports.c", *NATIVE_KINDS[kind][0]]


def handwritten_files(kind: str, fmi_version: int = 2) -> list[str]:
    check_kind(kind)
    c_files, headers = NATIVE_KINDS[kind]
    check_fmi_version(fmi_version)
    every = (*FACE_SOURCES[fmi_version], "model_ports.c", *COMMON_HEADERS, *FACE_HEADERS[fmi_version], *c_files,
             *headers)
    return [n for n in every if n not in GENERATED]


def has_time_events(kind: str) -> bool:
    """Does the kind announce scheduled instants (an output named TIME_EVENT_OUTPUT)?"""
    return any(p.name == TIME_EVENT_OUTPUT and p.causality == "output" for p in face(kind).ports)


def has_event_mode(kind: str) -> bool:
    """FMI 3.0 ``hasEventMode``: a kind with onsets (early return) or time events."""
    return kind in ONSET_INDICATORS or has_time_events(kind)


def might_return_early(kind: str) -> bool:
    """FMI 3.0 ``mightReturnEarlyFromDoStep``: a kind whose step may end at an onset, or at
    its time event when a host steps past it (docs/other_tools.md, "Time events")."""
    return has_event_mode(kind)


def events_header(kind: str) -> str:
    """The FMI 3.0 face's ``model_events.h``: the value reference of the independent
    variable (time, after the ports), the kind's onset indicator (ONSET_INDICATORS) and
    its time-event output (TIME_EVENT_OUTPUT)."""
    indicator = ONSET_INDICATORS.get(kind)
    lines = [f"/* Generated by fmus/native/ports.py for the FMI 3.0 face of {kind}: do not edit. */",
             "#ifndef ROTORDROP_MODEL_EVENTS_H", "#define ROTORDROP_MODEL_EVENTS_H", "",
             "#define VR_TIME N_VARIABLES   /* the independent variable, after the ports */"]
    if indicator is None:
        lines += ["#define ONSET_INDICATOR (-1)   /* no onsets: never returns early */", "#define ONSET_START 0",
                  "#define ONSET_TOLERANCE 0.0"]
    else:
        smallest, now, tolerance = indicator
        lines += [f"#define ONSET_INDICATOR {c_identifier(smallest)}   /* smallest over the last step */",
                  f"#define ONSET_START {c_identifier(now)}   /* its value now (a feedthrough output) */",
                  f"#define ONSET_TOLERANCE {tolerance!r}   /* how far below zero an onset may be located */"]
    if has_time_events(kind):
        lines += [f"#define TIME_EVENT_OUTPUT {c_identifier(TIME_EVENT_OUTPUT)}   /* the next scheduled instant, s */"]
    else:
        lines += ["#define TIME_EVENT_OUTPUT (-1)   /* no scheduled instants: no time events */"]
    lines += [f"#define HAS_EVENT_MODE {int(has_event_mode(kind))}   /* hasEventMode: eventModeUsed allowed */",
              f"#define NO_TIME_EVENT {NO_TIME_EVENT!r}   /* its value when none is coming */",
              f"#define TIME_EVENT_RESOLUTION {TIME_EVENT_RESOLUTION!r}   /* s: this close, an instant is reached */"]
    return "\n".join(lines + ["", "#endif", ""])


def c_identifier(port_name: str) -> str:
    """The value-reference constant of a port: ``force.x`` -> ``VR_force_x``."""
    return "VR_" + re.sub(r"\W", "_", port_name)


def c_string(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def reduction_files(kind: str, rotor_build: RotorBuild | None = None) -> dict[str, str]:
    """The generated tables of the rotor's modal reduction (rotor_tables.py; default the
    reference rig's); none for the other kinds."""
    check_kind(kind)
    return (rotor_build or RotorBuild.of()).files() if kind == "rotor" else {}


def native_guid(kind: str, reduction: dict[str, str] | None = None, fmi_version: int = 2) -> str:
    """A hash of the port table, the hand-written C sources of the FMI version's face
    and ``reduction`` (the rotor's generated tables, reduction_files): the FMI 2.0 GUID,
    the FMI 3.0 instantiation token."""
    digest = hashlib.sha256(kind.encode() if fmi_version == 2 else f"{kind} FMI {fmi_version}".encode())
    for port in face(kind).ports:
        digest.update(repr(port).encode())
    digest.update(repr(sorted((n, r.interval) for n, r in ranges(kind).items())).encode())
    for name in handwritten_files(kind, fmi_version):
        digest.update(name.encode() + (C_DIR / name).read_bytes())
    for name, text in sorted((reduction if reduction is not None else reduction_files(kind)).items()):
        digest.update(name.encode() + text.encode())
    return "{" + str(uuid.UUID(bytes=digest.digest()[:16], version=5)) + "}"


def ranges(kind: str) -> dict:
    """The physical ranges of the kind's parameters (fmus/parameter_ranges.py), each
    checked to name a parameter port."""
    table = parameter_ranges(kind)
    parameters = {p.name for p in face(kind).ports if p.causality == "parameter"}
    unknown = sorted(set(table) - parameters)
    if unknown:
        raise ValueError(f"{kind}: the range table names {', '.join(unknown)}, which are no parameters")
    return table


def c_double(value: float) -> str:
    return {math.inf: "INFINITY", -math.inf: "-INFINITY"}.get(value, repr(float(value)))


def ports_header(kind: str, guid: str) -> str:
    the_face = face(kind)
    names = [p.name for p in the_face.ports]
    identifiers = [c_identifier(n) for n in names]
    if len(set(identifiers)) != len(identifiers):
        raise ValueError(f"{kind}: two port names map to one C identifier: {identifiers}")
    lines = [f"/* Generated by fmus/native/ports.py from the port table of {type(the_face).__name__}: do not edit. */",
             "#ifndef ROTORDROP_MODEL_PORTS_H", "#define ROTORDROP_MODEL_PORTS_H", "",
             f"#define MODEL_IDENTIFIER {c_string(the_face.model_name)}", f"#define MODEL_GUID {c_string(guid)}",
             f"#define N_VARIABLES {len(names)}", "", "enum {   /* value references, as in modelDescription.xml */"]
    for vr, (port, identifier) in enumerate(zip(the_face.ports, identifiers)):
        lines.append(f"    {identifier} = {vr},   /* {port.causality}, {port.unit} */")
    lines += ["};", "",
              "extern const double PORT_START[N_VARIABLES];               /* start values, exact */",
              "extern const char PORT_CAUSALITY[N_VARIABLES];             /* 'p'arameter, 'i'nput, 'o'utput */",
              "extern const unsigned char PORT_FEEDTHROUGH[N_VARIABLES];  /* 1: evaluated from the inputs when read */",
              "extern const char* const PORT_NAME[N_VARIABLES];",
              "/* a parameter's physical range (fmus/parameter_ranges.py): refused at the end of initialisation",
              " * outside [PORT_MIN, PORT_MAX] (inclusive ends, as FMI's min and max); PORT_RANGE[vr] says it",
              " * with the unit, \"\" where no range is set */",
              "extern const double PORT_MIN[N_VARIABLES];", "extern const double PORT_MAX[N_VARIABLES];",
              "extern const char* const PORT_RANGE[N_VARIABLES];", "", "#endif", ""]
    return "\n".join(lines)


def ports_table(kind: str) -> str:
    ports, span = face(kind).ports, ranges(kind)
    rows = lambda values: ",\n".join("    " + v for v in values)   # noqa: E731
    low = [span[p.name].smallest() if p.name in span else -math.inf for p in ports]
    high = [span[p.name].largest() if p.name in span else math.inf for p in ports]
    text = [f"{span[p.name].interval}{'' if p.unit == '1' else ' ' + p.unit}" if p.name in span else "" for p in ports]
    return "\n".join([
        "/* Generated by fmus/native/ports.py from the Python face's port table: do not edit. */",
        "#include <math.h>", "", '#include "model_ports.h"', "",
        "const double PORT_MIN[N_VARIABLES] = {", rows(map(c_double, low)), "};", "",
        "const double PORT_MAX[N_VARIABLES] = {", rows(map(c_double, high)), "};", "",
        "const char* const PORT_RANGE[N_VARIABLES] = {", rows(map(c_string, text)), "};", "",
        "const double PORT_START[N_VARIABLES] = {", rows(repr(float(p.start)) for p in ports), "};", "",
        "const char PORT_CAUSALITY[N_VARIABLES] = {", rows(f"'{CAUSALITY_CODES[p.causality]}'" for p in ports), "};",
        "", "const unsigned char PORT_FEEDTHROUGH[N_VARIABLES] = {", rows("1" if p.depends_on else "0" for p in ports),
        "};", "", "const char* const PORT_NAME[N_VARIABLES] = {", rows(c_string(p.name) for p in ports), "};", ""])


def model_description(kind: str, guid: str) -> bytes:
    """The native FMU's modelDescription.xml: the Python FMU's face, compiled-FMU flags."""
    the_face = face(kind)
    xml = ElementTree.tostring(the_face.to_xml(), encoding="utf-8")
    root = ElementTree.fromstring(complete_model_description(xml, type(the_face)))
    root.set("guid", guid)
    root.set("generationTool", GENERATION_TOOL)
    root.attrib.pop("generationDateAndTime", None)   # the same sources give the same file
    span = ranges(kind)
    for scalar in root.find("ModelVariables"):
        if scalar.get("name") in span:   # FMI's min and max: inclusive, the range's extreme doubles
            limits = span[scalar.get("name")]
            scalar.find("Real").set("min", repr(limits.smallest()))
            if math.isfinite(limits.high):
                scalar.find("Real").set("max", repr(limits.largest()))
    co_simulation = root.find("CoSimulation")
    for key, value in CO_SIMULATION.items():
        co_simulation.set(key, value)
    files = ElementTree.SubElement(co_simulation, "SourceFiles")
    for name in sources(kind):
        ElementTree.SubElement(files, "File", name=name)
    ElementTree.indent(root)
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + ElementTree.tostring(root, encoding="utf-8")


def write_sources(kind: str, folder: Path, guid: str, reduction: dict[str, str] | None = None,
                  fmi_version: int = 2) -> Path:
    """Write a kind's complete C sources (hand-written and generated) for the FMI
    version's face into folder; ``reduction``: the rotor's tables (reduction_files;
    default the reference rig's)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    if fmi_version == 3:
        (folder / "model_events.h").write_text(events_header(kind))
    for name in handwritten_files(kind, fmi_version):
        (folder / name).write_bytes((C_DIR / name).read_bytes())
    for name, text in (reduction if reduction is not None else reduction_files(kind)).items():
        (folder / name).write_text(text)
    (folder / "model_ports.h").write_text(ports_header(kind, guid))
    (folder / "model_ports.c").write_text(ports_table(kind))
    return folder
