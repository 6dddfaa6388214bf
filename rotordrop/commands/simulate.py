"""rotordrop simulate: co-simulate a drop with the FMUs and write it as a drop record."""
from __future__ import annotations

import shutil
import tempfile
from dataclasses import replace
from pathlib import Path

from orchestrator.masters import DEFAULT_MASTER, MASTERS, master_class

from ..errors import InputError
from ..records import write_record
from ..chain.model import rig_chain
from ..rig import Scenario
from ..simulation import DropAssembly, result_to_record, scenario_for, simulate, simulate_record
from .common import add_model_options, add_plugin_option, load_plugins, model_from_args


def add_parser(sub):
    p = sub.add_parser("simulate", help="co-simulate a drop with the FMUs and write a drop record")
    add_model_options(p)
    p.add_argument("--speed0", type=float, default=None, help="spin at t = 0, rad/s")
    p.add_argument("--t-fail", type=float, default=None, help="AMB failure instant, s")
    p.add_argument("--t-end", type=float, default=None, help="end of the record, s")
    noise = p.add_mutually_exclusive_group()
    noise.add_argument("--noise", dest="noise", action="store_true", help="apply the rig's measurement noise")
    noise.add_argument("--no-noise", dest="noise", action="store_false", help="noise-free record (default)")
    p.set_defaults(noise=False)
    p.add_argument("--seed", type=int, default=None, help="seed of the measurement noise")
    p.add_argument("--rate", type=float, default=None, help="sampling rate of the record, Hz (default: the rig's)")
    chain = p.add_argument_group("measurement chain (default: the rig's [measurement]; written into the record)")
    chain.add_argument("--probe-bandwidth", type=float, default=None, metavar="HZ",
                       help="probes' low-pass cutoff, Hz (0: none)")
    chain.add_argument("--probe-order", type=int, choices=(1, 2), default=None,
                       help="order of the probes' low-pass: 1, or 2 (Butterworth)")
    chain.add_argument("--tachometer", nargs="?", const="timer", choices=("timer", "sampled"), default=None,
                       help="a once-per-revolution tachometer as the speed channel: pulse times to a fine "
                            "timer (default) or 'sampled' at the record's samples")
    p.add_argument("--master", default=None,
                   help=f"master algorithm: {DEFAULT_MASTER} (default), {', '.join(sorted(set(MASTERS) - {DEFAULT_MASTER}))}, "
                        "or one a --plugin file registers")
    p.add_argument("--step", type=float, default=None, help="communication step of a fixed-step master, s")
    p.add_argument("--system", default=None, metavar="DROP.ssp",
                   help="run this SSP system (its FMUs and parameter values) instead of building one from the rig")
    p.add_argument("--out", required=True, help="output record NAME.toml")
    add_plugin_option(p)
    p.set_defaults(run=run)


def run(args) -> int:
    out = Path(args.out)
    if out.suffix != ".toml":
        raise InputError(f"{out}: the output record must be a .toml path")
    if not out.parent.exists():
        raise InputError(f"{out}: the output folder {out.parent} does not exist")
    load_plugins(args)
    if args.master:
        master_class(args.master)   # an unknown master is bad input: refused before any simulation
    model = model_from_args(args)
    scenario = scenario_for(model, args.speed0, args.t_fail, args.t_end)   # ScenarioError: out of range
    options = {"step_size": args.step} if args.step else {}
    chain = _chain_from_args(args, model.load_rig())
    if args.rate is not None and not 0 < args.rate <= 1e6:
        raise InputError(f"--rate must be a positive number of Hz up to 1e6, got {args.rate}")
    if args.system:
        record = _simulate_ssp(args, model, options, out.stem, chain)
    else:
        record = simulate_record(model, scenario, noise=args.noise, seed=args.seed, name=out.stem,
                                 master=args.master, progress=True, rate=args.rate, chain=chain, **options)
    write_record(record, out)
    print(f"wrote {out} ({record.n_samples} samples, {model.describe()})")
    return 0


def _chain_from_args(args, rig):
    """The rig's measurement chain with the command line's changes."""
    chain = rig_chain(rig)
    if args.probe_bandwidth is not None:
        if not args.probe_bandwidth >= 0 or args.probe_bandwidth == float("inf"):
            raise InputError(f"--probe-bandwidth must be a number of Hz >= 0, got {args.probe_bandwidth}")
        chain = replace(chain, probe_bandwidth=args.probe_bandwidth)
    if args.probe_order is not None:
        chain = replace(chain, probe_order=args.probe_order)
    if args.tachometer:
        chain = replace(chain, speed_sensor="tachometer" if args.tachometer == "timer" else "tachometer_sampled")
    return chain


def _simulate_ssp(args, model, options, name, chain):
    """Run a system read from an SSP file: its FMUs, connections and parameter values;
    the scenario is the one the SSP was written for."""
    from orchestrator.ssp import read_ssp   # here: a drop from the rig needs no SSP reader
    folder = tempfile.mkdtemp(prefix="rotordrop_ssp_")
    try:
        description = read_ssp(args.system, folder)
        values = description.annotations.get("scenario", {})
        scenario = Scenario(float(values.get("speed0", 0.0)), float(values.get("t_fail", 0.0)),
                            description.stop_time)
        result = simulate(model, scenario, args.master or DEFAULT_MASTER, progress=True,
                          assembly=DropAssembly(system=description), rate=args.rate, **options)
        return result_to_record(result, noise=args.noise, seed=args.seed, name=name, chain=chain)
    finally:
        shutil.rmtree(folder, ignore_errors=True)
