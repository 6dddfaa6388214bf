"""Compare a drop record with a model (docs/compare.md; the API behind ``rotordrop compare``).

    from rotordrop.compare import compare, residual_vector
    comparison = compare(record, model)          # simulates the record's scenario
    comparison.error                             # RMS of residual_vector(record, simulated)
    comparison.to_json()                         # the CLI contract's JSON

The metric ("drop-residual/1") is the RMS of a vector of dimensionless residuals made of
three blocks of equal weight (each block contributes its mean square):

1. ``trajectory``: the first EARLY_SPAN (30 ms) after t_fail, sample by sample: the
   difference model - measurement of the plane-common motion (mean of planes A and B) and
   of the plane-difference motion (half of A - B), x and y, divided by the clearance.
   Early in the drop two correct models agree to well under 1 um (physics.md section 7).
2. ``windows``: every `window` (5 ms) of the whole record, statistics that do not depend
   on the phase of chaotic late motion: per plane the mean and std of the radius and the
   path travelled (the window's D_val), for the common motion the centroid (x, y) and the
   swept area sum(x dy - y dx) (signed: tells forward from backward whirl), all in
   clearance units, plus the mean spin speed in units of SPEED_SCALE * speed0.
3. ``features``: per plane the relative differences of first-contact time (relative to
   the fall time), first-impact velocity, rebound height (in clearances) and D_val,a; the
   spin-down rate relative to max(|measured|, SPIN_RATE_FLOOR, 3 standard errors).

Discrete features (impact count, whirl direction, whirl frequency) are reported but kept
out of the residual: they jump as a parameter moves, and least-squares needs residuals
that move smoothly.  Positions are denoised (`severity.denoise_plane`) for both records.

Units: s, m, rad/s; every residual, error and relative difference is dimensionless.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.signal import savgol_filter

from .errors import InputError
from .features import DropFeatures, drop_features
from .floor import Block
from .model_file import ModelSpec
from .phases import OVERALL, PHASE_NAMES, Phase, phase_labels_at, record_phases
from .record import DropRecord
from .rig import Rig, load_rig
from .severity import DEFAULT_WINDOW, DenoisedPlane, denoise_plane

METRIC = "drop-residual/1"
PLANES = ("A", "B")
EARLY_SPAN = 0.030           # s after t_fail compared sample by sample
SPEED_SCALE = 0.05           # spin speeds are compared in units of 5 % of speed0
SPIN_RATE_FLOOR = 3.0        # rad/s^2: spin-down rates below this count as "no spin-down"
BLOCK_WEIGHTS = {"trajectory": 1.0, "windows": 1.0, "features": 0.2}
# Late in the drop the plane-difference (tilting) motion is chaotic, so windows look at the
# plane-common motion only; the planes one by one enter through the early trajectory and
# the early features.
WINDOW_STATS = ("r_mean_common", "r_std_common", "path_common", "x_common", "y_common",
                "sweep_common", "speed")
RESIDUAL_FEATURES = ("t_contact", "impact_velocity", "rebound_height")
PATH_SMOOTHING = 0.001       # s: both records' common motion is smoothed alike before the path
                             # and swept area are summed (what is left of the noise would
                             # otherwise lengthen the measured path)
MISSING_FEATURE = 1.0        # residual when one record shows a feature and the other not


class CompareError(InputError):
    """The record and the model output cannot be compared (e.g. bad window, time grids
    that do not overlap)."""


# ----- the pieces the metric is built from ---------------------------------------------
@dataclass
class Prepared:
    """One record on the analysis time grid: denoised planes and the derived signals."""
    record: DropRecord
    t: np.ndarray
    planes: dict[str, DenoisedPlane]
    speed: np.ndarray
    _smooth: tuple | None = field(default=None, repr=False)

    def xy(self, plane: str) -> tuple[np.ndarray, np.ndarray]:
        return self.planes[plane].x, self.planes[plane].y

    def common(self) -> tuple[np.ndarray, np.ndarray]:
        (xa, ya), (xb, yb) = self.xy("A"), self.xy("B")
        return 0.5 * (xa + xb), 0.5 * (ya + yb)

    def smooth_common(self) -> tuple[np.ndarray, np.ndarray]:
        """Common motion through a PATH_SMOOTHING local-quadratic filter (m)."""
        if self._smooth is None:
            n = 2 * max(1, int(round(0.5 * PATH_SMOOTHING / (self.t[1] - self.t[0])))) + 1
            xc, yc = self.common()
            if n <= xc.size:
                xc, yc = savgol_filter(xc, n, 2, mode="interp"), savgol_filter(yc, n, 2, mode="interp")
            self._smooth = (xc, yc)
        return self._smooth

    def difference(self) -> tuple[np.ndarray, np.ndarray]:
        (xa, ya), (xb, yb) = self.xy("A"), self.xy("B")
        return 0.5 * (xa - xb), 0.5 * (ya - yb)


def prepare(record: DropRecord, t: np.ndarray | None = None) -> Prepared:
    """Denoise ``record``'s planes and, if ``t`` is given, resample it onto ``t`` (linear;
    a simulation at the record's rate needs none)."""
    planes = {p: denoise_plane(*record.plane_xy(p), record.rate) for p in PLANES}
    speed = np.asarray(record.speed, dtype=float)
    if t is not None and (len(t) != len(record.t) or not np.allclose(t, record.t, rtol=0, atol=1e-9)):
        if t[0] < record.t[0] - 1e-9 or t[-1] > record.t[-1] + 1e-9:
            raise CompareError(f"record {record.name!r} covers {record.t[0]:g}..{record.t[-1]:g} s, "
                               f"cannot be compared over {t[0]:g}..{t[-1]:g} s")
        planes = {p: DenoisedPlane(np.interp(t, record.t, d.x), np.interp(t, record.t, d.y),
                                   d.sigma_x, d.sigma_y, np.interp(t, record.t, d.scale))
                  for p, d in planes.items()}
        speed = np.interp(t, record.t, speed)
    return Prepared(record, np.asarray(record.t if t is None else t, dtype=float), planes, speed)


def window_bounds(t: np.ndarray, t_fail: float, window: float) -> list[tuple[int, int]]:
    """[start, stop) sample ranges of windows of ``window`` s over the whole record, one
    boundary at t_fail; an end piece shorter than half a window joins its neighbour."""
    dt = float(np.median(np.diff(t)))
    tol = 1e-6 * dt
    k_first = math.floor((t[0] - t_fail + tol) / window)
    k_last = math.floor((t[-1] - t_fail + tol) / window)
    edges = [t_fail + k * window for k in range(k_first, k_last + 2)]
    idx = np.searchsorted(t, np.array(edges) - tol)
    bounds = [(int(a), int(b)) for a, b in zip(idx[:-1], idx[1:]) if b > a]
    min_len = max(2, int(0.5 * window / dt))
    if len(bounds) > 1 and bounds[-1][1] - bounds[-1][0] < min_len:
        bounds[-2:] = [(bounds[-2][0], bounds[-1][1])]
    if len(bounds) > 1 and bounds[0][1] - bounds[0][0] < min_len:
        bounds[:2] = [(bounds[0][0], bounds[1][1])]
    return bounds


def segment_stats(data: Prepared, a: int, b: int, clearance: float, window: float, speed_unit: float) -> np.ndarray:
    """The WINDOW_STATS of samples [a, b) (dimensionless).  The path counts the steps that
    end inside the segment and is scaled to a full ``window`` so short segments compare
    on the same footing."""
    t = data.t
    duration = max(t[min(b, t.size - 1)] - t[a], (b - a) * (t[1] - t[0]))
    xc, yc = data.common()
    r = np.hypot(xc[a:b], yc[a:b]) / clearance
    xs, ys = data.smooth_common()
    lo = max(a, 1)
    dx, dy = np.diff(xs[lo - 1:b]), np.diff(ys[lo - 1:b])
    path = np.sum(np.hypot(dx, dy)) / clearance
    sweep = np.sum(xs[lo - 1:b - 1] * dy - ys[lo - 1:b - 1] * dx) / clearance ** 2
    scale = window / duration
    return np.array([r.mean(), r.std(), path * scale, xc[a:b].mean() / clearance, yc[a:b].mean() / clearance,
                     sweep * scale, data.speed[a:b].mean() / speed_unit], dtype=float)


def early_range(t: np.ndarray, t_fail: float, span: float = EARLY_SPAN) -> tuple[int, int]:
    """Sample range [a, b) of the first ``span`` s after t_fail."""
    dt = float(np.median(np.diff(t)))
    return int(np.searchsorted(t, t_fail - 1e-6 * dt)), int(np.searchsorted(t, t_fail + span - 1e-6 * dt))


def trajectory_residuals(measured: Prepared, model: Prepared, a: int, b: int, clearance: float) -> np.ndarray:
    """Rows (common x, common y, difference x, difference y) of (model - measured) / c for
    samples [a, b); shape (4, b - a)."""
    rows = []
    for part in ("common", "difference"):
        (xm, ym), (xs, ys) = getattr(measured, part)(), getattr(model, part)()
        rows += [(xs[a:b] - xm[a:b]) / clearance, (ys[a:b] - ym[a:b]) / clearance]
    return np.array(rows)


def _relative(model_value, measured_value, scale=None) -> float:
    """Signed difference (model - measured) / scale, scale default |measured|; a feature
    present in one record only gives MISSING_FEATURE."""
    if model_value is None and measured_value is None:
        return 0.0
    if model_value is None or measured_value is None:
        return MISSING_FEATURE
    if isinstance(model_value, float) and math.isnan(model_value):
        return MISSING_FEATURE
    scale = abs(measured_value) if scale is None else scale
    if scale == 0:
        return 0.0 if model_value == measured_value else MISSING_FEATURE
    return float((model_value - measured_value) / scale)


def feature_residuals(measured: DropFeatures, model: DropFeatures, t_fail: float, clearance: float) -> dict[str, float]:
    """The feature block, named: "<feature>_<plane>" and "spin_down_rate"."""
    out = {}
    for p in PLANES:
        fm, fs = measured.planes[p], model.planes[p]
        fall = None if fm.t_contact is None else max(fm.t_contact - t_fail, 1e-4)
        out[f"t_contact_{p}"] = _relative(fs.t_contact, fm.t_contact, fall)
        out[f"impact_velocity_{p}"] = _relative(fs.impact_velocity, fm.impact_velocity)
        out[f"rebound_height_{p}"] = _relative(fs.rebound_height, fm.rebound_height, clearance)
    scale = max(abs(measured.spin_down_rate), SPIN_RATE_FLOOR, 3.0 * measured.spin_down_rate_std)
    out["spin_down_rate"] = _relative(model.spin_down_rate, measured.spin_down_rate, scale)
    return out


@dataclass
class ResidualParts:
    """The blocks of the metric before weighting.  ``trajectory``: (4, n_early) array;
    ``windows``: (n_windows, len(WINDOW_STATS)); ``features``: name -> residual."""
    trajectory: np.ndarray
    window_bounds: list[tuple[int, int]]
    windows: np.ndarray
    window_measured: np.ndarray
    window_model: np.ndarray
    features: dict[str, float]
    early: tuple[int, int]

    def block_mean_squares(self) -> dict[str, float]:
        def ms(values):
            values = np.asarray(values, dtype=float)
            return float(np.mean(values ** 2)) if values.size else 0.0
        return {"trajectory": ms(self.trajectory), "windows": ms(self.windows),
                "features": ms(list(self.features.values()))}

    def vector(self) -> np.ndarray:
        """Weighted, concatenated residuals: entry r of block b is scaled by
        sqrt(N w_b / (n_b W)) (N entries in all, W the sum of weights) so that
        RMS(vector)^2 = sum_b w_b mean_b(r^2) / W."""
        blocks = {"trajectory": self.trajectory.ravel(), "windows": self.windows.ravel(),
                  "features": np.array(list(self.features.values()), dtype=float)}
        present = {k: v for k, v in blocks.items() if v.size}
        total = sum(v.size for v in present.values())
        weight = sum(BLOCK_WEIGHTS[k] for k in present)
        return np.concatenate([v * math.sqrt(total * BLOCK_WEIGHTS[k] / (v.size * weight))
                               for k, v in present.items()]) if present else np.zeros(0)

    def blocks(self) -> list[Block]:
        """Where each block lies in ``vector()``, with its scale (for the floor)."""
        sizes = {"trajectory": self.trajectory.size, "windows": self.windows.size, "features": len(self.features)}
        rows = {"trajectory": self.trajectory.shape[0] if self.trajectory.ndim == 2 else 1,
                "windows": len(WINDOW_STATS), "features": 1}
        present = {k: n for k, n in sizes.items() if n}
        total, weight = sum(present.values()), sum(BLOCK_WEIGHTS[k] for k in present)
        out, start = [], 0
        for k, n in present.items():
            out.append(Block(k, start, start + n, rows[k], int(k == "trajectory"),
                             math.sqrt(total * BLOCK_WEIGHTS[k] / (n * weight))))
            start += n
        return out

    def error(self) -> float:
        vec = self.vector()
        return float(np.sqrt(np.mean(vec ** 2))) if vec.size else 0.0


def residual_groups(blocks: list[Block]) -> dict[str, np.ndarray]:
    """Indices of the residual vector by what they measure: the early trajectory's common
    and A-B motion in x and y, each window statistic in the first and second half of the
    record, and each plane's drop features (for ``Floor.structure``)."""
    groups = {}
    for b in blocks:
        idx = np.arange(b.start, b.stop)
        if b.name == "trajectory":
            rows = idx.reshape(b.rows, -1)
            for k, label in enumerate(("common x", "common y", "A-B x", "A-B y")[:b.rows]):
                groups[f"trajectory {label}"] = rows[k]
        elif b.name == "windows":
            table = idx.reshape(-1, b.rows)
            half = table.shape[0] // 2
            for k, stat in enumerate(WINDOW_STATS[:b.rows]):
                groups[f"windows {stat} first half"] = table[:half, k]
                groups[f"windows {stat} second half"] = table[half:, k]
        else:
            per_plane = len(RESIDUAL_FEATURES)
            for k, plane in enumerate(PLANES):
                groups[f"features plane {plane}"] = idx[k * per_plane:(k + 1) * per_plane]
            groups["spin_down_rate"] = idx[len(PLANES) * per_plane:]
    return groups


def analysis_rig(record: DropRecord) -> Rig:
    """The record's own rig: it sets the clearance the residuals are normalised by."""
    return load_rig(record.rig, relative_to=Path(record.path).parent if record.path else None)


def residual_parts(measured: Prepared, model: Prepared, measured_features: DropFeatures,
                   model_features: DropFeatures, rig: Rig, window: float) -> ResidualParts:
    record = measured.record
    clearance = rig.backup_bearing_model.clearance
    speed_unit = SPEED_SCALE * max(abs(record.speed0), 1.0)
    a, b = early_range(measured.t, record.t_fail)
    trajectory = trajectory_residuals(measured, model, a, b, clearance)
    bounds = window_bounds(measured.t, record.t_fail, window)
    stats_m = np.array([segment_stats(measured, i, j, clearance, window, speed_unit) for i, j in bounds])
    stats_s = np.array([segment_stats(model, i, j, clearance, window, speed_unit) for i, j in bounds])
    features = feature_residuals(measured_features, model_features, record.t_fail, clearance)
    return ResidualParts(trajectory, bounds, stats_s - stats_m, stats_m, stats_s, features, (a, b))


def _check_window(window) -> float:
    if isinstance(window, bool) or not isinstance(window, (int, float)) or not math.isfinite(window) or window <= 0:
        raise CompareError(f"--window must be a positive number of seconds, got {window!r}")
    return float(window)


def _check_pair(record: DropRecord, simulated: DropRecord) -> None:
    if not (record.t[0] - 1e-6 * record.dt <= record.t_fail < record.t[-1]):
        raise CompareError(f"{record.path or record.name}: scenario.t_fail = {record.t_fail} s is outside "
                           f"the samples ({record.t[0]} .. {record.t[-1]} s)")
    if record.n_samples < 20:
        raise CompareError(f"{record.path or record.name}: too few samples to compare ({record.n_samples})")
    if abs(simulated.t_fail - record.t_fail) > 0.5 * record.dt:
        raise CompareError(f"simulated record {simulated.name!r} fails at {simulated.t_fail} s, "
                           f"record {record.name!r} at {record.t_fail} s")


def residual_vector(record: DropRecord, simulated: DropRecord, window: float = DEFAULT_WINDOW,
                    rig: Rig | None = None) -> np.ndarray:
    """Dimensionless residuals of ``simulated`` against ``record`` (see the module doc);
    RMS(residual_vector) is the comparison's ``error``.  Its length depends only on the
    record and the window, so it can be handed to scipy.optimize.least_squares."""
    window = _check_window(window)
    _check_pair(record, simulated)
    rig = rig or analysis_rig(record)
    measured = prepare(record)
    model = prepare(simulated, measured.t)
    return residual_parts(measured, model, drop_features(record, rig, measured.planes, window),
                          drop_features(simulated, rig, None, window), rig, window).vector()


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
                              "relative": _relative(getattr(self.model_features.planes[p], k),
                                                    getattr(self.features.planes[p], k))}
                          for k in ("D_val_a", "V_val_a")} for p in PLANES}
        return {
            "record": self.record.name,
            "model": self.model.describe() if self.model is not None else self.simulated.notes.get("model", self.simulated.name),
            "metric": METRIC,
            "error": self.error,
            "window": self.window,
            "t_fail": self.record.t_fail,
            "blocks": {k: {"error": v, "weight": BLOCK_WEIGHTS[k]} for k, v in self.block_errors.items()},
            "trajectory": {"span": EARLY_SPAN, **self.trajectory_errors},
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
                                "plane-difference x, y over the first 30 ms after t_fail, sample by sample), "
                                "window statistics (radius mean/std, path, common centroid and swept area, "
                                "spin speed) and feature differences; positions denoised, in clearance units"),
                "early_span": EARLY_SPAN, "speed_scale": SPEED_SCALE, "spin_rate_floor": SPIN_RATE_FLOOR,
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
        relative = _relative(float(model), float(measured))
    return {"name": name, "plane": plane, "unit": unit, "measured": measured, "model": model,
            "difference": difference, "relative": relative}


def simulate_scenario_of(record: DropRecord, model: ModelSpec) -> DropRecord:
    """The model's noise-free drop in the record's scenario (speed0, t_fail, t_end, rate)."""
    from .simulation import scenario_for, simulate_record
    scenario = scenario_for(model, record.speed0, record.t_fail, record.t_end)
    return simulate_record(model, scenario, noise=False, rate=record.rate, name=f"{record.name}-model")


def default_model(record: DropRecord) -> ModelSpec:
    """The baseline model of the record's rig (every catalog effect off)."""
    base_dir = str(Path(record.path).parent) if record.path else None
    return ModelSpec(rig=record.rig, base_dir=base_dir)


def compare(record: DropRecord, model: ModelSpec | None = None, simulated: DropRecord | None = None,
            window: float = DEFAULT_WINDOW) -> Comparison:
    """Compare ``record`` with ``model`` (default: the rig's baseline model), simulating the
    record's scenario noise-free unless ``simulated`` (that simulation) is given.
    ``window``: duration of the comparison windows, s."""
    window = _check_window(window)
    if simulated is None:
        model = model or default_model(record)
        simulated = simulate_scenario_of(record, model)
    _check_pair(record, simulated)
    rig = analysis_rig(record)
    clearance = rig.backup_bearing_model.clearance
    measured = prepare(record)
    modelled = prepare(simulated, measured.t)
    features_m = drop_features(record, rig, measured.planes, window)
    features_s = drop_features(simulated, rig, None, window)
    parts = residual_parts(measured, modelled, features_m, features_s, rig, window)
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
                      measured, modelled)


def attach_floor(comparison: Comparison, floor) -> Comparison:
    """Give each of ``comparison``'s windows the error a correct model would still show
    there (``w["floor"]``, from a floor.Floor of the compared model on this record), computed
    like the window's own error, so the report can draw the floor as a band."""
    variance = floor.variance
    blocks = {b.name: b for b in floor.blocks}
    windows = blocks.get("windows")
    trajectory = blocks.get("trajectory")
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


def _rms(values) -> float:
    values = np.asarray(values, dtype=float)
    return float(np.sqrt(np.mean(values ** 2))) if values.size else 0.0


def _dominant(labels: np.ndarray) -> str | None:
    names = [n for n in labels if n is not None]
    if not names:
        return None
    values, counts = np.unique(np.array(names, dtype=object).astype(str), return_counts=True)
    return str(values[int(np.argmax(counts))])
