"""Print the FMUs' ports as markdown tables (the source of docs/ports.md):

    python -m fmus.describe > docs/ports.md
"""
from __future__ import annotations

from fmus.build import FMU_SOURCES, face_class
from fmus.parameter_ranges import parameter_ranges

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
- A parameter's *range* is its physical range (`fmus/parameter_ranges.py`, one table):
  `(0, inf)` strictly positive, `[0, inf)` non-negative, `[0, inf]` +inf allowed (a
  failure that never comes), `any` any number.  The native FMUs (FMI 2.0 and 3.0) carry
  it in their model description as `min`/`max` (inclusive, so `(0, inf)` is
  `min="5e-324"`, the smallest positive double) and refuse a value outside it at
  `fmi2ExitInitializationMode`/`fmi3ExitInitializationMode` with `fmi2Error`/`fmi3Error`,
  logging one line: `initialisation failed: clearance = -0.001 is outside its physical
  range (0, inf) m`.  Every parameter must also be a finite number (`t_fail` may be +inf).
  The table imports nothing, so the Python faces (fmus/*/fmu.py) can check against it too.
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

The FMI 3.0 AMB also declares `hasEventMode` and announces its failure instant as a time
event: in event mode (after initialisation, and whenever the host enters it)
`fmi3UpdateDiscreteStates` returns `nextEventTimeDefined = true` and `nextEventTime =
t_fail` while the failure is ahead, and `nextEventTimeDefined = false` from t_fail on
(an instant within 1e-12 s of the current time counts as reached, as for the masters).
A host in event mode clips its step to `nextEventTime`, lands on t_fail with no rollback
and enters event mode there; the values are those of the FMI 2.0 twin stepped onto
t_fail by `next_event_time`, to the bit.  A host may also step on its own grid and leave
the instant to the FMU, as fmpy's and Reference-FMUs' `fmusim` FMI 3.0 co-simulation
loops do (they read no `nextEventTime`): so the AMB declares `mightReturnEarlyFromDoStep`
(with `canReturnEarlyAfterIntermediateUpdate`, `providesIntermediateUpdate`) too, and a
step that would pass t_fail ends on it (`earlyReturn`, `lastSuccessfulTime = t_fail`)
when the host allowed early return (and its intermediate-update callback, if it gave
one, requests it at t_fail; declined, the step is taken whole, as asked).  In event mode
a step that reaches t_fail (ends on it, early or as asked, or passes it) sets
`eventHandlingNeeded`, the event encountered at `lastSuccessfulTime` (FMI 3.0,
`fmi3DoStep`).  The AMB's physics may not straddle t_fail (its step-mean force jumps
there), so a host that neither lands on t_fail nor allows early return gets the FMI 2.0
AMB's answer to the same step.  A contact onset is no time event: it is a state
event, found in the step (early return, above), so the bearing announces none; nor does
the rotor, which splits its own step at t_fail (its drive lets go there) and needs no
host at that instant: it has no event mode, and refuses `eventModeUsed` at
instantiation, as FMI 3.0 requires.  No FMU has discrete states, so none declares
`providesEvaluateDiscreteStates`.
"""


def port_tables(kind: str) -> str:
    face = face_class(kind)(instance_name="describe")
    span = parameter_ranges(kind)
    lines = [f"## {kind}.fmu — `{face.model_name}`", "", type(face).description, ""]
    for causality, title in (("parameter", "Parameters"), ("input", "Inputs"), ("output", "Outputs")):
        ports = [p for p in face.ports if p.causality == causality]
        extra = {"parameter": ("start", "range"), "input": ("start",), "output": ()}[causality]
        lines += [f"### {title}", "", "| name | unit | " + "".join(f"{e} | " for e in extra) + "description |",
                  "|---|---|" + "---|" * len(extra) + "---|"]
        for p in ports:
            text = p.description + (f" *(feedthrough: {', '.join(p.depends_on)})*" if p.depends_on else "")
            start = f"{p.start:g} | " if causality != "output" else ""
            if causality == "parameter":
                start += f"{span[p.name].interval if p.name in span else 'any'} | "
            lines.append(f"| `{p.name}` | {p.unit} | {start}{text} |")
        lines.append("")
    return "\n".join(lines)


def ports_markdown() -> str:
    return INTRO + "\n" + "\n".join(port_tables(kind) for kind in FMU_SOURCES)


if __name__ == "__main__":
    print(ports_markdown(), end="")
