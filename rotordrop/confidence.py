"""The level of every interval and band the project reports, and its normal quantile, in
one place (95 %: ASME V&V 20-2009 and the seed paper report 95 % intervals)."""
from __future__ import annotations

from statistics import NormalDist

INTERVAL_LEVEL = 0.95
INTERVAL_Z = NormalDist().inv_cdf(0.5 + INTERVAL_LEVEL / 2.0)   # 1.959964: two-sided, normal
