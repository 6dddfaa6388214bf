"""The severity indicators a bearing's life is judged by (docs/life.md, "Indicators"):
per plane the normalised path D_val_a (``analysis.severity``) and the peak mount force
F_peak (N), measured on each drop's record (denoised as ``rotordrop severity`` does) and
trended against drop number (``life.trend.indicator_trend``: their own errors are not
known, so the scatter about the line is what the slope's interval is made of)."""
from __future__ import annotations

from ..analysis.severity import DEFAULT_WINDOW, severity_indicators
from .predictions import indicator_values, unit_of
from .trend import indicator_trend

FAMILIES = ("D_val_a", "F_peak")      # what a --limit may name: each plane's indicator of the family


def life_indicators(values: dict) -> dict[str, float]:
    """The families' indicators of a flat indicator map (``prediction.indicators.indicator_values``)."""
    return {name: v for name, v in values.items() if name.split(".")[0] in FAMILIES}


def measured(record, rig, window: float = DEFAULT_WINDOW) -> dict[str, float]:
    """The life indicators of one measured record, its paths over ``rig``'s clearance."""
    return life_indicators(indicator_values(severity_indicators(record, rig, window=window)))


def indicator_table(history, window: float = DEFAULT_WINDOW) -> dict:
    """{indicator: {"unit", "drops": [{"drop", "value"}], "trend"}} over the history's drops,
    every path over the new bearing's clearance (the history model's rig: the forecast's
    yardstick too, ``forecast.on_the_rigs_clearance``)."""
    rig = history.model.load_rig()
    per_drop = [(d.number, measured(d.record, rig, window)) for d in history.drops]
    names = sorted({name for _, values in per_drop for name in values})
    out = {}
    for name in names:
        rows = [(n, values[name]) for n, values in per_drop if name in values]
        out[name] = {"unit": unit_of(name), "drops": [{"drop": n, "value": v} for n, v in rows],
                     "trend": indicator_trend([n for n, _ in rows], [v for _, v in rows])}
    return out
