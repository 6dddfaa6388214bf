"""A drop record resolved once (issue 28): the record, its rig, its measurement chain and
its scenario in one object, made at the top of a command and handed down to everything
that compares, fits or simulates against the record (the evaluator, compare, calibrate,
predict and the workers), so that nothing below reads the rig file again or estimates the
chain again.

    case = resolve(record)           # reads the record's rig, estimates its chain, tests its hum
    case.rig, case.chain, case.notes, case.hum_lines, case.scenario
    model = case.bind(model)         # the model's rig, when it is the record's, bound: no file read

What the record leaves unknown of its chain (a probe bandwidth, a tachometer) is estimated
from its data once (``chain.estimate.effective_chain``), and the mains hum it carries is
tested once (``chain.hum.detect_hum``).  ``resolve`` of a resolved record returns it.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

from ..levitation import settling_of
from ..records import DropRecord
from ..rig import Rig, Scenario, load_rig
from .estimate import coloured_chain, effective_chain, probe_delay_uncertainty
from .hum import HumLines, detect_hum
from .model import MeasurementChain
from .policy import DEFAULT_CHAIN_POLICY, ChainPolicy
from .spectrum import HUM_HARMONICS


def record_rig(record: DropRecord) -> Rig:
    """The record's own rig (its ``rig``, relative to the record's folder): it sets the
    clearance the residuals are normalised by.  The one place a record's rig is read."""
    return load_rig(record.rig, relative_to=Path(record.path).parent if record.path else None)


@dataclass(frozen=True, eq=False)
class ResolvedRecord:
    """A record with what every comparison of it needs, resolved once: its ``rig``, its
    measurement ``chain`` (the rig's and the record's, what they leave unknown estimated
    from the data), the ``notes`` saying what was estimated, the estimated probe filter's
    ``delay_uncertainty`` (``chain.estimate.probe_delay_uncertainty``; None when the
    bandwidth is given), the mains ``hum_lines`` the record carries (None: no hum) and the
    ``policy`` they were found under."""
    record: DropRecord
    rig: Rig
    chain: MeasurementChain
    notes: dict
    delay_uncertainty: dict | None
    hum_lines: HumLines | None
    policy: ChainPolicy = DEFAULT_CHAIN_POLICY

    @property
    def name(self) -> str:
        return self.record.name

    @property
    def scenario(self) -> Scenario:
        """The drop the record shows: its speed, logged failure instant and end (s)."""
        return Scenario(self.record.speed0, self.record.t_fail, self.record.t_end)

    def with_chain(self, chain: MeasurementChain) -> "ResolvedRecord":
        """The same record compared through ``chain`` (e.g. with channel gains taken)."""
        return replace(self, chain=chain)

    def bind(self, model):
        """``model`` (a ``ModelSpec``) with this record's rig bound to it when it names the
        record's rig file and has none bound: its ``load_rig`` then reads no file.  A
        model of another rig is returned unchanged."""
        if getattr(model, "loaded_rig", None) is not None:
            return model
        try:
            same = str(model.rig_file()) == str(self.rig.source)
        except Exception:   # noqa: BLE001 - an unknown rig name is the model's own error, raised where it loads
            return model
        return replace(model, loaded_rig=self.rig) if same else model


def resolve(record: DropRecord | ResolvedRecord, rig: Rig | None = None, chain: MeasurementChain | None = None,
            policy: ChainPolicy = DEFAULT_CHAIN_POLICY) -> ResolvedRecord:
    """``record`` resolved (see the module doc); ``rig``: its rig when already read (default
    ``record_rig``); ``chain``: its chain when known (a simulation re-measured through a
    chain: nothing is estimated); ``policy``: the numbers that steer the estimates (a
    ``DiagnosisPolicy`` is one).  A ``ResolvedRecord`` is returned as it is."""
    if isinstance(record, ResolvedRecord):
        return record
    rig = rig or record_rig(record)
    if chain is not None:
        return ResolvedRecord(record, rig, chain, {}, None, detect_hum(record, chain, rig, policy), policy)
    chain, notes = effective_chain(record, rig, policy)
    hum = detect_hum(record, chain, rig, policy)
    coloured = coloured_chain(record, rig, chain, policy) if hum is None else None
    if coloured is not None:      # the hum looked for through the low-pass the noise comes nearest
        hum = detect_hum(record, coloured, rig, policy)
    beyond = hum is not None and bool(set(hum.harmonics) - set(HUM_HARMONICS))
    if beyond:
        # lines beyond the 3rd were left in the noise the bandwidth was estimated from, where they
        # read as a low-pass (a 5 kHz record with 60 Hz hum at its 3rd, 5th and 6th: "1180 Hz"):
        # the chain again with them taken out, then the hum again through that chain
        chain, notes = effective_chain(record, rig, policy, hum)
        hum = detect_hum(record, chain, rig, policy)
    delay = probe_delay_uncertainty(record, chain, notes, policy, hum if beyond else None,
                                    settling_of(record, rig)[1])
    return ResolvedRecord(record, rig, chain, notes, delay, hum, policy)
