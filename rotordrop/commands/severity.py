"""``rotordrop severity RECORD.toml [--map MAP.toml] [--window 0.005] [--t-d T] [--json OUT.json]``

Computes the seed paper's severity indicators (D_val, V_val per bearing plane and
window), the rotor's lateral kinetic energy and impact impulses of a drop record, and
writes them as JSON (CLI contract).  Without ``--json`` it prints them as a table: each
indicator per plane with its unit (``summary_table``).  See docs/severity.md.
"""
from __future__ import annotations

from pathlib import Path

from ..analysis.severity import DEFAULT_WINDOW, severity_indicators
from ..records import read_record
from ..rig import load_rig
from .common import add_map_option, write_json


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser(
        "severity", help="severity indicators (D_val, V_val, kinetic energy, impulses) of a drop record")
    parser.add_argument("record", type=Path, help="the drop record's NAME.toml, or a DAQ file with --map")
    add_map_option(parser)
    parser.add_argument("--window", type=float, default=DEFAULT_WINDOW,
                        help="window duration t_k, s (default 0.005)")
    parser.add_argument("--t-d", dest="t_d", type=float, default=None,
                        help="analysed duration after t_fail, s (default: to the record's end)")
    parser.add_argument("--raw", action="store_true",
                        help="sum the raw samples instead of the denoised trajectory")
    parser.add_argument("--json", dest="json_out", type=Path, default=None,
                        help="where to write the JSON result (without it: a table of the indicators)")
    parser.set_defaults(run=run)


def run(args) -> int:
    record = read_record(args.record, args.column_map)
    rig = load_rig(record.rig, relative_to=record.path.parent)
    result = severity_indicators(record, rig, window=args.window, t_d=args.t_d, denoise=not args.raw)
    if args.json_out is None:
        print("\n".join(summary_table(result)))
        return 0
    write_json(result, Path(args.json_out))
    print(f"{record.name}: t_fail {result['t_fail']:g} s, t_d {result['t_d']:g} s, "
          f"{len(result['planes']['A']['windows'])} windows of {result['window']:g} s")
    for plane, values in result["planes"].items():
        raw = result["method"]["raw_D_val_a"][plane]
        print(f"  plane {plane}: D_val,a = {values['D_val_a']:.4g} (raw samples {raw:.4g}), "
              f"V_val,a = {values['V_val_a']:.4g} 1/s")
    print(f"  lateral kinetic energy max {result['kinetic_energy']['max']:.3g} J at "
          f"{result['kinetic_energy']['t_max']:.4f} s; {len(result['impacts'])} impacts")
    print(f"  written {args.json_out}")
    return 0




def _plane_rows(result: dict) -> list[tuple[str, dict, str]]:
    """(indicator, {plane: value}, unit) of the seed paper's per-plane indicators."""
    planes = result["planes"]
    impacts = result.get("impacts") or []

    def per_plane(function):
        return {p: function(values, [i for i in impacts if i["plane"] == p]) for p, values in planes.items()}

    def peak(key):
        return per_plane(lambda _, mine: max((float(i[key]) for i in mine if key in i), default=None))

    rows = [("D_val,a (path / clearance)", per_plane(lambda v, _: v["D_val_a"]), "1"),
            ("V_val,a (D_val,a / t_d)", per_plane(lambda v, _: v["V_val_a"]), "1/s"),
            ("D_val,k largest window", per_plane(lambda v, _: max(w["D_val"] for w in v["windows"])), "1"),
            ("V_val,k largest window", per_plane(lambda v, _: max(w["V_val"] for w in v["windows"])), "1/s"),
            ("impacts", per_plane(lambda _, mine: len(mine)), "count"),
            ("impact velocity v_in, max", peak("v_in"), "m/s"),
            ("impulse, max", peak("impulse"), "N s")]
    forces = peak("F_peak")
    if any(v is not None for v in forces.values()):
        rows.append(("mount force F_peak, max", forces, "N"))
    return rows


def cell(value) -> str:
    return "-" if value is None else (str(value) if isinstance(value, int) else f"{value:.6g}")


def summary_table(result: dict) -> list[str]:
    """The severity JSON ``result`` as printed lines: a header, then per indicator its
    value in each plane (6 significant digits) and its unit; the rotor's lateral kinetic
    energy last."""
    planes = list(result["planes"])
    denoised = "denoised" if result["method"]["denoised"] else "raw samples"
    lines = [f"{result['record']}: t_fail {result['t_fail']:g} s, t_d {result['t_d']:g} s, "
             f"{len(result['planes'][planes[0]]['windows'])} windows of {result['window']:g} s ({denoised})",
             f"  {'indicator':30s}" + "".join(f"{'plane ' + p:>14s}" for p in planes) + "  unit"]
    for name, values, unit in _plane_rows(result):
        lines.append(f"  {name:30s}" + "".join(f"{cell(values[p]):>14s}" for p in planes) + f"  {unit}")
    energy = result["kinetic_energy"]
    lines.append(f"  {'lateral kinetic energy, max':30s}{cell(energy['max']):>14s}  J  (the whole rotor, at "
                 f"t = {energy['t_max']:.4f} s)")
    lines.append("  (--json OUT.json writes every window and impact)")
    return lines
