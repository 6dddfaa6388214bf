"""The numbers that steer what the measurement chain tells from a record, in one frozen
object (docs/diagnosis.md, "The policy"): how a probe filter, a tachometer and mains hum
are recognised, and how the probes' zeros are weighed against their prior.

``fitting.policy.DiagnosisPolicy`` extends it, so a diagnosis's one policy holds these
entries too (in its JSON, its ``--policy`` file and the docs' table).  Each entry says
where its value comes from: ``derived`` (a model of noise or statistics), ``budget`` (a
resource limit) or ``tuned`` (chosen by experiment, the experiment named).
"""
from __future__ import annotations

from dataclasses import dataclass, field

SECTIONS = ("derived", "budget", "tuned")
CHAIN_DEVELOPMENT = ("tests/test_measurement_chain.py and benchmarks/independent_records.py (D08-D12, "
                     "recorded through real chains)")


def policy_entry(value, section: str, source: str, why: str):
    """A policy field: its default, section, source and reason."""
    return field(default=value, metadata={"section": section, "source": source, "why": why})


@dataclass(frozen=True)
class ChainPolicy:
    """The chain's numbers; see the module docstring."""
    hum_false_alarm: float = policy_entry(
        1e-3, "derived", "a chi-square test of 2 x 4 degrees of freedom per harmonic, Bonferroni-shared among the "
        "candidate harmonics (chain.hum.detect_hum)",
        "probability that a record without hum is read as carrying a mains family")
    hum_noise_consistency: float = policy_entry(
        2.0, "tuned", CHAIN_DEVELOPMENT + ": by chance a fit leaves 1 +- 0.1 noise variances",
        "the hum test holds only where the levitated fit leaves at most this many noise variances")
    noise_free_share: float = policy_entry(
        1e-3, "tuned", "a noise-free simulation's numerical ripple is 1e-12 m on the reference rig, 1e-6 m stated",
        "a record whose noise is below this share of the rig's stated position noise is a noise-free simulation: "
        "no hum is tested on it")
    mode_visible: float = policy_entry(
        1e-3, "tuned", CHAIN_DEVELOPMENT,
        "a free mode of the levitated rotor decayed below this share of its start amplitude is no column of the "
        "levitated fits")
    white_noise_rejection: float = policy_entry(
        5.0, "derived", "a chi-square of 2 degrees of freedom beyond 25 (5 standard errors): false alarm ~4e-6",
        "standard errors by which white noise must misfit the difference variances before a probe low-pass is "
        "estimated")
    lowest_bandwidth: float = policy_entry(
        200.0, "tuned", CHAIN_DEVELOPMENT + "; below it the noise is no longer noise against the levitated "
        "motion's few-hundred-Hz content", "Hz, the lowest probe cutoff tried")
    bandwidth_grid: int = policy_entry(240, "budget", "1.7 % steps from the lowest cutoff to half the rate",
                                       "probe cutoffs tried on a log grid")
    tachometer_hold_share: float = policy_entry(
        0.9, "tuned", CHAIN_DEVELOPMENT + ": a continuous channel with noise never repeats its value",
        "a speed channel that holds its value over this share of its steps is a pulse timer ...")
    tachometer_pulse_share: float = policy_entry(
        0.2, "tuned", CHAIN_DEVELOPMENT,
        "... when it changes at most once per revolution, give or take this share")
    fall_batches: int = policy_entry(
        8, "derived", "batch means (e.g. Law and Kelton, Simulation Modeling and Analysis, 9.5.3): 8 batches give "
        "the mean's variance with 7 degrees of freedom", "batches of the fall's samples the probes' zeros are "
        "weighed in against their prior (chain.zeros)")


DEFAULT_CHAIN_POLICY = ChainPolicy()
