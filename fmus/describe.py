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
  defaults below are the reference rig's.  The native C FMUs are the bearing and the
  AMB only; there is no native rotor.
- Physics plugins (docs/effects.md, "Adding physics: plugins") add parameters
  `<term>.<parameter>` to the FMU they are packed into (today: backup_bearing.fmu), with
  the term's unit and its off value as start (e.g. `hertz.k_h`, N/m1.5, start 0, from
  examples/hertz_contact_physics.py); the tables below are the FMUs without plugins.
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
