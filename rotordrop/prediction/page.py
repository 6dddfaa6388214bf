"""The prediction page of ``rotordrop predict --report DIR`` (docs/predictions.md): each
indicator against speed with its 95 % band, the measured drops as points, the parts of
the band at the predicted speed, D_val per window, and the relation of V_val to the
impact forces across the drops.  It takes the prediction JSON (plain dicts): this room
knows nothing of campaigns."""
from __future__ import annotations

import html
from pathlib import Path

import numpy as np

from .curves import CURVES, NO_MODEL_FORM_LABEL, plot_curves

PAGE_NAME = "prediction.html"
PART_NAMES = ("input", "numerical", "predictability", "model_form", "data")


def curves_caption(said: dict) -> str:
    """What the curves say, in words above them: which bands lack the model-form part and
    how many measured drops fall outside."""
    lacking = [name for name, s in said.items() if not s["model_form"]]
    outside = {name: s for name, s in said.items() if s["outside"]}
    text = ("Bands are drawn only at the speeds a full prediction was made at (never interpolated "
            "between them); the line goes through simulated values only.")
    if lacking:
        text += (f" <strong>{html.escape(NO_MODEL_FORM_LABEL)}</strong> for {html.escape(', '.join(lacking))}: "
                 "no campaign validation has set a model-form part (rotordrop campaign validate), so these "
                 "bands leave out the model's own error.")
    if outside:
        text += " Measured drops outside the band as the rig would measure it (marked &#10006;): " + \
            html.escape(", ".join(f"{name} {s['outside']} of {s['judged']}" for name, s in outside.items())) + "."
    rough = [name for name, s in said.items() if s.get("rough")]
    if rough:
        text += (f" Rough in speed: {html.escape(', '.join(rough))} change between neighbouring simulated speeds "
                 "by more than twice their band's half-width, so a band holds only at its own speed (the "
                 "predictability part covers the speed sensor's error, not a speed that is not known).")
    return f"<p>{text}</p>"


def plot_windows(data: dict) -> str:
    from ..output.page_kit import MODEL_COLOUR, figure_png, plt   # here: matplotlib only when a page is drawn
    fig, axes = plt.subplots(1, 2, figsize=(10, 2.8), squeeze=False)
    for ax, plane in zip(axes.ravel(), ("A", "B")):
        names = sorted(n for n in data["indicators"] if n.startswith(f"D_val.{plane}.w"))
        values = np.array([data["indicators"][n]["value"] for n in names])
        half = np.array([data["indicators"][n]["half_width"] for n in names])
        k = np.arange(len(names))
        ax.fill_between(k, values - half, values + half, color=MODEL_COLOUR, alpha=0.2, step="mid")
        ax.step(k, values, where="mid", color=MODEL_COLOUR)
        ax.set_title(f"D_val per window, plane {plane} (95 % band)", fontsize=9)
        ax.set_xlabel("window after t_fail")
    fig.tight_layout()
    return figure_png(fig)


def plot_relation(relation: dict) -> str | None:
    """V_val against the impacts' impulse and force, per window, with the fitted line and
    its 95 % band (``relation["per_window"][target]["line"]``)."""
    from ..output.page_kit import MODEL_COLOUR, figure_png, plt   # here: matplotlib only when a page is drawn
    level = relation.get("per_window", {})
    targets = [t for t in ("impulse", "F_peak") if level.get(t)]
    if not targets:
        return None
    fig, axes = plt.subplots(1, len(targets), figsize=(5 * len(targets), 3.2), squeeze=False)
    for ax, target in zip(axes.ravel(), targets):
        points = [p for p in level["points"] if target in p]
        for drop in sorted({p["drop"] for p in points}):
            mine = [p for p in points if p["drop"] == drop]
            ax.plot([p["V_val"] for p in mine], [p[target] for p in mine], "o", ms=3, alpha=0.7, label=drop)
        fit, line = level[target], level[target]["line"]
        ax.fill_between(line["x"], line["low"], line["high"], color=MODEL_COLOUR, alpha=0.2)
        ax.plot(line["x"], line["mean"], color=MODEL_COLOUR,
                label=f"slope {fit['slope']:.3g} [{fit['slope_interval'][0]:.3g}, {fit['slope_interval'][1]:.3g}]")
        ax.set_xlabel("V_val of the window (1/s)")
        ax.set_ylabel(f"{target} ({relation['units'][target]})")
        ax.legend(fontsize=7)
    fig.tight_layout()
    return figure_png(fig)


def parts_rows(data: dict) -> list[list]:
    rows = []
    for name, _ in CURVES:
        entry = data["indicators"].get(name)
        if entry is None:
            continue
        parts = entry["parts"]
        row = [name, entry["value"], entry["half_width"], entry["unit"]] + [parts.get(p) for p in PART_NAMES]
        row += [entry["u_val"], entry.get("D"), entry.get("E")]
        rows.append(row)
    return rows


def relation_rows(relation: dict) -> list[list]:
    rows = []
    for level in ("per_window", "per_drop"):
        for target in ("impulse", "F_peak"):
            fit = relation.get(level, {}).get(target)
            if fit:
                rows.append([level, target, fit["n"], fit["slope"], f"{fit['slope_interval'][0]:.4g} .. "
                             f"{fit['slope_interval'][1]:.4g}", fit["intercept"], fit["r"], fit["p_value"]])
    return rows


def render_page(data: dict) -> str:
    from ..output.page_kit import html_table, image_tag, page_head   # here: matplotlib only when a page is drawn
    scenario = data["scenario"]
    svg, said = plot_curves(data)
    title = f"Prediction at {scenario['speed0']:g} rad/s"
    body = [page_head(title), f"<h1>{html.escape(title)}</h1>",
            f"<p>{html.escape(data['model'])}; t_fail {scenario['t_fail']:g} s, t_end {scenario['t_end']:g} s; "
            f"{data['simulations']} simulations. Band: value &plusmn; 1.96 &radic;(sum of the parts&sup2;), each "
            "part a standard uncertainty (docs/predictions.md).</p>",
            "<h2>Indicators against speed</h2>", curves_caption(said), svg,
            "<h2>The band's parts at the predicted speed</h2>",
            html_table(["indicator", "value", "95 % half-width", "unit", *(f"u_{p}" for p in PART_NAMES),
                        "u_val", "D", "E"], parts_rows(data)),
            "<h2>D_val per window</h2>", image_tag(plot_windows(data), "D_val per window")]
    relation = data.get("relation") or {}
    figure = plot_relation(relation) if relation else None
    body.append(f"<h2>V_val and the impact forces ({html.escape(relation.get('source', ''))})</h2>")
    body.append(image_tag(figure, "V_val against impulse and force") if figure else
                "<p>Too few impacts for a fit.</p>")
    body.append(html_table(["level", "target", "n", "slope", "95 % interval", "intercept", "r", "p"],
                           relation_rows(relation)))
    if data.get("notes"):
        body.append("<h2>Notes</h2><ul>" + "".join(f"<li>{html.escape(n)}</li>" for n in data["notes"]) + "</ul>")
    body.append("</body></html>")
    return "\n".join(body)


def write_prediction_page(data: dict, folder: str | Path) -> Path:
    """Write ``folder/prediction.html`` (atomically) from the prediction JSON ``data``."""
    return rendered_page(data, folder)()


def rendered_page(data: dict, folder: str | Path):
    """The page of ``data`` drawn now (the slow part), and a function that writes it into
    ``folder`` (fast, atomic) and returns its path: so a command can write it in one block
    with the JSON it shows (``interrupt.uninterrupted``)."""
    from ..output.page_kit import check_page_folder, write_page   # here: matplotlib only when a page is drawn
    check_page_folder(folder, "--report")
    html = render_page(data)
    return lambda: write_page(html, folder, PAGE_NAME)
