"""``rotordrop rig check RIG [--json OUT.json]`` and ``rotordrop rig show RIG --out DIR``.

``check`` refuses a rig the rotor cannot be built from (exit 2, the key named) and prints
what it builds: mass, centre of gravity, lift per AMB, static sag; ``--json`` adds the
natural frequencies at standstill (``free_free_hz``, ``levitated_hz``).  ``show`` writes
DIR/rig.html: the rotor's half-section, those numbers, the levitated mode shapes and the
Campbell diagram.  RIG is a shipped rig's name (``reference``) or a rig TOML.  See
docs/rig_commands.md.
"""
from __future__ import annotations

from pathlib import Path

from ..analysis.rig_summary import campbell, rotor_fe_of, summarize
from ..rig import load_rig
from .common import write_json

UM = 1e6


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser("rig", help="check a rig file and show its rotor")
    actions = parser.add_subparsers(dest="action", required=True)

    check = actions.add_parser("check", help="refuse a rig that cannot be built; print what it builds")
    check.add_argument("rig", help="rig name (e.g. reference) or rig TOML")
    check.add_argument("--json", dest="json_out", type=Path, default=None,
                       help="also write the numbers and the natural frequencies as JSON")
    check.set_defaults(run=run_check)

    show = actions.add_parser("show", help="draw the rotor, its mode shapes and Campbell diagram (HTML)")
    show.add_argument("rig", help="rig name (e.g. reference) or rig TOML")
    show.add_argument("--out", type=Path, required=True, help="folder for rig.html")
    show.set_defaults(run=run_show)


def run_check(args) -> int:
    rig = load_rig(args.rig)
    summary = summarize(rig)
    print(f"rig {rig.name} ({rig.source}): can be built")
    print(f"  rotor mass            {summary.mass_kg:10.5g} kg")
    print(f"  centre of gravity z   {summary.centre_of_gravity_z_m:10.5g} m")
    for name, lift in summary.lift_n.items():
        print(f"  lift of AMB {name:<10}{lift:10.5g} N")
    print("  static sag on the AMBs (x, y), um:")
    for station, (x, y) in summary.static_sag_m.items():
        x, y = (round(v * UM, 3) + 0.0 for v in (x, y))   # + 0.0: no "-0.000" from round-off
        print(f"    {station:<20}{x:9.3f} {y:9.3f}")
    print("  free-free bending, Hz:  " + ", ".join(f"{f:.5g}" for f in summary.free_free_hz))
    print("  levitated on the AMBs, Hz: " + ", ".join(f"{f:.5g}" for f in summary.levitated_hz))
    if args.json_out:
        write_json(summary.to_json(), args.json_out)
        print(f"  written {args.json_out}")
    return 0


def run_show(args) -> int:
    from ..output.rig_view import check_page_folder, write_rig_page   # heavy (matplotlib): only for a page
    check_page_folder(args.out, "--out")     # refuse a bad --out before the work
    rig = load_rig(args.rig)
    summary = summarize(rig)
    page = write_rig_page(rig, summary, campbell(rig, rotor_fe_of(rig)), args.out)
    print(f"rig {rig.name}: levitated {', '.join(f'{f:.4g}' for f in summary.levitated_hz[:3])} Hz ...; "
          f"written {page}")
    return 0
