"""The page of ``rotordrop life forecast --page DIR`` (docs/life.md): each parameter of the
bearing's set against drop number (the measured drops with their 95 % intervals, the
trend and its band), each indicator against drop number (the measured drops, the model's
forecast with its 95 % band, the limits), the limits' answers and the band's parts at the
next drop.  It takes the forecast JSON (plain dicts, with the tracking in it)."""
from __future__ import annotations

import html
from pathlib import Path

import numpy as np

PAGE_NAME = "life.html"
PART_NAMES = ("input", "numerical", "predictability", "model_form")
INTERVAL_Z = 1.959963984540054


def plot_parameters(data: dict) -> str:
    from .report import MEASURED_COLOUR, MODEL_COLOUR, figure_png, plt   # here: matplotlib only when a page is drawn
    drift = [dict(entry, unit=entry.get("unit", ""), drops=entry.get("drops") or _drops_of(data, entry["parameter"]))
             for entry in data["tracking"]["drift"]]
    fig, axes = plt.subplots(1, max(1, len(drift)), figsize=(5 * max(1, len(drift)), 3.2), squeeze=False)
    for ax, entry in zip(axes.ravel(), drift):
        name = entry["parameter"]
        n = np.array([d["drop"] for d in entry["drops"]], float)
        v = np.array([d["value"] for d in entry["drops"]])
        s = np.array([d["std"] for d in entry["drops"]])
        ax.errorbar(n, v, yerr=INTERVAL_Z * s, fmt="o", color=MEASURED_COLOUR, label="each drop (95 %)")
        points = data["points"]
        pn = np.array([p["drop"] for p in points], float)
        pv = np.array([p["parameters"][name]["value"] for p in points])
        ps = np.array([p["parameters"][name]["std"] for p in points])
        ax.plot(pn, pv, color=MODEL_COLOUR, label="trend" + ("" if entry["drifting"] else " (steady: its mean)"))
        ax.fill_between(pn, pv - INTERVAL_Z * ps, pv + INTERVAL_Z * ps, color=MODEL_COLOUR, alpha=0.2, label="trend's 95 %")
        ax.axvline(data["last_drop"] + 0.5, color="grey", lw=0.8, ls=":")
        ax.set_title(f"{name} ({'drifts' if entry['drifting'] else 'steady'})")
        ax.set_xlabel("drop")
        ax.set_ylabel(entry["unit"])
        ax.legend(fontsize=7)
    return figure_png(fig)


def _drops_of(data: dict, name: str) -> list[dict]:
    """Each drop's value and standard error of ``name`` from the tracking's drops."""
    return [{"drop": d["drop"], "value": d["values"][name],
             "std": float(np.sqrt(d["covariance"][k][k]))}
            for d in data["tracking"]["drops"] for k in [list(d["values"]).index(name)]]


def plot_indicators(data: dict) -> str:
    from .report import MEASURED_COLOUR, MODEL_COLOUR, figure_png, plt   # here: matplotlib only when a page is drawn
    names = sorted(data["points"][0]["indicators"])
    fig, axes = plt.subplots(1, max(1, len(names)), figsize=(4 * max(1, len(names)), 3.2), squeeze=False)
    for ax, name in zip(axes.ravel(), names):
        pn = np.array([p["drop"] for p in data["points"]], float)
        band = [p["indicators"][name] for p in data["points"]]
        value = np.array([b["value"] for b in band])
        ax.plot(pn, value, color=MODEL_COLOUR, marker=".", label="model at the trend")
        ax.fill_between(pn, [b["low"] for b in band], [b["high"] for b in band], color=MODEL_COLOUR, alpha=0.2,
                        label="95 % band")
        measured = data["measured"].get(name, {}).get("drops", [])
        if measured:
            ax.plot([m["drop"] for m in measured], [m["value"] for m in measured], "o", color=MEASURED_COLOUR,
                    label="measured")
        family = name.split(".")[0]
        if family in data["limits"]:
            ax.axhline(data["limits"][family]["limit"], color="black", ls="--", lw=1, label="limit")
        ax.axvline(data["last_drop"] + 0.5, color="grey", lw=0.8, ls=":")
        ax.set_title(name)
        ax.set_xlabel("drop")
        ax.legend(fontsize=7)
    return figure_png(fig)


def parts_rows(point: dict) -> list[list]:
    rows = []
    for name, band in sorted(point["indicators"].items()):
        rows.append([name, band["value"], band["half_width"], band["unit"],
                     *(band["parts"].get(p) for p in PART_NAMES)])
    return rows


def render_page(data: dict) -> str:
    from .report import html_table, image_tag, page_head   # here: matplotlib only when a page is drawn
    tracking = data["tracking"]
    title = f"Life of {data['history']}"
    scenario = data["scenario"]
    upcoming = next((p for p in data["points"] if p["drop"] > data["last_drop"]), data["points"][-1])
    body = [page_head(title), f"<h1>{html.escape(title)}</h1>",
            f"<p>Bearing pair {html.escape(str(tracking.get('bearing_pair') or '?'))}; "
            f"{len(tracking['drops'])} drops; the bearing's set: "
            f"{html.escape(', '.join(tracking['bearing_set']['effects'] + tracking['bearing_set']['parameters']))}; "
            f"drifting: <strong>{html.escape(', '.join(tracking.get('drifting', [])) or 'nothing')}</strong>. "
            f"Forecast at {scenario['speed0']:g} rad/s; {data['simulations']} simulations. The indicators are the "
            "model's at the parameters' trend, never the measured values extrapolated.</p>",
            "<h2>The limits</h2>",
            html_table(["limit", "value", "first crossed"],
                       [[name, answer["limit"], answer["answer"]] for name, answer in data["limits"].items()]),
            "<h2>The bearing's parameters against drop number</h2>",
            image_tag(plot_parameters(data), "parameters against drop number"),
            "<h2>The indicators against drop number</h2>",
            image_tag(plot_indicators(data), "indicators against drop number"),
            f"<h2>The band's parts at drop {upcoming['drop']}</h2>",
            html_table(["indicator", "value", "95 % half-width", "unit", *(f"u_{p}" for p in PART_NAMES)],
                       parts_rows(upcoming))]
    notes = list(tracking.get("notes", [])) + list(dict.fromkeys(upcoming.get("notes", [])))
    if notes:
        body.append("<h2>Notes</h2><ul>" + "".join(f"<li>{html.escape(n)}</li>" for n in notes) + "</ul>")
    body.append("</body></html>")
    return "\n".join(body)


def write_life_page(data: dict, folder: str | Path) -> Path:
    """Write ``folder/life.html`` (atomically) from the forecast JSON ``data``."""
    return rendered_life_page(data, folder)()


def rendered_life_page(data: dict, folder: str | Path):
    """The page drawn now (the slow part) and a function that writes it into ``folder``
    (fast, atomic) and returns its path: a command writes it in one block with its JSON."""
    from .report import check_page_folder, write_page   # here: matplotlib only when a page is drawn
    check_page_folder(folder, "--page")
    page = render_page(data)
    return lambda: write_page(page, folder, PAGE_NAME)
