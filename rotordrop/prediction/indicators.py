"""The indicators a prediction gives, flat (docs/predictions.md, "What is predicted"): one
name per number of a severity JSON (``analysis.severity``), and their units."""
from __future__ import annotations

import numpy as np

UNITS = {"D_val_a": "1", "V_val_a": "1/s", "D_val": "1", "V_val": "1/s", "impact_velocity_max": "m/s",
         "impulse_max": "N s", "kinetic_energy_max": "J", "F_peak_max": "N", "F_peak": "N"}


def indicator_values(severity: dict) -> dict[str, float]:
    """The predicted indicators of a severity JSON (``analysis.severity``), flat: per
    plane P ``D_val_a.P``, ``V_val_a.P`` and per window k ``D_val.P.wKK``, ``V_val.P.wKK``;
    ``impact_velocity_max`` (m/s), ``impulse_max`` (N s), ``kinetic_energy_max`` (J) and,
    where the record has mount forces, ``F_peak_max`` (N, the impacts' peak force) and
    per plane ``F_peak.P`` (N, the mount force's largest magnitude after t_fail)."""
    out = {}
    for plane, values in severity["planes"].items():
        out[f"D_val_a.{plane}"] = float(values["D_val_a"])
        out[f"V_val_a.{plane}"] = float(values["V_val_a"])
    for plane, values in severity["planes"].items():
        for k, window in enumerate(values["windows"]):
            out[f"D_val.{plane}.w{k:02d}"] = float(window["D_val"])
            out[f"V_val.{plane}.w{k:02d}"] = float(window["V_val"])
    impacts = severity.get("impacts") or []
    out["impact_velocity_max"] = max((float(i["v_in"]) for i in impacts), default=0.0)
    out["impulse_max"] = max((float(i["impulse"]) for i in impacts), default=0.0)
    out["kinetic_energy_max"] = float(severity["kinetic_energy"]["max"])
    forces = [float(i["F_peak"]) for i in impacts if "F_peak" in i]
    if forces:
        out["F_peak_max"] = max(forces)
    for plane, peak in (severity.get("mount_force_peak") or {}).items():
        out[f"F_peak.{plane}"] = float(peak)      # the mount force's largest magnitude after t_fail
    return out


def unit_of(indicator: str) -> str:
    return UNITS[indicator.split(".")[0]]


def vector(values: dict, names: list[str]) -> np.ndarray:
    """``values`` in the order of ``names`` (0 where one is missing: e.g. no impact)."""
    return np.array([values.get(name, 0.0) for name in names], float)
