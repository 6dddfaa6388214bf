"""The chain matrix of issue 28: drops of the project's simulator passed through measurement
chains across the space a real rig spans, each diagnosed from the baseline, the verdict
checked against the truth and the truth checked against the 95 % intervals.

Per record a chain is drawn (seeded): channel gains 0.95-1.05 on a random subset of the
position channels, probe zeros up to 20 um, a drift up to 2 um over the record, mains hum
at 50 or 60 Hz with random harmonic content up to the 10th, a first- or second-order probe
of 2-10 kHz, a trigger latency up to 2 ms and a 5-50 kHz DAQ; none of it is stated in the
record (only its rate).  Each chain is laid on one of: nothing missing, contact friction,
a side load, unbalance.  Gains, the probe filter and the rate go through the simulator's
own chain (``chain.model``); zeros, drift and hum are added to the written positions.

    python benchmarks/chain_matrix.py [--records 32] [--seed 1] [--t-end 0.15] [--only zeros,hum,...]

``--only`` keeps only the named parts of every chain (gains, zeros, drift, hum, probe,
latency, rate), to see which part breaks a verdict; ``--stated-tolerances`` has every
record state the data sheet its chains are drawn from (not the values): zeros within
20 um and a drift within 2 um over the record (13 um/s over the default 0.15 s, more
than the 5 um/s a 0.4 s drop's data sheet states: a prior narrower than the drifts drawn
would bias every zero fitted under it).  Since 0.16.0 that is what a record stating
nothing gets by default (docs/rigs.md, "Priors"), so the flag states the same widths.
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from rotordrop.chain.instruments import result_to_record  # noqa: E402
from rotordrop.chain.model import MeasurementChain  # noqa: E402
from rotordrop.fitting.diagnose import diagnose  # noqa: E402
from rotordrop.model_file import ModelSpec  # noqa: E402
from rotordrop.planes import POSITION_COLUMNS  # noqa: E402
from rotordrop.rig_measurement import DEFAULT_ZERO_TOLERANCE  # noqa: E402
from rotordrop.simulation import scenario_for, simulate  # noqa: E402

EFFECTS = [("nothing", {}), ("contact_friction", {"mu": 0.12}), ("side_load", {"Fx": 0.0, "Fy": -15.0}),
           ("unbalance", {"u": 2e-5, "phase": 1.0})]
PARTS = ("gains", "zeros", "drift", "hum", "probe", "latency", "rate")
DRIFT_OVER_RECORD = 2e-6    # m: the largest drift a chain draws over its record (issue 28)


def draw_chain(rng, parts) -> dict:
    chain = {}
    if "gains" in parts:
        chosen = [c for c in POSITION_COLUMNS if rng.random() < 0.5]
        chain["gains"] = {c: float(rng.uniform(0.95, 1.05)) for c in chosen}
    if "zeros" in parts:
        chain["zeros"] = {c: float(rng.uniform(-20e-6, 20e-6)) for c in POSITION_COLUMNS}
    if "drift" in parts:
        chain["drift"] = {c: float(rng.uniform(-DRIFT_OVER_RECORD, DRIFT_OVER_RECORD)) for c in POSITION_COLUMNS}
    if "hum" in parts:
        chain["hum_hz"] = float(rng.choice([50.0, 60.0]))
        chain["hum"] = {k: float(rng.uniform(0.0, 2e-6) / k ** 0.5) for k in range(1, 11) if rng.random() < 0.6}
    if "probe" in parts:
        chain["probe"] = (float(rng.uniform(2000.0, 10000.0)), int(rng.choice([1, 2])))
    if "latency" in parts:
        chain["latency"] = float(rng.uniform(0.0, 2e-3))
    if "rate" in parts:
        chain["rate"] = float(rng.choice([5000.0, 8000.0, 10000.0, 20000.0, 50000.0]))
    return chain


def record_through(effect, values, chain, seed, t_end, stated: dict | None = None):
    model = ModelSpec() if effect == "nothing" else ModelSpec().with_effect(effect, values)
    model = replace(model, t_fail_offset=chain.get("latency", 0.0))
    scenario = scenario_for(model, 1047.2, 0.05, t_end)
    rate = chain.get("rate", 20000.0)
    result = simulate(model, scenario, rate=rate)
    bandwidth, order = chain.get("probe", (None, 1))
    if bandwidth and bandwidth > 0.45 * rate:
        bandwidth = None          # a probe faster than the DAQ's Nyquist: none to see
    measured = MeasurementChain(bandwidth, order, gains=chain.get("gains", {}))
    record = result_to_record(result, noise=True, seed=seed, name=f"chain-{seed:02d}", chain=measured)
    rng = np.random.default_rng(seed + 1000)
    x, y = dict(record.x), dict(record.y)
    span = float(record.t[-1] - record.t[0])
    for c in POSITION_COLUMNS:
        table, plane = (x if c[0] == "x" else y), c[2]
        extra = chain.get("zeros", {}).get(c, 0.0) + chain.get("drift", {}).get(c, 0.0) * record.t / span
        for k, amplitude in chain.get("hum", {}).items():
            extra = extra + amplitude * np.cos(2 * math.pi * k * chain["hum_hz"] * record.t - rng.uniform(0, 2 * np.pi))
        table[plane] = table[plane] + extra
    return replace(record, x=x, y=y, measurement=dict(stated or {})), model


def covered(diagnosis, effect, values) -> tuple[int, int]:
    inside = total = 0
    for name, bounds in diagnosis.intervals.items():
        if name != effect:
            continue
        for parameter, (low, high) in bounds.items():
            truth = values.get(parameter)
            if truth is None or parameter == "phase":
                continue
            total += 1
            inside += low <= truth <= high
    return inside, total


def gains_covered(diagnosis, chain, misses: list | None = None) -> tuple[int, int, int]:
    """(gains whose 95 % interval holds the truth, gains with an interval, gains at their
    prior's edge) of the diagnosis's profiled gains against the chain's (1 where none).
    ``misses``: given, each interval missing its truth is appended to it as a line."""
    found = (diagnosis.measurement_chain or {}).get("gains") or {}
    truth = chain.get("gains", {})
    edge = set(found.get("at_prior_edge") or [])
    inside = total = 0
    for c, interval in (found.get("intervals") or {}).items():
        if interval is None:
            continue
        total += 1
        held = interval[0] <= truth.get(c, 1.0) <= interval[1]
        inside += held
        if not held and misses is not None:
            misses.append(_miss(f"gain {c}", truth.get(c, 1.0), interval) + (" (at its prior's edge)" if c in edge else ""))
    return inside, total, len(edge)


def _miss(what: str, truth: float, interval) -> str:
    """One interval that misses its truth, and by how many of its half-widths."""
    centre, half = 0.5 * (interval[0] + interval[1]), 0.5 * (interval[1] - interval[0])
    return (f"{what}: truth {truth:.4g}, interval [{interval[0]:.4g}, {interval[1]:.4g}]"
            f" ({abs(truth - centre) / max(half, 1e-300):.2f} half-widths off)")


def zeros_covered(diagnosis, chain, span: float, what: str = "zero", misses: list | None = None) -> tuple[int, int, int]:
    """(zeros whose 95 % interval holds the truth, zeros reported with an interval, zeros at
    their prior's edge) of the diagnosis's profiled zeros against the chain's (0 where none);
    ``what="drift"``: the same of the drifts (m/s; the chain's drift over ``span`` s).
    ``misses``: given, each interval missing its truth is appended to it as a line."""
    found = ((diagnosis.measurement_chain or {}).get("zeros") or {})
    truth = chain.get("zeros", {}) if what == "zero" else {c: v / span for c, v in chain.get("drift", {}).items()}
    loose = set(found.get("not_constrained") or [])
    inside = total = edge = 0
    for c, entry in (found.get("channels") or {}).items():
        if f"{what} {c}" in loose:
            continue
        total += 1
        interval = entry[f"{what}_interval"]
        held = interval[0] <= truth.get(c, 0.0) <= interval[1]
        inside += held
        if not held and misses is not None:
            misses.append(_miss(f"{what} {c}", truth.get(c, 0.0), interval))
        edge += bool(entry.get("at_prior_edge"))
    return inside, total, edge


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--records", type=int, default=32)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--t-end", type=float, default=0.15)
    parser.add_argument("--only", default=",".join(PARTS))
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--record", type=int, default=None,
                        help="diagnose only this record of the matrix (the chains drawn as for the whole)")
    parser.add_argument("--stated-tolerances", action="store_true",
                        help="each record states the data sheet its chains are drawn from (zeros 20 um, "
                             "drift 2 um over the record; the defaults since 0.16.0, docs/rigs.md, 'Priors')")
    args = parser.parse_args()
    # the data sheet the matrix's own chains follow: zeros within 20 um, a drift within 2 um over the record
    stated = ({"zero_tolerance": DEFAULT_ZERO_TOLERANCE, "drift_tolerance": DRIFT_OVER_RECORD / args.t_end}
              if args.stated_tolerances else None)
    parts = set(args.only.split(","))
    rng = np.random.default_rng(args.seed)
    right = inside_total = total_total = gains_inside = gains_total = at_edge = 0
    zeros_inside = zeros_total = zeros_edge = drifts_inside = drifts_total = 0
    started = time.perf_counter()
    print("| # | truth | chain | verdict | right | intervals | gains | zeros | drifts | s |\n"
          "|---|---|---|---|---|---|---|---|---|---|")
    for k in range(args.records):
        effect, values = EFFECTS[k % len(EFFECTS)]
        chain = draw_chain(rng, parts)
        if args.record is not None and k != args.record:
            continue
        record, _ = record_through(effect, values, chain, args.seed * 100 + k, args.t_end, stated)
        t0 = time.perf_counter()
        d = diagnose(record, workers=args.workers, limits=False, forms=False)
        expected = [] if effect == "nothing" else [effect]
        ok = sorted(d.missing_effects) == expected and not d.recalibrate and not d.unexplained
        right += ok
        inside, total = covered(d, effect, values)
        inside_total, total_total = inside_total + inside, total_total + total
        missed = []
        g_inside, g_total, g_edge = gains_covered(d, chain, misses=missed)
        gains_inside, gains_total, at_edge = gains_inside + g_inside, gains_total + g_total, at_edge + g_edge
        z_inside, z_total, z_edge = zeros_covered(d, chain, args.t_end, misses=missed)
        zeros_inside, zeros_total, zeros_edge = zeros_inside + z_inside, zeros_total + z_total, zeros_edge + z_edge
        d_inside, d_total, _ = zeros_covered(d, chain, args.t_end, "drift", misses=missed)
        drifts_inside, drifts_total = drifts_inside + d_inside, drifts_total + d_total
        described = ", ".join(f"{key}" for key in chain)
        verdict = "unexplained" if d.unexplained else (", ".join(d.missing_effects + d.recalibrate) or "nothing")
        print(f"| {k} | {effect} | {described} (rate {chain.get('rate', 20000):g}) | {verdict} | "
              f"{'yes' if ok else 'NO'} | {inside}/{total} | {g_inside}/{g_total} | {z_inside}/{z_total} | "
              f"{d_inside}/{d_total} | {time.perf_counter() - t0:.0f} |",
              flush=True)
        for line in missed:
            print(f"|   | missed: {line} |", flush=True)
    print(f"\nverdicts right: {right}/{args.records}; intervals holding the truth: {inside_total}/{total_total}; "
          f"gain intervals holding the truth: {gains_inside}/{gains_total}, gains at their prior's edge: {at_edge}; "
          f"zero intervals holding the truth: {zeros_inside}/{zeros_total}, zeros at their prior's edge: {zeros_edge}; "
          f"drift intervals holding the truth: {drifts_inside}/{drifts_total}; "
          f"{time.perf_counter() - started:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
