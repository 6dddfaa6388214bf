"""The shipped demo record and the demo story."""
import pytest

from rotordrop.demo import demo_record_path
from rotordrop.effects import CATALOG
from rotordrop.records import read_record


def test_shipped_record_is_small_readable_and_does_not_tell():
    path = demo_record_path()
    assert path.stat().st_size + path.with_suffix(".csv").stat().st_size < 1.5e6
    record = read_record(path)
    assert record.rig == "reference" and record.t_end == pytest.approx(0.2)
    text = " ".join(str(v) for v in record.notes.values()).lower() + path.read_text().lower()
    assert not any(name in text for name in CATALOG), "the record must not name its hidden effect"


@pytest.mark.slow
def test_demo_runs_the_story_and_the_error_falls(tmp_path):
    from rotordrop.demo import run_demo
    lines = []
    summary = run_demo(tmp_path / "demo", say=lines.append)
    errors = summary["errors"]
    assert errors[-1] < 0.3 * errors[0]
    assert (tmp_path / "demo" / "report.html").read_text().count("Model history") == 1
    assert (tmp_path / "demo" / "model.history.json").exists()
    assert summary["diagnosis"]["verdict"]["missing_effects"], "\n".join(lines)
    assert summary["seconds"] < 300
