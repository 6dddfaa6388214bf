"""rotordrop build-fmus --out DIR [--rig RIG]: write rotor.fmu (carrying the rig's shaft
sections and disks, docs/rigs.md), backup_bearing.fmu, amb.fmu and the system's SSP
(drop.ssp) into DIR.  With --native all three are compiled C (fmus/native), for hosts
without Python; the native rotor's modal reduction is the rig's (its geometry, mesh and
stations).  With --plugin, the physics files of the effects the plugin files register are
packed into the FMUs their terms act on (docs/effects.md); the native bearing cannot run
them, so --native refuses bearing terms, and with rotor terms the rotor is the Python
rotor.fmu carrying them.  --fmi 3 (with --native) writes the native FMUs as FMI 3.0
co-simulation FMUs from the same C core (default --fmi 2, FMI 2.0)."""
from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from fmus.build import build_fmus, plugins_for
from fmus.native.build import NativeBuildError, build_system_fmus
from fmus.native.rotor_tables import RotorBuild
from orchestrator.ssp import write_ssp

from ..effects import CATALOG
from ..errors import InputError
from ..model_file import ModelSpec
from ..rig import Scenario, load_rig
from ..simulation.assembly import component_parameters, drop_system
from .common import add_plugin_option, load_plugins


def add_parser(sub):
    p = sub.add_parser("build-fmus", help="build the three FMUs and the SSP of the drop system")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--rig", default="reference",
                   help="rig (name or TOML file) whose geometry the rotor FMU carries and whose values the SSP's parameters take")
    p.add_argument("--native", action="store_true",
                   help="compiled C rotor.fmu, backup_bearing.fmu and amb.fmu (no Python needed to run them)")
    p.add_argument("--fmi", type=int, choices=(2, 3), default=2,
                   help="FMI version of the native FMUs: 2 (FMI 2.0, the default) or 3 (FMI 3.0; needs --native)")
    add_plugin_option(p)
    p.set_defaults(run=run)


def run(args) -> int:
    out = Path(args.out)
    model = replace(ModelSpec(), rig=args.rig)
    rig = load_rig(args.rig)
    geometry = rig.rotor_geometry()
    if args.fmi == 3 and not args.native:
        raise InputError("build-fmus --fmi 3: only the native FMUs are built as FMI 3.0; add --native "
                         "(the Python FMUs are FMI 2.0)")
    load_plugins(args)
    physics = {f: name for name, effect in CATALOG.items() for f in effect.physics}
    native_bodies = sorted({name for f, name in physics.items() if plugins_for("backup_bearing", [f])})
    if args.native and native_bodies:
        raise InputError(f"build-fmus --native: the native (C) bearing FMU cannot run Python physics plugins "
                         f"(effects {', '.join(native_bodies)}); build the Python FMUs instead")
    rotor_build = RotorBuild.of(geometry, component_parameters(rig, model, Scenario.of_rig(rig))["rotor"])
    paths = _build_native(out, rotor_build, plugins_for("rotor", sorted(physics)), args.fmi) if args.native else \
        build_fmus(out, rotor_geometry=geometry, physics_plugins=sorted(physics))
    for kind, path in paths.items():
        print(f"{kind}: {path}")
    ssp = write_ssp(drop_system(model, paths), out / "drop.ssp")
    print(f"system: {ssp}")
    return 0


def _build_native(out: Path, rotor_build: RotorBuild, rotor_plugins, fmi_version: int) -> dict:
    try:
        return build_system_fmus(out, rotor_build, rotor_plugins, fmi_version)
    except NativeBuildError as err:
        raise RuntimeError(f"build-fmus --native: {err}") from None
