"""The measurement chain as reported (the JSON's ``measurement_chain``), apart from the physics."""
from __future__ import annotations

from .model import MeasurementChain


def chain_summary(chain: MeasurementChain, notes: dict, hum: dict | None = None, gains: dict | None = None,
                  delay: dict | None = None, zeros: dict | None = None) -> dict:
    """The JSON's ``measurement_chain``: the chain the simulations pass through (as a
    ``[measurement]`` table and in words), what of it was measured from the record, the
    mains hum (``HumFit.as_dict``), the channel gains (``fitting.gains.GainFit.as_dict``),
    the estimated filter's delay uncertainty (``probe_delay_uncertainty``) and the probes'
    zeros and drifts profiled out (``chain.zeros.ZeroFit.as_dict``)."""
    return {"chain": chain.as_table(), "described": chain.describe(), "measured_from_the_record": dict(notes),
            "hum": hum, "gains": gains, "probe_delay": delay, "zeros": zeros}




UM = 1e6


def zero_lines(zeros: dict | None) -> list[str]:
    """The text output's line for the probes' zeros and drifts fitted (``ZeroFit.as_dict``;
    none: nothing, they were known)."""
    if not zeros:
        return []
    loose = set(zeros.get("not_constrained", []))
    parts = []
    for c, v in zeros["channels"].items():
        zero = "zero not constrained" if f"zero {c}" in loose else \
            f"zero {v['zero'] * UM:+.1f} um (95 % {v['zero_interval'][0] * UM:+.1f} .. {v['zero_interval'][1] * UM:+.1f})"
        drift = "drift not constrained" if f"drift {c}" in loose else f"drift {v['drift'] * UM:+.2f} um/s"
        parts.append(f"{c} {zero}, {drift}" + (" (at its prior's edge)" if v["at_prior_edge"] else ""))
    prior = zeros["prior_95"]
    return [f"  probe zeros and drifts profiled out (priors +-{prior['zero'] * UM:g} um, +-{prior['drift'] * UM:g} um/s): "
            + "; ".join(parts)]
