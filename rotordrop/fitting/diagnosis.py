"""A diagnosis's result: the verdict, the ranking, the intervals and limits, and their
JSON (the CLI contract's) and text (docs/diagnosis.md, "Output")."""
from __future__ import annotations

from dataclasses import dataclass, field

from ..chain.report import zero_lines
from ..analysis.residuals import METRIC
from ..model_file import DEFAULT_ALLOWANCE, ModelSpec
from ..parameter_units import unit_of, unit_suffix as _unit, units_map, with_unit
from .assessment import WHITENED_DEFINITION, error_phrase
from .failure_instant import offset_line
from .floor import Floor
from .forms.text import form_lines
from .gains import gain_lines
from .limits import limit_lines
from .policy import DEFAULT_POLICY, DiagnosisPolicy
from .ranking import Ranked


@dataclass
class Diagnosis:
    record: str
    model: ModelSpec
    baseline_error: float
    floor_band: float                    # the metric's RMS error a correct model reaches (Floor.band)
    ranking: list[Ranked]
    missing_effects: list[str]
    recalibrate: list[str]
    unexplained: bool
    final_model: ModelSpec
    final_error: float
    baseline_whitened: float = float("nan")
    final_whitened: float = float("nan")
    steps: list[dict] = field(default_factory=list)
    simulations: int = 0
    wall_time: float = 0.0
    floor: Floor | None = None
    remaining: dict = field(default_factory=dict)
    intervals: dict = field(default_factory=dict)
    ambiguous: list = field(default_factory=list)
    structure: dict = field(default_factory=dict)
    at_bound: list = field(default_factory=list)     # fitted parameters pinned at a bound: not claimed
    t_fail_offset: dict = field(default_factory=dict)   # failure_instant.offset_report
    partners: list = field(default_factory=list)     # a pair against each of its singles (verdict)
    limits: dict = field(default_factory=dict)       # name -> {parameter: 95 % bound} (limits)
    measurement_chain: dict = field(default_factory=dict)   # the chain seen through (chain.model)
    policy: DiagnosisPolicy = DEFAULT_POLICY                 # the numbers that steered it
    form: dict = field(default_factory=dict)                 # the forms tier's report when unexplained (forms.tier)
    trade_offs: dict = field(default_factory=dict)           # claimed parameters traded off against the gains

    def to_json(self) -> dict:
        return {
            "record": self.record, "metric": METRIC, "baseline_error": self.baseline_error,
            "ranking": [r.as_dict() for r in self.ranking],
            "verdict": {"missing_effects": self.missing_effects, "recalibrate": self.recalibrate,
                        "unexplained": self.unexplained},
            "model": self.model.describe(), "noise_floor": self.floor_band,
            "baseline_whitened_error": self.baseline_whitened, "explained_below": self.policy.explained,
            "final_model": self.final_model.describe(), "final_error": self.final_error,
            "final_whitened_error": self.final_whitened,
            "final_parameters": {"effects": self.final_model.effects, "parameters": self.final_model.parameters},
            "steps": self.steps, "simulations": self.simulations, "wall_time": self.wall_time,
            "floor": {"band": self.floor_band, "parts": self.floor.parts() if self.floor else {},
                      "allowance": {**DEFAULT_ALLOWANCE, **self.model.allowance}},
            "remaining": self.remaining, "intervals": self.intervals, "ambiguous": self.ambiguous,
            "at_bound": self.at_bound, "t_fail_offset": self.t_fail_offset, "partner_evidence": self.partners,
            "detection_limits": self.limits, "measurement_chain": self.measurement_chain,
            "remaining_structure": self.structure, "form": self.form,
            "traded_off_against_the_gains": self.trade_offs,
            "units": self.units(), "whitened_error_definition": WHITENED_DEFINITION,
            "policy": self.policy.to_json(),
        }

    def units(self) -> dict:
        """{candidate: {parameter: unit}} of every parameter the JSON gives a value of (the
        ranking, the final model, the intervals, the detection limits), "t_fail_offset": s."""
        merged = {}
        for table in [{r.name: r.parameters} for r in self.ranking] + [self.final_model.effects, self.intervals,
                                                                        self.limits]:
            for name, params in units_map(table).items():
                merged.setdefault(name, {}).update(params)
        return {**merged, "parameters": {k: unit_of(k, k) for k in self.final_model.parameters},
                "t_fail_offset": "s", "error": "1 (drop-residual/1)", "whitened_error": "1"}


def chain_lines(chain: dict) -> list[str]:
    """The measurement chain seen through, apart from the physics: never a reason for a
    verdict, never a stand-in for an effect."""
    if not chain:
        return []
    lines = [f"measurement chain (not physics): {chain['described']}"] + gain_lines(chain.get("gains"), chain["chain"]["gains"])
    lines += zero_lines(chain.get("zeros"))
    lines += [f"  measured from the record: {note}" for note in chain["measured_from_the_record"].values()]
    hum = chain.get("hum")
    if hum:
        fundamental = [c[0]["amplitude"] for c in hum["channels"].values() if c]
        lines.append(f"  mains hum at {hum['hum_hz']:g} Hz and harmonics profiled out of every comparison: "
                     f"fundamental {min(fundamental) * 1e6:.2f}-{max(fundamental) * 1e6:.2f} um on the position channels")
    return lines


def trade_off_lines(trade_offs: dict) -> list[str]:
    """A line per claimed parameter traded off against the probe gains
    (``gains.gain_trade_offs``)."""
    lines = []
    for name, parameters in trade_offs.items():
        for parameter, found in parameters.items():
            by = f" ({', '.join(found['channels'])})" if found["channels"] else ""
            lines.append(f"  {name}.{parameter} is traded off against the probe gains{by}: its interval is "
                         f"{found['widening']:.2g} x wider with the gains free"
                         + ("" if found["identifiable"] else "; with them free this record cannot tell it from none"))
    return lines


def summary_lines(diagnosis: Diagnosis, rows: int = 6) -> list[str]:
    """A short human-readable table of the diagnosis."""
    lines = [f"baseline: {error_phrase(diagnosis.baseline_error, diagnosis.baseline_whitened, diagnosis.floor_band)}",
             f"  (explained at whitened <= {diagnosis.policy.explained}; 'whitened' below is the same measure)",
             f"{'rank':>4}  {'kind':<9} {'name':<24} {'error':>9} {'whitened':>8} {'reduction':>9} {'conf.':>6}  "
             "parameters"]
    for i, r in enumerate(diagnosis.ranking[:rows], 1):
        params = ", ".join(with_unit(r.name, k, v) for k, v in r.parameters.items())
        lines.append(f"{i:>4}  {r.kind:<9} {r.name:<24} {r.error:>9.4g} {r.whitened:>8.3g} {r.reduction:>9.1%} "
                     f"{r.confidence:>6.2f}  "
                     f"{params}{'' if r.fitted else '  (screened)'}")
    verdict = ("nothing missing: the model explains the record to within the floor"
               if not (diagnosis.missing_effects or diagnosis.recalibrate or diagnosis.unexplained) else
               "unexplained: no known effect or parameter brings the error down to the floor, or none clearly "
               "better than the others"
               if diagnosis.unexplained else
               "missing: " + ", ".join(diagnosis.missing_effects or ["-"]) +
               "; recalibrate: " + ", ".join(diagnosis.recalibrate or ["-"]))
    if diagnosis.t_fail_offset:
        lines.append(offset_line(diagnosis.t_fail_offset))
    lines += chain_lines(diagnosis.measurement_chain) + trade_off_lines(diagnosis.trade_offs)
    for name, values in diagnosis.intervals.items():
        lines.append(f"95 % intervals, {name}: " + ", ".join(f"{k} {lo:.4g} .. {hi:.4g}" + _unit(name, k)
                                                             for k, (lo, hi) in values.items()))
    for p in diagnosis.partners:
        lines.append(f"pair against {p['single']} alone (same floor): likelihood ratio {p['likelihood_ratio']:.1f}"
                     f" / dispersion {p['dispersion']:.2g}, {p['extra_parameters']} more parameters: partner "
                     f"{'claimed' if p['partner_claimed'] else 'not claimed'}")
    lines += limit_lines(diagnosis.limits) + form_lines(diagnosis.form)
    if diagnosis.ambiguous:
        lines.append("ambiguous: " + " and ".join(diagnosis.ambiguous) + " explain the record about equally well")
    lines.append(f"verdict: {verdict}  ({diagnosis.simulations} simulations, {diagnosis.wall_time:.0f} s)")
    return lines
