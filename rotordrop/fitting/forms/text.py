"""The forms tier in the text summary (docs/forms.md, "What the verdict says"): a proposed
law in one sentence with its coefficients and the range it was constrained over, else
why none was proposed, with the detection limits.

    lines = form_lines(diagnosis.form)
"""
from __future__ import annotations

from ..policy import DEFAULT_POLICY


def proposal_lines(proposed: dict) -> list[str]:
    """A proposed law in the text summary: its sentence, the law with its coefficients and
    their 95 % intervals, and the range of its variable the drops visited."""
    intervals = proposed["intervals"].get(proposed["effect"], {})
    return [f"beyond the catalog: {proposed['sentence']}",
            f"  law: {proposed['law_quantity']} = {proposed['basis']}; " +
            ", ".join(f"{k} = {v:.4g} (95 % {lo:.4g} .. {hi:.4g})"
                      for (k, v), (lo, hi) in zip(proposed["coefficients"].items(), intervals.values())) +
            f"; constrained over {proposed['variable']} {proposed['visited_range'][0]:.4g} .. "
            f"{proposed['visited_range'][1]:.4g} only" + _shape_note(proposed.get("band_holds_order"))]


def _shape_note(shape: dict | None) -> str:
    if not shape:
        return ""
    return (f"; the record cannot tell its shape: order {shape['order']} reaches the floor too "
            f"(whitened {shape['whitened']:.3g}), and the law's 95 % band holds both")


def form_lines(report: dict) -> list[str]:
    """The forms tier in the text summary: the proposal in one sentence, else why not."""
    if not report:
        return []
    proposed = report.get("proposed")
    if proposed:
        return proposal_lines(proposed)
    if report.get("ambiguous"):
        return ["beyond the catalog: " + " and ".join(report["ambiguous"]) +
                " explain the rest about equally well: this record cannot tell these ports apart; no law proposed"]
    base = report.get("base", {})
    found = report.get("conditional") or report.get("shape_untold")   # found, not proposed
    if found:
        lines = [f"beyond the catalog: {found['sentence']}"]
    elif base.get("whitened_error", float("inf")) <= report.get("explained_below", DEFAULT_POLICY.explained):
        alike = report.get("catalog_alike", [])
        alike = f"; the diagnosis found {' and '.join(alike)} explaining it about as well" if alike else ""
        lines = [f"beyond the catalog: the catalog's best, {base['name']}, already reaches the floor "
                 f"(whitened {base['whitened_error']:.3g}) and no form improves on it by the nested test: this "
                 f"record cannot tell a law at these ports from {base['name']} refitted{alike}; no law proposed "
                 f"(the detection limits below are on top of {base['name']}, which may stand in for one)"]
    else:
        lines = ["beyond the catalog: no form at the ports tried reaches the floor and passes the nested test; "
                 "no law proposed"]
    for name, bounds in report.get("detection_limits", {}).items():
        whole = " (its whole range: not constrained by this record)" if name in report.get("not_constrained", ()) \
            else ""
        lines.append(f"  not proposed, 95 % detection limit on top of {base.get('name', 'the base')}: {name}: " +
                     ", ".join(f"|{k}| < {v:.3g}" for k, v in _limit_values(bounds)) + whole)
    return lines


def _limit_values(bounds: dict):
    for k, v in bounds.items():
        yield k, (max(abs(x) for x in v) if isinstance(v, (list, tuple)) else float(v))
