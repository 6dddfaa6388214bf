"""The history of a model's comparisons with records: ``MODEL.history.json`` beside the
model file (docs/diagnosis.md).

Every comparison or calibration of a record against a model appends one entry::

    {"version": 2, "timestamp": "2024-05-01T12:00:00+00:00", "model": "rig reference, ...",
     "record": "hidden_drop", "error": 0.0045, "phase_errors": {"bouncing": 0.004, ...},
     "source": "calibrate"}

``version`` counts the distinct model descriptions in the order they first appear, so
re-comparing the same model keeps its version and an edited or calibrated model gets the
next one.  Entries are the format ``report.write_report(..., history=...)`` takes.
The file is rewritten atomically (temporary file, then rename).
"""
from __future__ import annotations

import base64
import json
from datetime import datetime, timezone
from pathlib import Path

from ..errors import InputError
from ..files import atomic_output

FORMAT = "rotordrop-history/1"


class HistoryError(InputError):
    pass


def history_path(model_path: str | Path) -> Path:
    model_path = Path(model_path)
    return model_path.with_name(f"{model_path.stem}.history.json")


def read_history(model_path: str | Path) -> list[dict]:
    """The entries of the model's history (empty if it has none yet)."""
    path = history_path(model_path)
    try:
        raw = json.loads(path.read_text())
    except FileNotFoundError:
        return []
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise HistoryError(f"{path}: not a readable history file ({err})") from None
    if not isinstance(raw, dict) or raw.get("format") != FORMAT or not isinstance(raw.get("entries"), list):
        raise HistoryError(f"{path}: expected {{\"format\": \"{FORMAT}\", \"entries\": [...]}}")
    for i, entry in enumerate(raw["entries"]):
        if not isinstance(entry, dict) or not isinstance(entry.get("error"), (int, float)):
            raise HistoryError(f"{path}: entry {i} has no numeric 'error'")
    return raw["entries"]


def write_history(model_path: str | Path, entries: list[dict]) -> Path:
    path = history_path(model_path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_output(path) as handle:
        json.dump({"format": FORMAT, "entries": entries}, handle, indent=1, default=float)
        handle.write("\n")
    return path


def next_version(entries: list[dict], description: str) -> int:
    for entry in entries:
        if entry.get("model") == description:
            return int(entry["version"])
    return max((int(e.get("version", 0)) for e in entries), default=0) + 1


def add_entry(model_path: str | Path, comparison, source: str = "compare", model=None) -> dict:
    """Append a comparison (``compare.Comparison``) of a record with the model stored at
    ``model_path`` to that model's history; returns the new entry."""
    entries = read_history(model_path)
    model = model if model is not None else comparison.model
    description = model.describe() if model is not None else str(comparison.to_json().get("model"))
    entry = {"version": next_version(entries, description),
             "timestamp": datetime.now(timezone.utc).isoformat(timespec="seconds"),
             "model": description, "record": comparison.record.name,
             "error": float(comparison.error),
             "phase_errors": {k: float(v) for k, v in comparison.phase_errors.items()},
             "source": source}
    entries.append(entry)
    write_history(model_path, entries)
    return entry


def for_record(entries: list[dict], record: str | None) -> list[dict]:
    return [e for e in entries if record is None or e.get("record") == record]


def latest_per_version(entries: list[dict]) -> list[dict]:
    """One entry per (record, version): the latest, in version order (what a report plots)."""
    latest = {}
    for entry in entries:
        latest[(entry.get("record"), entry.get("version"))] = entry
    return sorted(latest.values(), key=lambda e: (str(e.get("record")), int(e.get("version", 0))))


def table_lines(entries: list[dict]) -> list[str]:
    """A text table: version, record, overall error and the error of each phase."""
    if not entries:
        return ["(no history yet)"]
    phases = []
    for entry in entries:
        phases += [p for p in entry.get("phase_errors", {}) if p not in phases]
    header = f"{'ver':>3}  {'record':<18} {'error':>9}  " + " ".join(f"{p[:14]:>14}" for p in phases) + "  model"
    lines = [header]
    for e in entries:
        cells = " ".join(f"{e['phase_errors'][p]:>14.4g}" if p in e.get("phase_errors", {}) else f"{'-':>14}"
                         for p in phases)
        lines.append(f"{e.get('version', '?'):>3}  {str(e.get('record'))[:18]:<18} {e['error']:>9.4g}  {cells}  "
                     f"{e.get('model', '')}")
    return lines


def plot_history_png(entries: list[dict], path: str | Path) -> Path:
    """The error per version (overall and per phase) as a PNG, written atomically."""
    from .report import plot_history   # heavy (matplotlib): only when a plot is asked for
    path = Path(path)
    if not path.parent.exists():
        raise HistoryError(f"{path}: the output folder {path.parent} does not exist")
    data = base64.b64decode(plot_history(entries))
    with atomic_output(path, "wb") as handle:
        handle.write(data)
    return path
