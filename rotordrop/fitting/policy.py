"""Every number that steers a diagnosis, in one frozen object (docs/diagnosis.md, "The
policy").

    from rotordrop.fitting.policy import DEFAULT_POLICY, read_policy
    policy = read_policy("my-policy.toml")       # the defaults, some overridden
    diagnose(record, model, policy=policy)

Each entry says where its value comes from, in one of three sections:

- ``derived``: from a model of noise or statistics, with the derivation's reference;
- ``budget``: a resource limit (evaluations, scan points, seeds): more costs time and
  changes a result only within the fit's tolerance;
- ``tuned``: chosen by experiment, the experiment named (the benchmarks/ scripts, run
  on the independent development records and on our own co-simulated matrices).

The policy travels with the evaluator (``Evaluator.policy``), so every stage of a
diagnosis, a campaign diagnosis and the fits inside them read the same numbers; it is
written into every diagnosis JSON under ``policy`` as {name: {value, section, source,
why}}.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from pathlib import Path

from ..chain.policy import SECTIONS, ChainPolicy, policy_entry
from ..confidence import INTERVAL_LEVEL, two_sided_quantile
from ..errors import InputError
from ..files import check_keys, read_toml

DEVELOPMENT = "benchmarks/independent_records.py (D01-D12) and benchmarks/hidden_effects.py (16 co-simulated drops)"


class PolicyError(InputError):
    pass


@dataclass(frozen=True)
class DiagnosisPolicy(ChainPolicy):
    """The numbers of a diagnosis; see the module docstring for the sections.  It extends
    the measurement chain's (``chain.policy.ChainPolicy``: its entries come first)."""
    # ----- the verdict -----
    explained: float = policy_entry(
        2.5, "tuned", DEVELOPMENT + "; with their true parameters the records give 0.75-0.92",
        "whitened error at or below which a record is explained: a correct model gives ~1, the margin "
        "holds the floor's own estimation error and the model-form allowance's")
    most_removed: float = policy_entry(
        0.9, "tuned", DEVELOPMENT,
        "share of the baseline's excess over the floor (squared floor units) a claim must remove")
    correct_model: float = policy_entry(
        1.0, "derived", "the floor's definition (fitting.floor): each residual over its floor, RMS, is ~1 "
        "for a correct model (0.75-0.92 at the development records' truths)",
        "whitened error a fit at the truth leaves: a search that reached explained but not this may "
        "stand in a local minimum, and keeps its restarts (forms.tier, campaign.forms)")
    decisive: float = policy_entry(
        10.0, "derived", "Kass and Raftery (1995), J. Am. Stat. Assoc. 90, 773: 'very strong' evidence",
        "information-criterion (BIC) difference by which a claim beats every rival, and a pair's partner "
        "beats its price: posterior odds of about 150 to 1")
    interval_level: float = policy_entry(
        INTERVAL_LEVEL, "derived", "ASME V&V 20-2009 and the seed paper report 95 % intervals",
        "two-sided level of every interval (its normal quantile is interval_z)")
    far_from_floor: float = policy_entry(
        4.0, "tuned", DEVELOPMENT + ": a polish gained at most 1.6 x",
        "a fit whose whitened error exceeds this x explained is taken as one part of a pair, not an "
        "explanation: it is polished only if no pair is found, and a second found this far is paired "
        "with the winner last")
    pinned: float = policy_entry(
        0.01, "tuned", DEVELOPMENT,
        "a fitted coordinate within this share of its range of a bound is pinned there: not claimed")
    # ----- screening and ranking -----
    competitive: float = policy_entry(
        2.0, "tuned", DEVELOPMENT,
        "a screened candidate is fitted in full when its score is within this x the best one's ...")
    competitive_share: float = policy_entry(
        0.25, "tuned", DEVELOPMENT,
        "... or it removed at least (1 - this) of what the best one removed")
    top_fits: int = policy_entry(3, "budget", "benchmarks/diagnosis_cost.py",
                                 "candidates fitted in full after screening")
    second_top_fits: int = policy_entry(2, "budget", "benchmarks/diagnosis_cost.py",
                                         "candidates fitted in full in the search for a second on top of the winner")
    own_floors: int = policy_entry(3, "budget", "benchmarks/diagnosis_cost.py",
                                    "top candidates rescored under their own floors")
    screening_evaluations: int = policy_entry(
        6, "budget", "benchmarks/diagnosis_cost.py",
        "least-squares evaluations of a screened candidate of one or two coordinates")
    screening_evaluations_many: int = policy_entry(
        4, "budget", "benchmarks/diagnosis_cost.py",
        "... of more coordinates (each evaluation costs a Jacobian of size + 1 simulations)")
    polish_evaluations: int = policy_entry(8, "budget", "benchmarks/diagnosis_cost.py",
                                            "further evaluations of the best candidate, under its own floor")
    baseline_evaluations: int = policy_entry(4, "budget", "tests/test_failure_instant.py (converges in 2-3)",
                                              "least-squares evaluations of the failure-instant offset alone")
    # ----- pairs -----
    pool: int = policy_entry(3, "budget", "benchmarks/diagnosis_cost.py",
                             "pairs are formed among this many best singles")
    partner_scales: tuple = policy_entry(
        (0.5, 1.0), "tuned", DEVELOPMENT + " (D07)",
        "the partner's single fit scaled so, on top of the other's, to start a pool pair's joint fit")
    near_miss_scales: tuple = policy_entry(
        (0.8, 0.85, 0.9, 0.95, 1.05, 1.1, 1.15, 1.2), "tuned",
        DEVELOPMENT + "; D07's pair landscape (fitting.pairs.along_its_scale): teeth ~10 % apart along the pair's scale",
        "a near miss (a pair short of the floor, within far_from_floor of it) is restarted at these "
        "multiples of its parts' sizes: steps of 5 %, half a tooth, out to two teeth either side")
    pair_evaluations: int = policy_entry(5, "budget", "benchmarks/diagnosis_cost.py",
                                          "least-squares evaluations of a pool pair's joint fit")
    joint_refit_evaluations: int = policy_entry(
        6, "budget", "benchmarks/diagnosis_cost.py",
        "least-squares evaluations of a second refitted jointly with the winner")
    refit_evaluations: int = policy_entry(6, "budget", "benchmarks/unbalance_grid.py",
                                           "least-squares evaluations of a single refitted from its pair's values")
    # ----- intervals -----
    profile_rounds: int = policy_entry(2, "budget", "tests/test_global_fit.py",
                                        "objective measurements per interval end (the profile)")
    profile_growth: float = policy_entry(
        4.0, "tuned", "tests/test_global_fit.py",
        "an interval end moves at most this x further per profile measurement (a secant step in t^2)")
    # ----- fit coordinates -----
    diff_step: float = policy_entry(
        0.03, "tuned", "benchmarks/master_accuracy.py: the adaptive master's output is noisy below ~1e-3 "
        "relative changes", "forward-difference step in the dimensionless fit coordinate z")
    parameter_ratio: float = policy_entry(
        5.0, "tuned", DEVELOPMENT + "; a rig parameter mis-set by more is a different rig",
        "a rig parameter is fitted within nominal x/÷ this")
    # ----- the floor -----
    tighter: float = policy_entry(
        0.25, "derived", "Hairer, Norsett and Wanner, Solving ODEs I, II.4 (error per unit step): a "
        "first-order error estimate by a rerun at a quarter of the tolerance is within 1/3 of the base's",
        "the numerical-error rerun runs at the master tolerance x this")
    speed_nudge: float = policy_entry(
        1e-3, "derived", "the rig's speed noise (0.5 rad/s, docs/rigs.md): 500 x below it",
        "rad/s added to the speed at t_fail for the predictability twin: unmeasurably small")
    smooth_samples: int = policy_entry(51, "tuned", DEVELOPMENT,
                                        "trajectory samples over which the floor's one-run estimates are averaged")
    smooth_windows: int = policy_entry(7, "tuned", DEVELOPMENT,
                                        "windows over which the floor's one-run estimates are averaged")
    coherent_spans: int = policy_entry(
        3, "tuned", DEVELOPMENT,
        "a discrepancy acts alike over a third of the record (fall and first impacts, bouncing, rest): "
        "evidence units per window statistic")
    noise_seeds: int = policy_entry(8, "budget", "benchmarks/severity_noise.py",
                                     "re-measurements of the model's simulation with the record's noise")
    # ----- probe gains -----
    gain_range: float = policy_entry(
        0.2, "tuned", "eddy-current probe data sheets: a few % off on another target material; off by "
        "more than 20 % a probe is broken, not mis-scaled", "a fitted gain lies within 1 +- this")
    gain_step: float = policy_entry(2e-3, "tuned", "tests/test_gain_statements.py",
                                     "the gains' Jacobian step: a 0.2 % gain, many times the residuals' jitter")
    gain_iterations: int = policy_entry(3, "budget", "tests/test_gain_statements.py",
                                         "Gauss-Newton steps of the gains (the readings are linear in them)")

    def __post_init__(self):
        for f in fields(self):
            value = getattr(self, f.name)
            numbers = value if isinstance(value, tuple) else (value,)
            if not numbers or not all(isinstance(v, (int, float)) and math.isfinite(v) and v > 0 for v in numbers):
                raise PolicyError(f"policy: {f.name} must be a positive number, not {value!r}")
        if not 0.5 < self.interval_level < 1.0:
            raise PolicyError(f"policy: interval_level must lie in (0.5, 1), not {self.interval_level}")

    @property
    def interval_z(self) -> float:
        """The normal quantile of ``interval_level`` (1.96 at 95 %)."""
        return two_sided_quantile(self.interval_level)

    def screening_budget(self, size: int) -> int:
        """Least-squares evaluations of a screened candidate of ``size`` coordinates."""
        return self.screening_evaluations if size <= 2 else self.screening_evaluations_many

    def is_far(self, whitened: float) -> bool:
        """A fit this far from the floor is a pair's part (``far_from_floor``)."""
        return whitened > self.far_from_floor * self.explained

    def near_miss(self, whitened: float) -> bool:
        """A fit short of the floor but not far from it (``near_miss_scales``)."""
        return self.explained < whitened and not self.is_far(whitened)

    def to_json(self) -> dict:
        return {f.name: {"value": list(v) if isinstance((v := getattr(self, f.name)), tuple) else v,
                         "section": f.metadata["section"], "source": f.metadata["source"], "why": f.metadata["why"]}
                for f in fields(self)}

    def counts(self) -> dict:
        """{section: number of entries}."""
        out = dict.fromkeys(SECTIONS, 0)
        for f in fields(self):
            out[f.metadata["section"]] += 1
        return out


DEFAULT_POLICY = DiagnosisPolicy()


def read_policy(path: str | Path) -> DiagnosisPolicy:
    """The default policy with the values a TOML file gives (``name = value`` at its top
    level, or under ``[policy]``); an unknown name or a bad value is an InputError naming
    the file."""
    data = read_toml(Path(path), PolicyError, "policy")
    data = data["policy"] if isinstance(data.get("policy"), dict) and len(data) == 1 else data
    names = [f.name for f in fields(DiagnosisPolicy)]
    check_keys(data, names, str(path), PolicyError)
    kinds = {f.name: type(f.default) for f in fields(DiagnosisPolicy)}
    values = {}
    for name, value in data.items():
        if kinds[name] is tuple:
            value = tuple(value) if isinstance(value, list) else value
        elif kinds[name] is int and not (isinstance(value, int) and not isinstance(value, bool)):
            raise PolicyError(f"{path}: {name} must be a whole number, not {value!r}")
        elif kinds[name] is float and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        values[name] = value
    try:
        return replace(DEFAULT_POLICY, **values)
    except PolicyError as error:
        raise PolicyError(f"{path}: {error}") from None
