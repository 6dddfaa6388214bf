"""How much a remainder of correlated samples says: its long-run variance (a sample's
variance as batch means tell it), and the chain's noise model's (white noise through the
probes' low-pass), which ``chain.zeros`` counts the levitated and the fall's samples by."""
from __future__ import annotations

import numpy as np


LEVITATED_BATCH = 25     # samples: the levitated stage's batch means, at least this long (a few times the
                         # correlation time of what its columns leave: the AMB's motion, a probe's filter)
LEVITATED_BATCHES = 32   # ... and at most this many (31 degrees of freedom: no Student widening needed)


def correlation_inflation(left: np.ndarray) -> float:
    """How much less than independent samples a fit's remainder ``left`` says: its long-run
    variance over its variance, from batch means (m var(means) / var(samples), batches of
    m >= LEVITATED_BATCH samples), at least 1.  The levitated samples carry what the
    nuisance columns do not model (a hum line too weak to be listed, the AMB's own
    motion, the probe's filter), and counted as white noise it narrowed the drifts'
    intervals (84 % of them held the truth in the chain matrix, seed 5)."""
    batches = min(LEVITATED_BATCHES, left.size // LEVITATED_BATCH)
    if batches < 4:
        return 1.0
    return max(long_run_variance(left, batches) / max(float(np.var(left)), 1e-300), 1.0)


def noise_inflation(rate: float, bandwidth: float | None, order: int = 1) -> float:
    """The long-run variance of the chain's noise over its variance: white noise through
    the probes' low-pass (the chain's noise model, ``chain.spectrum``), (sum h)^2 / sum h^2
    of the filter's unit-sample response h; 1 without a low-pass.

    What a drift is read through: a slope over the levitated samples averages the noise
    over the whole window, so its variance is the noise's at zero frequency, the long-run
    variance.  Estimated from the levitated remainder alone it comes out low, because the
    fit on [1, t, the free modes, ...] removed the remainder's own low frequencies: with
    white noise of 1 um through a second-order 2148 Hz probe at 20 kHz (662 levitated
    samples, 16 columns) the batch means gave 3.35 where the noise's is 4.65, and the
    drift's interval held its truth 89.5 % of the time (flat prior, 200 records; a lag
    model of the remainder, 3.65).  Measured in 0.11.0 (2026-12-24)."""
    if not bandwidth:
        return 1.0
    from .filters import impulse_response   # here: scipy.signal only where a probe low-pass is known
    h = impulse_response(rate, bandwidth, order)
    return max(float(np.sum(h)) ** 2 / float(np.sum(h * h)), 1.0)


def long_run_variance(left: np.ndarray, batches: int) -> float:
    """A sample's variance as ``batches`` batch means of ``left`` tell it: m var(means) for
    batches of m samples (what white noise's variance is, and more where the samples are
    correlated)."""
    means = np.array([part.mean() for part in np.array_split(left, batches)])
    return float(np.var(means, ddof=1)) * left.size / batches
