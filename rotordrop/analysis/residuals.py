"""The comparison metric of a drop record and a model's simulation of it (docs/compare.md).

    from rotordrop.analysis.comparator import Comparator, residual_vector
    residual_vector(record, simulated)           # the residuals; their RMS is the error
    Comparator(record).residuals(simulated)      # the same, measured side prepared once

This module holds the metric's pieces (a record on the analysis grid: ``analysis.prepared``);
``analysis.comparator`` the comparison of one record with many simulations, the chain's
linear nuisances profiled out.

The metric ("drop-residual/1") is the RMS of a vector of dimensionless residuals made of
three blocks of equal weight (each block contributes its mean square):

1. ``trajectory``: from LEVITATED_SPAN (5 ms) before t_fail to EARLY_SPAN (30 ms) after
   it, sample by sample: the difference model - measurement of the plane-common motion
   (mean of planes A and B) and of the plane-difference motion (half of A - B), x and y,
   divided by the clearance.  Early in the drop two correct models agree to well under
   1 um (docs/spec/physics.md section 7); the levitated samples before t_fail show a
   static shift the model lacks (a side load's on the AMBs) that a probe zero fitted on
   the fall does not take (docs/records.md, "Zeros and drifts").
2. ``windows``: every `window` (5 ms) of the whole record, statistics that do not depend
   on the phase of chaotic late motion: per plane the mean and std of the radius and the
   path travelled (the window's D_val), for the common motion the centroid (x, y) and the
   swept area sum(x dy - y dx) (signed: tells forward from backward whirl), all in
   clearance units, plus the mean spin speed in units of SPEED_SCALE * speed0.
3. ``features``: per plane the relative differences of first-contact time (relative to
   the fall time), first-impact velocity, rebound height (in clearances) and D_val,a; the
   spin-down rate relative to max(|measured|, SPIN_RATE_FLOOR, 3 standard errors).

Mains hum on the record (``chain.hum.detect_hum``) and, unless a record states them known,
the probes' zeros and drifts (``chain.zeros``) are profiled out: fitted to (record -
simulation), they are added to the simulation before the comparison
(``Comparator.with_chain``).

Discrete features (impact count, whirl direction, whirl frequency) are reported but kept
out of the residual: they jump as a parameter moves, and least-squares needs residuals
that move smoothly.  Positions are denoised (`denoise.denoise_plane`) for both records.

Units: s, m, rad/s; every residual, error and relative difference is dimensionless.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..planes import PLANES
from ..records import DropRecord
from ..rig import Rig
from .features import DropFeatures
from .prepared import CompareError, Prepared

METRIC = "drop-residual/1"
EARLY_SPAN = 0.030           # s after t_fail compared sample by sample
LEVITATED_SPAN = 0.005       # s before t_fail, too: the levitated level (one window's span)
SPEED_SCALE = 0.05           # spin speeds are compared in units of 5 % of speed0
SPIN_RATE_FLOOR = 3.0        # rad/s^2: spin-down rates below this count as "no spin-down"
BLOCK_WEIGHTS = {"trajectory": 1.0, "windows": 1.0, "features": 0.2}
# Late in the drop the plane-difference (tilting) motion is chaotic, so windows look at the
# plane-common motion only; the planes one by one enter through the early trajectory and
# the early features.
WINDOW_STATS = ("r_mean_common", "r_std_common", "path_common", "x_common", "y_common",
                "sweep_common", "speed")
RESIDUAL_FEATURES = ("t_contact", "impact_velocity", "rebound_height")
MISSING_FEATURE = 1.0        # residual when one record shows a feature and the other not


# ----- the pieces the metric is built from ---------------------------------------------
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
    radius, steps, swept = data.segment_series(clearance)
    r = radius[a:b]
    lo = max(a, 1)
    path = np.sum(steps[lo - 1:b - 1]) / clearance
    sweep = np.sum(swept[lo - 1:b - 1]) / clearance ** 2
    scale = window / duration
    return np.array([_mean(r), _std(r), path * scale, _mean(xc[a:b]) / clearance, _mean(yc[a:b]) / clearance,
                     sweep * scale, _mean(data.speed[a:b]) / speed_unit], dtype=float)


# A record has ~90 windows of 7 statistics, each of a few dozen samples: numpy's mean and
# std wrappers cost more than their sums there.  These are the same sums (np.add.reduce,
# pairwise, as ndarray.mean and .std take them) and the same divisions, to the bit.
def _mean(values: np.ndarray):
    return np.add.reduce(values) / values.size


def _std(values: np.ndarray):
    centred = values - np.add.reduce(values) / values.size
    return np.sqrt(np.add.reduce(centred * centred) / values.size)


def early_range(t: np.ndarray, t_fail: float, span: float = EARLY_SPAN) -> tuple[int, int]:
    """Sample range [a, b) of the first ``span`` s after t_fail."""
    dt = float(np.median(np.diff(t)))
    return int(np.searchsorted(t, t_fail - 1e-6 * dt)), int(np.searchsorted(t, t_fail + span - 1e-6 * dt))


def trajectory_range(t: np.ndarray, t_fail: float) -> tuple[int, int]:
    """Sample range [a, b) of the trajectory block: LEVITATED_SPAN before t_fail to EARLY_SPAN after."""
    return early_range(t, t_fail - LEVITATED_SPAN, EARLY_SPAN + LEVITATED_SPAN)


def trajectory_residuals(measured: Prepared, model: Prepared, a: int, b: int, clearance: float) -> np.ndarray:
    """Rows (common x, common y, difference x, difference y) of (model - measured) / c for
    samples [a, b); shape (4, b - a)."""
    rows = []
    for part in ("common", "difference"):
        (xm, ym), (xs, ys) = getattr(measured, part)(), getattr(model, part)()
        rows += [(xs[a:b] - xm[a:b]) / clearance, (ys[a:b] - ym[a:b]) / clearance]
    return np.array(rows)


def relative_difference(model_value, measured_value, scale=None) -> float:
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
        out[f"t_contact_{p}"] = relative_difference(fs.t_contact, fm.t_contact, fall)
        out[f"impact_velocity_{p}"] = relative_difference(fs.impact_velocity, fm.impact_velocity)
        out[f"rebound_height_{p}"] = relative_difference(fs.rebound_height, fm.rebound_height, clearance)
    scale = max(abs(measured.spin_down_rate), SPIN_RATE_FLOOR, 3.0 * measured.spin_down_rate_std)
    out["spin_down_rate"] = relative_difference(model.spin_down_rate, measured.spin_down_rate, scale)
    return out


@dataclass(frozen=True)
class Block:
    """Where one block of the residual vector lies: entries [start, stop), ``rows`` series
    (trajectory: 4 rows along time; windows: one row per window of ``rows`` statistics),
    each entry scaled by ``scale`` (the block's weight in ``ResidualParts.vector``)."""
    name: str
    start: int
    stop: int
    rows: int
    along_time_axis: int      # 1: each row is a time series (trajectory); 0: rows are windows
    scale: float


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


def window_table(data: Prepared, bounds: list[tuple[int, int]], clearance: float, window: float,
                 speed_unit: float) -> np.ndarray:
    """``segment_stats`` of every window of ``bounds``: (n_windows, len(WINDOW_STATS))."""
    return np.array([segment_stats(data, i, j, clearance, window, speed_unit) for i, j in bounds])


def residual_parts(measured: Prepared, model: Prepared, measured_features: DropFeatures,
                   model_features: DropFeatures, rig: Rig, window: float,
                   measured_windows: np.ndarray | None = None) -> ResidualParts:
    """The metric's blocks of ``model`` against ``measured`` (``measured_windows``: the
    measured side's ``window_table``, when a comparator has it already)."""
    record = measured.record
    clearance = rig.backup_bearing_model.clearance
    speed_unit = SPEED_SCALE * max(abs(record.speed0), 1.0)
    a, b = trajectory_range(measured.t, record.t_fail)
    trajectory = trajectory_residuals(measured, model, a, b, clearance)
    bounds = window_bounds(measured.t, record.t_fail, window)
    stats_m = window_table(measured, bounds, clearance, window, speed_unit) if measured_windows is None \
        else measured_windows
    stats_s = window_table(model, bounds, clearance, window, speed_unit)
    features = feature_residuals(measured_features, model_features, record.t_fail, clearance)
    return ResidualParts(trajectory, bounds, stats_s - stats_m, stats_m, stats_s, features, (a, b))


def check_window(window) -> float:
    if isinstance(window, bool) or not isinstance(window, (int, float)) or not math.isfinite(window) or window <= 0:
        raise CompareError(f"--window must be a positive number of seconds, got {window!r}")
    return float(window)


def check_pair(record: DropRecord, simulated: DropRecord) -> None:
    if not (record.t[0] - 1e-6 * record.dt <= record.t_fail < record.t[-1]):
        raise CompareError(f"{record.path or record.name}: scenario.t_fail = {record.t_fail} s is outside "
                           f"the samples ({record.t[0]} .. {record.t[-1]} s)")
    if record.n_samples < 20:
        raise CompareError(f"{record.path or record.name}: too few samples to compare ({record.n_samples})")
    if abs(simulated.t_fail - record.t_fail) > 0.5 * record.dt:
        raise CompareError(f"simulated record {simulated.name!r} fails at {simulated.t_fail} s, "
                           f"record {record.name!r} at {record.t_fail} s")
