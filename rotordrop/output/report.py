"""A self-contained HTML report of a comparison (``rotordrop compare --report DIR``).

One page, ``DIR/report.html``: the plots are PNGs drawn with matplotlib's Agg backend and
embedded as base64 data URIs, the styling is an inline <style>; nothing is fetched from a
server.  Contents: summary, the measurement chain (what the rig and the record gave, what
was estimated from the record: bandwidth, speed sensor, hum lines, channel gains, the
failure instant's offset), orbits inside the clearance circle per plane, x and y against
time with the measured phases shaded, the windowed error, the severity indicators side by
side, the spin speed, the table of features (measured, model, difference) and, given a
``history`` of model versions, the error falling across versions; given a ``diagnosis``
(a diagnosis or campaign JSON, ``--diagnosis``), the law its forms tier proposed beyond the
catalog, drawn against the catalog's over the range the drop visited (law_section.py).
"""
from __future__ import annotations

import html
from pathlib import Path

import numpy as np

from ..analysis.phases import OVERALL, PHASE_NAMES
from .law_section import law_section
from .measurement_section import measurement_section, offset_sentence
from .page_kit import (MEASURED_COLOUR, MODEL_COLOUR, UM, ReportError, check_page_folder, figure_png,
                       html_table, image_tag, page_head, plt, write_page)

REPORT_NAME = "report.html"
PHASE_COLOURS = {"levitated": "#d9d9d9", "free_fall": "#c6dbef", "first_impact": "#fc9272",
                 "bouncing": "#fdd0a2", "forward_whirl": "#c7e9c0", "backward_whirl": "#dadaeb",
                 "rest": "#f7f7f7"}


def _shade_phases(ax, phases, t_max=None):
    seen = set()
    for p in phases:
        if p.plane != OVERALL:
            continue
        t1 = p.t1 if t_max is None else min(p.t1, t_max)
        if t1 <= p.t0:
            continue
        label = p.name.replace("_", " ") if p.name not in seen else None
        seen.add(p.name)
        ax.axvspan(p.t0, t1, color=PHASE_COLOURS.get(p.name, "#eeeeee"), alpha=0.8, lw=0, label=label, zorder=0)


# ----- plots ----------------------------------------------------------------------------
def plot_orbits(cmp) -> str:
    clearance = cmp.rig.backup_bearing_model.clearance * UM
    fig, axes = plt.subplots(1, 2, figsize=(10, 5))
    theta = np.linspace(0, 2 * np.pi, 361)
    after = cmp.measured_prepared.t >= cmp.record.t_fail - 0.002
    for ax, plane in zip(axes, ("A", "B")):
        xm, ym = cmp.measured_prepared.xy(plane)
        xs, ys = cmp.model_prepared.xy(plane)
        ax.plot(clearance * np.cos(theta), clearance * np.sin(theta), color="k", lw=1.2, label="clearance circle")
        ax.plot(xm[after] * UM, ym[after] * UM, color=MEASURED_COLOUR, lw=0.6, label="measured (denoised)")
        ax.plot(xs[after] * UM, ys[after] * UM, color=MODEL_COLOUR, lw=0.6, alpha=0.8, label="model")
        lim = 1.15 * max(clearance, np.abs(xm[after]).max() * UM, np.abs(ym[after]).max() * UM)
        ax.set_xlim(-lim, lim)
        ax.set_ylim(-lim, lim)
        ax.set_aspect("equal")
        ax.set_title(f"plane {plane}")
        ax.set_xlabel("x, um")
        ax.set_ylabel("y, um")
        ax.grid(alpha=0.3)
    fig.legend(*axes[0].get_legend_handles_labels(), loc="lower center", ncol=3, fontsize=9)
    fig.suptitle("Orbits from t_fail - 2 ms")
    fig.subplots_adjust(bottom=0.18)
    return figure_png(fig)


def plot_time_series(cmp) -> str:
    t = cmp.measured_prepared.t
    fig, axes = plt.subplots(4, 1, figsize=(11, 9), sharex=True)
    for ax, (plane, axis) in zip(axes, [("A", "x"), ("A", "y"), ("B", "x"), ("B", "y")]):
        k = 0 if axis == "x" else 1
        _shade_phases(ax, cmp.phases)
        ax.plot(t, cmp.measured_prepared.xy(plane)[k] * UM, color=MEASURED_COLOUR, lw=0.7, label="measured")
        ax.plot(t, cmp.model_prepared.xy(plane)[k] * UM, color=MODEL_COLOUR, lw=0.7, alpha=0.85, label="model")
        ax.set_ylabel(f"{axis}_{plane}, um")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper right", fontsize=7, ncol=4)
    axes[-1].set_xlabel("t, s")
    fig.suptitle("Journal position against time (measured phases shaded)")
    fig.tight_layout()
    return figure_png(fig)


def plot_window_error(cmp) -> str:
    fig, ax = plt.subplots(figsize=(11, 3.6))
    for w in cmp.windows:
        ax.bar(w["t0"], w["error"], width=w["t1"] - w["t0"], align="edge",
               color=PHASE_COLOURS.get(w["phase"], "#bbbbbb"), edgecolor="#555555", lw=0.4)
    handles = [plt.Rectangle((0, 0), 1, 1, color=PHASE_COLOURS[n], ec="#555555")
               for n in PHASE_NAMES if any(w["phase"] == n for w in cmp.windows)]
    labels = [n.replace("_", " ") for n in PHASE_NAMES if any(w["phase"] == n for w in cmp.windows)]
    ax.legend(handles, labels, fontsize=8, ncol=4, loc="upper right")
    if cmp.windows and all("floor" in w for w in cmp.windows):
        # the floor: what a correct model would still leave in each window (noise,
        # numerical error, predictability, model-form allowance; docs/diagnosis.md)
        edges = np.array([w["t0"] for w in cmp.windows] + [cmp.windows[-1]["t1"]])
        floor = [w["floor"] for w in cmp.windows]
        ax.stairs(floor, edges, fill=True, color="#444444", alpha=0.35, zorder=3)
        ax.stairs(floor, edges, color="#222222", lw=1.0, zorder=4)
        handles.append(plt.Rectangle((0, 0), 1, 1, color="#444444", alpha=0.35))
        labels.append("floor: a correct model")
        ax.legend(handles, labels, fontsize=8, ncol=5, loc="upper right")
    ax.axhline(cmp.error, color="k", ls="--", lw=0.8)
    ax.text(cmp.windows[0]["t0"] if cmp.windows else 0, cmp.error, f" overall error {cmp.error:.3g}",
            va="bottom", fontsize=8)
    ax.set_xlabel("t, s")
    ax.set_ylabel("window error, -")
    ax.set_title(f"Error per {cmp.window * 1e3:g} ms window (bar colour: measured phase)")
    ax.grid(alpha=0.3, axis="y")
    return figure_png(fig)


def plot_indicators(cmp) -> str:
    sev_m, sev_s = cmp.features.severity, cmp.model_features.severity
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.6), sharey=True)
    for ax, plane in zip(axes, ("A", "B")):
        wm, ws = sev_m["planes"][plane]["windows"], sev_s["planes"][plane]["windows"]
        edges = np.array([w["t0"] for w in wm] + [wm[-1]["t1"]]) if wm else np.zeros(1)
        for windows, colour, label in ((wm, MEASURED_COLOUR, "measured"), (ws, MODEL_COLOUR, "model")):
            values = [w["D_val"] for w in windows]
            if values:
                ax.stairs(values, edges[:len(values) + 1], color=colour, lw=1.3, label=label)
        ax.set_title(f"plane {plane}: D_val,a {sev_m['planes'][plane]['D_val_a']:.3g} measured, "
                     f"{sev_s['planes'][plane]['D_val_a']:.3g} model", fontsize=9)
        ax.set_xlabel("window start, s")
        ax.grid(alpha=0.3, axis="y")
    axes[0].set_ylabel("D_val per window, -")
    axes[0].legend(fontsize=8)
    return figure_png(fig)


def plot_speed(cmp) -> str:
    t = cmp.measured_prepared.t
    fig, ax = plt.subplots(figsize=(11, 3.2))
    _shade_phases(ax, cmp.phases)
    ax.plot(t, cmp.measured_prepared.speed, color=MEASURED_COLOUR, lw=0.6, label="measured")
    ax.plot(t, cmp.model_prepared.speed, color=MODEL_COLOUR, lw=1.0, label="model")
    ax.set_xlabel("t, s")
    ax.set_ylabel("spin speed, rad/s")
    ax.set_title(f"Spin speed; spin-down rate {cmp.features.spin_down_rate:.3g} rad/s^2 measured, "
                 f"{cmp.model_features.spin_down_rate:.3g} model", fontsize=10)
    ax.legend(fontsize=8, loc="lower left")
    ax.grid(alpha=0.3)
    return figure_png(fig)


def plot_history(history: list[dict]) -> str:
    versions = [str(h.get("version", i)) for i, h in enumerate(history)]
    x = np.arange(len(history))
    fig, ax = plt.subplots(figsize=(9, 3.8))
    plotted = [h["error"] for h in history]
    ax.plot(x, plotted, "o-", color="k", lw=2, label="overall")
    phases = [n for n in PHASE_NAMES if any(n in (h.get("phase_errors") or {}) for h in history)]
    for name in phases:
        values = [(h.get("phase_errors") or {}).get(name, np.nan) for h in history]
        ax.plot(x, values, ".--", lw=1, label=name.replace("_", " "))
        plotted += values
    ax.set_xticks(x, versions)
    if np.nanmax(np.asarray(plotted, dtype=float), initial=0.0) > 0.0:   # all-zero errors: keep linear
        ax.set_yscale("log")
    ax.set_xlabel("model version")
    ax.set_ylabel("error, -")
    ax.set_title("Error across model versions")
    ax.legend(fontsize=7, ncol=3)
    ax.grid(alpha=0.3, which="both")
    return figure_png(fig)


# ----- page -----------------------------------------------------------------------------
def _validate_history(history) -> list[dict]:
    if history is None:
        return []
    if not isinstance(history, list):
        raise ReportError("history must be a list of {version, model, error, phase_errors}")
    for i, h in enumerate(history):
        if not isinstance(h, dict) or not isinstance(h.get("error"), (int, float)):
            raise ReportError(f"history entry {i} must be a dict with a numeric 'error'")
    return history


def render_html(cmp, history: list[dict] | None = None, diagnosis: dict | None = None) -> str:
    """The report page as a string; ``diagnosis``: a diagnosis's JSON whose forms tier's law is drawn."""
    history = _validate_history(history)
    data = cmp.to_json()
    worst_phase = cmp.worst_phase()
    worst_window = cmp.worst_window()
    parts = [page_head(f"Compare {cmp.record.name}"),
             f"<h1>Drop record <code>{html.escape(cmp.record.name)}</code> against the model</h1>",
             *([f"<p>Record source: {html.escape(str(cmp.record.notes['source']))}</p>"]
               if cmp.record.notes.get("source") else []),
             f"<p>Model: {html.escape(data['model'])}<br>Metric <code>{data['metric']}</code>: "
             f"<b>error {cmp.error:.4g}</b> (dimensionless; 0 = identical, residuals in clearance units)."]
    if worst_phase:
        parts.append(f" Worst phase: <b>{html.escape(worst_phase[0])}</b> ({worst_phase[1]:.3g}).")
    if worst_window:
        parts.append(f" Worst window: {worst_window['t0']:.4f}-{worst_window['t1']:.4f} s "
                     f"({html.escape(str(worst_window['phase']))}, {worst_window['error']:.3g}).")
    parts.append("</p>")
    if cmp.t_fail_offset is not None:
        parts.append(f"<p>{html.escape(offset_sentence(cmp.t_fail_offset))}</p>")
    parts.append(measurement_section(cmp))
    parts.append(html_table(["block", "error", "weight"],
                        [[k, v["error"], v["weight"]] for k, v in data["blocks"].items()]))
    parts.append("<p class='note'>Early trajectory (first "
                 f"{data['trajectory']['span'] * 1e3:g} ms after t_fail, RMS / clearance): "
                 + ", ".join(f"{k} {data['trajectory'][k]:.3g}" for k in ("A", "B", "common", "difference"))
                 + "</p>")

    parts.append("<h2>Orbits</h2>" + image_tag(plot_orbits(cmp), "orbits"))
    parts.append("<h2>Position against time</h2>" + image_tag(plot_time_series(cmp), "positions"))
    parts.append("<h2>Phases and error per phase</h2>")
    phase_rows = [[p.name, p.t0, p.t1, cmp.phase_errors.get(p.name)] for p in cmp.phases if p.plane == OVERALL]
    parts.append(html_table(["measured phase (both planes)", "t0, s", "t1, s", "phase error"], phase_rows))
    model_rows = [[p.name, p.t0, p.t1] for p in cmp.model_phases if p.plane == OVERALL]
    parts.append(html_table(["model phase (both planes)", "t0, s", "t1, s"], model_rows))
    parts.append("<h2>Error per window</h2>" + image_tag(plot_window_error(cmp), "window error"))
    if cmp.floor_band is not None:
        above = [w for w in cmp.windows if w["error"] > 2.0 * w.get("floor", float("inf"))]
        parts.append(f"<p class='note'>Grey band: the floor, the error a correct model would still show "
                     f"(measurement noise, numerical error, the drop's predictability and the model-form "
                     f"allowance; overall {cmp.floor_band:.3g}). {len(above)} of {len(cmp.windows)} windows "
                     f"lie more than twice above it: there the model should have matched and did not.</p>")
    parts.append("<h2>Severity indicators</h2>" + image_tag(plot_indicators(cmp), "severity indicators"))
    ind_rows = [[f"{k} {p}", v["measured"], v["model"], v["relative"]]
                for p, d in data["indicators"].items() for k, v in d.items()]
    parts.append(html_table(["indicator", "measured", "model", "relative difference"], ind_rows))
    parts.append("<h2>Spin speed</h2>" + image_tag(plot_speed(cmp), "spin speed"))
    parts.append("<h2>Features</h2>")
    parts.append(html_table(["feature", "plane", "unit", "measured", "model", "difference", "relative / residual"],
                        [[r["name"], r["plane"], r["unit"], r["measured"], r["model"], r["difference"], r["relative"]]
                         for r in cmp.feature_table()], "features"))
    if history:
        parts.append("<h2>Model history</h2>" + image_tag(plot_history(history), "error history"))
        names = [n for n in PHASE_NAMES if any(n in (h.get("phase_errors") or {}) for h in history)]
        rows = [[h.get("version", i), h.get("model", ""), h["error"]] +
                [(h.get("phase_errors") or {}).get(n) for n in names] for i, h in enumerate(history)]
        parts.append(html_table(["version", "model", "error"] + names, rows, "history"))
    if diagnosis is not None:
        parts.append(law_section(diagnosis))
    parts.append(f"<p class='note'>{html.escape(data['method']['description'])}. See docs/compare.md.</p>")
    parts.append("</body></html>")
    return "\n".join(parts)


def write_report(comparison, folder: str | Path, history: list[dict] | None = None,
                 diagnosis: dict | None = None) -> Path:
    """Write ``folder/report.html`` (created if needed) and return its path.  Atomic: the
    page is written in a temporary folder next to ``folder`` and renamed into place, so
    a reader never sees half a report."""
    check_page_folder(folder, "--report")
    return write_page(render_html(comparison, history, diagnosis), folder, REPORT_NAME)
