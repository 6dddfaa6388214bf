"""A bearing's next drops forecast (docs/life.md, "Forecast"; the API behind ``rotordrop
life forecast``)::

    from rotordrop.life.forecast import forecast
    result = forecast(tracking.to_json(), {"D_val_a": 45.0, "F_peak": 400.0})

The bearing's parameters at drop n come from their trends (``life.trend.joint_trend``: the
generalised least squares of every drop's values with its full covariance; a parameter
that drifts follows a line, one that does not keeps its weighted mean), their covariance
widened by the Birge ratio where the drops scatter more than their intervals say.  At each
n of a grid (the measured drops, every drop of the next five, then further apart to the
horizon) the model with those parameters is predicted as ``rotordrop predict`` predicts
(``rotordrop.prediction``: the value, the input part propagated from the trend's covariance,
the numerical part, the predictability ensemble, and the model-form part, taken from the
history's own drops: ``life.model_form``), at the drop's speed (default: the history's
last).  An indicator is forecast by
the model, never by extrapolating its own measured values.

A limit L on a family (``D_val_a``: each plane's D_val_a; ``F_peak``: each plane's peak
mount force) is first crossed at the first n where the band's centre reaches L; its 95 %
interval runs from where the band's upper edge reaches L to where its lower edge does;
"not within N drops" where that does not happen by the horizon.  Between two predicted
drops the indicator need not be monotone (a drop's motion can change regime), so the
drops inside each crossing's bracket are predicted too (``refinement``), and an end still
between two predicted drops is taken at the bracket's safe side.  The family's answer is
its first plane to cross.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, fields, replace

import numpy as np

from ..campaign.calibrate import physical_candidate
from ..errors import InputError
from ..model_file import ModelSpec
from ..rig import Scenario
from . import parameters as trend_parameters
from .indicators import FAMILIES, life_indicators
from .model_form import comparison_errors, form_line, form_std
from .predictions import CalibrationFile, parts_of, predict_points, unit_of
from .trend import joint_trend

FORMAT = "rotordrop-life-forecast/1"
NEAR = 5                    # every drop of the next NEAR is predicted ...
FAR_STEPS = 4               # ... then this many more, evenly in log(distance), to the horizon


class ForecastError(InputError):
    pass


def parse_limit(text: str) -> tuple[str, float]:
    """``NAME=VALUE`` of a --limit (NAME a family: D_val_a, F_peak)."""
    name, sep, value = text.partition("=")
    if not sep or name not in FAMILIES:
        raise ForecastError(f"--limit {text!r}: give NAME=VALUE with NAME one of {', '.join(FAMILIES)}")
    try:
        number = float(value)
    except ValueError:
        raise ForecastError(f"--limit {text!r}: {value!r} is not a number") from None
    if not math.isfinite(number) or number <= 0:
        raise ForecastError(f"--limit {text!r}: the limit must be a positive number")
    return name, number


def grid_of(numbers: list[int], horizon: int) -> list[int]:
    """The measured drops, each of the next NEAR, then FAR_STEPS more to ``horizon`` drops
    after the last."""
    last = max(numbers)
    far = np.unique(np.round(np.geomspace(NEAR + 1, horizon, FAR_STEPS)).astype(int)) if horizon > NEAR else []
    return sorted(set(numbers) | {last + k for k in range(1, min(NEAR, horizon) + 1)} | {last + int(k) for k in far})


def trend_of(tracking: dict):
    """The joint trend of the tracking's drops (its covariance Birge-widened)."""
    drift = tracking["drift"]
    names = [d["parameter"] for d in drift]
    drifting = [d["drifting"] for d in drift]
    drops = tracking["drops"]
    values = [[d["values"][n] for n in names] for d in drops]
    covariances = [d["covariance"] for d in drops]
    trend = joint_trend(names, drifting, [d["drop"] for d in drops], values, covariances)
    ratio = max(1.0, trend.chi2 / trend.dof) if trend.dof > 0 else 1.0
    trend.covariance = trend.covariance * ratio
    return trend, ratio


def model_at(base: ModelSpec, effects, parameters, vector) -> tuple:
    """(the model with the physical ``vector``, a trend's parameters; the calibration of
    its candidate on that model, its covariance zero for the caller to fill; the
    candidate)."""
    model = trend_parameters.model_with(base, effects, parameters, vector)
    own = physical_candidate(model, effects, parameters)     # rig parameters: nominal = their value here
    z = trend_parameters.to_z(own, vector)
    size = len(z)
    return model, CalibrationFile(parts_of(own), list(z), np.zeros((size, size)).tolist()), own


@dataclass
class Ask:
    """What the user asks of a forecast: the drops' speed (rad/s; default the history's
    last drop's), the horizon (drops after the last), the ensembles' seed."""
    speed0: float | None = None
    horizon: int = 20
    seed: int = 0


def forecast(tracking: dict, base: ModelSpec, limits: dict, ask: Ask | None = None, records: dict | None = None,
             workers=None, progress: bool = False) -> dict:
    """The forecast JSON (module doc) of a tracking (``Tracking.to_json()``) of a history
    whose new bearing is ``base``; ``records``: {drop number: its DropRecord}, the measured
    drops the model-form part is taken from (``life.model_form``; without them it is 0)."""
    started = time.perf_counter()
    ask = ask or Ask()
    effects, parameters = tracking["bearing_set"]["effects"], tracking["bearing_set"]["parameters"]
    if not (effects or parameters) or not tracking["drops"]:
        raise ForecastError(f"{tracking.get('source') or tracking['history']}: no drop was calibrated, so there "
                            "is no bearing to forecast")
    if ask.horizon < 1:
        raise ForecastError(f"--horizon must be at least 1 drop, got {ask.horizon}")
    trend, ratio = trend_of(tracking)
    last = tracking["drops"][-1]
    ahead = Scenario(float(ask.speed0 if ask.speed0 is not None else last["conditions"]["speed0"]),
                     float(last["conditions"]["t_fail"]), float(last.get("t_end", 0.45)))
    run = _Forecaster(tracking, base, trend, ahead, ask, records or {}, (workers, progress))
    done = run.predict(grid_of(list(run.conditions), ask.horizon))
    lines = {name: form_line(rows) for name, rows in comparison_errors(
        [(n, prediction.bands) for n, _, _, prediction, record in done if record is not None]).items()}
    points = [_point(n, v, c, prediction, lines, trend.names, n in run.conditions) for n, v, c, prediction, _ in done]
    last_drop = max(run.conditions)
    extra = refinement(points, limits, last_drop)
    if extra:                         # the brackets of each crossing filled in, drop by drop
        points = sorted(points + [_point(n, v, c, prediction, lines, trend.names, False)
                                  for n, v, c, prediction, _ in run.predict(extra)], key=lambda p: p["drop"])
    reach = max(p["drop"] for p in points) - last_drop     # the horizon, or where the trend leaves the range
    return {"format": FORMAT, "history": tracking["history"], "source": tracking.get("source"),
            "scenario": {"speed0": ahead.speed0, "t_fail": ahead.t_fail, "t_end": ahead.t_end},
            "last_drop": last_drop, "horizon": ask.horizon, "reach": reach,
            "trend": {"parameters": trend.names, "drifting": trend.drifting, "birge_ratio": math.sqrt(ratio),
                      "chi2": trend.chi2, "dof": trend.dof},
            "model_form": {"from": "the history's measured drops: E = S - D (like with like), its line against "
                                   "drop number (docs/life.md)", "lines": lines},
            "points": points, "limits": {name: crossing(points, name, value, last_drop, reach)
                                         for name, value in limits.items()},
            "measured": tracking.get("indicators", {}), "notes": list(dict.fromkeys(run.notes)),
            "simulations": run.simulations,
            "wall_time": time.perf_counter() - started}


@dataclass
class _Forecaster:
    """What every prediction of one forecast shares."""
    tracking: dict
    base: ModelSpec
    trend: object
    ahead: Scenario
    ask: Ask
    records: dict
    pool: tuple                   # (workers, progress)

    def __post_init__(self):
        self.conditions = {d["drop"]: d for d in self.tracking["drops"]}
        self.notes, self.simulations = [], 0

    def predict(self, grid: list) -> list[tuple]:
        """(n, parameters, their covariance, the Prediction, the measured record or None)
        per drop number of ``grid``, up to where the trend leaves the model's range."""
        set_ = self.tracking["bearing_set"]
        rows, points = [], []
        for n in grid:
            vector, covariance = self.trend.at(float(n))
            try:
                model, calibration = _calibrated(self.base, set_["effects"], set_["parameters"], vector, covariance)
            except InputError as err:         # the trend has left a parameter's physical range
                self.notes.append(f"from drop {n} on the trend leaves the model's range ({err}): not forecast further")
                break
            measured = n in self.conditions
            scenario = _measured_scenario(self.conditions[n]) if measured else self.ahead
            rows.append((n, vector, covariance, model))
            points.append((model, calibration, scenario, self.records.get(n) if measured else None))
        if not points:
            return []
        done, simulations = predict_points(points, self.tracking.get("window", 0.005), self.ask.seed, *self.pool)
        self.simulations += simulations
        return [(n, vector, covariance, on_the_rigs_clearance(prediction, model, self.base), point[3])
                for (n, vector, covariance, model), prediction, point in zip(rows, done, points)]


REFINE_PER_BRACKET = 6      # drops predicted inside one crossing's bracket, at most


def refinement(points: list[dict], limits: dict, last: int) -> list[int]:
    """The drops between two predicted ones where a band's centre or edge first reaches a
    limit (each bracket's inner drops, at most REFINE_PER_BRACKET evenly spread)."""
    future = [p for p in points if p["drop"] > last]
    ns = [p["drop"] for p in future]
    extra = set()
    for family, limit in limits.items():
        names = {name for p in future for name in p["indicators"] if name.split(".")[0] == family}
        for name in names:
            for key in ("value", "low", "high"):
                ys = [p["indicators"][name][key] for p in future]
                k = next((i for i, y in enumerate(ys) if y >= limit), None)
                if k is not None and k > 0 and ns[k] - ns[k - 1] > 1:
                    inner = np.arange(ns[k - 1] + 1, ns[k])
                    extra |= {int(v) for v in np.unique(np.round(np.linspace(inner[0], inner[-1],
                                                                             min(len(inner), REFINE_PER_BRACKET))))}
    return sorted(extra - set(ns))


def on_the_rigs_clearance(prediction, model: ModelSpec, base: ModelSpec):
    """``prediction`` with its path indicators (D_val_a.P) over the new bearing's clearance
    (``base``'s, the rig file's) instead of the worn one of ``model``: a life measures every
    drop's path with one yardstick, as its records are measured (``life.indicators``) and
    a limit is set.  D_val_a is a path over the clearance, so the band and every part scale
    by c_model / c_base (on W06, 260 / 250 um: 38.27 becomes 39.80, its truth 39.82)."""
    factor = model.load_rig().backup_bearing_model.clearance / base.load_rig().backup_bearing_model.clearance
    if factor == 1.0:
        return prediction
    for name, band in prediction.bands.items():
        if name.split(".")[0] == "D_val_a":
            prediction.bands[name] = _scaled(band, factor)
    return prediction


def _scaled(band, factor: float):
    def times(value):
        return None if value is None else (tuple(v * factor for v in value) if isinstance(value, tuple)
                                           else value * factor)
    return replace(band, **{f.name: times(getattr(band, f.name)) for f in fields(band)})


def _measured_scenario(drop: dict) -> Scenario:
    """A measured drop's own conditions: its speed, logged failure instant and end."""
    c = drop["conditions"]
    return Scenario(float(c["speed0"]), float(c["t_fail"]), float(drop.get("t_end", 0.45)))


def _calibrated(base, effects, parameters, vector, covariance) -> tuple:
    """(the model at a trend's ``vector``, its calibration with the trend's covariance
    carried into the candidate's z)."""
    model, calibration, candidate = model_at(base, effects, parameters, vector)
    inverse = np.linalg.pinv(trend_parameters.jacobian(candidate, calibration.z))
    calibration.covariance_z = (inverse @ covariance @ inverse.T).tolist()
    return model, calibration


def _point(n, vector, covariance, prediction, lines: dict, names: list, measured: bool) -> dict:
    """One drop number's parameters and indicator bands, the model-form part set from the
    history's comparison errors where no calibration gave one."""
    bands = {}
    for name, band in prediction.bands.items():
        if name not in life_indicators({name: 0.0}):
            continue
        if not band.model_form and name in lines:
            band.model_form = form_std(lines[name], float(n))
        bands[name] = band.to_json(unit_of(name))
    return {"drop": int(n), "measured_drop": measured,
            "parameters": {name: {"value": float(v), "std": float(math.sqrt(max(c, 0.0)))}
                           for name, v, c in zip(names, vector, np.diag(covariance))},
            "indicators": bands, "notes": [note for note in prediction.notes if not lines or
                                           not note.startswith("no model-form allowance")]}


def _first(ns, ys, limit) -> float | None:
    """The first n where the piecewise-linear ys reaches ``limit`` (None if never)."""
    for k in range(len(ns)):
        if ys[k] >= limit:
            if k == 0:
                return float(ns[0])
            return float(ns[k - 1] + (limit - ys[k - 1]) / (ys[k] - ys[k - 1]) * (ns[k] - ns[k - 1]))
    return None


def crossing(points: list[dict], family: str, limit: float, last: int, horizon: int) -> dict:
    """When ``family``'s first plane crosses ``limit`` (module doc), per plane and overall."""
    future = [p for p in points if p["drop"] > last]
    ns = [p["drop"] for p in future]
    planes = sorted({name for p in future for name in p["indicators"] if name.split(".")[0] == family})
    per_plane = {}
    for name in planes:
        value = [p["indicators"][name]["value"] for p in future]
        low = [p["indicators"][name]["low"] for p in future]
        high = [p["indicators"][name]["high"] for p in future]
        at = _first(ns, value, limit)
        per_plane[name] = {"drop": _drop(at), "interval": [_bracket(ns, high, limit, early=True),
                                                           _bracket(ns, low, limit, early=False)]}
    if not per_plane:
        return {"limit": limit, "answer": f"no {family} indicator in the forecast"}
    first = min(per_plane.values(), key=lambda c: (c["interval"][0] is None, c["interval"][0] or 0,
                                                  c["drop"] is None, c["drop"] or 0))
    if first["interval"][0] is None:
        answer = f"not within {horizon} drop{'s' if horizon != 1 else ''} (after drop {last})"
    else:
        low, high = first["interval"]
        answer = (f"drop {first['drop'] if first['drop'] is not None else f'> {last + horizon}'}"
                  f" (95 %: {low} .. {high if high is not None else f'not within {horizon} drops'})")
    return {"limit": limit, "first_crossing": first, "planes": per_plane, "answer": answer}


def _bracket(ns, ys, limit, early: bool) -> int | None:
    """The interval's end from the first predicted drop n_k where ``ys`` (a band's edge)
    reaches ``limit``: the upper edge may have crossed just after the drop before it
    (early: n_{k-1} + 1), the lower edge has crossed by n_k (late: n_k).  None if never."""
    k = next((i for i, y in enumerate(ys) if y >= limit), None)
    if k is None:
        return None
    return int(ns[k - 1] + 1) if early and k > 0 else int(ns[k])


def _drop(n: float | None) -> int | None:
    """The first whole drop at or after a crossing at ``n``."""
    return None if n is None else int(math.ceil(n - 1e-9))
