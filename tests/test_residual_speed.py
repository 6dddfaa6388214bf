"""The comparator's fast path (issue 33) is the metric as written, to 1e-12: the residual
vector of a co-simulated record against a measured one, computed by
``Comparator.residuals`` (the noise-free simulation's planes taken as sampled, once, for the trajectories
and the features, the measured side's window statistics kept, each window's sums taken
from series computed once per record), equals the one composed here from the metric's
definition (module docstring of analysis/residuals.py): both records prepared and
featured independently, every window's statistics computed from its own samples.

D01 (single effect, no hum) and D09 (mains hum on the record: the hum profiled out of
every evaluation) against the baseline model's co-simulation of their scenario, then a
second, different simulation against the same comparator (what is kept between
evaluations must not leak from one into the next)."""
from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from rotordrop.analysis.comparator import Comparator
from rotordrop.analysis.compare import default_model
from rotordrop.analysis.denoise import DenoisedPlane
from rotordrop.analysis.features import drop_features
from rotordrop.analysis.prepared import prepare, simulated_side
from rotordrop.analysis.residuals import (SPEED_SCALE, ResidualParts, feature_residuals, trajectory_range,
                                          trajectory_residuals, window_bounds)
from rotordrop.chain.resolved import resolve
from rotordrop.planes import PLANES
from rotordrop.records import read_record
from rotordrop.simulation import result_to_record, scenario_for, simulate

DATA = Path(__file__).resolve().parents[1] / "rotordrop" / "data" / "independent"


def window_statistics(data, a: int, b: int, clearance: float, window: float, speed_unit: float) -> np.ndarray:
    """WINDOW_STATS of samples [a, b), from those samples alone (the metric's definition)."""
    t = data.t
    duration = max(t[min(b, t.size - 1)] - t[a], (b - a) * (t[1] - t[0]))
    (xa, ya), (xb, yb) = data.xy("A"), data.xy("B")
    xc, yc = 0.5 * (xa + xb), 0.5 * (ya + yb)
    r = np.hypot(xc[a:b], yc[a:b]) / clearance
    xs, ys = data.smooth_common()
    lo = max(a, 1)
    dx, dy = np.diff(xs[lo - 1:b]), np.diff(ys[lo - 1:b])
    path = np.sum(np.hypot(dx, dy)) / clearance
    sweep = np.sum(xs[lo - 1:b - 1] * dy - ys[lo - 1:b - 1] * dx) / clearance ** 2
    scale = window / duration
    return np.array([r.mean(), r.std(), path * scale, xc[a:b].mean() / clearance, yc[a:b].mean() / clearance,
                     sweep * scale, data.speed[a:b].mean() / speed_unit])


def defined_residuals(comparator: Comparator, simulated) -> np.ndarray:
    """The residual vector of ``simulated`` composed from the definition, nothing shared."""
    record, rig, window = comparator.record, comparator.rig, comparator.window
    simulated, _, _ = comparator.with_chain(simulated)   # the hum added (the zeros are known: none)
    # a noise-free simulation is its own trajectory: its samples, not denoised (tests/test_noise_free_side.py)
    as_sampled = {p: DenoisedPlane(*(np.asarray(v, float) for v in simulated.plane_xy(p)), 0.0, 0.0,
                                   np.zeros(simulated.n_samples)) for p in PLANES}
    measured, modelled = prepare(record), prepare(simulated, comparator.measured.t, as_sampled)
    features_m = drop_features(record, rig, None, window)
    features_s = drop_features(simulated, rig, as_sampled, window)
    clearance = rig.backup_bearing_model.clearance
    speed_unit = SPEED_SCALE * max(abs(record.speed0), 1.0)
    a, b = trajectory_range(measured.t, record.t_fail)
    bounds = window_bounds(measured.t, record.t_fail, window)
    stats_m = np.array([window_statistics(measured, i, j, clearance, window, speed_unit) for i, j in bounds])
    stats_s = np.array([window_statistics(modelled, i, j, clearance, window, speed_unit) for i, j in bounds])
    parts = ResidualParts(trajectory_residuals(measured, modelled, a, b, clearance), bounds, stats_s - stats_m,
                          stats_m, stats_s, feature_residuals(features_m, features_s, record.t_fail, clearance),
                          (a, b))
    return parts.vector()


@pytest.mark.parametrize("name", ["D01", "D09"])
def test_the_comparators_residuals_are_the_metric_as_defined(name):
    record = read_record(DATA / f"{name}.toml")
    # the zeros known (profiled by default, they put the measured side in the bearing frame: tested apart,
    # tests/test_probe_zeros.py); the metric's composition is what is tested here
    record = replace(record, measurement={**(record.measurement or {}), "zero_tolerance": 0.0, "drift_tolerance": 0.0})
    case = resolve(record)
    rig, chain = case.rig, case.chain
    comparator = Comparator(case)
    if name == "D09":
        assert comparator.hum_lines is not None   # the hum branch is the one tested here
    baseline = default_model(record)
    models = [baseline, baseline.with_effect("contact_friction", {"mu": 0.2})]
    for model in models:
        scenario = scenario_for(model, record.speed0, record.t_fail, record.t_end)
        simulated = result_to_record(simulate(model, scenario, rate=record.rate), noise=False, name="model",
                                     chain=chain)
        fast = comparator.residuals(simulated)
        defined = defined_residuals(comparator, simulated)
        # the simulated side made beforehand (the noise floor's way) gives the same vector
        reused = comparator.residuals(simulated, simulated_side(simulated, rig, comparator.window))
        assert np.array_equal(reused, fast)
        assert fast.shape == defined.shape
        assert np.max(np.abs(fast - defined)) <= 1e-12 * np.max(np.abs(defined))
        assert np.max(np.abs(defined)) > 0   # a different model: residuals to compare


@pytest.mark.parametrize("scales, samples", [(2, 50), (19, 9001), (12, 7)])
def test_the_intersection_of_confidence_intervals_is_the_accumulated_one(scales, samples):
    """denoise._ici_scale, row by row, picks per sample the scale the accumulations along
    the scale axis pick (the rule as written in its docstring), to the index."""
    from rotordrop.analysis.denoise import _ici_scale
    rng = np.random.default_rng(scales * samples)
    # estimates that drift apart with the scale, as at a corner, on some samples only
    stack = rng.normal(0.0, 1.0, (scales, samples)) + np.outer(np.arange(scales), rng.uniform(-2, 2, samples))
    sds = np.sqrt(np.linspace(1.0, 0.1, scales))
    lower = np.maximum.accumulate(stack - 2.5 * sds[:, None], axis=0)
    upper = np.minimum.accumulate(stack + 2.5 * sds[:, None], axis=0)
    accumulated = np.logical_and.accumulate(lower <= upper, axis=0).sum(axis=0) - 1
    found = _ici_scale(stack, sds, 2.5)
    assert np.array_equal(found, accumulated)
    assert np.unique(found).size > 1   # not one scale everywhere: the rule decided something
