"""The prediction page of ``rotordrop predict --report DIR`` (docs/predictions.md): each
indicator against speed with its 95 % band, the measured drops as points, the parts of
the band at the predicted speed, D_val per window, and the relation of V_val to the
impact forces across the drops.  It takes the prediction JSON (plain dicts): this room
knows nothing of campaigns."""
from __future__ import annotations

import html
from pathlib import Path

import numpy as np

PAGE_NAME = "prediction.html"
CURVES = (("D_val_a.A", "D_val,a plane A"), ("D_val_a.B", "D_val,a plane B"),
          ("V_val_a.A", "V_val,a plane A"), ("V_val_a.B", "V_val,a plane B"),
          ("impact_velocity_max", "peak impact velocity"), ("impulse_max", "peak impulse"),
          ("kinetic_energy_max", "max lateral kinetic energy"), ("F_peak_max", "peak mount force"))
PART_NAMES = ("input", "numerical", "predictability", "model_form", "data")


def _curve_points(data: dict, name: str):
    curve = data.get("curve") or [data]
    rows = [(c["scenario"]["speed0"], c["indicators"][name]) for c in curve if name in c["indicators"]]
    speeds = np.array([r[0] for r in rows], float)
    return speeds, np.array([r[1]["value"] for r in rows]), np.array([r[1]["low"] for r in rows]), \
        np.array([r[1]["high"] for r in rows])


def _as_measured(data: dict, name: str):
    """(speeds, S, low, high) of the indicator as the rig would measure it: S +- 1.96
    sqrt(u^2 + u_D^2), or None when the curve does not carry it."""
    curve = data.get("curve") or [data]
    rows = [(c["scenario"]["speed0"], c["indicators"][name]) for c in curve
            if "as_measured" in c["indicators"].get(name, {})]
    if not rows:
        return None
    speeds = np.array([r[0] for r in rows], float)
    s = np.array([r[1]["as_measured"]["S"] for r in rows])
    half = 1.96 * np.hypot([r[1]["standard_uncertainty"] for r in rows], [r[1]["as_measured"]["u_D"] for r in rows])
    return speeds, s, s - half, s + half


def plot_curves(data: dict) -> str:
    from .report import MEASURED_COLOUR, MODEL_COLOUR, figure_png, plt   # here: matplotlib only when a page is drawn
    shown = [(n, t) for n, t in CURVES if n in data["indicators"]]
    columns = 2
    rows = (len(shown) + columns - 1) // columns
    fig, axes = plt.subplots(rows, columns, figsize=(10, 2.8 * rows), squeeze=False)
    at = data["scenario"]["speed0"]
    for ax, (name, title) in zip(axes.ravel(), shown):
        speeds, value, low, high = _curve_points(data, name)
        ax.fill_between(speeds, low, high, color=MODEL_COLOUR, alpha=0.2, label="95 % band")
        ax.plot(speeds, value, "-o", color=MODEL_COLOUR, ms=3, label="predicted")
        measured_curve = _as_measured(data, name)
        if measured_curve is not None:
            speeds_m, s, low_m, high_m = measured_curve
            ax.plot(speeds_m, s, "--", color=MODEL_COLOUR, lw=1, label="as the rig would measure it")
            ax.plot(speeds_m, low_m, ":", color=MODEL_COLOUR, lw=0.8)
            ax.plot(speeds_m, high_m, ":", color=MODEL_COLOUR, lw=0.8)
        entry = data["indicators"][name]
        ax.errorbar([at], [entry["value"]], yerr=[[entry["half_width"]], [entry["half_width"]]], fmt="s",
                    color=MODEL_COLOUR, capsize=4)
        measured = [(m["speed0"], m["indicators"][name]) for m in data.get("measured", []) if name in m["indicators"]]
        if measured:
            ax.plot(*zip(*measured), "o", color=MEASURED_COLOUR, label="measured drops")
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("speed0 (rad/s)")
        ax.set_ylabel(entry["unit"])
    for ax in axes.ravel()[len(shown):]:
        ax.set_visible(False)
    axes.ravel()[0].legend(fontsize=7)
    fig.tight_layout()
    return figure_png(fig)


def plot_windows(data: dict) -> str:
    from .report import MODEL_COLOUR, figure_png, plt   # here: matplotlib only when a page is drawn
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
    from .report import MODEL_COLOUR, figure_png, plt   # here: matplotlib only when a page is drawn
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
    from .report import html_table, image_tag, page_head   # here: matplotlib only when a page is drawn
    scenario = data["scenario"]
    title = f"Prediction at {scenario['speed0']:g} rad/s"
    body = [page_head(title), f"<h1>{html.escape(title)}</h1>",
            f"<p>{html.escape(data['model'])}; t_fail {scenario['t_fail']:g} s, t_end {scenario['t_end']:g} s; "
            f"{data['simulations']} simulations. Band: value &plusmn; 1.96 &radic;(sum of the parts&sup2;), each "
            "part a standard uncertainty (docs/predictions.md).</p>",
            "<h2>Indicators against speed</h2>", image_tag(plot_curves(data), "indicators against speed"),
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
    from .report import check_page_folder, write_page   # here: matplotlib only when a page is drawn
    check_page_folder(folder, "--report")
    return write_page(render_page(data), folder, PAGE_NAME)
