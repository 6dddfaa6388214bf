"""The seed paper's indicator validation over a campaign (docs/predictions.md, "The
indicator relation"): does the velocity indicator V_val, computed from positions alone,
tell how hard the rotor hits?  Across drops, per plane and window, V_val of the window
against the impacts in it: their summed impulse (N s) and, where the records have mount
forces, their peak force F_peak (N).  A straight line y = a + b V_val is fitted by least
squares (``scipy.stats.linregress``), with 95 % intervals of a and b (Student t on
n - 2 degrees of freedom) and the 95 % band of the mean line; one point per drop (V_val,a
against the drop's largest impulse or force) gets the same fit when there are three drops
or more.

    relation = indicator_relation([severity_json_1, severity_json_2, ...])
    relation["per_window"]["impulse"]["slope"], ...["slope_interval"]
"""
from __future__ import annotations

import numpy as np
from scipy import stats

CONFIDENCE = 0.95
TARGETS = {"impulse": "N s", "F_peak": "N"}


def window_points(severity: dict, name: str = "") -> list[dict]:
    """Per plane and window holding at least one impact: {"drop", "plane", "t0", "V_val",
    "impulse" (summed), "F_peak" (largest; only with forces)}."""
    points = []
    impacts = severity.get("impacts") or []
    for plane, values in severity["planes"].items():
        for window in values["windows"]:
            t0 = float(window["t0"])
            t1 = float(window.get("t1", t0 + float(severity["window"])))
            inside = [i for i in impacts if i["plane"] == plane and t0 <= float(i["t"]) < t1]
            if not inside:
                continue
            point = {"drop": name, "plane": plane, "t0": t0, "V_val": float(window["V_val"]),
                     "impulse": float(sum(float(i["impulse"]) for i in inside))}
            forces = [float(i["F_peak"]) for i in inside if "F_peak" in i]
            if forces:
                point["F_peak"] = max(forces)
            points.append(point)
    return points


def drop_point(severity: dict, name: str = "") -> dict:
    """One point per drop: V_val,a (mean over the planes) and its largest impulse and force."""
    impacts = severity.get("impacts") or []
    point = {"drop": name, "V_val": float(np.mean([v["V_val_a"] for v in severity["planes"].values()])),
             "impulse": max((float(i["impulse"]) for i in impacts), default=0.0)}
    forces = [float(i["F_peak"]) for i in impacts if "F_peak" in i]
    if forces:
        point["F_peak"] = max(forces)
    return point


def line_fit(x, y, confidence: float = CONFIDENCE) -> dict | None:
    """y = intercept + slope x by least squares with ``confidence`` intervals (None with
    fewer than three points or no spread in x)."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    n = x.size
    if n < 3 or np.ptp(x) == 0:
        return None
    fit = stats.linregress(x, y)
    t = float(stats.t.ppf(0.5 + confidence / 2, n - 2))
    residual_std = float(np.sqrt(np.sum((y - fit.intercept - fit.slope * x) ** 2) / (n - 2)))
    return {"n": int(n), "slope": float(fit.slope), "intercept": float(fit.intercept),
            "slope_interval": [float(fit.slope - t * fit.stderr), float(fit.slope + t * fit.stderr)],
            "intercept_interval": [float(fit.intercept - t * fit.intercept_stderr),
                                   float(fit.intercept + t * fit.intercept_stderr)],
            "r": float(fit.rvalue), "p_value": float(fit.pvalue), "residual_std": residual_std,
            "t_quantile": t, "x_mean": float(x.mean()), "sxx": float(np.sum((x - x.mean()) ** 2)),
            "confidence": confidence}


def with_line(fit: dict | None, x, points: int = 50) -> dict | None:
    """``fit`` with its mean line and 95 % band sampled over the range of ``x`` (plain
    lists, for a page that knows nothing of fits)."""
    if fit is None:
        return None
    grid = np.linspace(float(np.min(x)), float(np.max(x)), points)
    line, low, high = mean_band(fit, grid)
    return {**fit, "line": {"x": grid.tolist(), "mean": line.tolist(), "low": low.tolist(), "high": high.tolist()}}


def mean_band(fit: dict, x) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(line, low, high) of the fitted mean at ``x`` with the fit's confidence."""
    x = np.asarray(x, float)
    line = fit["intercept"] + fit["slope"] * x
    half = fit["t_quantile"] * fit["residual_std"] * np.sqrt(1.0 / fit["n"] + (x - fit["x_mean"]) ** 2 / fit["sxx"])
    return line, line - half, line + half


def indicator_relation(severities: list[dict], names: list[str] | None = None) -> dict:
    """The relation over ``severities`` (severity JSONs of the drops, ``names`` theirs):
    {"per_window": {"points": [...], "impulse": fit, "F_peak": fit or None},
     "per_drop": {"points": [...], "impulse": fit, "F_peak": fit}, "units": ...}."""
    names = names or [s.get("record", f"drop {i + 1}") for i, s in enumerate(severities)]
    out = {"units": {"V_val": "1/s", **TARGETS}, "confidence": CONFIDENCE}
    for level, points in (("per_window", [p for s, n in zip(severities, names) for p in window_points(s, n)]),
                          ("per_drop", [drop_point(s, n) for s, n in zip(severities, names)])):
        entry = {"points": points}
        for target in TARGETS:
            having = [p for p in points if target in p]
            x = [p["V_val"] for p in having]
            entry[target] = with_line(line_fit(x, [p[target] for p in having]), x)
        out[level] = entry
    return out
