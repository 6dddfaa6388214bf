"""The shipped demo record and the demo story."""
import json

import pytest

from rotordrop.demo import demo_record_path
from rotordrop.effects import CATALOG
from rotordrop.records import read_record


def test_shipped_record_is_independent_readable_and_does_not_tell():
    path = demo_record_path()
    assert path.stat().st_size + path.with_suffix(".csv").stat().st_size < 1.5e6
    record = read_record(path)
    assert record.rig == "reference" and record.t_end == pytest.approx(0.45)
    assert "independent" in record.notes["source"]
    text = " ".join(str(v) for v in record.notes.values()).lower() + path.read_text().lower()
    assert not any(name in text for name in CATALOG), "the record must not name its hidden effect"


@pytest.mark.slow
def test_demo_names_the_independent_records_effect_and_the_error_falls(tmp_path):
    """The demo record D01 was made by an independent simulator with contact friction
    mu = 0.1 (rotordrop/data/independent/answers.json): the diagnosis must name it alone,
    fit mu within 5 % with the truth inside its 95 % interval, and the error must fall."""
    from rotordrop.demo import run_demo
    truth = json.loads((demo_record_path().parent / "answers.json").read_text())["records"]["D01"]
    lines = []
    summary = run_demo(tmp_path / "demo", say=lines.append)
    errors = summary["errors"]
    assert errors[-1] < 0.1 * errors[0]
    page = (tmp_path / "demo" / "report.html").read_text()
    assert page.count("Model history") == 1 and "independent reference simulator" in page and "floor" in page
    assert (tmp_path / "demo" / "model.history.json").exists()
    diagnosis = summary["diagnosis"]
    assert diagnosis["verdict"] == truth["expected_verdict"], "\n".join(lines)
    mu = diagnosis["final_parameters"]["effects"]["contact_friction"]["mu"]
    low, high = diagnosis["intervals"]["contact_friction"]["mu"]
    true_mu = truth["effects"]["contact_friction"]["mu"]
    assert mu == pytest.approx(true_mu, rel=0.05) and low <= true_mu <= high
