"""Print the FMUs' ports as markdown tables (the source of docs/ports.md):

    python -m fmus.describe > docs/ports.md
"""
from __future__ import annotations

from fmus.build import FMU_SOURCES, face_class

INTRO = """# FMU ports

Generated from the FMI faces by `python -m fmus.describe` (a test checks that this file
is current).  All variables are FMI 2.0 Reals.  Parameters are `fixed` and start at the
reference rig's values; inputs and outputs are `continuous`.

Conventions shared by the three FMUs:
- SI units, the rig's frames: x horizontal, y up (gravity along -y), spin positive
  counter-clockwise about +z.
- Inputs are the values at the start of the communication step.  Force outputs named
  `force.*` are the **mean over the last step** (impulse / step), so a host that holds
  them over the next step transfers the exact impulse; `force_now.*` are instantaneous.
- `journal.ax/ay` and `journal.effective_mass` (bearing), `rotor.ax/ay` (AMB) refine the
  FMU's prediction of its inputs inside a step; left at 0 the prediction is linear.
  `predicted.*` outputs report where that prediction ended, for a master's error estimate.
- An output named `gap` is a contact indicator (m, negative in contact); one named
  `next_event_time` is an instant where the FMU's equations jump (a step should end there).
- Outputs marked *feedthrough* depend directly on the listed inputs (ModelStructure).
- The rotor's geometry (shaft sections with their materials, rigid disks with their
  offsets) is no parameter: the rotor FMU carries it as `resources/rotor_geometry.json`,
  written when it is built (`rotordrop build-fmus --rig RIG`; docs/rigs.md).  The
  defaults below are the reference rig's.
- Physics plugins (docs/effects.md, "Adding physics: plugins") add parameters
  `<term>.<parameter>` to the FMU they are packed into (today: backup_bearing.fmu), with
  the term's unit and its off value as start (e.g. `hertz.k_h`, N/m1.5, start 0, from
  examples/hertz_contact_physics.py); the tables below are the FMUs without plugins.
- The Python FMUs refuse a parameter outside its physical range (`fmus/ranges.py`: e.g.
  a mass, a stiffness in series, the clearance > 0; a damping >= 0; the friction
  coefficient in [0, 1]) at initialisation: an FMI error naming it, then NaN outputs and
  every step discarded (docs/decisions.md, "Never silently wrong").

## FMI 2.0 and FMI 3.0

The Python FMUs (pythonfmu) are FMI 2.0.  The native C FMUs (fmus/native) are built
from one C core with one face per FMI version: `rotordrop build-fmus --native` (or
`--fmi 2`) writes FMI 2.0 co-simulation FMUs, `--native --fmi 3` FMI 3.0 co-simulation
FMUs.  Both model descriptions are generated from the port table below:

| | FMI 2.0 | FMI 3.0 |
|---|---|---|
| a port | `<ScalarVariable>` with `<Real>` | `<Float64>`, same name, value reference, causality, variability, unit, start, description |
| time | (implicit) | `time`, causality `independent`, value reference = the number of ports |
| output dependencies | by variable index | by value reference (the same ports) |
| identity | `guid` | `instantiationToken` (another hash: each binary refuses the other's) |
| binaries | `linux64`, `win64` | `x86_64-linux`, `x86_64-windows` |
| sources | `<SourceFiles>` in the model description | `sources/buildDescription.xml` |
| FMU state | `canGetAndSetFMUstate`, `canSerializeFMUstate` | `canGetAndSetFMUState`, `canSerializeFMUState` |

The FMI 3.0 bearing also declares `hasEventMode`, `mightReturnEarlyFromDoStep`,
`canReturnEarlyAfterIntermediateUpdate` and `providesIntermediateUpdate`: it can end a
step at a contact onset.  Its onset indicator is `min_gap` (the smallest gap over the
step), starting from `gap` (the gap now).  When the host allowed early return at
`fmi3InstantiateCoSimulation` and a step takes the gap from open to more than 10 nm of
penetration, the bearing re-takes the step from its start, shorter, until it ends 5 to
10 nm past the onset, and returns there (`earlyReturn`, `lastSuccessfulTime`).  A host
that gave an intermediate-update callback is asked first, at the onset instant, and the
step ends early only if it requests it; without a callback the bearing returns early on
its own.  With `eventModeUsed`, the early return sets `eventHandlingNeeded`: the
components have no discrete states, so `fmi3UpdateDiscreteStates` changes nothing and
the host goes on with `fmi3EnterStepMode`.  Without early return allowed (and for FMI 2.0
hosts) every step ends where it was asked to, and both versions compute the same values
to the bit.  The AMB's `next_event_time` output is in both versions: an FMI 2.0 host (or
any host) ends a step at t_fail by it.
"""


def port_tables(kind: str) -> str:
    face = face_class(kind)(instance_name="describe")
    lines = [f"## {kind}.fmu — `{face.model_name}`", "", type(face).description, ""]
    for causality, title in (("parameter", "Parameters"), ("input", "Inputs"), ("output", "Outputs")):
        ports = [p for p in face.ports if p.causality == causality]
        lines += [f"### {title}", "", "| name | unit | " + ("start | " if causality != "output" else "")
                  + "description |", "|---|---|" + ("---|" if causality != "output" else "") + "---|"]
        for p in ports:
            text = p.description + (f" *(feedthrough: {', '.join(p.depends_on)})*" if p.depends_on else "")
            start = f"{p.start:g} | " if causality != "output" else ""
            lines.append(f"| `{p.name}` | {p.unit} | {start}{text} |")
        lines.append("")
    return "\n".join(lines)


def ports_markdown() -> str:
    return INTRO + "\n" + "\n".join(port_tables(kind) for kind in FMU_SOURCES)


if __name__ == "__main__":
    print(ports_markdown(), end="")
