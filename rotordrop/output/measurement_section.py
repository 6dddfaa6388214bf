"""The report's measurement-chain section (``rotordrop compare --report``; docs/records.md,
"The measurement chain"): what the rig and the record gave, what was estimated from the
record (bandwidth, speed sensor, hum lines, channel gains, the probe filter's delay) and
the failure instant's offset, each stated with its source."""
from __future__ import annotations

import html

from .page_kit import UM, html_table


def measurement_section(cmp) -> str:
    """The measurement chain, apart from the physics: what the rig and the record gave and
    what was estimated from the record (``Comparison.measurement_chain``,
    ``chain.report.chain_summary``), and the failure instant's offset."""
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
    out.append(_zero_table(chain.get("zeros")))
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


def _zero_table(zeros: dict | None) -> str:
    """The probes' zeros and drifts fitted (``chain.zeros.ZeroFit.as_dict``), or a line
    saying they were taken as known."""
    if not zeros:
        return ("<p class='zeros'>Probe zeros and drifts: taken as known (the rig states no tolerance; "
                "docs/rigs.md, \"Priors\").</p>")
    loose = set(zeros.get("not_constrained", []))
    rows = []
    for c, v in zeros["channels"].items():
        zero_lo, zero_hi = (None, None) if f"zero {c}" in loose else v["zero_interval"]
        rows.append([c, None if f"zero {c}" in loose else v["zero"] * UM,
                     None if zero_lo is None else zero_lo * UM, None if zero_hi is None else zero_hi * UM,
                     None if f"drift {c}" in loose else v["drift"] * UM,
                     "at its prior's edge" if v["at_prior_edge"] else ("not constrained" if f"zero {c}" in loose else "")])
    prior = zeros["prior_95"]
    return (f"<p class='zeros'>Probe zeros and drifts fitted in every comparison under the data sheet's priors "
            f"(95 %: zero +-{prior['zero'] * UM:g} um, drift +-{prior['drift'] * UM:g} um/s); a blank is a value "
            "the record does not constrain:</p>"
            + html_table(["channel", "zero, um", "95 % low", "95 % high", "drift, um/s", "note"], rows, "zeros"))


def _gain_table(gains: dict | None, applied: dict) -> str:
    if not gains:
        rows = [[c, g, "given (rig or record)" if g != 1.0 else "unit (not estimated)", None, None]
                for c, g in applied.items()]
        return html_table(["channel", "gain", "source", "95 % low", "95 % high"], rows, "gains")
    if gains.get("profiled"):
        return _profiled_gain_table(gains, applied)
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


def _profiled_gain_table(gains: dict, applied: dict) -> str:
    """The gains profiled out of the metric (``fitting.chain_profile.ChainProfile.report``) and the given ones."""
    rows = [[c, _gain(applied.get(c, 1.0)), "given (rig or record)", None, None]
            for c in applied if c not in gains["values"]]
    edge = set(gains.get("at_prior_edge", []))
    for c, g in gains["values"].items():
        if g is None:
            rows.append([c, None, "profiled; not constrained by this record", None, None])
            continue
        lo, hi = gains["intervals"][c]
        rows.append([c, _gain(g), "profiled" + ("; at its prior's edge" if c in edge else ""), _gain(lo), _gain(hi)])
    return (f"<p class='note'>Channel gains profiled out of the metric under the data sheet's prior (95 %: "
            f"1 +- {gains['prior_95']:g}), beside the probes' zeros: every comparison is judged with the gains and "
            "zeros that suit it best, and the comparison shown is read through them.</p>" + html_table(["channel", "gain", "source", "95 % low", "95 % high"], rows, "gains"))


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
