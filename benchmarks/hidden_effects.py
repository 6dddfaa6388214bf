"""The hidden-effect matrix: records from the virtual rig with known hidden physics,
diagnosed against the baseline (or a stated) model; prints one row per case.

    python benchmarks/hidden_effects.py [--t-end 0.15] [--workers 2] [--cases NAME ...]

Columns: hidden (the truth), named first (ranking[0]), fitted vs true within 30 %
(every non-zero magnitude of the hidden effect / parameter; angles within 0.5 rad),
reduction of the top candidate, verdict correct?, wall time.  The out-of-catalog case
makes its record with a benchmark-only effect (bearing B's mount softened) that is NOT
offered to the diagnosis: the right answer is "unexplained".
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))   # this tree's package, not whichever is installed (a snapshot measures itself)

from rotordrop.effects import CATALOG, Effect, EffectParameter, register_effect  # noqa: E402
from rotordrop.model_file import ModelSpec  # noqa: E402
from rotordrop.rig import load_rig  # noqa: E402

NOMINAL_MOUNT = load_rig("reference").parameter("mount_stiffness")


def soft_mount_b(values):   # module level: spawned workers find it by reference
    return {"bearing_B": {"mount_stiffness": values["factor"] * NOMINAL_MOUNT}}


OUTSIDE = Effect("bench_mount_softening_B", "benchmark only: bearing B's mount softer than A's",
                 (EffectParameter("factor", "1", 0.05, 1.0, 1.0, 0.5, scale="log"),), soft_mount_b)
register_effect(OUTSIDE)
OFFERED = [n for n in CATALOG if n != OUTSIDE.name]


@dataclass
class Case:
    name: str
    effects: dict = field(default_factory=dict)          # hidden effects: name -> values
    parameters: dict = field(default_factory=dict)       # hidden rig parameter changes
    speed0: float | None = None
    rigid_model: bool = False                            # diagnose with the rigid rotor
    expect: str = "effects"                              # effects | parameters | none | unexplained
    t_end: float | None = None                           # the record's end, s (None: --t-end)


CASES = [
    Case("friction mu=0.08", {"contact_friction": {"mu": 0.08}}),
    Case("friction mu=0.25 @600 rad/s", {"contact_friction": {"mu": 0.25}}, speed0=600.0),
    Case("amb_decay tau=3 ms", {"amb_decay": {"tau": 3e-3}}),
    Case("amb_negative_stiffness 5e4", {"amb_negative_stiffness": {"k_neg": 5e4}}),
    Case("unbalance 3e-5 @2.0", {"unbalance": {"u": 3e-5, "phase": 2.0}}),
    Case("unbalance 2e-5 @-1 @700 rad/s", {"unbalance": {"u": 2e-5, "phase": -1.0}}, speed0=700.0),
    Case("bb_offset", {"bb_offset": {"dx_A": 2e-5, "dy_A": -3e-5, "dx_B": -1e-5, "dy_B": 2e-5}}),
    Case("side_load 30,-20 N", {"side_load": {"Fx": 30.0, "Fy": -20.0}}),
    # windage is a slow spin-down that grows with time: on a 0.15 s record its ~1.7 rad/s is
    # inside the floor (0.91 floor units, measured), so its case runs the 0.45 s record that
    # the independent development records have
    Case("windage 2e-4", {"windage": {"b_w": 2e-4}}, t_end=0.45),
    Case("sensor_runout", {"sensor_runout": {"r_A": 1e-5, "phase_A": 0.5, "r_B": 1.5e-5, "phase_B": -1.0}}),
    Case("friction + side_load", {"contact_friction": {"mu": 0.12}, "side_load": {"Fx": 25.0, "Fy": 0.0}}),
    Case("none", expect="none"),
    Case("contact_stiffness x3", parameters={"contact_stiffness": 6e7}, expect="parameters"),
    Case("mount_stiffness x0.4", parameters={"mount_stiffness": 2e7}, expect="parameters"),
    Case("outside catalog (mount B soft)", {OUTSIDE.name: {"factor": 0.2}}, expect="unexplained"),
    Case("rigid model, flexible rig", rigid_model=True, expect="effects"),
]


def make_record(case: Case, t_end: float, seed: int):
    from rotordrop.simulation import scenario_for, simulate_record
    truth = ModelSpec()
    for name, values in case.effects.items():
        truth = truth.with_effect(name, values)
    truth = truth.with_parameters(case.parameters) if case.parameters else truth
    scenario = scenario_for(truth, speed0=case.speed0, t_end=t_end)
    return simulate_record(truth, scenario, noise=True, seed=seed, name=case.name.replace(" ", "_"))


def expected(case: Case) -> tuple[set, set, bool]:
    if case.rigid_model:
        return {"rotor_flexibility"}, set(), False
    if case.expect == "unexplained":
        return set(), set(), True
    return set(case.effects), set(case.parameters), False


def values_match(case: Case, top) -> str:
    truth = dict(case.effects.get(top.name, {}))
    truth.update({k: v for k, v in case.parameters.items() if k == top.name})
    if not truth:
        return "-" if not top.parameters else "n/a"
    ok = True
    for key, true_value in truth.items():
        fitted = top.parameters.get(key)
        if fitted is None:
            continue
        if "phase" in key:
            ok &= abs(math.remainder(fitted - true_value, 2 * math.pi)) < 0.5
        elif true_value != 0:
            ok &= abs(fitted / true_value - 1) <= 0.3
        else:
            ok &= abs(fitted) <= 0.3 * max(abs(v) for v in truth.values())
    return "yes" if ok else "no"


def _tier(d) -> str:
    """What the forms tier said of an unexplained record: the law proposed, else the
    detection limit it gave bearing B's mount form (the out-of-catalog case's truth)."""
    report = getattr(d, "form", None)
    if not report:
        return ""
    proposed = report.get("proposed")
    if proposed:
        coefficients = ", ".join(f"{k} {v:.3g} [{lo:.3g}, {hi:.3g}]" for k, v in proposed["coefficients"].items()
                                 for lo, hi in [proposed["intervals"][proposed["effect"]][k]])
        return f"; form {proposed['form']} {coefficients}"
    limit = next((v for k, v in (report.get("detection_limits") or {}).items() if k.startswith("mount_B")), None)
    return f"; no form proposed (mount_B limit {limit})"


def run_case(case: Case, t_end: float, workers: int, seed: int) -> dict:
    from rotordrop.fitting.diagnose import diagnose
    record = make_record(case, case.t_end or t_end, seed)
    model = ModelSpec().without_effect("rotor_flexibility") if case.rigid_model else ModelSpec()
    started = time.perf_counter()
    d = diagnose(record, model, effects=OFFERED, workers=workers)
    seconds = time.perf_counter() - started
    effects, parameters, unexplained = expected(case)
    correct = (set(d.missing_effects) == effects and set(d.recalibrate) == parameters
               and d.unexplained == unexplained)
    top = d.ranking[0] if d.ranking else None       # empty: the baseline already explains the record
    return {"hidden": case.name, "named_first": top.name if top else "(nothing to rank)",
            "within_30": values_match(case, top) if top else "-",
            "reduction": top.reduction if top else 0.0, "whitened": top.whitened if top else d.baseline_whitened,
            "baseline_whitened": d.baseline_whitened,
            "verdict": f"missing={d.missing_effects} recal={d.recalibrate} unexpl={d.unexplained}{_tier(d)}",
            "correct": correct, "seconds": seconds, "simulations": d.simulations}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--t-end", type=float, default=0.15)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--cases", nargs="*", default=None, help="substrings of case names to run")
    args = parser.parse_args(argv)
    cases = [c for c in CASES if not args.cases or any(s in c.name for s in args.cases)]
    header = (f"{'hidden':<32} {'named first':<24} {'30%?':>5} {'reduction':>9} {'noise sd':>9} "
              f"{'correct':>7} {'time s':>7} {'sims':>5}  verdict")
    print(header, flush=True)
    rows = []
    for case in cases:
        row = run_case(case, args.t_end, args.workers, args.seed)
        rows.append(row)
        print(f"{row['hidden']:<32} {row['named_first']:<24} {row['within_30']:>5} {row['reduction']:>9.1%} "
              f"{row['whitened']:>9.3g} {str(row['correct']):>7} {row['seconds']:>7.0f} {row['simulations']:>5}  "
              f"{row['verdict']}", flush=True)
    print(f"\n{sum(r['correct'] for r in rows)}/{len(rows)} verdicts correct, "
          f"total {sum(r['seconds'] for r in rows) / 60:.1f} min")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
