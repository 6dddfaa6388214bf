"""The page of a campaign validation (``rotordrop campaign validate --report DIR``):
``DIR/validation.html``.

- the coverage: the share of held-out drops whose measured indicator falls in its band;
- per headline indicator, a plot against speed: each held-out drop's prediction S with
  its 95 % band, beside the drop's measured value D;
- the table ASME V&V 20 gives: per drop and indicator E = S - D beside u_val (and its
  parts), u_pred, the model-form part from the other drops, and whether D is in the band.

Takes the validation's JSON (``campaign.validate.Validation.to_json``): plain dicts.
"""
from __future__ import annotations

import html
from pathlib import Path

from .page_kit import (MEASURED_COLOUR, MODEL_COLOUR, check_page_folder, figure_png, html_table, image_tag, page_head,
                     plt, write_page)

PAGE_NAME = "validation.html"
PLOTTED = ("D_val_a.A", "D_val_a.B", "V_val_a.A", "impulse_max", "kinetic_energy_max", "F_peak_max")


def plot_indicator(data: dict, name: str) -> str | None:
    rows = [(r["speed0"], r["indicators"][name]) for r in data["drops"] if name in r["indicators"]]
    if not rows:
        return None
    rows.sort(key=lambda r: r[0])
    speeds = [r[0] for r in rows]
    s = [r[1]["S"] for r in rows]
    low = [r[1]["S"] - r[1]["band"][0] for r in rows]
    high = [r[1]["band"][1] - r[1]["S"] for r in rows]
    fig, ax = plt.subplots(figsize=(6.0, 3.4))
    ax.errorbar(speeds, s, yerr=[low, high], fmt="s", color=MODEL_COLOUR, capsize=4,
                label="predicted from the other drops (95 % band)")
    ax.plot(speeds, [r[1]["D"] for r in rows], "o", color=MEASURED_COLOUR, label="measured")
    ax.set_xlabel("speed at failure, rad/s")
    ax.set_ylabel(name)
    ax.set_title(f"{name}: leave-one-out")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return figure_png(fig)


def table_rows(data: dict) -> list[list]:
    rows = []
    for drop in data["drops"]:
        for name in PLOTTED + ("V_val_a.B", "impact_velocity_max"):
            e = drop["indicators"].get(name)
            if e is not None:
                rows.append([drop["record"], name, e["S"], e["D"], e["E"], e["u_val"], e["u_num"], e["u_input"],
                             e["u_D"], e["u_pred"], e["s_form_others"], "yes" if e["D_in_band"] else "NO"])
    return rows


def render_page(data: dict) -> str:
    coverage = ", ".join(f"{k}: {v:.0%}" for k, v in data["coverage"].items())
    parts = [page_head(f"rotordrop validation: {data['campaign']}"),
             f"<h1>Validation for the intended use: {html.escape(str(data['campaign']))}</h1>",
             "<p>Each drop was held out, the model calibrated on the others and the held-out drop predicted "
             "as its record measures it. E = S &minus; D is the comparison error, u_val = "
             "&radic;(u_num&sup2; + u_input&sup2; + u_D&sup2;) the validation uncertainty (ASME V&amp;V 20), "
             "u_pred the predictability spread and s_form the model-form part estimated from the other drops.</p>",
             f"<p><b>Coverage</b> (share of measured values inside their 95 % band): {html.escape(coverage)}</p>"]
    for name in PLOTTED:
        png = plot_indicator(data, name)
        if png is not None:
            parts.append(image_tag(png, name))
    parts.append("<h2>The comparison table</h2>")
    parts.append(html_table(["drop", "indicator", "S", "D", "E", "u_val", "u_num", "u_input", "u_D", "u_pred",
                             "s_form", "D in band"], table_rows(data)))
    parts.append("<h2>The model-form allowance</h2><p>What the campaign's drops leave beyond their uncertainties "
                 "(s_form over all drops), written into the calibration file for predictions:</p>")
    parts.append(html_table(["indicator", "s_form"],
                            [[k, v] for k, v in data["model_form"].items() if k.count(".") <= 1]))
    for note in data.get("notes", []):
        parts.append(f"<p>{html.escape(note)}</p>")
    parts.append("</body></html>")
    return "".join(parts)


def write_validation_page(data: dict, folder: str | Path) -> Path:
    folder = check_page_folder(folder, "--report")
    return write_page(render_page(data), folder, PAGE_NAME)
