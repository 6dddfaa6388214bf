"""The report's law beyond the catalog (``rotordrop compare ... --report DIR --diagnosis
DIAG.json``; docs/forms.md): when a diagnosis's (or a campaign diagnosis's) forms tier
proposed a law, the fitted law with its 95 % band against the catalog's law of the same
fit, over the range the drop visited, on the axes the form states (force vs penetration,
mu vs load or slip, ...); beyond the visited range the plot is greyed "not constrained".
With no proposal, what the tier says instead (ambiguous ports, detection limits).

This module reads the JSON the tier wrote (``form``: ``proposed``'s ``curve`` with
``x``, ``law``, ``low``, ``high``, ``catalog``; ``visited_range``; ``variable``;
``law_quantity``), never the tier itself: the page is drawn from what was recorded."""
from __future__ import annotations

import html
import json
import re
from pathlib import Path

import numpy as np

from ..errors import InputError
from .page_kit import MEASURED_COLOUR, MODEL_COLOUR, figure_png, html_table, image_tag, plt

CURVE_KEYS = ("x", "law", "low", "high", "catalog")
BEYOND_VISITED = 0.25          # the plot shows a quarter of the visited span beyond it, greyed
# a variable in metres (penetration, displacement) is drawn in micrometres, a time in ms
DISPLAY_UNITS = {"m": ("um", 1e6), "s": ("ms", 1e3)}


class DiagnosisFileError(InputError):
    """A ``--diagnosis`` file that is not a diagnosis or campaign diagnosis JSON."""


def read_diagnosis(path: str | Path) -> dict:
    """A diagnosis or campaign-diagnosis JSON, its ``form`` checked (exit 2 naming the file
    and what is wrong, before any simulation)."""
    path = Path(path)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except OSError as err:
        raise DiagnosisFileError(f"{path}: --diagnosis cannot be read ({err.strerror})") from None
    except ValueError as err:
        raise DiagnosisFileError(f"{path}: --diagnosis is not JSON ({err})") from None
    if not isinstance(data, dict):
        raise DiagnosisFileError(f"{path}: --diagnosis must hold a JSON object (a diagnosis's --json)")
    form = data.get("form") or {}
    if not isinstance(form, dict):
        raise DiagnosisFileError(f"{path}: 'form' must be an object (the forms tier's report)")
    if form.get("proposed"):
        check_proposed(form["proposed"], str(path))
    return data


def check_proposed(proposed: dict, source: str) -> None:
    """A proposal carries its curve (equal-length finite arrays) and its visited range."""
    where = f"{source}: form.proposed"
    if not isinstance(proposed, dict) or not isinstance(proposed.get("curve"), dict):
        raise DiagnosisFileError(f"{where} has no 'curve'")
    curve = proposed["curve"]
    missing = [k for k in CURVE_KEYS if k not in curve]
    if missing:
        raise DiagnosisFileError(f"{where}.curve lacks {', '.join(missing)}")
    try:
        arrays = [np.asarray(curve[k], dtype=float) for k in CURVE_KEYS]
    except (TypeError, ValueError):
        raise DiagnosisFileError(f"{where}.curve: {', '.join(CURVE_KEYS)} must be lists of numbers") from None
    if any(a.ndim != 1 or a.size != arrays[0].size for a in arrays) or arrays[0].size < 2:
        raise DiagnosisFileError(f"{where}.curve: {', '.join(CURVE_KEYS)} must be lists of one length >= 2")
    if not all(np.all(np.isfinite(a)) for a in arrays):
        raise DiagnosisFileError(f"{where}.curve holds a value that is not finite")
    visited = proposed.get("visited_range")
    if not (isinstance(visited, list) and len(visited) >= 2 and all(isinstance(v, (int, float)) for v in visited[:2])):
        raise DiagnosisFileError(f"{where}.visited_range must be [low, high]")
    for key in ("variable", "law_quantity"):
        if not isinstance(proposed.get(key), str):
            raise DiagnosisFileError(f"{where}.{key} must be a string (the axis label)")


def _display(variable: str) -> tuple[str, float]:
    """The axis label and the factor the variable is drawn with ('penetration delta (m)' ->
    'penetration delta (um)', 1e6)."""
    match = re.search(r"\(([^()]*)\)\s*$", variable)
    if match and match.group(1) in DISPLAY_UNITS:
        unit, factor = DISPLAY_UNITS[match.group(1)]
        return f"{variable[:match.start()]}({unit})", factor
    return variable, 1.0


def law_figure(proposed: dict):
    """The figure of a proposed law: its band and curve, the catalog's law (dashed), the
    visited range marked and the rest greyed "not constrained"."""
    curve = proposed["curve"]
    label, factor = _display(proposed["variable"])
    x = np.asarray(curve["x"], float) * factor
    low_end, high_end = (float(v) * factor for v in proposed["visited_range"][:2])
    span = max(high_end - low_end, abs(high_end), 1e-300)
    figure, axes = plt.subplots(figsize=(8.0, 4.4))
    axes.fill_between(x, curve["low"], curve["high"], color=MODEL_COLOUR, alpha=0.25, lw=0,
                      label="95 % band of the fitted law")
    fitted = ", ".join(f"{k} = {v:.3g}" for k, v in (proposed.get("coefficients") or {}).items())
    axes.plot(x, curve["law"], color=MODEL_COLOUR, lw=2.0, label=f"proposed: the fitted law ({fitted})")
    axes.plot(x, curve["catalog"], color=MEASURED_COLOUR, lw=1.5, ls="--",
              label=f"catalog: {proposed.get('catalog_law', 'its law')} (the same fit, the form off)")
    if "catalog_best" in curve:       # the diagnosis's tier: the catalog's best explanation's own fit
        axes.plot(x, curve["catalog_best"], color="#555555", lw=1.2, ls=":",
                  label=f"catalog's best fit ({proposed.get('base', 'the base')}), no form")
    left, right = low_end, high_end + BEYOND_VISITED * span
    if low_end > 0.0:           # the variable's own zero was not reached either
        left = low_end - BEYOND_VISITED * span
        axes.axvspan(left, low_end, color="#bbbbbb", alpha=0.35, lw=0)
    outside = proposed.get("outside_visited_range", "not constrained")
    constrained = outside == "not constrained"
    axes.axvspan(high_end, right, color="#bbbbbb", alpha=0.35, lw=0,
                 label="not constrained (not visited)" if constrained else f"beyond: {outside}")
    axes.set_xlim(left, right)
    bottom, top = axes.get_ylim()
    axes.text(high_end + 0.5 * BEYOND_VISITED * span, bottom + 0.5 * (top - bottom),
              "not constrained" if constrained else "catalog's law",
              rotation=90, ha="center", va="center", color="#555555", fontsize=9)
    axes.set_xlabel(f"{label}; visited {low_end:.3g} .. {high_end:.3g}")
    axes.set_ylabel(proposed["law_quantity"])
    axes.set_title(f"{proposed.get('port', '')}\n{proposed['law_quantity'].split(' (')[0]} = "
                   f"{proposed.get('basis', 'the fitted law')}", fontsize=9)
    axes.legend(fontsize=8, loc="best")
    axes.grid(alpha=0.3)
    figure.tight_layout()
    return figure


def _coefficient_rows(proposed: dict) -> list[list]:
    """The form's coefficients, then the catalog values fitted with it, with their 95 %
    intervals (``intervals``: {effect: {parameter: [low, high]}}, as the tier writes them)."""
    own = proposed.get("effect")
    values = dict(proposed.get("fitted_with") or proposed.get("parameters") or {})
    values[own] = proposed.get("coefficients") or {}
    intervals = proposed.get("intervals") or {}
    rows = [[name, value, *_bounds(intervals.get(own, {}).get(name))]
            for name, value in values[own].items()]
    for effect, bounds in intervals.items():
        if effect == "t_fail_offset" and isinstance(proposed.get("t_fail_offset"), (int, float)):
            rows.append(["failure-instant offset, s (fitted with it)", proposed["t_fail_offset"],
                         *_bounds(next(iter(bounds.values()), None) if isinstance(bounds, dict) else bounds)])
            continue
        if effect == own or not isinstance(bounds, dict):
            continue
        rows += [[f"{effect}.{name} (fitted with it)", (values.get(effect) or {}).get(name), *_bounds(bound)]
                 for name, bound in bounds.items()]
    return rows


def _bounds(bound) -> tuple:
    return tuple(bound) if isinstance(bound, (list, tuple)) and len(bound) == 2 else (None, None)


def law_section(data: dict, source: str = "the diagnosis") -> str:
    """The report's section on the forms tier of ``data`` (a diagnosis or campaign JSON)."""
    form = data.get("form") or {}
    title = "<h2>Beyond the catalog: the law the diagnosis proposes</h2>"
    if not form:
        return (f"{title}<p class='note'>{html.escape(source)}: the catalog explained the record, or the forms "
                "tier did not run; no law beyond the catalog.</p>")
    proposed = form.get("proposed")
    if not proposed:
        return title + _not_proposed(form, source)
    label, factor = _display(proposed["variable"])
    low_end, high_end = (float(v) * factor for v in proposed["visited_range"][:2])
    parts = [title, f"<p>The forms tier of {html.escape(source)}: {html.escape(proposed.get('sentence', ''))}.</p>",
             image_tag(figure_png(law_figure(proposed)), "proposed law"),
             "<p class='note'>The fitted law (solid, its 95 % band shaded) against the catalog's law of the same "
             "fit (dashed)" + (" and as the catalog's best explanation fitted alone left it (dotted)"
                               if "catalog_best" in proposed["curve"] else "") + ", over the range of "
             f"{html.escape(label)} the drop visited ({low_end:.4g} .. {high_end:.4g}); "
             + ("outside it the record does not constrain the law (greyed: not constrained)"
                if proposed.get("outside_visited_range", "not constrained") == "not constrained"
                else f"beyond it {html.escape(proposed['outside_visited_range'])} (greyed)") + ".</p>"]
    whitened = [proposed.get("whitened_before"), proposed.get("whitened_after")]
    if all(isinstance(w, (int, float)) for w in whitened):
        mattered = (proposed.get("mattered_in") or {}).get("phase")
        parts.append(f"<p>Whitened error {whitened[0]:.3g} &rarr; <b>{whitened[1]:.3g}</b> floor units"
                     + (f", mattering most in {html.escape(str(mattered))}" if mattered else "") + ".</p>")
    parts.append(html_table(["coefficient", "value", "95 % low", "95 % high"], _coefficient_rows(proposed)))
    return "\n".join(parts)


def _not_proposed(form: dict, source: str) -> str:
    found = form.get("conditional") or form.get("shape_untold")   # found, not proposed
    if form.get("ambiguous"):
        text = (f"{' and '.join(map(str, form['ambiguous']))} explain the rest about equally well: the record "
                "cannot tell these ports apart; no law proposed.")
    elif found:
        text = found["sentence"] + "."
    else:
        text = "no form at the ports tried reaches the floor and passes the nested test; no law proposed."
    whole = set(form.get("not_constrained") or ())
    rows = [[name + (" (not constrained by this record)" if name in whole else ""), key,
             max(abs(v) for v in bound) if isinstance(bound, (list, tuple)) else bound]
            for name, bounds in (form.get("detection_limits") or {}).items() for key, bound in bounds.items()]
    base = (form.get("base") or {}).get("name")
    limit = f"95 % detection limit on top of {base} (|value| <)" if base else "95 % detection limit (|value| <)"
    table = html_table(["form", "coefficient", limit], rows) if rows else ""
    return f"<p>{html.escape(source)}: {html.escape(text)}</p>{table}"
