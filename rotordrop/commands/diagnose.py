"""``rotordrop diagnose RECORD.toml [--map MAP.toml] [--model MODEL.toml] [--plugin FILE.py]... [--parameter KEY]...
[--policy POLICY.toml] [--workers N] [--system DROP.ssp] [--draft DIR] --json OUT.json``

Names what the model lacks to explain the record: the missing catalog effects, the mis-set
rig parameters, or that the rest is unexplained (CLI contract; docs/diagnosis.md).
``--system DROP.ssp`` simulates with that SSP's FMUs (e.g. the native bearings and AMBs);
``--policy`` overrides numbers of the diagnosis policy (docs/diagnosis.md, "The policy").
``--draft DIR``: when the forms tier proposes a law (docs/forms.md), write it there as a
physics plugin and a model file using it (an existing, non-empty DIR is refused).
"""
from __future__ import annotations

import time
from pathlib import Path

from ..errors import InputError
from ..fitting.search import DEFAULT_PARAMETERS
from ..model_file import read_model
from ..progress import say
from ..records import read_record
from ..workers.pool import simulation_pool
from .common import (add_map_option, add_plugin_option, add_policy_option, add_system_option, add_workers_option,
                     load_plugins, policy_of, system_fmus_of, write_json)


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser("diagnose", help="name what a model lacks to explain a drop record")
    parser.add_argument("record", type=Path, help="the drop record's NAME.toml, or a DAQ file with --map")
    add_map_option(parser)
    parser.add_argument("--model", default=None, help="model TOML (default: the record rig's baseline model)")
    add_plugin_option(parser)
    parser.add_argument("--parameter", action="append", default=None, metavar="KEY",
                        help="rig parameter to consider as mis-set (repeatable; default: "
                             + ", ".join(DEFAULT_PARAMETERS) + ")")
    parser.add_argument("--top", type=int, default=None,
                        help="candidates fitted in full after screening (default: the policy's top_fits)")
    add_policy_option(parser)
    add_workers_option(parser)
    add_system_option(parser)
    parser.add_argument("--draft", type=Path, default=None, metavar="DIR",
                        help="write a proposed law beyond the catalog as a physics plugin and model file here "
                             "(docs/forms.md; refused if DIR exists and is not empty)")
    parser.add_argument("--json", dest="json_out", type=Path, required=True, help="where to write the JSON result")
    parser.set_defaults(run=run)


def run(args) -> int:
    if not args.json_out.parent.exists():   # fail before minutes of simulations
        raise InputError(f"{args.json_out}: the output folder {args.json_out.parent} does not exist")
    if args.top is not None and args.top < 1:
        raise InputError(f"--top must be at least 1, got {args.top}")
    policy = policy_of(args)
    if args.draft is not None:
        from ..fitting.forms.draft import check_draft_folder   # here: heavy, loaded beside the workers
        check_draft_folder(args.draft)
    load_plugins(args)
    record = read_record(args.record, args.column_map)
    model = read_model(args.model) if args.model else None
    # the workers start now, and import what they need while this process loads the
    # diagnosis's modules (~1 s each, side by side: the first simulation waited on both)
    simulation_pool(args.workers)
    from ..analysis.compare import default_model   # here, as the comment above says
    from ..fitting.diagnose import diagnose, summary_lines   # (~1 s: scipy, the comparator)
    model = model or default_model(record)
    started = time.perf_counter()
    with system_fmus_of(args) as fmu_paths:
        result = diagnose(record, model, parameters=tuple(args.parameter or DEFAULT_PARAMETERS),
                          policy=policy, workers=args.workers, progress=True, fmu_paths=fmu_paths,
                          log=lambda line: say(f"  {line}"), **({} if args.top is None else {"top": args.top}))
    write_json(result.to_json(), args.json_out)
    print(f"{record.name} vs {model.describe()}:")
    for line in summary_lines(result):
        print(f"  {line}")
    if args.draft is not None:
        _draft(result, model, record, args.draft)
    print(f"  diagnosis took {time.perf_counter() - started:.0f} s; written {args.json_out}")
    return 0


def _draft(result, model, record, folder) -> None:
    proposed = (result.form or {}).get("proposed")
    if not proposed:
        print(f"  --draft {folder}: no law beyond the catalog was proposed; nothing drafted")
        return
    from ..fitting.forms.draft import write_draft   # here: only a proposed law is drafted
    written = write_draft(proposed, model, record.name, folder)
    print(f"  drafted {proposed['form']} as a plugin: " + ", ".join(str(p) for p in written))
    print(f"  next: rotordrop model calibrate {written[2]} {record.path or record.name} --plugin {written[1]} "
          f"--effect {written[1].stem} --out CALIBRATED.toml")
