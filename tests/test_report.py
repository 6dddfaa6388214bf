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
