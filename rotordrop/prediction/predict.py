"""Predict a drop's severity indicators with 95 % bands (docs/predictions.md; the API
behind ``rotordrop predict``)::

    from rotordrop.prediction.predict import predict
    prediction = predict(model, read_calibration("fitted.toml"), Scenario(1047.2, 0.05, 0.45))
    prediction.bands["D_val_a.A"].half_width, prediction.to_json()

One prediction is a set of co-simulations submitted together to a worker pool
(``rotordrop.workers.pool``): the model itself (the value), the input propagation, a
rerun at a tighter master tolerance and an ensemble of nudged twins (``plan``), run in
one pool (``run``) and made into bands part by part (``assemble``).  With a record, the
model's own simulation is also measured as that record was (its chain, the rig's noise,
several seeds) and denoised as ``severity`` does: the spread of those is the data part
u_D, their mean the comparable S.
"""
from __future__ import annotations

import time

from ..model_file import ModelSpec
from ..records import DropRecord
from ..rig import Scenario
from .assemble import Prediction, Request, assemble
from .calibration_file import CalibrationFile
from .plan import PredictionOptions, input_plan, scenario_runs
from .run import run_all
from .settings import apply_settings


def predict(model: ModelSpec, calibration: CalibrationFile | None, scenario: Scenario,
            record: DropRecord | None = None, workers=None, progress: bool = False,
            options: PredictionOptions | None = None) -> Prediction:
    """The indicators of ``model`` in ``scenario`` with their 95 % bands, part by part,
    compared with ``record`` if given (module doc)."""
    return predict_many(model, calibration, [scenario], [record], workers, progress, options)[0]


def predict_many(model: ModelSpec, calibration: CalibrationFile | None, scenarios: list[Scenario],
                 records: list | None = None, workers=None, progress: bool = False,
                 options: PredictionOptions | None = None) -> list[Prediction]:
    """One prediction per scenario, every simulation submitted to one pool at once.
    ``records[i]`` (or None): the record scenario i is compared with (the data part);
    ``options``: the method, the --set values, the ensembles' sizes, the seed."""
    options = (options or PredictionOptions()).checked(model)
    records = list(records or [None] * len(scenarios))
    started = time.perf_counter()
    plan = input_plan(model, calibration, options)
    base = apply_settings(model, options.settings)
    runs = [scenario_runs(base, plan, s, record.rate if record is not None else None, options)
            for s, record in zip(scenarios, records)]
    done = run_all(runs, workers, progress)
    wall = time.perf_counter() - started
    request = Request(base, calibration, plan, options)
    return [assemble(request, scenario, record, outcomes, wall)
            for scenario, record, outcomes in zip(scenarios, records, done)]
