"""The prediction page's indicators against speed (docs/predictions.md), drawn so that they
do not mislead:

- a band is drawn only at a speed where a full prediction was made (a bar there), never
  interpolated between speeds; the value line goes through simulated points only (the
  predictions and, when the prediction carries one, ``dense_curve``: the value alone at
  more speeds), else the predictions are markers without a line;
- a band without a model-form part (no campaign validation has set one) is labelled
  "input + numerical only" and the reason is written in the panel itself;
- each measured drop is compared with the band as the rig would measure it at its own
  speed (S +- 1.96 sqrt(u^2 + u_D^2)); a drop outside it gets its own marker and colour.

The figure is inline SVG with its text kept as text, so the page's words are searchable
(and tested).  Takes the prediction JSON (plain dicts)."""
from __future__ import annotations

import io

import numpy as np

from ..confidence import INTERVAL_Z

CURVES = (("D_val_a.A", "D_val,a plane A"), ("D_val_a.B", "D_val,a plane B"),
          ("V_val_a.A", "V_val,a plane A"), ("V_val_a.B", "V_val,a plane B"),
          ("impact_velocity_max", "peak impact velocity"), ("impulse_max", "peak impulse"),
          ("kinetic_energy_max", "max lateral kinetic energy"), ("F_peak_max", "peak mount force"))
NO_MODEL_FORM_LABEL = "95 % band: input + numerical only"
NO_MODEL_FORM_REASON = ("no model-form part: no campaign validation has set one\n"
                        "(rotordrop campaign validate), so the band omits the model's own error")
OUTSIDE_COLOUR = "#c2185b"
OUTSIDE_GID = "outside-band"
SAME_SPEED = 1e-3      # relative: a measured drop is compared with a prediction at its speed within this


def curve_entries(data: dict, name: str) -> list[tuple[float, dict]]:
    """(speed0, the indicator's band entry) of each full prediction, by speed."""
    curve = data.get("curve") or [data]
    return sorted((float(c["scenario"]["speed0"]), c["indicators"][name]) for c in curve if name in c["indicators"])


def has_model_form(entries: list[tuple[float, dict]]) -> bool:
    """True when every band of the indicator has a model-form part (a validation set one)."""
    return bool(entries) and all((entry["parts"].get("model_form") or 0.0) > 0.0 for _, entry in entries)


def as_measured_band(entry: dict) -> tuple[float, float, float]:
    """(S, low, high): the band as the rig would measure it, else the model's band."""
    if "as_measured" not in entry:
        return entry["value"], entry["low"], entry["high"]
    s = entry["as_measured"]["S"]
    half = INTERVAL_Z * float(np.hypot(entry["standard_uncertainty"], entry["as_measured"]["u_D"]))
    return s, s - half, s + half


def judged_drops(data: dict, name: str, entries: list) -> list[dict]:
    """The measured drops of indicator ``name``: {"record", "speed0", "value", "outside"}
    (``outside`` None when no prediction was made at the drop's speed)."""
    out = []
    for drop in data.get("measured", []):
        if name not in drop.get("indicators", {}):
            continue
        value, speed = float(drop["indicators"][name]), float(drop["speed0"])
        near = [e for s, e in entries if abs(s - speed) <= SAME_SPEED * max(abs(speed), 1.0)]
        outside = None
        if near:
            _, low, high = as_measured_band(near[0])
            outside = not (low <= value <= high)
        out.append({"record": drop.get("record"), "speed0": speed, "value": value, "outside": outside})
    return out


def value_line(data: dict, name: str, entries: list) -> tuple[np.ndarray, np.ndarray] | None:
    """The value through simulated points only: the predictions and the dense curve's
    values (None without a dense curve)."""
    dense = data.get("dense_curve") or {}
    values = (dense.get("indicators") or {}).get(name)
    if not values:
        return None
    points = {s: e["value"] for s, e in entries}
    points.update({float(s): float(v) for s, v in zip(dense["speeds"], values) if v is not None})
    speeds = np.array(sorted(points))
    return speeds, np.array([points[s] for s in speeds])


def roughness(line, half: np.ndarray) -> tuple[float, float] | None:
    """(the largest step of the value between neighbouring simulated speeds, the bands'
    median half-width) when that step is over twice the half-width: between the
    predicted speeds the indicator changes more than a band there admits."""
    if line is None or len(line[1]) < 3 or not half.size:
        return None
    step, width = float(np.max(np.abs(np.diff(line[1])))), float(np.median(half))
    return (step, width) if step > 2.0 * width else None


def draw_panel(ax, data: dict, name: str, title: str, colours: tuple[str, str]) -> dict:
    """One indicator against speed; returns what it says ({"model_form", "outside", "judged"})."""
    model_colour, measured_colour = colours
    entries = curve_entries(data, name)
    speeds = np.array([s for s, _ in entries])
    value = np.array([e["value"] for _, e in entries])
    half = np.array([e["half_width"] for _, e in entries])
    with_form = has_model_form(entries)
    ax.errorbar(speeds, value, yerr=half, fmt="none", ecolor=model_colour, elinewidth=7, alpha=0.25,
                label="95 % band" if with_form else NO_MODEL_FORM_LABEL)
    line = value_line(data, name, entries)
    if line is not None:
        ax.plot(*line, "-o", color=model_colour, lw=0.7, ms=2.5, alpha=0.9,
                label="predicted value (one simulation per dot; no band between the bars)")
        ax.plot(speeds, value, "o", color=model_colour, ms=4)
    else:
        ax.plot(speeds, value, "o", color=model_colour, ms=4, label="predicted")
    measured = [as_measured_band(e) for _, e in entries if "as_measured" in e]
    if measured:
        s, low, high = (np.array(v) for v in zip(*measured))
        at = speeds[[("as_measured" in e) for _, e in entries]]
        ax.errorbar(at, s, yerr=[s - low, high - s], fmt="d", mfc="none", color=model_colour, ms=4, lw=0.8,
                    capsize=3, label="as the rig would measure it (95 %)")
    drops = judged_drops(data, name, entries)
    inside = [d for d in drops if not d["outside"]]
    outside = [d for d in drops if d["outside"]]
    if inside:
        ax.plot([d["speed0"] for d in inside], [d["value"] for d in inside], "o", color=measured_colour,
                label="measured drops")
    if outside:
        marks, = ax.plot([d["speed0"] for d in outside], [d["value"] for d in outside], "X", ms=9,
                         color=OUTSIDE_COLOUR, mec="black", mew=0.5, label="measured, outside the band")
        marks.set_gid(f"{OUTSIDE_GID}-{name}")
    judged = [d for d in drops if d["outside"] is not None]
    lines = [] if with_form else [NO_MODEL_FORM_REASON]
    rough = roughness(line, half)
    if rough is not None:
        lines.append(f"rough in speed: the value moves by up to {rough[0]:.3g} between neighbouring dots "
                     f"(band +-{rough[1]:.3g})")
    if outside:
        lines.append(f"{len(outside)} of {len(judged)} measured drops outside the band as measured")
    note = "\n".join(lines)
    if note:   # above the axes, under the title: on the panel, never over the data
        ax.text(0.0, 1.02, note, transform=ax.transAxes, fontsize=7, va="bottom", ha="left",
                color=OUTSIDE_COLOUR if outside else "#333333", gid=f"band-note-{name}")
    ax.set_title(title, fontsize=9, pad=6 + 10 * (note.count("\n") + 1 if note else 0))
    ax.set_xlabel("speed0 (rad/s)")
    ax.set_ylabel(entries[0][1]["unit"] if entries else "")
    ax.margins(y=0.08)   # room for the large outside markers inside the frame
    return {"model_form": with_form, "outside": len(outside), "judged": len(judged), "rough": rough}


def figure_svg(fig, plt) -> str:
    """The figure as an inline <svg> element, its text kept as text."""
    buffer = io.StringIO()
    with plt.rc_context({"svg.fonttype": "none"}):
        fig.savefig(buffer, format="svg", bbox_inches="tight")
    plt.close(fig)
    text = buffer.getvalue()
    return text[text.index("<svg"):]


def plot_curves(data: dict) -> tuple[str, dict]:
    """(the inline SVG of every indicator against speed, {indicator: what its panel says})."""
    from ..output.page_kit import MEASURED_COLOUR, MODEL_COLOUR, plt   # here: matplotlib only when a page is drawn
    shown = [(n, t) for n, t in CURVES if n in data["indicators"]]
    columns = 2
    rows = (len(shown) + columns - 1) // columns
    fig, axes = plt.subplots(rows, columns, figsize=(11, 3.4 * rows), squeeze=False)
    said = {}
    for ax, (name, title) in zip(axes.ravel(), shown):
        said[name] = draw_panel(ax, data, name, title, (MODEL_COLOUR, MEASURED_COLOUR))
        at = data["scenario"]["speed0"]
        entry = data["indicators"][name]
        ax.errorbar([at], [entry["value"]], yerr=[[entry["half_width"]], [entry["half_width"]]], fmt="s",
                    color=MODEL_COLOUR, capsize=4, label=f"the prediction asked for ({at:g} rad/s)")
    for ax in axes.ravel()[len(shown):]:
        ax.set_visible(False)
    legend = {}
    for ax in axes.ravel()[:len(shown)]:
        for handle, label in zip(*ax.get_legend_handles_labels()):
            legend.setdefault(label, handle)
    fig.tight_layout(rect=(0, 0, 1, 1 - 0.5 / fig.get_figheight()))
    fig.legend(list(legend.values()), list(legend), loc="upper center", ncol=3, fontsize=8, frameon=False)
    return figure_svg(fig, plt), said

