"""The level of every interval and band the project reports, and its normal quantile, in
one place (95 %: ASME V&V 20-2009 and the seed paper report 95 % intervals)."""
from __future__ import annotations

from statistics import NormalDist

INTERVAL_LEVEL = 0.95


def two_sided_quantile(level: float) -> float:
    """The standard normal's quantile of a two-sided interval at ``level`` (1.96 at 0.95)."""
    return NormalDist().inv_cdf(0.5 + level / 2.0)


INTERVAL_Z = two_sided_quantile(INTERVAL_LEVEL)   # 1.959964
