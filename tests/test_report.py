"""The HTML report: written atomically, self-contained (inline PNGs and style, no
external references), with the plots and tables a reader expects."""
from __future__ import annotations

import base64
import os
import re

import pytest

from rotordrop.output.history import plot_history_png
from rotordrop.output.report import REPORT_NAME, ReportError, write_report
from tests.test_compare import comparisons

HISTORY = [{"version": "v1", "model": "baseline", "error": 0.2, "phase_errors": {"bouncing": 0.3, "rest": 0.1}},
           {"version": "v2", "model": "+friction", "error": 0.05, "phase_errors": {"bouncing": 0.06, "rest": 0.02}},
           {"version": "v3", "model": "+friction, kc", "error": 0.006, "phase_errors": {"bouncing": 0.007}}]


@pytest.fixture(scope="module")
def page(tmp_path_factory):
    folder = tmp_path_factory.mktemp("reports") / "stiff"
    path = write_report(comparisons()["stiff"], folder, history=HISTORY)
    return path, path.read_text(encoding="utf-8")


def test_report_is_written_in_the_folder(page):
    path, _ = page
    assert path.name == REPORT_NAME and path.is_file()
    assert [p.name for p in path.parent.parent.iterdir()] == ["stiff"]   # no staging folder left


def test_report_is_self_contained(page):
    _, text = page
    assert not re.search(r"""(src|href)\s*=\s*["']?(https?:)?//""", text)
    assert "<script" not in text and "<link" not in text


def test_report_has_the_plots_and_tables(page):
    _, text = page
    images = re.findall(r'<img alt="([^"]+)" src="data:image/png;base64,([A-Za-z0-9+/=]+)"', text)
    alts = [a for a, _ in images]
    for alt in ("orbits", "positions", "window error", "severity indicators", "spin speed", "error history"):
        assert alt in alts
    for _, data in images:
        assert base64.b64decode(data)[:8] == b"\x89PNG\r\n\x1a\n"
    assert "t_contact" in text and "impact_velocity" in text and "spin_down_rate" in text
    assert "D_val_a A" in text and "V_val_a B" in text
    assert "v1" in text and "v3" in text                     # history table
    assert text.count("<table") >= 6


def test_report_without_history_has_no_history_section(tmp_path):
    text = write_report(comparisons()["self"], tmp_path / "r").read_text()
    assert "Model history" not in text and "orbits" in text


def test_report_on_a_file_is_an_input_error(tmp_path):
    target = tmp_path / "file"
    target.write_text("x")
    with pytest.raises(ReportError, match="folder"):
        write_report(comparisons()["self"], target)


def test_a_failed_history_plot_leaves_no_file_behind(tmp_path, monkeypatch):
    entries = [{"version": 1, "record": "r", "error": 0.2, "phase_errors": {"bouncing": 0.1}},
               {"version": 2, "record": "r", "error": 0.01, "phase_errors": {"bouncing": 0.005}}]
    target = tmp_path / "history.png"
    assert plot_history_png(entries, target) == target and target.read_bytes()[:4] == b"\x89PNG"
    before = target.read_bytes()

    def disk_full(*args):
        raise OSError(28, "No space left on device")
    monkeypatch.setattr(os, "replace", disk_full)
    with pytest.raises(OSError, match="No space"):
        plot_history_png(entries, target)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["history.png"]    # no temporary PNG left
    assert target.read_bytes() == before                                   # and the old plot kept


# ----- the measurement-chain section ----------------------------------------------------------------------------------
def chained_record():
    """A short drop recorded through a chain the record does not state: 3 kHz first-order
    probes, a tachometer read at the DAQ's samples, a 3 % gain on y_A and 60 Hz hum."""
    from dataclasses import replace

    from rotordrop.model_file import ModelSpec
    from rotordrop.chain.model import MeasurementChain
    from rotordrop.simulation import scenario_for, simulate_record
    from tests.test_measurement_chain import hum_signals

    model = ModelSpec()
    chain = MeasurementChain(probe_bandwidth=3000.0, speed_sensor="tachometer_sampled", gains={"y_A": 1.03})
    record = simulate_record(model, scenario_for(model, t_end=0.08), noise=True, seed=4, name="chained", chain=chain)
    hum = hum_signals(record.t)
    return replace(record, x={p: v + hum[f"x_{p}"] for p, v in record.x.items()},
                   y={p: v + hum[f"y_{p}"] for p, v in record.y.items()}, measurement={})


@pytest.fixture(scope="module")
def chained(tmp_path_factory):
    from rotordrop.fitting.assessment import compare_with
    from rotordrop.fitting.evaluator import Evaluator
    from rotordrop.fitting.failure_instant import measure_gains, offset_report
    from rotordrop.model_file import ModelSpec

    record = chained_record()
    evaluator = Evaluator(record, workers=1)
    model = ModelSpec()
    evaluator.use_floor_of(model)
    measure_gains(model, evaluator)          # as a diagnosis does: the gain the record shows, compared through
    comparison = compare_with(record, model, evaluator)
    comparison.t_fail_offset = offset_report(0.0, [-2e-5, 2e-5], record.t_fail, evaluator.delay_uncertainty)
    text = write_report(comparison, tmp_path_factory.mktemp("reports") / "chained").read_text(encoding="utf-8")
    start = text.index("<h2 id='measurement-chain'>")
    return comparison.to_json(), text[start:text.index("<h2>", start + 10)]


def table_rows(section: str, css: str) -> list[list[str]]:
    body = re.search(rf'<table class="{css}">.*?<tbody>(.*?)</tbody>', section, re.S).group(1)
    return [re.findall(r"<td>(.*?)</td>", row) for row in re.findall(r"<tr>(.*?)</tr>", body)]


def test_the_report_states_the_estimated_chain_as_the_json_does(chained):
    from rotordrop.output.page_kit import cell_text as _fmt
    data, section = chained
    chain = data["measurement_chain"]
    rows = {r[0]: r[1:] for r in table_rows(section, "chain")}
    assert rows["probe bandwidth, Hz"] == [_fmt(chain["chain"]["probe_bandwidth"]), "estimated from the record"]
    assert rows["speed sensor"] == ["tachometer_sampled", "estimated from the record"]
    assert chain["chain"]["probe_bandwidth"] == pytest.approx(3000.0, rel=0.2)
    delay = chain["probe_delay"]
    assert f"{delay['delay'] * 1e6:.1f} us" in section and f"{delay['sigma'] * 1e6:.1f} us" in section


def test_the_report_lists_the_hum_lines_with_their_amplitudes(chained):
    from rotordrop.output.page_kit import UM, cell_text as _fmt
    data, section = chained
    hum = data["measurement_chain"]["hum"]
    assert hum is not None and hum["hum_hz"] == 60.0
    rows = table_rows(section, "hum")
    expected = [[c, _fmt(line["hz"]), _fmt(line["amplitude"] * UM), _fmt(line["amplitude_se"] * UM), _fmt(line["phase"])]
                for c, lines in hum["channels"].items() for line in lines]
    assert rows == expected and len(rows) == 8     # 60 Hz and its third harmonic on each channel (no second)


def test_the_report_gives_each_gain_with_its_interval_as_the_json_does(chained):
    """The gains profiled out of the metric (the default): each channel's row is the
    JSON's value and interval, or "not constrained" with no number; the 3 % gain is seen."""
    data, section = chained
    gains = data["measurement_chain"]["gains"]
    rows = {r[0]: r[1:] for r in table_rows(section, "gains")}
    assert gains["profiled"] and set(rows) == set(gains["values"])
    for channel, value in gains["values"].items():
        if channel in gains["not_constrained"]:
            assert value is None and gains["intervals"][channel] is None
            assert rows[channel] == ["&ndash;", "profiled; not constrained by this record", "&ndash;", "&ndash;"]
            continue
        low, high = gains["intervals"][channel]
        assert rows[channel][0] == f"{value:.4f}" and rows[channel][2:] == [f"{low:.4f}", f"{high:.4f}"]
        assert rows[channel][1].startswith("profiled")
    assert "y_A" in gains["significant"] and gains["intervals"]["y_A"][0] <= 1.03 <= gains["intervals"]["y_A"][1]
    assert f"1 +- {gains['prior_95']:g}" in section


def test_the_report_states_the_failure_instant_with_its_widened_interval(chained):
    data, section = chained
    offset = data["t_fail_offset"]
    low, high = offset["interval"]
    assert low < -2e-5 and high > 2e-5           # the estimated filter's delay widens the fit's interval
    assert f"95 % {low * 1e3:+.3f} .. {high * 1e3:+.3f} ms" in section
    assert "is consistent with the data" in section and f"{offset['physical_t_fail']:.6g} s" in section
