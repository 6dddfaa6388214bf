"""The model-form part of a life forecast's band, from the history's own drops (docs/life.md,
"The model-form part").

At each measured drop the forecast's model (the trend's parameters at that drop) is
measured as the drop's record was (``prediction.assemble``'s data part: the record's chain,
the rig's noise, several seeds, denoised as ``severity`` does) and compared with it, like
with like: E_i = S_i - D_i, V&V 20's comparison error.  What the model's form leaves is
what E_i does not owe to the band's other parts; on a wearing bearing it can grow with
the wear, so E is trended against drop number:
the ordinary least-squares line of E_i on n_i (its mean, with fewer than 3 drops), and at
drop n

    u_form(n)^2 = max(0, E(n)^2 + k^2 (se(n)^2 + s_r^2) - mean(u_val,i^2 + u_pred,i^2)),

E(n) the line's value (a bias the forecast does not correct, so it counts whole), se(n)
its standard error, s_r the scatter about it (a new drop's E scatters so), k =
t_{0.975, N-2} / 1.96 (few drops: the Student-t width carried into the band's 1.96), less
what the band's validation and predictability parts already hold.
"""
from __future__ import annotations

import math

import numpy as np
from scipy import stats

from ..confidence import INTERVAL_Z


def comparison_errors(points: list) -> dict:
    """{indicator: [(n, E, u_val^2 + u_pred^2)]} of the measured drops' bands
    (``bands.Band`` with their record's data part)."""
    out = {}
    for n, bands in points:
        for name, band in bands.items():
            if band.error is not None:
                out.setdefault(name, []).append((float(n), float(band.error),
                                                 band.u_val ** 2 + band.predictability ** 2))
    return out


def form_line(rows: list) -> dict | None:
    """The line (or mean) of E against drop number, and what u_form needs of it."""
    if not rows:
        return None
    n, e, held = (np.array(c, float) for c in zip(*rows))
    if len(n) >= 3 and np.ptp(n) > 0:
        fit = stats.linregress(n, e)
        residual = e - (fit.intercept + fit.slope * n)
        s_r = math.sqrt(float(np.sum(residual ** 2)) / (len(n) - 2)) if len(n) > 2 else 0.0
        k = float(stats.t.ppf(0.975, len(n) - 2)) / INTERVAL_Z if len(n) > 2 else 1.0
        return {"intercept": float(fit.intercept), "slope": float(fit.slope), "n_mean": float(np.mean(n)),
                "sxx": float(np.sum((n - np.mean(n)) ** 2)), "count": int(len(n)), "s_r": s_r, "k": k,
                "held": float(np.mean(held)), "drops": [[float(a), float(b)] for a, b in zip(n, e)]}
    s_r = float(np.std(e, ddof=1)) if len(e) > 1 else 0.0
    return {"intercept": float(np.mean(e)), "slope": 0.0, "n_mean": float(np.mean(n)), "sxx": 0.0,
            "count": int(len(n)), "s_r": s_r, "k": 1.0, "held": float(np.mean(held)),
            "drops": [[float(a), float(b)] for a, b in zip(n, e)]}


def form_std(line: dict | None, n: float) -> float:
    """u_form at drop number ``n`` (module doc); 0 without a line."""
    if line is None:
        return 0.0
    value = line["intercept"] + line["slope"] * n
    count = line["count"]
    se2 = line["s_r"] ** 2 * (1.0 / count + ((n - line["n_mean"]) ** 2 / line["sxx"] if line["sxx"] > 0 else 0.0))
    total = value ** 2 + line["k"] ** 2 * (se2 + line["s_r"] ** 2) - line["held"]
    return math.sqrt(max(0.0, total))
