"""The drops a calibration was fitted to, as their records measure them (``rotordrop
predict``'s ``measured`` and the page's points; docs/predictions.md)."""
from __future__ import annotations

from pathlib import Path

from ..analysis.severity import DEFAULT_WINDOW, severity_indicators
from ..records import read_record
from ..rig import load_rig
from .calibration_file import CalibrationFile
from .indicators import indicator_values


def measured_drops(calibration: CalibrationFile | None, folder, t_d: float | None = None,
                   window: float = DEFAULT_WINDOW) -> tuple[list[dict], list[str]]:
    """The indicators the calibration's drops measure (their records denoised as severity
    does, over ``t_d`` s after t_fail at most; a path is read as given, else beside the
    calibration file in ``folder``): ([{"record", "speed0", "path", "indicators",
    "severity"}], notes on the drops left out)."""
    out, notes = [], []
    for drop in (calibration.drops if calibration is not None else []):
        path = drop.get("path")
        candidates = [Path(path), Path(folder) / path] if path else []
        found = next((c for c in candidates if c.is_file()), None)
        if found is None:
            notes.append(f"drop {drop.get('record')}: its record {path!r} is not readable here; not plotted")
            continue
        record = read_record(found)
        rig = load_rig(record.rig, relative_to=found.parent)
        span = float(record.t[-1]) - float(record.t_fail)
        severity = severity_indicators(record, rig, window=window, t_d=min(span, t_d) if t_d else None)
        out.append({"record": record.name, "speed0": float(record.speed0), "path": str(found),
                    "indicators": indicator_values(severity), "severity": severity})
    return out, notes
