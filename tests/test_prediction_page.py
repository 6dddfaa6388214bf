"""The prediction page does not mislead (issue 32 item 8): a band without a model-form
part is labelled "input + numerical only" with the reason on the panel itself, a measured
drop outside the band as the rig would measure it gets its own marker, bands are drawn
only where a prediction was made, and the value between the predictions is drawn only
from simulated points (the prediction's dense curve).  On prediction JSON written here:
no simulation."""
import re

import pytest

from rotordrop.prediction.curves import NO_MODEL_FORM_LABEL, OUTSIDE_GID, judged_drops, curve_entries
from rotordrop.prediction.page import render_page

SPEEDS = (500.0, 800.0, 1100.0)
NAMES = ("D_val_a.A", "kinetic_energy_max")


def entry(value, model_form, unit):
    parts = {"input": 0.1, "numerical": 0.01, "predictability": 0.02, "model_form": model_form, "data": None}
    u = sum(v * v for v in parts.values() if v) ** 0.5
    return {"value": value, "unit": unit, "low": value - 1.96 * u, "high": value + 1.96 * u, "half_width": 1.96 * u,
            "standard_uncertainty": u, "parts": parts, "u_val": 0.1, "as_measured": {"S": value, "u_D": 0.05}}


def prediction(model_form, dense=True):
    """A prediction at 1100 rad/s with a curve at SPEEDS; the drop at 800 measures 2 above
    the value (outside an input + numerical band of +-0.23, inside one with a model-form
    part of 2)."""
    def indicators(speed):
        out = {name: entry(40.0 - speed / 1000.0, model_form, unit) for name, unit in zip(NAMES, ("1", "J"))}
        out.update({f"D_val.{p}.w{k:02d}": entry(0.5, model_form, "1") for p in "AB" for k in range(2)})
        return out
    curve = [{"scenario": {"speed0": s, "t_fail": 0.05, "t_end": 0.45}, "indicators": indicators(s)} for s in SPEEDS]
    measured = [{"record": f"C{i}", "speed0": s, "indicators": {n: 40.0 - s / 1000.0 + (2.0 if s == 800.0 else 0.05)
                                                                  for n in NAMES}} for i, s in enumerate(SPEEDS)]
    data = {"format": "rotordrop-prediction/1", "model": "rig reference, test", "scenario": curve[-1]["scenario"],
            "indicators": curve[-1]["indicators"], "curve": curve, "measured": measured, "simulations": 14,
            "notes": [], "relation": {}}
    if dense:
        speeds = [600.0, 700.0, 900.0, 1000.0]
        data["dense_curve"] = {"speeds": speeds, "indicators": {n: [40.0 - s / 1000.0 for s in speeds] for n in NAMES},
                               "simulations": 4}
    return data


def svg_of(page: str) -> str:
    return page[page.index("<svg"):page.index("</svg>")]


def test_without_a_model_form_part_the_band_says_so_and_the_drop_outside_is_marked():
    page = render_page(prediction(model_form=0.0))
    svg = svg_of(page)
    assert NO_MODEL_FORM_LABEL == "95 % band: input + numerical only"
    assert NO_MODEL_FORM_LABEL in svg                       # the legend, in the figure
    assert "no model-form part" in svg                      # the reason, on each panel
    for name in NAMES:
        assert f'id="{OUTSIDE_GID}-{name}"' in svg          # its own marker
        assert f'id="band-note-{name}"' in svg
    assert "1 of 3 measured drops outside the band" in svg
    assert "input + numerical only" in page[:page.index("<svg")]   # and in words above the figure


def test_with_a_model_form_part_neither_label_nor_outside_marker():
    page = render_page(prediction(model_form=2.0))
    assert "input + numerical only" not in page and "no model-form part" not in page
    assert OUTSIDE_GID not in page
    assert "measured, outside the band" not in page


def test_a_drop_is_judged_against_the_band_as_measured_at_its_own_speed():
    data = prediction(model_form=0.0)
    drops = judged_drops(data, "D_val_a.A", curve_entries(data, "D_val_a.A"))
    assert [d["outside"] for d in drops] == [False, True, False]
    data["measured"].append({"record": "far", "speed0": 650.0, "indicators": {"D_val_a.A": 99.0}})
    drops = judged_drops(data, "D_val_a.A", curve_entries(data, "D_val_a.A"))
    assert drops[-1]["outside"] is None                     # no prediction at its speed: not judged


def test_the_value_line_is_drawn_only_from_simulated_points():
    with_dense = svg_of(render_page(prediction(model_form=0.0)))
    without = svg_of(render_page(prediction(model_form=0.0, dense=False)))
    assert "one simulation per dot" in with_dense and "one simulation per dot" not in without


@pytest.mark.parametrize("model_form", [0.0, 2.0])
def test_the_curves_are_text_searchable_svg(model_form):
    svg = svg_of(render_page(prediction(model_form)))
    assert re.search(r"<text[^>]*>[^<]*D_val,a plane A", svg)
