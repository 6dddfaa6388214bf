"""The scan's cheaper simulations (scan.SCAN_VARIANT: a looser master tolerance and twice
the evaluations' step bound) keep what the scan needs: the order of the scan points
of a candidate, with a fidelity error far below the differences between them."""
from dataclasses import replace

import numpy as np
import pytest

from rotordrop.fitting.calibrate import effect_candidate
from rotordrop.fitting.evaluator import ALIGN_ONSET, Evaluator
from rotordrop.fitting.simulation_job import EvaluationJob, evaluation_job
from rotordrop.fitting.scan import SCAN_VARIANT, scan_points
from rotordrop.model_file import ModelSpec
from rotordrop.simulation import scenario_for, simulate_record
from rotordrop.fitting.evaluator import EVALUATION_MAX_STEP
from rotordrop.fitting.floor import VARIANTS
from rotordrop.simulation.cosim import CONTACT_MAX_STEP

T_END = 0.15


@pytest.fixture(scope="module")
def friction_record():
    truth = ModelSpec().with_effect("contact_friction", {"mu": 0.15})
    record = simulate_record(truth, scenario_for(truth, t_end=T_END), noise=True, seed=5, name="scan-fidelity")
    # the simulations' fidelity, apart from the gains' profile: with the gains profiled on the fall the
    # scan's coarse and nominal scores of the same point differ by up to 0.39 of the points' spacing
    # (0.7.0; the order kept), as the wrong models' gains, fitted to a chaotic fall, differ between them
    return replace(record, measurement={**(record.measurement or {}), "gain_tolerance": 0.0})


def test_the_scan_variant_bounds_the_step_at_its_own_limit(friction_record):
    model = ModelSpec().with_effect("contact_friction", {"mu": 0.15})
    evaluator = Evaluator(friction_record, workers=1)
    def run(variant):
        return evaluation_job(EvaluationJob(model, evaluator.case, evaluator.window, True, variant))[1]
    coarse = run(SCAN_VARIANT)
    nominal = run({"max_step": EVALUATION_MAX_STEP})   # what a diagnosis's evaluator runs
    tight = run(VARIANTS["tight"])
    assert tight.statistics["largest_step"] <= CONTACT_MAX_STEP * (1 + 1e-9)   # the floor's rerun: the drop's bound
    assert CONTACT_MAX_STEP < nominal.statistics["largest_step"] <= EVALUATION_MAX_STEP * (1 + 1e-9)
    assert EVALUATION_MAX_STEP < coarse.statistics["largest_step"] <= SCAN_VARIANT["max_step"] * (1 + 1e-9)
    assert coarse.statistics["accepted"] < 0.8 * nominal.statistics["accepted"] < 0.8 * tight.statistics["accepted"]


def test_scan_scores_keep_their_order_at_the_scan_fidelity(friction_record):
    evaluator = Evaluator(friction_record, workers=2, max_step=EVALUATION_MAX_STEP)   # as a diagnosis's
    evaluator.use_floor_of(ModelSpec())
    friction = effect_candidate(ModelSpec(), "contact_friction")
    points = scan_points(friction)
    coarse = [evaluator.score(evaluator.submit(friction.model(z), variant=SCAN_VARIANT).result()) for z in points]
    # the defaults, aligned on the fall like the scan (the alignment is the scan's on purpose;
    # this test is about the fidelity of its cheaper simulations)
    nominal = [evaluator.score(evaluator.submit(friction.model(z), variant=ALIGN_ONSET).result()) for z in points]
    assert np.argsort(coarse).tolist() == np.argsort(nominal).tolist()
    spread = np.min(np.diff(np.sort(nominal)))
    assert np.max(np.abs(np.subtract(coarse, nominal))) < 0.2 * spread
