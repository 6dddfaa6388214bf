"""What a calibration knows beyond the fitted model: ``MODEL.calibration.json`` beside the
model file (docs/campaigns.md).  ``rotordrop predict`` reads it to give its bands.

    {"format": "rotordrop-calibration/1",
     "parts": [{"kind": "effect", "name": "contact_friction"},
               {"kind": "parameter", "name": "contact_stiffness", "ratio": 5.0}],
     "z": [...], "covariance_z": [[...]],          # the fit's coordinates and their covariance
     "values": {"contact_friction": {"mu": 0.11}},  # physical values at z
     "intervals": {"contact_friction": {"mu": [0.105, 0.115]}},
     "drops": [{"record": "C01", "path": "...", "speed0": 500.0, "t_fail": 0.05,
                "t_fail_offset": 0.0, "error": 0.01, "whitened": 1.1}],
     "numerical_parts": {...}, "model_form": {...}}

The covariance is in the fit's dimensionless coordinates z (``fitting.calibrate``'s
Candidate of ``parts`` on the fitted model): in them the fit is close to linear, and a
rig parameter's log-ratio coordinate does not depend on its nominal value, so the same
covariance holds around the fitted model.  ``model_form``: what a validation over the
campaign found the model's form to leave, per indicator (V&V 20's delta_model spread;
``campaign.validate``), empty until one has run.
"""
from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..files import atomic_output, check_keys
from ..fitting.calibrate import Candidate, effect_candidate, joint_candidate, parameter_candidate
from ..fitting.coordinates import DEFAULT_RATIO
from ..model_file import ModelSpec

FORMAT = "rotordrop-calibration/1"
PART_KEYS = ("kind", "name", "ratio")
PART_KINDS = ("effect", "parameter")
DROP_KEYS = ("record", "path", "speed0", "t_fail", "t_end", "t_fail_offset", "t_fail_offset_interval",
             "error_before", "whitened_before", "error", "whitened", "phases")   # what the calibrations write
MODEL_FORM_KEYS = ("std", "relative")


class CalibrationFileError(InputError):
    pass


@dataclass
class CalibrationFile:
    parts: list                    # [{"kind": "effect"|"parameter", "name": ..., "ratio": ...}]
    z: list                        # the fit's coordinates (dimensionless)
    covariance_z: list             # their covariance (95 % half-width = 1.96 sqrt(diagonal))
    values: dict = field(default_factory=dict)      # part -> {parameter: value}
    intervals: dict = field(default_factory=dict)   # part -> {parameter: [low, high]} (95 %)
    drops: list = field(default_factory=list)       # per drop: record, path, speed0, t_fail, offset, errors
    numerical_parts: dict = field(default_factory=dict)   # floor parts per drop (docs/diagnosis.md)
    model_form: dict = field(default_factory=dict)  # indicator -> std (campaign validation)

    @property
    def covariance(self) -> np.ndarray:
        return np.asarray(self.covariance_z, float).reshape(len(self.z), len(self.z))

    def candidate(self, model: ModelSpec) -> Candidate:
        """The fit's candidate on ``model`` (untimed): its z is the fitted model's own."""
        return candidate_of(self.parts, model)


def part_entry(candidate: Candidate) -> dict:
    entry = {"kind": candidate.kind, "name": candidate.name}
    if candidate.kind == "parameter":
        entry["ratio"] = float(candidate.coordinates[0].ratio)
    return entry


def parts_of(candidate: Candidate) -> list[dict]:
    return [part_entry(p) for p in (candidate.parts or [candidate])]


def candidate_of(parts: list[dict], model: ModelSpec) -> Candidate:
    built = []
    for part in parts:
        if part["kind"] == "parameter":
            built.append(parameter_candidate(model, part["name"], float(part.get("ratio", DEFAULT_RATIO))))
        else:
            built.append(effect_candidate(model, part["name"]))
    return built[0] if len(built) == 1 else joint_candidate(model, built)


def fitted_z(parts: list[dict], model: ModelSpec, values: dict) -> list[float]:
    """z of the fitted ``values`` (part -> values) on the fitted ``model`` itself: the point
    the covariance is about (a rig parameter's coordinate is then 0, its nominal the fit)."""
    candidate = candidate_of(parts, model)
    return [float(v) for v in candidate.to_z(values if candidate.parts else values[candidate.name])]


def single_record_calibration(fit, record) -> CalibrationFile:
    """The calibration file of a one-record ``fitting.calibrate.Calibration``: its physical
    coordinates and their covariance (the failure instant's offset, a nuisance of that
    record, left out)."""
    n = fit.candidate.physical_size
    physical = replace(fit.candidate, timed=False)
    drop = {"record": record.name, "path": str(record.path) if record.path else None,
            "speed0": float(record.speed0), "t_fail": float(record.t_fail), "t_end": float(record.t_end),
            "t_fail_offset": float(fit.t_fail_offset), "t_fail_offset_interval": fit.t_fail_offset_interval,
            "error_before": fit.error_before, "error": fit.error, "whitened": fit.whitened}
    parts = parts_of(physical)
    return CalibrationFile(parts, fitted_z(parts, fit.model, fit.values), fit.covariance[:n, :n].tolist(),
                           fit.values, fit.intervals, [drop])


def calibration_path(model_path: str | Path) -> Path:
    model_path = Path(model_path)
    return model_path.with_name(f"{model_path.stem}.calibration.json")


def write_calibration(calibration: CalibrationFile, model_path: str | Path) -> Path:
    path = calibration_path(model_path)
    with atomic_output(path) as handle:
        json.dump({"format": FORMAT, **asdict(calibration)}, handle, indent=1, default=float)
        handle.write("\n")
    return path


def read_calibration(model_path: str | Path) -> CalibrationFile | None:
    """The calibration beside ``model_path`` (None if it has none)."""
    path = calibration_path(model_path)
    try:
        raw = json.loads(path.read_text())
    except FileNotFoundError:
        return None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise CalibrationFileError(f"{path}: not a readable calibration file ({err})") from None
    if not isinstance(raw, dict) or raw.get("format") != FORMAT:
        raise CalibrationFileError(f"{path}: key 'format' must be {FORMAT!r}")
    _check_calibration_keys(raw, str(path))
    try:
        calibration = CalibrationFile(**{k: v for k, v in raw.items() if k != "format"})
        n = len(calibration.z)
        if np.asarray(calibration.covariance_z, float).shape != (n, n):
            raise ValueError(f"covariance_z must be {n} x {n}")
    except (TypeError, ValueError) as err:
        raise CalibrationFileError(f"{path}: {err}") from None
    return calibration


def _check_calibration_keys(raw: dict, where: str) -> None:
    """The calibration file is strict (files.check_keys): its top level, each part, each
    drop and each model-form entry.  ``values``, ``intervals``, ``numerical_parts`` and a
    drop's ``phases`` are keyed by the parts, drops and angles themselves."""
    check_keys(raw, ("format",) + tuple(f.name for f in fields(CalibrationFile)), where, CalibrationFileError)
    for key, known in (("parts", PART_KEYS), ("drops", DROP_KEYS)):
        entries = raw.get(key, [])
        if not isinstance(entries, list) or not all(isinstance(e, dict) for e in entries):
            raise CalibrationFileError(f"{where}: key '{key}' must be a list of tables")
        for i, entry in enumerate(entries):
            check_keys(entry, known, where, CalibrationFileError, f"{key}[{i}].")
    for i, part in enumerate(raw.get("parts", [])):
        if part.get("kind") not in PART_KINDS or not isinstance(part.get("name"), str):
            raise CalibrationFileError(f"{where}: parts[{i}] needs a kind ({', '.join(PART_KINDS)}) and a name")
    model_form = raw.get("model_form", {})
    if not isinstance(model_form, dict):
        raise CalibrationFileError(f"{where}: key 'model_form' must be a table of indicators")
    for name, entry in model_form.items():
        if isinstance(entry, dict):
            check_keys(entry, MODEL_FORM_KEYS, where, CalibrationFileError, f"model_form.{name}.")


def model_form_std(model_form: dict, indicator: str, value: float) -> float | None:
    """The model-form standard uncertainty of ``indicator`` (e.g. "D_val_a.A",
    "D_val.A.w03") from a calibration's ``model_form``: its own entry, else its family's
    (the name before the first dot, "D_val_a").  An entry is a std in the indicator's
    units, or {"std": s} or {"relative": r} (r |value|).  None when there is none."""
    entry = model_form.get(indicator, model_form.get(indicator.split(".")[0]))
    if entry is None:
        return None
    if isinstance(entry, dict):
        return float(entry["std"]) if "std" in entry else float(entry["relative"]) * abs(value)
    return float(entry)


def read_calibration_file(path: str | Path) -> CalibrationFile:
    """The calibration file at ``path`` (named MODEL.calibration.json), which must exist."""
    path = Path(path)
    suffix = ".calibration.json"
    if not path.name.endswith(suffix):
        raise CalibrationFileError(f"{path}: a calibration file is named MODEL{suffix}")
    calibration = read_calibration(path.with_name(path.name[:-len(suffix)] + ".toml"))
    if calibration is None:
        raise CalibrationFileError(f"{path}: no such calibration file")
    return calibration
