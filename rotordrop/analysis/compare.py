"""Compare a drop record with a model (docs/compare.md; the API behind ``rotordrop compare``).

    from rotordrop.analysis.compare import compare
    comparison = compare(record, model)          # simulates the record's scenario
    comparison.error                             # RMS of residual_vector(record, simulated)
    comparison.to_json()                         # the CLI contract's JSON

The metric is built in ``rotordrop.analysis.residuals``; a comparison adds what a reader
wants besides the one number: the error per window and per phase, the feature table and
the phases detected in both records.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..chain.report import chain_summary
from ..chain.resolved import ResolvedRecord, resolve
from ..model_file import ModelSpec
from ..records import DropRecord
from ..rig import Rig
from ..simulation import scenario_for, simulate_record
from .comparator import Comparator
from .features import DropFeatures
from .phases import OVERALL, PHASE_NAMES, Phase, phase_labels_at, record_phases
from .prepared import Prepared
from .residuals import (BLOCK_WEIGHTS, EARLY_SPAN, LEVITATED_SPAN, METRIC, PLANES, RESIDUAL_FEATURES, SPEED_SCALE,
                        SPIN_RATE_FLOOR, WINDOW_STATS, ResidualParts, check_window, relative_difference, segment_stats)
from .severity import DEFAULT_WINDOW


# ----- the comparison ------------------------------------------------------------------
@dataclass
class Comparison:
    """A record compared with a model's simulation of its scenario.

    ``error``: the metric (RMS of the residual vector).  ``windows``: per window
    {"t0", "t1", "phase", "error", "trajectory_error", "stats_error"}.  ``phase_errors``:
    measured overall phase name -> error over that phase.  ``phases`` /
    ``model_phases``: detected in the record / in the simulation."""
    record: DropRecord
    simulated: DropRecord
    model: ModelSpec | None
    rig: Rig
    window: float
    parts: ResidualParts
    error: float
    block_errors: dict[str, float]
    trajectory_errors: dict[str, float]
    windows: list[dict]
    phases: list[Phase]
    model_phases: list[Phase]
    phase_errors: dict[str, float]
    features: DropFeatures
    model_features: DropFeatures
    measured_prepared: Prepared = field(repr=False)
    model_prepared: Prepared = field(repr=False)
    floor_band: float | None = None      # the metric's error a correct model reaches (attach_floor)
    t_fail_offset: dict | None = None    # the failure instant fitted to the record (fitting.failure_instant)
    measurement_chain: dict | None = None   # the chain seen through (chain.report.chain_summary)
    whitened: float | None = None        # each residual over its floor, RMS (fitting.assessment)

    @property
    def residuals(self) -> np.ndarray:
        return self.parts.vector()

    def worst_window(self) -> dict | None:
        return max(self.windows, key=lambda w: w["error"]) if self.windows else None

    def worst_phase(self) -> tuple[str, float] | None:
        return max(self.phase_errors.items(), key=lambda kv: kv[1]) if self.phase_errors else None

    def feature_table(self) -> list[dict]:
        """Rows {"name", "plane", "unit", "measured", "model", "difference", "relative"}."""
        rows = []
        units = {"t_contact": "s", "impact_velocity": "m/s", "rebound_height": "m", "n_impacts": "-",
                 "whirl_direction": "-", "whirl_frequency": "Hz", "D_val_a": "-", "V_val_a": "1/s",
                 "D_val_early": "-"}
        for p in PLANES:
            fm, fs = self.features.planes[p].as_dict(), self.model_features.planes[p].as_dict()
            for name, unit in units.items():
                rows.append(_feature_row(name, p, unit, fm[name], fs[name],
                                         self.parts.features.get(f"{name}_{p}")))
        rows.append(_feature_row("spin_down_rate", "rotor", "rad/s^2", self.features.spin_down_rate,
                                 self.model_features.spin_down_rate, self.parts.features["spin_down_rate"]))
        return rows

    def to_json(self) -> dict:
        """The CLI contract's JSON: {"record", "metric", "error", "windows": [{"t0", "t1",
        "phase", "error"}]} plus model, phases, phase_errors, features, indicators, planes,
        trajectory, blocks and the method's constants."""
        rows = self.feature_table()
        planes = {}
        for p in PLANES:
            planes[p] = {"trajectory_error": self.trajectory_errors[p],
                         "features": {r["name"]: {k: r[k] for k in ("measured", "model", "difference", "relative")}
                                      for r in rows if r["plane"] == p}}
        indicators = {p: {k: {"measured": getattr(self.features.planes[p], k),
                              "model": getattr(self.model_features.planes[p], k),
                              "relative": relative_difference(getattr(self.model_features.planes[p], k),
                                                    getattr(self.features.planes[p], k))}
                          for k in ("D_val_a", "V_val_a")} for p in PLANES}
        return {
            "record": self.record.name,
            "model": self.model.describe() if self.model is not None else self.simulated.notes.get("model", self.simulated.name),
            "metric": METRIC,
            "error": self.error,
            **({"floor_band": self.floor_band} if self.floor_band is not None else {}),
            **({"whitened_error": self.whitened} if self.whitened is not None else {}),
            "window": self.window,
            "t_fail": self.record.t_fail,
            **({"t_fail_offset": self.t_fail_offset} if self.t_fail_offset is not None else {}),
            **({"measurement_chain": self.measurement_chain} if self.measurement_chain is not None else {}),
            "blocks": {k: {"error": v, "weight": BLOCK_WEIGHTS[k]} for k, v in self.block_errors.items()},
            "trajectory": {"span": EARLY_SPAN, "levitated_span": LEVITATED_SPAN, **self.trajectory_errors},
            "windows": self.windows,
            "phases": [p.as_dict() for p in self.phases],
            "model_phases": [p.as_dict() for p in self.model_phases],
            "phase_errors": self.phase_errors,
            "features": {"measured": self.features.as_dict(), "model": self.model_features.as_dict(),
                         "differences": rows, "residuals": self.parts.features},
            "indicators": indicators,
            "planes": planes,
            "method": {
                "description": ("RMS of three equally weighted blocks: early trajectory (plane-common and "
                                "plane-difference x, y from 5 ms before t_fail to 30 ms after, sample by sample), "
                                "window statistics (radius mean/std, path, common centroid and swept area, "
                                "spin speed) and feature differences; positions denoised, in clearance units"),
                "early_span": EARLY_SPAN, "levitated_span": LEVITATED_SPAN, "speed_scale": SPEED_SCALE,
                "spin_rate_floor": SPIN_RATE_FLOOR,
                "window_stats": list(WINDOW_STATS), "residual_features": list(RESIDUAL_FEATURES) + ["spin_down_rate"],
                "clearance": self.rig.backup_bearing_model.clearance,
                "units": {"error": "1", "t": "s", "positions": "m"},
            },
        }


def _feature_row(name, plane, unit, measured, model, relative) -> dict:
    numeric = isinstance(measured, (int, float)) and isinstance(model, (int, float)) \
        and not isinstance(measured, bool)
    difference = float(model - measured) if numeric else None
    if relative is None and numeric:
        relative = relative_difference(float(model), float(measured))
    return {"name": name, "plane": plane, "unit": unit, "measured": measured, "model": model,
            "difference": difference, "relative": relative}



def default_model(record: DropRecord) -> ModelSpec:
    """The baseline model of the record's rig (every catalog effect off)."""
    base_dir = str(Path(record.path).parent) if record.path else None
    return ModelSpec(rig=record.rig, base_dir=base_dir)


def compare(record: DropRecord | ResolvedRecord, model: ModelSpec | None = None, simulated: DropRecord | None = None,
            window: float = DEFAULT_WINDOW, fmu_paths: dict | None = None) -> Comparison:
    """Compare ``record`` with ``model`` (default: the rig's baseline model), simulating the
    record's scenario noise-free unless ``simulated`` (that simulation) is given.
    ``record``: the record or the record resolved (``chain.resolved.resolve``: its rig and
    chain, made once; a plain record is resolved here).  ``window``: duration of the
    comparison windows, s; ``fmu_paths``: {FMU kind: file} to simulate with (default: the
    Python FMUs)."""
    window = check_window(window)
    case = resolve(record)
    record, rig, chain = case.record, case.rig, case.chain
    if simulated is None:
        model = case.bind(model or default_model(record))
        scenario = scenario_for(model, record.speed0, record.t_fail, record.t_end)
        simulated = simulate_record(model, scenario, noise=False, rate=record.rate, name=f"{record.name}-model",
                                    fmu_paths=fmu_paths, chain=chain)
    clearance = rig.backup_bearing_model.clearance
    comparator = Comparator(case, window)   # the measured side; its hum, zeros, drifts profiled out
    sides = comparator.sides(simulated)
    simulated, measured, features_m, modelled, features_s = sides
    parts = comparator.parts_of(sides)
    phases = record_phases(record, clearance)
    model_phases = record_phases(simulated, clearance)

    a, b = parts.early
    early_rows = parts.trajectory
    trajectory_errors = {
        "common": _rms(early_rows[:2]), "difference": _rms(early_rows[2:]),
        **{p: _rms(early_rows[:2] + sign * early_rows[2:])
           for p, sign in (("A", 1.0), ("B", -1.0))}}
    t = measured.t
    labels = phase_labels_at(phases, t)
    windows = []
    for (i, j), row in zip(parts.window_bounds, parts.windows):
        stats_ms = float(np.mean(row ** 2))
        lo, hi = max(i, a), min(j, b)
        entry = {"t0": float(t[i]), "t1": float(t[j]) if j < t.size else float(t[-1]),
                 "phase": _dominant(labels[i:j]), "stats_error": math.sqrt(stats_ms)}
        if hi > lo:
            traj_ms = float(np.mean(early_rows[:, lo - a:hi - a] ** 2))
            entry["trajectory_error"] = math.sqrt(traj_ms)
            entry["error"] = math.sqrt(0.5 * (stats_ms + traj_ms))
        else:
            entry["error"] = math.sqrt(stats_ms)
        windows.append(entry)

    speed_unit = SPEED_SCALE * max(abs(record.speed0), 1.0)
    phase_errors = {}
    for name in PHASE_NAMES:
        segments = [p for p in phases if p.plane == OVERALL and p.name == name]
        if not segments:
            continue
        total, duration = 0.0, 0.0
        for seg in segments:
            i = int(np.searchsorted(t, seg.t0 - 1e-9))
            j = max(i + 2, int(np.searchsorted(t, seg.t1 - 1e-9)))
            j = min(j, t.size)
            row = segment_stats(modelled, i, j, clearance, window, speed_unit) - \
                segment_stats(measured, i, j, clearance, window, speed_unit)
            ms = float(np.mean(row ** 2))
            lo, hi = max(i, a), min(j, b)
            if hi > lo:
                ms = 0.5 * (ms + float(np.mean(early_rows[:, lo - a:hi - a] ** 2)))
            total += ms * seg.duration
            duration += seg.duration
        phase_errors[name] = math.sqrt(total / duration) if duration > 0 else 0.0

    block_errors = {k: math.sqrt(v) for k, v in parts.block_mean_squares().items()}
    return Comparison(record, simulated, model, rig, window, parts, parts.error(), block_errors,
                      trajectory_errors, windows, phases, model_phases, phase_errors, features_m, features_s,
                      measured, modelled,
                      measurement_chain=chain_summary(
                          chain, case.notes, comparator.hum.as_dict() if comparator.hum else None,
                          zeros=comparator.zeros.as_dict() if comparator.zeros else None))


def _rms(values) -> float:
    values = np.asarray(values, dtype=float)
    return float(np.sqrt(np.mean(values ** 2))) if values.size else 0.0


def _dominant(labels: np.ndarray) -> str | None:
    names = [n for n in labels if n is not None]
    if not names:
        return None
    values, counts = np.unique(np.array(names, dtype=object).astype(str), return_counts=True)
    return str(values[int(np.argmax(counts))])



def attach_floor(comparison: Comparison, floor) -> Comparison:
    """Give each of ``comparison``'s windows the error a correct model would still show
    there (``w["floor"]``, from a ``fitting.floor.Floor`` of the compared model on this
    record), computed like the window's own error, so the report can draw the floor as a
    band."""
    blocks = {b.name: b for b in floor.blocks}
    variance = floor.variance
    windows, trajectory = blocks.get("windows"), blocks.get("trajectory")
    stats_var = variance[windows.start:windows.stop].reshape(-1, windows.rows) / windows.scale ** 2 \
        if windows else None
    traj_var = variance[trajectory.start:trajectory.stop].reshape(trajectory.rows, -1) / trajectory.scale ** 2 \
        if trajectory else None
    a, b = comparison.parts.early
    for k, ((i, j), w) in enumerate(zip(comparison.parts.window_bounds, comparison.windows)):
        stats_ms = float(np.mean(stats_var[k])) if stats_var is not None else 0.0
        lo, hi = max(i, a), min(j, b)
        if hi > lo and traj_var is not None:
            w["floor"] = math.sqrt(0.5 * (stats_ms + float(np.mean(traj_var[:, lo - a:hi - a]))))
        else:
            w["floor"] = math.sqrt(stats_ms)
    comparison.floor_band = floor.band()
    return comparison
