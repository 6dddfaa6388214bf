"""The measurement chain as reported (the JSON's ``measurement_chain``), apart from the physics."""
from __future__ import annotations

from .model import MeasurementChain


def chain_summary(chain: MeasurementChain, notes: dict, hum: dict | None = None, gains: dict | None = None,
                  delay: dict | None = None, offsets: dict | None = None) -> dict:
    """The JSON's ``measurement_chain``: the chain the simulations pass through (as a
    ``[measurement]`` table and in words), what of it was measured from the record, the
    mains hum (``HumFit.as_dict``), the channel gains (``fitting.gains.GainFit.as_dict``),
    the estimated filter's delay uncertainty (``probe_delay_uncertainty``) and the probes'
    zeros and drifts profiled out (``chain.offsets.OffsetFit.as_dict``)."""
    return {"chain": chain.as_table(), "described": chain.describe(), "measured_from_the_record": dict(notes),
            "hum": hum, "gains": gains, "probe_delay": delay, "offsets": offsets}


