"""The DAQ files of tests/data/import/, written from one drop: 20 ms around the failure
of the shipped independent record D01 (400 samples at 20 kHz), as a rig's acquisition
would write it in each format, with the column map that reads it back.

    python -m tests.helpers.import_examples tests/data/import     # regenerate the shipped files

Each example's conventions differ on purpose: names, units (mm, um, rpm, kN), a y sensor
pointing down, a trigger channel instead of a number, time as a channel or as the
channels' own waveform timing.
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import scipy.io
import tomli_w

from rotordrop.records import read_record

D01 = Path(__file__).resolve().parents[2] / "rotordrop" / "data" / "independent" / "D01.toml"
WINDOW = (0.040, 0.060)       # s: 10 ms either side of D01's t_fail (0.05 s)
ENABLE_HIGH = 5.0             # V, the AMB amplifier enable line while levitating
CSV_HEADER = ("Time [s]", "Sensor A-X (mm)", "Sensor A-Y (mm)", "Sensor B-X (mm)", "Sensor B-Y (mm)", "RPM",
              "AMB enable (V)")


def source_drop():
    """The drop every example holds: D01 cut to WINDOW (SI columns, its t_fail and rate)."""
    record = read_record(D01)
    keep = (record.t >= WINDOW[0] - 1e-9) & (record.t < WINDOW[1] - 1e-9)
    columns = {name: values[keep] for name, values in record.columns().items()}
    return columns, record.t_fail, record.rate


def enable_line(t: np.ndarray, t_fail: float) -> np.ndarray:
    """The amplifier enable as a digital line logs it: high, then low from t_fail on."""
    return np.where(t < t_fail, ENABLE_HIGH, 0.0)


def write_csv(folder: Path, columns: dict, t_fail: float) -> tuple[Path, Path]:
    """A European bench export: three lines of metadata, ';' between fields, decimal
    commas, mm, rpm, y sensors pointing down, the enable line beside."""
    rows = zip(columns["t"], columns["x_A"] * 1e3, -columns["y_A"] * 1e3, columns["x_B"] * 1e3,
               -columns["y_B"] * 1e3, columns["speed"] * 60.0 / (2.0 * np.pi), enable_line(columns["t"], t_fail))
    lines = ["Rig export;drop test 14", "Operator;bench software 3.2", "Samples;%d" % columns["t"].size,
             ";".join(CSV_HEADER)]
    lines += [";".join(repr(float(v)).replace(".", ",") for v in row) for row in rows]
    data = folder / "bench_export.csv"
    data.write_text("\n".join(lines) + "\n", encoding="utf-8")
    channels = {"t": {"column": "Time [s]", "unit": "s"}, "speed": {"column": "RPM", "unit": "rpm"}}
    for plane in "AB":
        channels[f"x_{plane}"] = {"column": f"Sensor {plane}-X", "unit": "mm"}
        channels[f"y_{plane}"] = {"column": f"Sensor {plane}-Y", "unit": "mm", "sign": -1}
    return data, _write_map(folder / "bench_export.map.toml", {
        "rig": "reference", "channels": channels,
        "trigger": {"column": "AMB enable", "threshold": ENABLE_HIGH / 2, "edge": "falling"}})


def write_hdf5(folder: Path, columns: dict, t_fail: float) -> tuple[Path, Path]:
    """Python acquisition code: datasets by path, positions in um with a ``unit``
    attribute, forces in kN, the failure instant a number in the map."""
    import h5py
    data = folder / "acquisition.h5"
    with h5py.File(data, "w") as handle:
        handle["drop/time"] = columns["t"]
        handle["drop/speed"] = columns["speed"]
        for name in ("x_A", "y_A", "x_B", "y_B"):
            handle[f"drop/sensors/{name}"] = columns[name] * 1e6
            handle[f"drop/sensors/{name}"].attrs["unit"] = "um"
        for name in ("Fx_A", "Fy_A", "Fx_B", "Fy_B"):
            handle[f"drop/forces/{name}"] = columns[name] * 1e-3
    channels = {"t": "drop/time", "speed": {"column": "drop/speed", "unit": "rad/s"}}
    channels.update({name: f"drop/sensors/{name}" for name in ("x_A", "y_A", "x_B", "y_B")})
    channels.update({name: {"column": f"drop/forces/{name}", "unit": "kN"}
                     for name in ("Fx_A", "Fy_A", "Fx_B", "Fy_B")})
    return data, _write_map(folder / "acquisition.map.toml",
                            {"rig": "reference", "t_fail": t_fail, "channels": channels})


def write_tdms(folder: Path, columns: dict, t_fail: float) -> tuple[Path, Path]:
    """LabVIEW: group "Drop", waveform channels timed by wf_increment / wf_start_offset
    (no time channel), units in unit_string, the enable line as a channel."""
    from nptdms import ChannelObject, TdmsWriter
    dt = float(np.median(np.diff(columns["t"])))
    timing = {"wf_increment": dt, "wf_start_offset": float(columns["t"][0])}
    objects = [ChannelObject("Drop", f"Sensor {plane}-{axis.upper()}", columns[f"{axis}_{plane}"] * 1e3,
                             properties={**timing, "unit_string": "mm"}) for plane in "AB" for axis in "xy"]
    objects.append(ChannelObject("Drop", "Rotor speed", columns["speed"] * 60.0 / (2.0 * np.pi),
                                 properties={**timing, "unit_string": "rpm"}))
    objects.append(ChannelObject("Drop", "AMB enable", enable_line(columns["t"], t_fail),
                                 properties={**timing, "unit_string": "V"}))
    data = folder / "labview.tdms"
    with TdmsWriter(str(data)) as writer:
        writer.write_segment(objects)
    channels = {f"{axis}_{plane}": f"Drop/Sensor {plane}-{axis.upper()}" for plane in "AB" for axis in "xy"}
    channels["speed"] = "Drop/Rotor speed"
    return data, _write_map(folder / "labview.map.toml", {
        "rig": "reference", "channels": channels, "trigger": {"column": "Drop/AMB enable", "edge": "falling"}})


def write_mat(folder: Path, columns: dict, t_fail: float) -> tuple[Path, Path]:
    """A BBSim-style MATLAB drop with its mapping file (the .mat reader's rules): its own
    variable names, um and rpm, the metadata in the mapping."""
    names = {"t": "time", "x_A": "XA", "y_A": "YA", "x_B": "XB", "y_B": "YB", "speed": "Omega", "Fy_A": "load_A"}
    scale = {"x_A": 1e6, "y_A": 1e6, "x_B": 1e6, "y_B": 1e6, "speed": 60.0 / (2.0 * np.pi)}
    data = folder / "bbsim.mat"
    scipy.io.savemat(data, {variable: columns[c] * scale.get(c, 1.0) for c, variable in names.items()})
    _write_map(folder / "bbsim.mapping.toml", {
        "format": "rotordrop-mat-mapping/1", "rig": "reference",
        "scenario": {"speed0": float(columns["speed"][0]), "t_fail": t_fail}, "columns": names,
        "units": {c: ("rpm" if c == "speed" else "um") for c in scale}})
    channels = {c: {"column": variable, "unit": {"speed": "rpm", "t": "s", "Fy_A": "N"}.get(c, "um")}
                for c, variable in names.items()}
    return data, _write_map(folder / "bbsim.map.toml", {"rig": "reference", "t_fail": t_fail, "channels": channels})


def _write_map(path: Path, table: dict) -> Path:
    table = table if "format" in table else {"format": "rotordrop-import-map/1", **table}
    path.write_text(tomli_w.dumps(table), encoding="utf-8")
    return path


WRITERS = {"csv": write_csv, "hdf5": write_hdf5, "tdms": write_tdms, "mat": write_mat}


def write_examples(folder: Path) -> dict[str, tuple[Path, Path]]:
    """Every example into ``folder``: {format: (data file, column map)}; each map is
    ``NAME.map.toml`` beside ``NAME.*``, where ``read_record`` finds it."""
    folder.mkdir(parents=True, exist_ok=True)
    columns, t_fail, _ = source_drop()
    return {kind: write(folder, columns, t_fail) for kind, write in WRITERS.items()}


if __name__ == "__main__":
    for kind, (data, column_map) in write_examples(Path(sys.argv[1])).items():
        print(f"{kind}: {data} ({data.stat().st_size} bytes), {column_map}")
