"""The diagnosis policy (issue 29): every number that steers a diagnosis in one frozen
object, each with its section, source and reason; at most 25 tuned; overridable from a
TOML file, refused where a name or value is wrong; written into the diagnosis JSON; and
actually steering: a changed threshold changes the verdict of a world whose answer is
known.  And the Protocols a fit needs, implemented by the single and the stacked
candidate and evaluator."""
import inspect
import json
import subprocess
import sys
from dataclasses import fields, replace

import pytest

from rotordrop.campaign.joint import CampaignCandidate, StackedEvaluator
from rotordrop.confidence import INTERVAL_Z
from rotordrop.fitting.calibrate import Candidate
from rotordrop.fitting.contracts import FitCandidate, FitEvaluator
from rotordrop.fitting.diagnose import diagnose
from rotordrop.fitting.evaluator import Evaluator
from rotordrop.fitting.policy import DEFAULT_POLICY, SECTIONS, DiagnosisPolicy, PolicyError, read_policy
from rotordrop.model_file import ModelSpec

from tests.test_pair_search import EFFECTS, LinearWorld, Record


def test_every_entry_states_its_section_source_and_reason_and_at_most_25_are_tuned():
    entries = DEFAULT_POLICY.to_json()
    assert set(entries) == {f.name for f in fields(DiagnosisPolicy)}
    for name, entry in entries.items():
        assert entry["section"] in SECTIONS, name
        assert len(entry["source"]) > 10 and len(entry["why"]) > 10, name
    counts = DEFAULT_POLICY.counts()
    assert sum(counts.values()) == len(entries)
    assert counts["tuned"] <= 25
    assert counts["derived"] >= 3 and counts["budget"] >= 10
    json.dumps(entries)      # plain JSON


def test_the_interval_quantile_is_the_normal_one_at_its_level():
    assert DEFAULT_POLICY.interval_z == pytest.approx(INTERVAL_Z, rel=1e-12)
    assert DEFAULT_POLICY.interval_z == pytest.approx(1.959964, abs=1e-6)
    assert replace(DEFAULT_POLICY, interval_level=0.6827).interval_z == pytest.approx(1.0, abs=1e-3)


def test_a_policy_file_overrides_and_its_mistakes_are_refused_naming_the_file(tmp_path):
    good = tmp_path / "policy.toml"
    good.write_text("explained = 3\ntop_fits = 2\npartner_scales = [0.25, 0.5, 1.0]\n")
    policy = read_policy(good)
    assert policy.explained == 3.0 and isinstance(policy.explained, float)
    assert policy.top_fits == 2 and policy.partner_scales == (0.25, 0.5, 1.0)
    assert policy.decisive == DEFAULT_POLICY.decisive
    under = tmp_path / "under.toml"
    under.write_text("[policy]\nmost_removed = 0.8\n")
    assert read_policy(under).most_removed == 0.8
    for text, said in [("explaned = 3\n", "did you mean 'explained'"), ("top_fits = 2.5\n", "whole number"),
                       ("decisive = -1\n", "positive"), ("interval_level = 1.5\n", "interval_level"),
                       ("explained = \n", "not valid TOML")]:
        bad = tmp_path / "bad.toml"
        bad.write_text(text)
        with pytest.raises(PolicyError, match=str(bad).replace("\\", "\\\\")) as caught:
            read_policy(bad)
        assert said in str(caught.value)


def test_the_command_line_refuses_a_bad_policy_before_any_simulation(tmp_path):
    bad = tmp_path / "policy.toml"
    bad.write_text("explained = 0\n")
    out = subprocess.run([sys.executable, "-m", "rotordrop.cli", "diagnose", "no-such-record.toml", "--policy", bad,
                          "--json", tmp_path / "d.json"], capture_output=True, text=True)
    assert out.returncode == 2 and "policy.toml" in out.stderr and "explained" in out.stderr


def test_the_policy_steers_the_verdict_and_is_written_into_the_json():
    """The linear world of tests/test_pair_search.py: friction and windage, each removing
    about half of the excess.  Under the default policy the pair is claimed; with
    ``explained`` above the baseline's whitened error, nothing is missing; with a
    ``decisive`` no pair can reach, the partner is not claimed."""
    truth = {"mu": 0.1, "b_w": 2e-4}
    found = diagnose(Record(), ModelSpec(), effects=EFFECTS, parameters=(), evaluator=LinearWorld(truth))
    assert set(found.missing_effects) == {"contact_friction", "windage"}
    assert found.to_json()["policy"] == DEFAULT_POLICY.to_json()
    lenient = replace(DEFAULT_POLICY, explained=found.baseline_whitened * 1.01)
    relaxed = diagnose(Record(), ModelSpec(), effects=EFFECTS, parameters=(), policy=lenient,
                       evaluator=LinearWorld(truth))
    assert relaxed.missing_effects == [] and not relaxed.unexplained
    assert relaxed.to_json()["policy"]["explained"]["value"] == lenient.explained
    assert relaxed.to_json()["explained_below"] == lenient.explained
    strict = replace(DEFAULT_POLICY, decisive=1e6)
    doubtful = diagnose(Record(), ModelSpec(), effects=EFFECTS, parameters=(), policy=strict, forms=False,
                        evaluator=LinearWorld(truth))
    assert len(doubtful.missing_effects) < 2


def _members(protocol) -> list[str]:
    return [name for name in dir(protocol) if not name.startswith("_")] + list(protocol.__annotations__)


@pytest.mark.parametrize("protocol, implementations", [(FitCandidate, (Candidate, CampaignCandidate)),
                                                       (FitEvaluator, (Evaluator, StackedEvaluator))])
def test_the_single_and_the_stacked_versions_implement_what_a_fit_needs(protocol, implementations):
    for cls in implementations:
        for name in _members(protocol):
            if not hasattr(cls, name):       # an instance attribute, set where it is made
                assert f"self.{name}" in inspect.getsource(cls.__init__), f"{cls.__name__} lacks {name}"
                continue
            wanted = getattr(protocol, name, None)
            if inspect.isfunction(wanted):
                needed = list(inspect.signature(wanted).parameters)[1:]
                given = list(inspect.signature(getattr(cls, name)).parameters)[1:]
                assert len(given) >= len(needed), f"{cls.__name__}.{name}{tuple(given)}"


def test_the_docs_table_lists_every_entry_at_its_value():
    from pathlib import Path
    text = (Path(__file__).resolve().parents[1] / "docs" / "diagnosis.md").read_text(encoding="utf-8")
    for name, entry in DEFAULT_POLICY.to_json().items():
        assert f"| `{name}` | {entry['value']} | {entry['section']} |" in text, name
