"""The scan's short span (issue 33, fitting.short_span): its error model, held on
co-simulated drops of the reference rig (0.45 s records, the rig's noise, a hidden
effect the baseline lacks).

For every candidate scanned, the scan point that scores best on the first ``scan_span``
seconds after the failure (under that span's own floor) scores, over the whole record
(under the whole record's floor, both at the scan's fidelity), within
``SCAN_SPAN_DISCREPANCY`` of the best whole-record scan point; the hidden effect is the
best candidate on both spans, and in the race."""
from __future__ import annotations

import numpy as np
import pytest

from rotordrop.fitting.evaluator import EVALUATION_MAX_STEP, Evaluator
from rotordrop.fitting.scan import SCAN_VARIANT, in_the_race, scan_points
from rotordrop.fitting.search import candidates_for
from rotordrop.fitting.short_span import SCAN_SPAN_DISCREPANCY, short_span_evaluator, until
from rotordrop.model_file import ModelSpec
from rotordrop.simulation import scenario_for, simulate_record


def _scores(evaluator, models) -> list[float]:
    futures = [evaluator.submit(m, variant=SCAN_VARIANT) for m in models]
    return [evaluator.score(f.result()) for f in futures]


@pytest.mark.parametrize("effect, values", [("contact_friction", {"mu": 0.12}),
                                            ("unbalance", {"u": 2e-5, "phase": 1.0})])
def test_the_short_span_scan_finds_what_the_whole_record_scan_finds(effect, values):
    truth = ModelSpec().with_effect(effect, values)
    record = simulate_record(truth, scenario_for(truth, t_end=0.45), noise=True, seed=7, name="hidden")
    evaluator = Evaluator(record, workers=2, max_step=EVALUATION_MAX_STEP)
    base = evaluator.case.bind(ModelSpec())
    evaluator.use_floor_of(base)
    before = evaluator.simulations
    short = short_span_evaluator(evaluator, base)
    span = evaluator.policy.scan_span
    assert short is not None and abs(short.record.t_end - (record.t_fail + span)) <= 1.0 / record.rate
    assert short.weights is not None and short.weights.variance.size < evaluator.weights.variance.size
    assert evaluator.simulations > before      # the short span's floor runs count in the diagnosis
    absolute, relative = SCAN_SPAN_DISCREPANCY
    best_full, best_short = {}, {}
    for c in candidates_for(base, effects=[effect, "bb_offset", "side_load"], parameters=()):
        models = [c.model(z) for z in scan_points(c)]
        full, on_short = _scores(evaluator, models), _scores(short, models)
        chosen = int(np.argmin(on_short))
        assert full[chosen] <= min(full) + absolute + relative * min(full), c.name
        best_full[c.name], best_short[c.name] = min(full), min(on_short)
    assert min(best_full, key=best_full.get) == min(best_short, key=best_short.get) == effect
    names = list(best_short)
    baseline = _scores(short, [base])[0]
    racing = in_the_race([best_short[n] for n in names], baseline, top=1)
    assert racing[names.index(effect)] and not all(racing)   # the effect runs on; not every candidate does


def test_a_record_is_cut_after_its_last_sample_up_to_the_end():
    truth = ModelSpec()
    record = simulate_record(truth, scenario_for(truth, t_end=0.1), noise=False, name="short")
    cut = until(record, 0.075)
    assert cut.t[-1] == pytest.approx(0.075, abs=0.5 / record.rate) and cut.n_samples < record.n_samples
    assert all(v.size == cut.n_samples for v in (*cut.x.values(), *cut.y.values(), cut.speed))
    assert np.array_equal(cut.x["A"], record.x["A"][:cut.n_samples])
    assert until(record, 1.0) is record
