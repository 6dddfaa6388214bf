"""``rotordrop severity RECORD.toml [--map MAP.toml] [--window 0.005] [--t-d T] --json OUT.json``

Computes the seed paper's severity indicators (D_val, V_val per bearing plane and
window), the rotor's lateral kinetic energy and impact impulses of a drop record, and
writes them as JSON (CLI contract).  See docs/severity.md.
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
    parser.add_argument("--json", dest="json_out", type=Path, required=True,
                        help="where to write the JSON result")
    parser.set_defaults(run=run)


def run(args) -> int:
    record = read_record(args.record, args.column_map)
    rig = load_rig(record.rig, relative_to=record.path.parent)
    result = severity_indicators(record, rig, window=args.window, t_d=args.t_d, denoise=not args.raw)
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


