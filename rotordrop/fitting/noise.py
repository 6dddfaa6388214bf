"""The noise part of the floor: what measurement noise alone does to the residual vector
of a perfect model (docs/diagnosis.md).  The noise is re-made with the record's own
spectrum: white noise of the record's pre-filter level through the measurement chain's
low-pass (``chain.spectrum``, docs/records.md)."""
from __future__ import annotations

import numpy as np

from ..analysis.comparator import Comparator
from ..analysis.prepared import simulated_side
from ..analysis.severity import DEFAULT_WINDOW
from ..chain.instruments import Instruments, TrueMotion, logged_t_fail, measure, measurement_effects, sampling_rate
from ..chain.model import MeasurementChain, record_chain
from ..chain.resolved import resolve
from ..chain.spectrum import estimate_noise_sigma, white_noise_sigma
from ..records import DropRecord
from ..simulation import result_to_record
from .policy import DEFAULT_POLICY

FIRST_SEED = 101    # the re-measurements' seeds: FIRST_SEED, FIRST_SEED + 1, ... (the policy's noise_seeds of them)
NOISE_JOBS = 2      # ... in this many jobs when a pool takes them


# ----- noise: what a perfect model would still show ----------------------------------------------------------------------
def record_noise(record: DropRecord, chain: MeasurementChain | None = None) -> tuple[float, float]:
    """(position noise std, m; speed noise std, rad/s) estimated from the samples: the
    position noise as white noise before the chain's low-pass (``white_noise_sigma``),
    the speed noise none behind a tachometer (a pulse timer)."""
    position = white_noise_sigma(record, chain)
    speed = 0.0 if chain is not None and chain.is_tachometer else estimate_noise_sigma(record.speed)
    return float(position), float(speed)


def noise_variance(record: DropRecord, result, window: float = DEFAULT_WINDOW, rig=None, pool=None,
                   chain: MeasurementChain | None = None, seeds: int = DEFAULT_POLICY.noise_seeds) -> np.ndarray:
    """What measurement noise alone does to the residual vector of a perfect model: per
    residual, its mean square when ``result`` (a noise-free simulation) is re-measured
    through ``chain`` (default: the record's, ``record_chain``) with the record's noise
    (estimated from its samples, of the record's spectrum) ``seeds`` times and compared
    with the noise-free record through the same chain, plus a quarter of the median, so
    that a residual noise barely moves cannot dominate.  The floor's noise part
    (fitting/floor.py).
    ``pool``: an Executor that takes the re-measurements in NOISE_JOBS jobs (each costs a
    denoising of both records, ~1 s), so they do not hold up the calling thread."""
    rig = rig or result.model.load_rig()
    chain = chain or record_chain(record, rig)
    position, speed = record_noise(record, chain)
    start = float(record.t[0])        # a DAQ export may start after t = 0: compare on its span
    every = tuple(range(FIRST_SEED, FIRST_SEED + seeds))
    if pool is None:
        rows = noise_rows(result, position, speed, every, window, rig, chain, start)
    else:
        jobs = [pool.submit(noise_rows, result, position, speed, every[k::NOISE_JOBS], window, rig, chain,
                            start)
                for k in range(NOISE_JOBS)]
        rows = np.concatenate([job.result() for job in jobs])
    mean_square = np.mean(rows ** 2, axis=0)
    return mean_square + 0.25 * max(float(np.median(mean_square)), 1e-18)


def noise_rows(result, position: float, speed: float, seeds, window: float, rig,
               chain: MeasurementChain, start: float = 0.0) -> np.ndarray:
    """Residual vectors of ``result`` re-measured with noise through ``chain`` (one row
    per seed) against the noise-free record through the same chain, both from ``start``
    (s: the record's first sample) on.  Module-level: it runs in the workers."""
    clean = result_to_record(result, noise=False, name="noise-free", chain=chain).since(start)
    side = simulated_side(clean, rig, window)   # the noise-free side denoised once, not once per seed
    return np.array([Comparator(resolve(_remeasure_with_noise(result, position, speed, seed, chain).since(start),
                                        rig, chain), window).residuals(clean, side)
                     for seed in seeds])


def _remeasure_with_noise(result, position, speed, seed, chain):
    model = result.model
    instruments = Instruments(model.rig, result.scenario.speed0, logged_t_fail(result), sampling_rate(result.t),
                              position, speed, chain=chain)
    return measure(TrueMotion.of(result, with_forces=False), instruments, measurement_effects(model), seed, "noisy")
