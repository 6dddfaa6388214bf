"""A self-contained HTML report of a comparison (``rotordrop compare --report DIR``).

One page, ``DIR/report.html``: the plots are PNGs drawn with matplotlib's Agg backend and
embedded as base64 data URIs, the styling is an inline <style>; nothing is fetched from a
server.  Contents: summary, the measurement chain (what the rig and the record gave, what
was estimated from the record: bandwidth, speed sensor, hum lines, channel gains, the
failure instant's offset), orbits inside the clearance circle per plane, x and y against
time with the measured phases shaded, the windowed error, the severity indicators side by
side, the spin speed, the table of features (measured, model, difference) and, given a
``history`` of model versions, the error falling across versions.
"""
from __future__ import annotations

import base64
import html
import io
import math
import os
import shutil
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (the backend must be chosen first)
import numpy as np  # noqa: E402

from ..analysis.phases import OVERALL, PHASE_NAMES  # noqa: E402
from ..errors import InputError  # noqa: E402

REPORT_NAME = "report.html"
PHASE_COLOURS = {"levitated": "#d9d9d9", "free_fall": "#c6dbef", "first_impact": "#fc9272",
                 "bouncing": "#fdd0a2", "forward_whirl": "#c7e9c0", "backward_whirl": "#dadaeb",
                 "rest": "#f7f7f7"}
MEASURED_COLOUR = "#1f4e9c"
MODEL_COLOUR = "#d9480f"
UM = 1e6   # plots show positions in micrometres


class ReportError(InputError):
    """The report cannot be written where asked (e.g. DIR is a file)."""


def figure_png(fig) -> str:
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=90, bbox_inches="tight")
    plt.close(fig)
    return base64.b64encode(buffer.getvalue()).decode("ascii")


def image_tag(data: str, alt: str) -> str:
    return f'<img alt="{html.escape(alt)}" src="data:image/png;base64,{data}">'


def _fmt(value) -> str:
    if value is None:
        return "&ndash;"
    if isinstance(value, bool):
        return str(value)
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        if not math.isfinite(value):
            return "&ndash;"
        return f"{value:.4g}"
    return html.escape(str(value))


def html_table(header: list[str], rows: list[list], css: str = "") -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{_fmt(v)}</td>" for v in row) + "</tr>" for row in rows)
    return f'<table class="{css}"><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>'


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
STYLE = """
body{font-family:sans-serif;margin:1.5em auto;max-width:1150px;color:#222}
h1{font-size:1.4em} h2{font-size:1.15em;border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:1.6em}
table{border-collapse:collapse;margin:.6em 0;font-size:.9em}
th,td{border:1px solid #ccc;padding:.25em .6em;text-align:right}
th{background:#f0f0f0} td:first-child,th:first-child{text-align:left}
img{max-width:100%} .note{color:#555;font-size:.9em}
"""


def _validate_history(history) -> list[dict]:
    if history is None:
        return []
    if not isinstance(history, list):
        raise ReportError("history must be a list of {version, model, error, phase_errors}")
    for i, h in enumerate(history):
        if not isinstance(h, dict) or not isinstance(h.get("error"), (int, float)):
            raise ReportError(f"history entry {i} must be a dict with a numeric 'error'")
    return history


def render_html(cmp, history: list[dict] | None = None) -> str:
    """The report page as a string."""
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
    parts.append(f"<p class='note'>{html.escape(data['method']['description'])}. See docs/compare.md.</p>")
    parts.append("</body></html>")
    return "\n".join(parts)


def measurement_section(cmp) -> str:
    """The measurement chain, apart from the physics: what the rig and the record gave and
    what was estimated from the record (``Comparison.measurement_chain``,
    ``noise_spectrum.chain_summary``), and the failure instant's offset."""
    chain = cmp.measurement_chain or {}
    table = chain.get("chain") or {}
    estimated = chain.get("measured_from_the_record") or {}
    out = ["<h2 id='measurement-chain'>Measurement chain (not physics)</h2>",
           "<p class='note'>What lies between the journal and the record. The simulation passes through the "
           "same chain before it is compared; nothing here is a reason for a verdict or a stand-in for a "
           "physical effect.</p>"]
    if not chain:
        return "\n".join(out + ["<p>Not measured for this comparison: the record's chain is taken as given.</p>"])
    out.append(f"<p>Chain: {html.escape(chain.get('described', ''))}.</p>")
    rows = [["probe bandwidth, Hz", table.get("probe_bandwidth") or None, _source("probe_bandwidth", table, estimated)],
            ["probe filter order", table.get("probe_order"), _source("probe_bandwidth", table, estimated)],
            ["speed sensor", table.get("speed_sensor"), _source("speed_sensor", table, estimated)]]
    out.append(html_table(["part", "value", "source"], rows, "chain"))
    out += [f"<p class='note'>Estimated: {html.escape(note)}</p>" for note in estimated.values()]
    out.append(_hum_table(chain.get("hum")))
    out.append(_gain_table(chain.get("gains"), table.get("gains") or {}))
    delay = chain.get("probe_delay")
    if delay:
        below, above = delay["realisation"]
        out.append(f"<p class='probe-delay'>The estimated probe filter delays the motion by {delay['delay'] * 1e6:.1f} us "
                   f"(standard error {delay['sigma'] * 1e6:.1f} us from its bandwidth, "
                   f"{delay['bandwidth_sigma_hz']:.0f} Hz); its realisation at the samples is not known, which moves "
                   f"the failure instant by up to {below * 1e6:.1f} us earlier or {above * 1e6:.1f} us later. "
                   "The failure instant's interval carries both.</p>")
    out.append(_offset_paragraph(cmp))
    return "\n".join(out)


def _source(key: str, table: dict, estimated: dict) -> str:
    if key in estimated:
        return "estimated from the record"
    default = {"probe_bandwidth": 0.0, "speed_sensor": "continuous"}[key]
    return "given (rig or record)" if table.get(key) not in (None, default) else "none (identity)"


def _hum_table(hum: dict | None) -> str:
    if not hum:
        return "<p class='hum'>Mains hum: none detected on the record.</p>"
    rows = [[channel, line["hz"], line["amplitude"] * UM, line["amplitude_se"] * UM, line["phase"]]
            for channel, lines in hum["channels"].items() for line in lines]
    return (f"<p class='hum'>Mains hum at {hum['hum_hz']:g} Hz and harmonics (detection statistic "
            f"{hum['statistic']:.4g}, threshold {hum['threshold']:.4g}), profiled out of every comparison:</p>"
            + html_table(["channel", "line, Hz", "amplitude, um", "standard error, um", "phase, rad"], rows, "hum"))


def _gain_table(gains: dict | None, applied: dict) -> str:
    if not gains:
        rows = [[c, g, "given (rig or record)" if g != 1.0 else "unit (not estimated)", None, None]
                for c, g in applied.items()]
        return html_table(["channel", "gain", "source", "95 % low", "95 % high"], rows, "gains")
    rows = []
    for c, g in gains["values"].items():
        if c in gains["given"]:
            rows.append([c, _gain(g), "given (rig or record)", None, None])
            continue
        if c in gains.get("not_constrained", []):
            rows.append([c, None, "estimated; not constrained by this record", None, None])
            continue
        lo, hi = gains["intervals"][c]
        used = applied.get(c, 1.0) != 1.0
        taken = ("estimated; compared through it" if used else
                 "estimated; interval excludes 1, not in this comparison's chain" if c in gains["significant"] else
                 "estimated; interval holds 1, compared through 1")
        rows.append([c, _gain(g), taken, _gain(lo), _gain(hi)])
    return ("<p class='note'>Channel gains fitted by re-measuring the model's simulation (no co-simulation). A "
            "diagnosis compares through a gain only where its 95 % interval excludes 1.</p>"
            + html_table(["channel", "gain", "source", "95 % low", "95 % high"], rows, "gains"))


def _gain(value: float) -> str:
    """A gain to 0.01 %: four significant digits would show 1.004 for 1.0041."""
    return f"{value:.4f}"


def _offset_paragraph(cmp) -> str:
    report = cmp.t_fail_offset
    if report is None:
        offset = getattr(cmp.model, "t_fail_offset", 0.0) if cmp.model is not None else 0.0
        return (f"<p class='offset'>Failure instant: offset {offset * 1e3:+.3f} ms from the record's t_fail "
                "(as the model states it; no interval fitted here).</p>")
    interval = report.get("interval")
    span = f"95 % {interval[0] * 1e3:+.3f} .. {interval[1] * 1e3:+.3f} ms" if interval else "no interval"
    off = "is off by more than that interval" if report.get("logged_is_off") else "is consistent with the data"
    return (f"<p class='offset'>Failure instant: offset {report['value'] * 1e3:+.3f} ms ({span}); the record's "
            f"t_fail ({report['logged_t_fail']:.6g} s) {off}; the AMBs failed at {report['physical_t_fail']:.6g} s.</p>")


def offset_sentence(report: dict) -> str:
    """The failure instant fitted to the record, as the report states it."""
    value, interval = report["value"], report.get("interval")
    span = f" (95 % {interval[0] * 1e3:+.3f} .. {interval[1] * 1e3:+.3f} ms)" if interval else ""
    if report.get("logged_is_off"):
        return (f"Failure instant: the AMBs failed {value * 1e3:+.3f} ms after the record's t_fail{span}; "
                f"the record's t_fail is off by more than that interval, and the model is compared at "
                f"t = {report['physical_t_fail']:.6g} s.")
    return f"Failure instant: the record's t_fail is consistent with the data (offset {value * 1e3:+.3f} ms{span})."


def write_report(comparison, folder: str | Path, history: list[dict] | None = None) -> Path:
    """Write ``folder/report.html`` (created if needed) and return its path.  Atomic: the
    page is written in a temporary folder next to ``folder`` and renamed into place, so
    a reader never sees half a report."""
    check_page_folder(folder, "--report")
    return write_page(render_html(comparison, history), folder, REPORT_NAME)


def check_page_folder(folder: str | Path, option: str) -> Path:
    """``folder`` can take a page: a folder or nothing yet, in a folder that exists."""
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise ReportError(f"{folder}: {option} must be a folder, this is a file")
    if not folder.parent.exists():
        raise ReportError(f"{folder}: the parent folder {folder.parent} does not exist")
    return folder


def page_head(title: str) -> str:
    """The opening of a self-contained page with the report style."""
    return (f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>"
            f"<style>{STYLE}</style></head><body>")


def write_page(page: str, folder: str | Path, name: str) -> Path:
    """Write ``page`` as ``folder/name`` (folder created if needed) and return its path.
    Atomic: written in a temporary folder next to ``folder`` and renamed into place."""
    folder = Path(folder)
    folder.mkdir(exist_ok=True)
    staging = Path(tempfile.mkdtemp(dir=folder.parent, prefix=f".{folder.name}.tmp-"))
    try:
        staged = staging / name
        staged.write_text(page, encoding="utf-8")
        os.chmod(staged, 0o644)
        target = folder / name
        os.replace(staged, target)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return target
