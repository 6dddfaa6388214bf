"""A campaign: several drops of one machine, and what a calibration shares across them
(docs/campaigns.md).  Stored as ``rotordrop-campaign/1`` TOML, or given as a list of
records::

    format = "rotordrop-campaign/1"
    name = "spin-down tests"        # optional (default: the file's stem)
    model = "baseline.toml"         # optional: the starting model (default: the rig's baseline)
    records = ["C01.toml", "C02.toml", "C03.toml"]     # relative to this file
    [shared]                        # optional: what `campaign calibrate` fits by default
    effects = ["contact_friction", "side_load"]
    parameters = []

The physical parameters are shared by every drop.  Each drop keeps its own nuisance: its
failure-instant offset, and its own scenario (speed0 from its speed channel, t_fail).
Refused (``CampaignError``, exit 2 at the command line): a missing record file, a record
given twice (the same file, or the same samples under another name), records of
different rigs or of another rig than the model's, fewer than one record.
"""
from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..analysis.compare import default_model
from ..chain.resolved import record_rig
from ..effects import get_effect
from ..errors import InputError
from ..files import check_keys, read_toml
from ..model_file import ModelSpec, read_model
from ..records import DropRecord, read_record
from ..rig import Scenario, ScenarioError, load_rig

FORMAT = "rotordrop-campaign/1"
KNOWN_KEYS = ("format", "name", "model", "records", "shared")
SHARED_KEYS = ("effects", "parameters")


class CampaignError(InputError):
    pass


@dataclass
class Campaign:
    name: str
    records: list            # DropRecord, in the campaign's order
    model: ModelSpec         # the starting model
    effects: list = field(default_factory=list)      # shared effects to fit (calibrate's default)
    parameters: list = field(default_factory=list)   # shared rig keys to fit
    source: str = ""

    @property
    def names(self) -> tuple:
        return tuple(r.name for r in self.records)


def is_campaign_file(path: str | Path) -> bool:
    """True when ``path`` is a .toml whose format is rotordrop-campaign/1."""
    path = Path(path)
    if path.suffix != ".toml" or not path.is_file():
        return False
    try:
        return read_toml(path, CampaignError, "campaign").get("format") == FORMAT
    except CampaignError:
        return False


@dataclass(frozen=True)
class FileKind:
    """A file of many drops: its kind (for messages), its ``format`` key's value, its
    known top-level keys and the error it raises."""
    kind: str
    format: str
    known_keys: tuple
    error: type


def read_drops_file(path: Path, model: ModelSpec | None, kind: FileKind) -> tuple[dict, ModelSpec | None]:
    """(the file's TOML table, checked for its format and keys; the model it names,
    relative to it, unless ``model`` overrides it): what a campaign and a drop history
    file (``life.history_file``) share."""
    raw = read_toml(path, kind.error, kind.kind)
    if raw.get("format") != kind.format:
        raise kind.error(f"{path}: key 'format' must be {kind.format!r}, got {raw.get('format')!r}")
    check_keys(raw, kind.known_keys, str(path), kind.error)
    if model is None and "model" in raw:
        if not isinstance(raw["model"], str):
            raise kind.error(f"{path}: 'model' must be a model file path")
        model = read_model(path.parent / raw["model"])
    return raw, model


def read_campaign(path: str | Path, model: ModelSpec | None = None) -> Campaign:
    """The campaign file at ``path`` (its records read and checked); ``model`` overrides
    the file's."""
    path = Path(path)
    raw, model = read_drops_file(path, model, FileKind("campaign", FORMAT, KNOWN_KEYS, CampaignError))
    entries = raw.get("records")
    if not isinstance(entries, list) or not entries or not all(isinstance(e, str) for e in entries):
        raise CampaignError(f"{path}: 'records' must be a non-empty list of record file paths")
    shared = raw.get("shared", {})
    if not isinstance(shared, dict):
        raise CampaignError(f"{path}: [shared] must be a table")
    check_keys(shared, SHARED_KEYS, str(path), CampaignError, "shared.")
    effects, parameters = _names(shared, "effects", path), _names(shared, "parameters", path)
    for name in effects:
        try:
            get_effect(name)
        except InputError as err:
            raise CampaignError(f"{path}: [shared].effects: {err}") from None
    records = [_read(path.parent / e, f"{path}: records[{i}] = {e!r}") for i, e in enumerate(entries)]
    return campaign_of(records, model, str(raw.get("name", path.stem)), effects, parameters, str(path))


def campaign_from_paths(paths: list, model: ModelSpec | None = None, name: str = "campaign") -> Campaign:
    """A campaign of record files given one by one (a single campaign file is read as one)."""
    paths = [Path(p) for p in paths]
    if len(paths) == 1 and is_campaign_file(paths[0]):
        return read_campaign(paths[0], model)
    return campaign_of([_read(p, str(p)) for p in paths], model, name, source="command line")


def campaign_of(records: list, model: ModelSpec | None, name: str, effects=(), parameters=(),
                source: str = "") -> Campaign:
    """Check ``records`` as one campaign of ``model``'s rig (default: the first record's
    baseline) and build it."""
    if not records:
        raise CampaignError(f"{source or name}: a campaign needs at least one record")
    _refuse_duplicates(records)
    for record in records:   # each drop is simulated in its own scenario: refused now, not mid-fit
        try:
            Scenario(float(record.speed0), float(record.t_fail), float(record.t_end))
        except ScenarioError as err:
            raise CampaignError(f"{record.path or record.name}: {err}") from None
    model = model or default_model(records[0])
    rig = load_rig(model.rig, relative_to=Path(model.base_dir) if model.base_dir else None)
    for record in records:
        if record_rig(record).raw != rig.raw:
            raise CampaignError(f"{record.path or record.name}: a record of rig {record.rig!r}, not of the "
                                f"campaign model's rig {model.rig!r}: one campaign is one machine")
    return Campaign(name, list(records), model, list(effects), list(parameters), source)


def _read(path: Path, where: str) -> DropRecord:
    if not path.exists():
        raise CampaignError(f"{where}: record file not found")
    return read_record(path)


def _names(table: dict, key: str, path: Path) -> list:
    value = table.get(key, [])
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise CampaignError(f"{path}: [shared].{key} must be a list of names")
    return list(value)


def _fingerprint(record: DropRecord) -> str:
    digest = hashlib.sha256()
    for plane in ("A", "B"):
        for axis in record.plane_xy(plane):
            digest.update(np.ascontiguousarray(np.asarray(axis, float)).tobytes())
    return digest.hexdigest()


def _refuse_duplicates(records: list) -> None:
    seen_paths, seen_names, seen_data = {}, {}, {}
    for record in records:
        where = str(record.path or record.name)
        resolved = str(Path(record.path).resolve()) if record.path else None
        if resolved and resolved in seen_paths:
            raise CampaignError(f"{where}: given twice in the campaign")
        if record.name in seen_names:
            raise CampaignError(f"{where}: a second record named {record.name!r} (also {seen_names[record.name]}); "
                                "each drop needs its own name")
        fingerprint = _fingerprint(record)
        if fingerprint in seen_data:
            raise CampaignError(f"{where}: the same samples as {seen_data[fingerprint]}: one drop given twice")
        seen_paths[resolved] = where
        seen_names[record.name] = where
        seen_data[fingerprint] = where
