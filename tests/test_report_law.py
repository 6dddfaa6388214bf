"""The report draws the law a diagnosis's forms tier proposed (docs/forms.md): the figure is
in the page, its curves are the diagnosis's own numbers on the axes the form states, the
range the drop did not visit is marked "not constrained", and a bad --diagnosis file is
refused before any simulation."""
from __future__ import annotations

import json
import re

import numpy as np
import pytest
from matplotlib.collections import PolyCollection

from rotordrop.cli import main
from rotordrop.fitting.forms.catalog import FORM_BY_NAME
from rotordrop.fitting.forms.law import outside_of
from rotordrop.output.law_section import DiagnosisFileError, law_figure, law_section, read_diagnosis
from rotordrop.output.page_kit import plt
from rotordrop.output.report import write_report
from tests.test_compare import comparisons

X = np.linspace(0.0, 274.0, 25)


def proposed_friction() -> dict:
    """A proposal as the tier writes it (keys of forms/law.py's law_report), with a law
    of this test's own: mu = 0.101 + 0.0328 F_n / 100 N and a band widening with load."""
    law = 0.101 + 0.0328 * X / 100.0
    half = 0.002 + 0.001 * X / 100.0
    return {"form": "friction_vs_load", "effect": "friction_vs_load_1", "port": "contact friction (both bearings)",
            "variable": "normal load F_n (N)", "law_quantity": "friction coefficient mu (1)",
            "basis": "mu + c1 (F_n / 100 N) + c2 (F_n / 100 N)^2", "catalog_law": "mu constant",
            "coefficients": {"c1": 0.0328}, "intervals": {"friction_vs_load_1": {"c1": [0.0315, 0.0342]},
                                                          "contact_friction": {"mu": [0.0989, 0.1030]},
                                                          "t_fail_offset": {"t_fail_offset": [-9e-6, 1e-5]}},
            "fitted_with": {"contact_friction": {"mu": 0.101}}, "t_fail_offset": 1e-5,
            "visited_range": [0.0, 274.0], "outside_visited_range": "not constrained",
            "curve": {"x": list(X), "law": list(law), "low": list(law - half), "high": list(law + half),
                      "catalog": [0.101] * X.size, "catalog_best": [0.157] * X.size, "band": "95 %"},
            "whitened_before": 4.5, "whitened_after": 0.74, "base": "contact_friction",
            "mattered_in": {"phase": "first impact and bouncing", "shares": {}},
            "sentence": "a friction coefficient growing with normal load at the contact friction explains the rest"}


def diagnosis_with(proposed) -> dict:
    return {"record": "fake", "verdict": "unexplained",
            "form": {"base": {"name": "contact_friction"}, "tried": [], "detection_limits": {},
                     "ambiguous": [], "proposed": proposed}}


def test_the_figure_plots_the_diagnosis_curve_band_and_catalog_law():
    proposed = proposed_friction()
    figure = law_figure(proposed)
    try:
        axes = figure.axes[0]
        lines = {line.get_label().split(":")[0]: line for line in axes.get_lines()}
        np.testing.assert_array_equal(lines["proposed"].get_xdata(), proposed["curve"]["x"])
        np.testing.assert_array_equal(lines["proposed"].get_ydata(), proposed["curve"]["law"])
        np.testing.assert_array_equal(lines["catalog"].get_ydata(), proposed["curve"]["catalog"])
        np.testing.assert_array_equal(lines["catalog's best fit (contact_friction), no form"].get_ydata(),
                                      proposed["curve"]["catalog_best"])
        band = next(c for c in axes.collections if isinstance(c, PolyCollection)
                    and c.get_label().startswith("95 %"))
        vertices = band.get_paths()[0].vertices
        for x, low, high in zip(X, proposed["curve"]["low"], proposed["curve"]["high"]):
            at_x = vertices[np.isclose(vertices[:, 0], x), 1]
            assert np.isclose(at_x.min(), low) and np.isclose(at_x.max(), high)
        assert axes.get_xlabel().startswith("normal load F_n (N)")
        assert axes.get_ylabel() == "friction coefficient mu (1)"
        assert axes.get_xlim()[1] > 274.0                          # the plot goes beyond the visited range...
        assert any(t.get_text() == "not constrained" for t in axes.texts)   # ...and says so there
    finally:
        plt.close(figure)


def test_a_length_in_metres_is_drawn_in_micrometres_with_the_same_law():
    proposed = proposed_friction()
    proposed.update(variable="penetration delta (m)", law_quantity="contact normal force F_n (N, static part)",
                    visited_range=[0.0, 1.3e-5])
    proposed["curve"]["x"] = list(np.linspace(0.0, 1.3e-5, 25))
    figure = law_figure(proposed)
    try:
        axes = figure.axes[0]
        line = next(li for li in axes.get_lines() if li.get_label().startswith("proposed"))
        np.testing.assert_allclose(line.get_xdata(), np.asarray(proposed["curve"]["x"]) * 1e6)
        np.testing.assert_array_equal(line.get_ydata(), proposed["curve"]["law"])
        assert axes.get_xlabel().startswith("penetration delta (um)")
    finally:
        plt.close(figure)


def test_the_report_of_a_diagnosis_with_a_form_has_the_law_section(tmp_path):
    path = write_report(comparisons()["self"], tmp_path / "r", diagnosis=diagnosis_with(proposed_friction()))
    text = path.read_text()
    assert re.search(r'<img alt="proposed law" src="data:image/png;base64,[A-Za-z0-9+/=]{1000,}"', text)
    assert "Beyond the catalog" in text and "not constrain" in text
    assert "0.0328" in text and "0.0315" in text and "0.0342" in text    # the coefficient and its interval
    assert "contact_friction.mu (fitted with it)" in text and "failure-instant offset, s (fitted with it)" in text
    assert "4.5 &rarr; <b>0.74</b>" in text


def test_without_a_proposal_the_section_gives_the_detection_limits():
    data = diagnosis_with(None)
    data["form"]["detection_limits"] = {"contact_vs_penetration": {"c2": [-0.085, 0.085]}}
    text = law_section(data)
    assert "no law proposed" in text and "contact_vs_penetration" in text and "0.085" in text
    assert "<img" not in text


def test_a_diagnosis_file_whose_curve_is_broken_is_refused(tmp_path):
    proposed = proposed_friction()
    proposed["curve"]["high"] = proposed["curve"]["high"][:-1]
    path = tmp_path / "d.json"
    path.write_text(json.dumps(diagnosis_with(proposed)))
    with pytest.raises(DiagnosisFileError, match=r"d\.json.*one length"):
        read_diagnosis(path)


def test_compare_refuses_a_bad_diagnosis_file_before_simulating(tmp_path, capsys):
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    code = main(["compare", "rotordrop/data/independent/D01.toml", "--report", str(tmp_path / "r"),
                 "--diagnosis", str(bad), "--json", str(tmp_path / "c.json")])
    assert code == 2 and "bad.json" in capsys.readouterr().err
    assert not (tmp_path / "c.json").exists() and not (tmp_path / "r").exists()


def test_a_campaign_diagnosis_is_drawn_alike():
    """campaign/forms.py's proposal: no catalog_law, the fitted values under 'parameters'."""
    proposed = proposed_friction()
    proposed.update(form="friction_vs_slip", effect="friction_vs_slip_1", variable="slip speed |s| (m/s)",
                    coefficients={"c1": 0.04}, parameters={"contact_friction": {"mu": 0.0601},
                                                           "friction_vs_slip_1": {"c1": 0.04}},
                    intervals={"friction_vs_slip_1": {"c1": [0.0393, 0.0407]},
                               "contact_friction": {"mu": [0.0593, 0.0608]}})
    for key in ("catalog_law", "fitted_with", "mattered_in"):
        proposed.pop(key)
    text = law_section({"form": {"flagged": ["contact_friction.mu"], "proposed": proposed}}, "the campaign")
    assert "the campaign" in text and '<img alt="proposed law"' in text
    assert "0.0393" in text and "0.0601" in text and "0.0593" in text


def test_the_amb_residual_is_drawn_in_ms_and_beyond_its_basis_is_the_catalogs_law():
    """The AMB form's basis ends 20 ms after the failure: beyond it the law is the
    catalog's, not unconstrained (forms/law.py's outside_of)."""
    form = FORM_BY_NAME["amb_residual_vs_time"]
    proposed = proposed_friction()
    proposed.update(variable=form.variable, law_quantity=form.law_quantity, visited_range=[0.0, 0.02],
                    outside_visited_range=outside_of(form))
    proposed["curve"]["x"] = list(np.linspace(0.0, 0.02, 25))
    figure = law_figure(proposed)
    try:
        axes = figure.axes[0]
        assert axes.get_xlabel().startswith("time since failure t - t_fail (ms)")
        assert [t.get_text() for t in axes.texts] == ["catalog's law"]
        line = next(li for li in axes.get_lines() if li.get_label().startswith("proposed"))
        np.testing.assert_allclose(line.get_xdata(), np.linspace(0.0, 20.0, 25))
    finally:
        plt.close(figure)
