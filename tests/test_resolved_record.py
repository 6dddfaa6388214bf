"""A record is resolved once (issue 28, ``rotordrop.chain.resolved``): its rig read, its
measurement chain estimated and its hum tested at the top of a diagnosis, and nothing
below climbs back to read the rig or estimate the chain again (issue 29's target: at
most 5 such climbs per diagnosis; 22 before the record was resolved)."""
import sys
from collections import Counter

import numpy as np
import pytest

from rotordrop.chain import estimate, hum
from rotordrop.chain.model import MeasurementChain
from rotordrop.chain.resolved import ResolvedRecord, resolve
from rotordrop.model_file import ModelSpec
from rotordrop import rig as rig_module
from rotordrop.simulation import scenario_for, simulate_record

T_END = 0.12


def short_record(name, effects=(), seed=4):
    model = ModelSpec()
    for effect, values in effects:
        model = model.with_effect(effect, values)
    return simulate_record(model, scenario_for(model, t_end=T_END), noise=True, seed=seed, name=name)


class Climbs:
    """Counts the calls that resolve a record (read its rig, estimate its chain, test its
    hum) wherever they are made from: every module's reference to the function is
    wrapped (a ``from x import f`` copies the name into the importer)."""
    def __init__(self, record_name: str):
        self.counts = Counter()
        self.record_name = record_name
        self.patched = []

    def watch(self, label, function, on_record_only=False):
        def counting(*args, **kwargs):
            first = args[0] if args else None
            if not on_record_only or getattr(first, "name", None) == self.record_name:
                self.counts[label] += 1
            return function(*args, **kwargs)
        for module in list(sys.modules.values()):
            names = getattr(module, "__dict__", {})
            for name, value in list(names.items()):
                if value is function and (module.__name__ or "").startswith(("rotordrop", "tests")):
                    self.patched.append((module, name, value))
                    setattr(module, name, counting)

    def restore(self):
        for module, name, value in self.patched:
            setattr(module, name, value)

    @property
    def total(self) -> int:
        return sum(self.counts.values())


@pytest.fixture
def climbs():
    # a friction drop, so that the diagnosis screens, fits and ranks (a clean record stops at
    # the baseline: with the zeros fitted, in 10 simulations)
    record = short_record("resolved-once", effects=(("contact_friction", {"mu": 0.1}),))
    counter = Climbs(record.name)
    counter.watch("read the rig", rig_module.load_rig)
    counter.watch("estimate the chain", estimate.effective_chain, on_record_only=True)
    counter.watch("test the hum", hum.detect_hum, on_record_only=True)
    yield record, counter
    counter.restore()


def test_a_diagnosis_resolves_its_record_once(climbs):
    from rotordrop.fitting.diagnose import diagnose
    record, counter = climbs
    diagnosis = diagnose(record, workers=1, limits=False, forms=False, progress=False)
    assert diagnosis.missing_effects == ["contact_friction"]        # a real diagnosis ran
    assert diagnosis.simulations > 30
    assert counter.counts == Counter({"read the rig": 1, "estimate the chain": 1, "test the hum": 1}), counter.counts
    assert counter.total <= 5


def test_a_bound_model_reads_no_rig_file_and_is_the_same_model(tmp_path):
    record = short_record("bound")
    case = resolve(record)
    model = ModelSpec().with_effect("contact_friction", {"mu": 0.1})
    bound = case.bind(model)
    assert bound == model and repr(bound) == repr(model)          # not part of the model's identity
    assert bound.loaded_rig is case.rig
    calls = Counter()
    original = rig_module.load_rig

    def counting(*args, **kwargs):
        calls["load"] += 1
        return original(*args, **kwargs)
    import rotordrop.model_file as model_file
    model_file.load_rig = counting
    try:
        assert bound.with_parameters({"clearance": 3e-4}).load_rig().backup_bearing_model.clearance == 3e-4
        assert bound.load_rig().raw == model.load_rig().raw
        assert calls["load"] == 1                                 # the unbound model's, only
    finally:
        model_file.load_rig = original
    other = tmp_path / "other.toml"
    other.write_text(open(case.rig.source).read())
    stranger = ModelSpec(rig=str(other))
    assert case.bind(stranger).loaded_rig is None                 # another rig file: not bound


def test_resolving_a_resolved_record_returns_it_and_its_chain_is_the_estimated_one():
    record = short_record("twice")
    case = resolve(record)
    assert resolve(case) is case
    chain, notes = estimate.effective_chain(record, case.rig)
    assert case.chain == chain and case.notes == notes
    given = resolve(record, case.rig, MeasurementChain(probe_bandwidth=5000.0))
    assert given.chain.probe_bandwidth == 5000.0 and given.notes == {}
    assert isinstance(given, ResolvedRecord) and given.scenario.t_fail == record.t_fail


def test_the_comparator_of_a_resolved_record_equals_the_plain_records():
    from rotordrop.analysis.comparator import Comparator
    record = short_record("same-metric", [("contact_friction", {"mu": 0.12})])
    simulated = simulate_record(ModelSpec(), scenario_for(ModelSpec(), record.speed0, record.t_fail, record.t_end))
    plain, case = Comparator(record).residuals(simulated), Comparator(resolve(record)).residuals(simulated)
    assert np.array_equal(plain, case) and np.sqrt(np.mean(plain ** 2)) > 0


def test_a_calibration_and_a_comparison_resolve_their_record_once(climbs):
    from rotordrop.analysis.compare import compare
    from rotordrop.fitting.calibrate import calibrate
    record, counter = climbs
    fitted = calibrate(record, ModelSpec(), "contact_friction", workers=1, progress=False, max_nfev=3)
    assert fitted.evaluations >= 3                                         # a real fit ran
    assert counter.counts == Counter({"read the rig": 1, "estimate the chain": 1, "test the hum": 1}), counter.counts
    compare(record, fitted.model)
    assert counter.counts == Counter({"read the rig": 2, "estimate the chain": 2, "test the hum": 2}), counter.counts
