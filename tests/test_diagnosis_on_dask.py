"""Diagnosis and calibration can send their simulations to dask, the engine of sweeps
(``ROTORDROP_SCHEDULER``), with the same results as the local process pool."""
import numpy as np
import pytest

from rotordrop.fitting.evaluator import Evaluator
from rotordrop.model_file import ModelSpec
from rotordrop.simulation import scenario_for, simulate_record
from rotordrop.workers.pool import shutdown_pools


def test_evaluations_on_dask_equal_those_of_the_process_pool(fmu_paths, reference_rig, monkeypatch):
    model = ModelSpec().with_effect("contact_friction", {"mu": 0.1})
    record = simulate_record(model, scenario_for(model, t_end=0.07), name="dask_check")
    candidates = [ModelSpec(), model]
    local = Evaluator(record, workers=2)
    expected = [local.evaluate(m).error for m in candidates]
    shutdown_pools()
    monkeypatch.setenv("ROTORDROP_SCHEDULER", "local")
    try:
        on_dask = Evaluator(record, workers=2)
        assert type(on_dask.pool.inner).__module__.startswith("distributed")   # in a Ctrl-C-able wrapper
        errors = [on_dask.evaluate(m).error for m in candidates]
    finally:
        shutdown_pools()
    assert errors == pytest.approx(expected, rel=1e-12)
    assert errors[1] < 1e-6 < errors[0]    # the true model explains its own record
    assert np.isfinite(errors).all()
