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
(``campaign.predict``: the value, the input part propagated from the trend's covariance,
the numerical part, the predictability ensemble, the model-form part when a validation
set one), at the drop's speed (default: the history's last).  An indicator is forecast by
the model, never by extrapolating its own measured values.

A limit L on a family (``D_val_a``: each plane's D_val_a; ``F_peak``: each plane's peak
mount force) is first crossed at the first n where the band's centre reaches L (linear
between grid points); its 95 % interval runs from where the band's upper edge reaches L to
where its lower edge does; "not within N drops" where that does not happen by the horizon.
The family's answer is its first plane to cross.
"""
from __future__ import annotations

import math
import time

import numpy as np

from ..campaign.calibrate import physical_candidate
from ..campaign.calibration_file import CalibrationFile, parts_of
from ..campaign.predict import DATA_SEEDS, MEMBERS, Request, assemble, input_plan, run_all, scenario_runs, unit_of
from ..errors import InputError
from ..model_file import ModelSpec
from ..rig import Scenario
from . import parameters as trend_parameters
from .indicators import FAMILIES, life_indicators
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
    candidate = physical_candidate(base, effects, parameters)
    model = candidate.model(trend_parameters.to_z(candidate, vector))
    own = physical_candidate(model, effects, parameters)     # rig parameters: nominal = their value here
    z = trend_parameters.to_z(own, vector)
    size = len(z)
    return model, CalibrationFile(parts_of(own), list(z), np.zeros((size, size)).tolist()), own


def forecast(tracking: dict, base: ModelSpec, limits: dict, speed0: float | None = None, horizon: int = 20,
             workers=None, progress: bool = False, seed: int = 0) -> dict:
    """The forecast JSON (module doc) of a tracking (``Tracking.to_json()``) of a history
    whose new bearing is ``base``."""
    started = time.perf_counter()
    effects, parameters = tracking["bearing_set"]["effects"], tracking["bearing_set"]["parameters"]
    if not (effects or parameters) or not tracking["drops"]:
        raise ForecastError(f"{tracking.get('source') or tracking['history']}: no drop was calibrated, so there "
                            "is no bearing to forecast")
    if horizon < 1:
        raise ForecastError(f"--horizon must be at least 1 drop, got {horizon}")
    trend, ratio = trend_of(tracking)
    last = tracking["drops"][-1]
    speed = float(speed0 if speed0 is not None else last["conditions"]["speed0"])
    scenario = Scenario(speed, float(last["conditions"]["t_fail"]), float(last.get("t_end", 0.45)))
    numbers = [d["drop"] for d in tracking["drops"]]
    grid = grid_of(numbers, horizon)
    requests, groups = [], []
    for n in grid:
        vector, covariance = trend.at(float(n))
        model, calibration, candidate = model_at(base, effects, parameters, vector)
        j = trend_parameters.jacobian(candidate, calibration.z)
        inverse = np.linalg.pinv(j)
        calibration.covariance_z = (inverse @ covariance @ inverse.T).tolist()
        plan = input_plan(model, calibration, {}, "central", 0, seed)
        requests.append((n, vector, covariance, Request(model, calibration, plan, "central", {}, MEMBERS,
                                                        DATA_SEEDS, tracking.get("window", 0.005), seed)))
        groups.append(scenario_runs(model, plan, {}, scenario, MEMBERS, seed))
    done = run_all(groups, [None] * len(groups), requests[0][3].window, workers, progress)
    wall = time.perf_counter() - started
    points = []
    for (n, vector, covariance, request), outcomes in zip(requests, done):
        prediction = assemble(request, scenario, None, outcomes, wall)
        bands = {name: band.to_json(unit_of(name)) for name, band in prediction.bands.items()
                 if name in life_indicators({k: 0.0 for k in prediction.bands})}
        points.append({"drop": int(n), "measured_drop": int(n) in numbers,
                       "parameters": {name: {"value": float(v), "std": float(math.sqrt(max(c, 0.0)))}
                                      for name, v, c in zip(trend.names, vector, np.diag(covariance))},
                       "indicators": bands, "notes": prediction.notes})
    return {"format": FORMAT, "history": tracking["history"], "source": tracking.get("source"),
            "scenario": {"speed0": scenario.speed0, "t_fail": scenario.t_fail, "t_end": scenario.t_end},
            "last_drop": max(numbers), "horizon": horizon,
            "trend": {"parameters": trend.names, "drifting": trend.drifting, "birge_ratio": math.sqrt(ratio),
                      "chi2": trend.chi2, "dof": trend.dof},
            "points": points, "limits": {name: crossing(points, name, value, max(numbers), horizon)
                                         for name, value in limits.items()},
            "measured": tracking.get("indicators", {}), "simulations": sum(len(g) for g in groups),
            "wall_time": time.perf_counter() - started}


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
        at, early, late = _first(ns, value, limit), _first(ns, high, limit), _first(ns, low, limit)
        per_plane[name] = {"drop": _drop(at), "interval": [_drop(early), _drop(late)]}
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


def _drop(n: float | None) -> int | None:
    """The first whole drop at or after a crossing at ``n``."""
    return None if n is None else int(math.ceil(n - 1e-9))
