"""The one door of the life room into the prediction machinery (``rotordrop.prediction``): every name the forecast takes from it
passes here, so that where that machinery lives is one module's business.

    predictions, simulations = predict_points([(model, calibration, scenario, record_or_None), ...], window)

Each point is one model with its calibration (the trend's parameters and covariance at
one drop number) predicted in one scenario, every point's simulations submitted to one
worker pool at once (``run_all``), each assembled as ``rotordrop predict`` assembles a
prediction (the value, the input, numerical and predictability parts, with a record the
data part and E = S - D).
"""
from __future__ import annotations

from ..prediction.assemble import Request, assemble
from ..prediction.calibration_file import CalibrationFile, parts_of
from ..prediction.indicators import indicator_values, unit_of
from ..prediction.plan import PredictionOptions, input_plan, scenario_runs
from ..prediction.run import run_all

__all__ = ["CalibrationFile", "indicator_values", "parts_of", "predict_points", "unit_of"]


def predict_points(points: list, window: float, seed: int = 0, workers=None, progress: bool = False) -> tuple:
    """(one ``Prediction`` per (model, calibration, scenario, record or None) of
    ``points``, the simulations run)."""
    options = PredictionOptions(window=window, seed=seed)
    requests, groups = [], []
    for model, calibration, scenario, record in points:
        plan = input_plan(model, calibration, options)
        requests.append(Request(model, calibration, plan, options))
        groups.append(scenario_runs(model, plan, scenario, record.rate if record is not None else None, options))
    done = run_all(groups, workers, progress)
    return [assemble(request, scenario, record, outcomes, 0.0)
            for request, (_, _, scenario, record), outcomes in zip(requests, points, done)], \
        sum(len(group) for group in groups)
