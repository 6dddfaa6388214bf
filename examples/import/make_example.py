"""Write examples/import/probe_export.txt: 30 ms around the failure of the shipped
independent record D01 (600 samples at 20 kHz) as an eddy-current-probe DAQ would export
it, with the column map that reads it back (probe_export.map.toml).

    python examples/import/make_example.py examples/import     # regenerate the two files

The layout differs from a drop record on purpose: two lines of metadata above the names,
tab-separated, time in ms, the probes in millivolts (7.874 mV/um, 200 mV/mil), the B-plane
x probe mounted the other way round, the speed from a tachometer in revolutions per second,
and the failure instant as a fault line (0, then 1). Each value is written with a fixed
number of decimals, so the import gives back D01 within the resolution RESOLUTION states.
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
from rotordrop.demo import demo_record_path
from rotordrop.records import read_record

WINDOW = (0.035, 0.065)        # s: 15 ms either side of D01's t_fail (0.05 s)
PROBE_MV_PER_UM = 7.874        # mV per um: 200 mV/mil
POSITIONS = (("x_A", "Probe A horiz", 1), ("y_A", "Probe A vert", 1),
             ("x_B", "Probe B horiz", -1), ("y_B", "Probe B vert", 1))   # B horiz mounted reversed
DECIMALS = {"time": 4, "probe": 2, "speed": 4}
# half of the last written digit, in SI: what the import is within of D01
RESOLUTION = {"t": 0.5e-4 * 1e-3, "position": 0.5e-2 / PROBE_MV_PER_UM * 1e-6,
              "speed": 0.5e-4 * 2.0 * math.pi}
DATA, MAP = "probe_export.txt", "probe_export.map.toml"


def source_drop():
    """D01 cut to WINDOW: (SI columns, t_fail, rate)."""
    record = read_record(demo_record_path())
    keep = (record.t >= WINDOW[0] - 1e-9) & (record.t < WINDOW[1] - 1e-9)
    return {name: values[keep] for name, values in record.columns().items()}, record.t_fail, record.rate


def rows(columns: dict, t_fail: float) -> list[str]:
    t = columns["t"]
    table = [np.round(t * 1e3, DECIMALS["time"])]
    table += [np.round(sign * columns[name] * 1e6 * PROBE_MV_PER_UM, DECIMALS["probe"]) for name, _, sign in POSITIONS]
    table += [np.round(columns["speed"] / (2.0 * math.pi), DECIMALS["speed"]), np.where(t < t_fail, 0, 1)]
    formats = [f"%.{DECIMALS['time']}f"] + [f"%.{DECIMALS['probe']}f"] * 4 + [f"%.{DECIMALS['speed']}f", "%d"]
    return ["\t".join(f % v for f, v in zip(formats, row)) for row in zip(*table)]


def map_text() -> str:
    """The column map, commented (a DAQ's user writes it once per export layout)."""
    lines = ['# The column map of probe_export.txt (written by make_example.py):',
             '#   rotordrop import probe_export.txt --map probe_export.map.toml --out D01_window.toml',
             '# The export\'s resolution: 0.0001 ms, 0.01 mV (0.6 nm), 0.0001 rev/s (0.0003 rad/s).',
             'format = "rotordrop-import-map/1"', 'rig = "reference"', '',
             '[text]', 'delimiter = "\\t"', 'header_line = 3            # two comment lines above the names', '',
             '[channels]', 't = { column = "Time", unit = "ms" }',
             'speed = { column = "Tacho", unit = "Hz" }   # revolutions per second']
    for name, column, sign in POSITIONS:
        why = "   # mounted reversed" if sign < 0 else ""
        lines.append(f'{name} = {{ column = "{column}", unit = "um", scale = {1.0 / PROBE_MV_PER_UM!r}, '
                     f'sign = {sign} }}{why}')
    lines[-4] += "   # um per mV: 1 / 7.874 mV/um"
    lines += ['', '[trigger]                  # the failure instant: the fault line rising',
              'column = "AMB fault"', 'threshold = 0.5', 'edge = "rising"']
    return "\n".join(lines) + "\n"


def write_example(folder: Path) -> tuple[Path, Path]:
    folder.mkdir(parents=True, exist_ok=True)
    columns, t_fail, _ = source_drop()
    names = ["Time [ms]", *(f"{column} [mV]" for _, column, _ in POSITIONS), "Tacho [Hz]", "AMB fault"]
    header = ["# probe DAQ export, rig: reference, drop D01 (rotordrop/data/independent)",
              f"# probes {PROBE_MV_PER_UM} mV/um; Probe B horiz mounted reversed", "\t".join(names)]
    data = folder / DATA
    data.write_text("\n".join(header + rows(columns, t_fail)) + "\n", encoding="utf-8")
    mapping = folder / MAP
    mapping.write_text(map_text(), encoding="utf-8")
    return data, mapping


if __name__ == "__main__":
    print(*write_example(Path(sys.argv[1] if len(sys.argv) > 1 else Path(__file__).parent)))
