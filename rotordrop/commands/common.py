"""Option parsing shared by the sub-commands: model selection, --effect switches,
--plugin files, --workers / --scheduler and --system (the FMUs of an SSP), and the JSON
writer."""
from __future__ import annotations

import json
from contextlib import nullcontext
from dataclasses import replace
from pathlib import Path

from ..errors import InputError
from ..files import write_text_atomically
from ..model_file import ModelSpec, read_model
from ..workers.plugins import load_plugin

# The SSP reader (simulation.system_fmus) and the diagnosis policy are imported where an
# option needs them: a `rotordrop simulate` of the rig's drop needs neither (issue 33).


def add_model_options(parser, effects: bool = True):
    parser.add_argument("--rig", default=None, help="rig name or rig TOML (default: the model's, else 'reference')")
    parser.add_argument("--model", default=None, help="model TOML (rig, effects, overridden parameters)")
    if effects:
        parser.add_argument("--effect", action="append", default=[], metavar="NAME:key=value,...",
                            help="switch on a catalog effect, e.g. contact_friction:mu=0.15 (repeatable)")


def parse_effect(text: str) -> tuple[str, dict]:
    name, _, rest = text.partition(":")
    values = {}
    for item in filter(None, rest.split(",")):
        key, sep, value = item.partition("=")
        if not sep:
            raise InputError(f"--effect {text!r}: expected key=value, got {item!r}")
        try:
            values[key.strip()] = float(value)
        except ValueError:
            raise InputError(f"--effect {text!r}: {key.strip()} = {value!r} is not a number") from None
    return name.strip(), values


def model_from_args(args) -> ModelSpec:
    model = read_model(args.model) if args.model else ModelSpec()
    if getattr(args, "rig", None):
        model = replace(model, rig=args.rig, base_dir=None)
        model.load_rig()
    for text in getattr(args, "effect", []) or []:
        name, values = parse_effect(text)
        model = model.with_effect(name, values)
    return model


def write_json(data: dict, path: str | Path) -> Path:
    """Write JSON atomically (temporary file in the same folder, then rename)."""
    return write_text_atomically(path, json.dumps(data, indent=2, default=float) + "\n", InputError)


def add_plugin_option(parser) -> None:
    parser.add_argument("--plugin", action="append", default=[], metavar="FILE.py",
                        help="a Python file that registers user-defined effects, masters or indicators "
                             "(repeatable); the only way rotordrop runs user code")


def load_plugins(args) -> None:
    for path in getattr(args, "plugin", []) or []:
        load_plugin(path)


def add_workers_option(parser) -> None:
    parser.add_argument("--workers", type=int, default=None,
                        help="worker processes for simulations (default: 2 on a machine with 2 cores or more)")
    parser.add_argument("--scheduler", default=None,
                        help="run the simulations on dask: a scheduler address, or 'local' for a local cluster")


def add_system_option(parser) -> None:
    parser.add_argument("--system", default=None, metavar="DROP.ssp",
                        help="simulate with the FMUs of this SSP drop system (e.g. build-fmus --native's "
                             "drop.ssp); the rig and the model's effects still set their parameters")


def system_fmus_of(args):
    """A context giving {FMU kind: file} of ``--system`` (extracted for as long as it is
    open), or None without the option: the Python FMUs."""
    if not getattr(args, "system", None):
        return nullcontext(None)
    from ..simulation.system_fmus import system_fmus   # here: the SSP reader only with --system
    return system_fmus(args.system)


def add_map_option(parser) -> None:
    parser.add_argument("--map", dest="column_map", type=Path, default=None, metavar="MAP.toml",
                        help="read RECORD, a DAQ file (CSV, HDF5, TDMS, .mat), through this column map "
                             "(docs/records.md, \"Importing DAQ files\")")


def add_policy_option(parser) -> None:
    parser.add_argument("--policy", type=Path, default=None, metavar="POLICY.toml",
                        help="override numbers of the diagnosis policy (name = value; docs/diagnosis.md, "
                             "'The policy', lists them)")


def policy_of(args):
    """The diagnosis policy of ``--policy`` (the defaults without it)."""
    from ..fitting.policy import DEFAULT_POLICY, read_policy   # here: a simulate needs no policy
    return read_policy(args.policy) if getattr(args, "policy", None) else DEFAULT_POLICY
