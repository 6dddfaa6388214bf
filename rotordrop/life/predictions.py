"""The one door of the life room into the prediction machinery (``campaign.predict``,
``campaign.bands``, ``campaign.calibration_file``): every name the forecast takes from it
passes here, so that where that machinery lives is one module's business.

    predictions, simulations = predict_points([(model, calibration, scenario, record_or_None), ...], window)

Each point is one model with its calibration (the trend's parameters and covariance at
one drop number) predicted in one scenario, every point's simulations submitted to one
worker pool at once (``run_all``), each assembled as ``rotordrop predict`` assembles a
prediction (the value, the input, numerical and predictability parts, with a record the
data part and E = S - D).
"""
from __future__ import annotations

from ..campaign.bands import Z95
from ..campaign.calibration_file import CalibrationFile, parts_of
from ..campaign.predict import (DATA_SEEDS, MEMBERS, Request, assemble, indicator_values, input_plan, run_all,
                                scenario_runs, unit_of)

__all__ = ["CalibrationFile", "Z95", "indicator_values", "parts_of", "predict_points", "unit_of"]


def predict_points(points: list, window: float, seed: int = 0, workers=None, progress: bool = False) -> tuple:
    """(one ``Prediction`` per (model, calibration, scenario, record or None) of
    ``points``, the simulations run)."""
    requests, groups = [], []
    for model, calibration, scenario, _ in points:
        plan = input_plan(model, calibration, {}, "central", 0, seed)
        requests.append(Request(model, calibration, plan, "central", {}, MEMBERS, DATA_SEEDS, window, seed))
        groups.append(scenario_runs(model, plan, {}, scenario, MEMBERS, seed))
    records = [record for *_, record in points]
    done = run_all(groups, records, window, workers, progress)
    return [assemble(request, scenario, record, outcomes, 0.0)
            for request, (_, _, scenario, record), outcomes in zip(requests, points, done)], \
        sum(len(group) for group in groups)
