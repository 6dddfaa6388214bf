"""The noise part of the floor: what measurement noise alone does to the residual vector
of a perfect model (docs/diagnosis.md)."""
from __future__ import annotations

import numpy as np

from ..analysis.denoise import estimate_noise_sigma
from ..analysis.residuals import residual_vector
from ..analysis.severity import DEFAULT_WINDOW
from ..records import DropRecord
from ..simulation import result_to_record
from ..simulation.measurement import logged_t_fail, measure, measurement_effects

NOISE_SEEDS = tuple(range(101, 109))   # re-measurements for the noise model ...
NOISE_JOBS = 2                         # ... in this many jobs when a pool takes them


# ----- noise: what a perfect model would still show ----------------------------------------------------------------------
def record_noise(record: DropRecord) -> tuple[float, float]:
    """(position noise std, m; speed noise std, rad/s) estimated from the samples."""
    position = np.mean([estimate_noise_sigma(c[p]) for c in (record.x, record.y) for p in record.x])
    return float(position), float(estimate_noise_sigma(record.speed))


def noise_variance(record: DropRecord, result, window: float = DEFAULT_WINDOW, rig=None, pool=None) -> np.ndarray:
    """What measurement noise alone does to the residual vector of a perfect model: per
    residual, its mean square when ``result`` (a noise-free simulation) is re-measured with
    the record's noise (estimated from its samples) NOISE_SEEDS times and compared with the
    noise-free record, plus a quarter of the median, so that a residual noise barely moves
    cannot dominate.  The floor's noise part (fitting/floor.py).
    ``pool``: an Executor that takes the re-measurements in NOISE_JOBS jobs (each costs a
    denoising of both records, ~1 s), so they do not hold up the calling thread."""
    position, speed = record_noise(record)
    rig = rig or result.model.load_rig()
    if pool is None:
        rows = noise_rows(result, position, speed, NOISE_SEEDS, window, rig)
    else:
        jobs = [pool.submit(noise_rows, result, position, speed, NOISE_SEEDS[k::NOISE_JOBS], window, rig)
                for k in range(NOISE_JOBS)]
        rows = np.concatenate([job.result() for job in jobs])
    mean_square = np.mean(rows ** 2, axis=0)
    return mean_square + 0.25 * max(float(np.median(mean_square)), 1e-18)


def noise_rows(result, position: float, speed: float, seeds, window: float, rig) -> np.ndarray:
    """Residual vectors of ``result`` re-measured with noise (one row per seed) against
    the noise-free record.  Module-level: it runs in the workers."""
    clean = result_to_record(result, noise=False, name="noise-free")
    return np.array([residual_vector(_remeasure_with_noise(result, position, speed, seed), clean, window, rig)
                     for seed in seeds])


def _remeasure_with_noise(result, position, speed, seed):
    model = result.model
    return measure(result.t, result.positions, result.speed, result.angle, None, rig_name=model.rig,
                   speed0=result.scenario.speed0, t_fail=logged_t_fail(result), rate=1.0 / (result.t[1] - result.t[0]),
                   position_noise=position, speed_noise=speed, effects=measurement_effects(model),
                   seed=seed, name="noisy")
