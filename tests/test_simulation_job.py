"""fitting/simulation_job.py: the one co-simulation job of the project, which a
diagnosis's evaluations (``EvaluationJob``) and a prediction's runs (``IndicatorJob``)
both run.

- a variant (floor.VARIANTS, the scan's, the evaluator's step bound) becomes the job's
  master options and scenario as documented: the tolerance scaled, the step bounded, the
  speed nudged, the model's failure-instant offset applied;
- the effects a worker does not know travel with the job, taken where it is made;
- an evaluation's kept simulation is the very simulation the plain job makes of the
  same model and scenario, and its residuals are the record's against that simulation."""
import pickle

import numpy as np
import pytest

from orchestrator.masters.adaptive import DEFAULT_TOLERANCE
from rotordrop.chain.model import MeasurementChain
from rotordrop.chain.resolved import ResolvedRecord, resolve
from rotordrop.effects import CATALOG, Effect, EffectParameter, register_effect
from rotordrop.fitting.floor import VARIANTS
from rotordrop.fitting.simulation_job import (EvaluationJob, IndicatorJob, SimulationJob, evaluation_job,
                                              indicator_job, residual_function, variant_options)
from rotordrop.model_file import ModelSpec
from rotordrop.rig import Scenario
from rotordrop.simulation import result_to_record, scenario_for, simulate_record

SHORT = Scenario(1047.2, 0.01, 0.035)


def test_a_variant_becomes_the_masters_options():
    assert variant_options(None) == {} and variant_options({"speed0_offset": 3.0}) == {}
    tight = variant_options(VARIANTS["tight"])
    assert tight["tolerance"] == pytest.approx(DEFAULT_TOLERANCE * VARIANTS["tight"]["tolerance_factor"])
    assert tight["max_step"] == VARIANTS["tight"]["max_step"]
    assert variant_options({"max_step": 1e-4}) == {"max_step": 1e-4}


def sets_nothing(values: dict) -> dict:
    return {}


class Record:
    name, path, rate = "job-record", None, 20000.0
    speed0, t_fail, t_end = 900.0, 0.05, 0.3


def test_an_evaluations_simulation_is_the_records_scenario_with_the_variant():
    model = ModelSpec(t_fail_offset=2e-4)
    job = EvaluationJob(model, ResolvedRecord(Record(), None, MeasurementChain(), {}, None, None), keep_result=True,
                        variant={"speed0_offset": 1.5, "tolerance_factor": 0.5, "max_step": 5e-5})
    simulation = job.simulation()
    assert simulation.scenario == Scenario(901.5, 0.05 + 2e-4, 0.3)
    assert simulation.rate == 20000.0 and simulation.keep_result
    assert simulation.tolerance == pytest.approx(0.5 * DEFAULT_TOLERANCE) and simulation.max_step == 5e-5
    plain = EvaluationJob(model, ResolvedRecord(Record(), None, MeasurementChain(), {}, None, None)).simulation()
    assert (plain.tolerance, plain.max_step, plain.keep_result) == (None, None, False)


def test_effects_a_worker_does_not_know_travel_with_the_job():
    effect = Effect("test_job_effect", "an effect defined here, unknown to a spawned worker",
                    (EffectParameter("k", "1", 0.0, 1.0, 0.0, 0.5),), sets_nothing)
    register_effect(effect)
    try:
        model = ModelSpec().with_effect("test_job_effect", {"k": 0.5}).with_effect("contact_friction", {"mu": 0.1})
        for job in (SimulationJob(model, SHORT), EvaluationJob(model, ResolvedRecord(Record(), None, MeasurementChain(), {}, None, None))):
            assert [e.name for e in job.shipped_effects] == ["test_job_effect"]      # not the built-in one
            assert [e.name for e in pickle.loads(pickle.dumps(job)).shipped_effects] == ["test_job_effect"]
        assert EvaluationJob(model, ResolvedRecord(Record(), None, MeasurementChain(), {}, None, None)).simulation().shipped_effects[0].name == "test_job_effect"
    finally:
        CATALOG.pop("test_job_effect", None)       # keep the catalog as other tests expect it
    assert SimulationJob(ModelSpec(), SHORT).shipped_effects == ()


def test_an_evaluation_and_a_prediction_run_the_same_simulation():
    truth = ModelSpec().with_effect("contact_friction", {"mu": 0.12})
    record = simulate_record(truth, SHORT, noise=True, seed=3, name="job-twin")
    model = ModelSpec().with_effect("contact_friction", {"mu": 0.1})
    case = resolve(record)
    residuals, kept, (shift, sigma) = evaluation_job(EvaluationJob(model, case, keep_result=True))
    scenario = scenario_for(model, record.speed0, record.t_fail, record.t_end)
    plain = SimulationJob(model, scenario, record.rate).run()
    assert (shift, sigma) == (0.0, 0.0)
    for plane in "AB":
        assert np.array_equal(kept.positions[plane][1], plain.positions[plane][1])
    expected = residual_function(case, 0.005)(result_to_record(plain, noise=False, name="job-twin-model"))
    assert np.array_equal(residuals, expected) and np.sqrt(np.mean(residuals ** 2)) > 0
    severity, none = indicator_job(IndicatorJob(SimulationJob(model, scenario, record.rate)))
    assert none is None and set(severity["planes"]) == {"A", "B"}


def test_a_model_thrown_out_of_the_bearing_fails_its_evaluation_instead_of_being_set_aside():
    """A record's samples beyond POSITION_LIMIT are a logging fault (set aside with a
    warning); a model's are its rotor leaving the bearing: ``left_the_bearing`` raises,
    naming the column and the instant, and the evaluator then scores the model failed."""
    import warnings
    from rotordrop.fitting.simulation_job import DivergedSimulation, left_the_bearing
    from rotordrop.records import POSITION_LIMIT, DropRecord
    t = np.arange(200) / 10000.0
    inside = np.full(t.size, 0.9 * POSITION_LIMIT)
    thrown = np.where(t >= 0.0123, 2.0 * POSITION_LIMIT, 0.0)

    def record(y_b):
        return DropRecord(name="m", t=t, x={"A": inside, "B": inside}, y={"A": inside, "B": y_b},
                          speed=np.full(t.size, 1000.0), rig="reference", speed0=1000.0, t_fail=0.005, rate=10000.0)

    with warnings.catch_warnings():
        warnings.simplefilter("error")          # no RecordWarning either way
        left_the_bearing(record(inside))
        with pytest.raises(DivergedSimulation, match=r"y_B .* from t = 0\.0123 s"):
            left_the_bearing(record(thrown))
        with pytest.raises(DivergedSimulation, match="y_B"):
            left_the_bearing(record(np.where(t > 0.01, np.nan, 0.0)))
