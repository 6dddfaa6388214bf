"""A drop history: the drops of one backup-bearing pair, in order, while it wears
(docs/life.md).  Stored as ``rotordrop-history/1`` TOML::

    format = "rotordrop-history/1"
    name = "BB-0042 wear"            # optional (default: the file's stem)
    bearing_pair = "BB-0042"         # optional: every drop's serial must be this one
    model = "baseline.toml"          # optional: the new bearing's model (default: the rig's baseline)

    [[drops]]
    record = "W01.toml"              # relative to this file
    index = 1                        # the drop's number in the bearing's life ...
    # date = 2026-03-02              # ... or its date (then the number is its rank by date)
    # bearing_pair = "BB-0042"       # the drop's serial, if the record's notes lack it

A drop's ``index``, ``date`` and ``bearing_pair`` may instead come from its record's
``[notes]`` (``drop_index``, ``date``, ``bearing_pair``): the file's entry wins.  Refused
(``HistoryError``, exit 2 at the command line, naming the file): a drop with neither an
index nor a date (a history without an order), indices and dates mixed, an index or a
date given twice, two bearing pairs in one history, and everything a campaign refuses
(``campaign.campaign_file.campaign_of``: a missing record, a drop given twice, another
rig).  The records' speeds are their own (their speed channels): the model explains a
drop's speed, so drops at different speeds belong in one history.
"""
from __future__ import annotations

import datetime
from dataclasses import dataclass
from pathlib import Path

from ..campaign.campaign_file import Campaign, CampaignError, FileKind, campaign_of, read_drops_file
from ..errors import InputError
from ..files import check_keys
from ..model_file import ModelSpec
from ..records import DropRecord, read_record

FORMAT = "rotordrop-history/1"
KNOWN_KEYS = ("format", "name", "bearing_pair", "model", "drops")
DROP_KEYS = ("record", "index", "date", "bearing_pair")


class HistoryError(InputError):
    pass


@dataclass
class Drop:
    record: DropRecord
    number: int                       # the drop's place in the bearing's life (1, 2, ...)
    index: int | None = None          # as given
    date: str | None = None           # ISO date, as given
    bearing_pair: str | None = None

    @property
    def speed0(self) -> float:
        return float(self.record.speed0)


@dataclass
class History:
    name: str
    drops: list                       # Drop, in the bearing's order
    model: ModelSpec                  # the new bearing's model
    bearing_pair: str | None = None
    source: str = ""
    ordered_by: str = "index"         # "index" or "date"

    @property
    def numbers(self) -> list[int]:
        return [d.number for d in self.drops]

    def campaign(self, drops=None) -> Campaign:
        """The drops (default all) as a campaign of records (the campaign room's checks)."""
        drops = self.drops if drops is None else drops
        return Campaign(self.name, [d.record for d in drops], self.model, source=self.source)

    def upto(self, count: int) -> "History":
        """The first ``count`` drops: the history as it stood then."""
        return History(self.name, self.drops[:count], self.model, self.bearing_pair, self.source, self.ordered_by)


def read_history(path: str | Path, model: ModelSpec | None = None) -> History:
    """The history file at ``path``, its records read, ordered and checked; ``model``
    overrides the file's."""
    path = Path(path)
    raw, model = read_drops_file(path, model, FileKind("history", FORMAT, KNOWN_KEYS, HistoryError))
    entries = raw.get("drops")
    if not isinstance(entries, list) or not entries or not all(isinstance(e, dict) for e in entries):
        raise HistoryError(f"{path}: 'drops' must be a non-empty array of [[drops]] tables")
    serial = raw.get("bearing_pair")
    drops = [_drop(path, k, entry) for k, entry in enumerate(entries)]
    ordered_by = _order(path, drops)
    serial = _serial(path, drops, serial)
    try:
        checked = campaign_of([d.record for d in drops], model, str(raw.get("name", path.stem)), source=str(path))
    except CampaignError as err:
        raise HistoryError(str(err)) from None
    return History(checked.name, drops, checked.model, serial, str(path), ordered_by)


def _drop(path: Path, k: int, entry: dict) -> Drop:
    where = f"{path}: drops[{k}]"
    check_keys(entry, DROP_KEYS, where, HistoryError, "drops.")
    name = entry.get("record")
    if not isinstance(name, str):
        raise HistoryError(f"{where}: 'record' must be a record file path")
    file = path.parent / name
    if not file.exists():
        raise HistoryError(f"{where}: record file {name!r} not found")
    record = read_record(file)
    notes = record.notes or {}
    index = entry.get("index", notes.get("drop_index"))
    date = entry.get("date", notes.get("date"))
    if index is not None and (isinstance(index, bool) or not isinstance(index, int) or index < 0):
        raise HistoryError(f"{where}: the drop index must be a whole number >= 0, got {index!r}")
    if date is not None:
        date = _iso_date(date, where)
    serial = entry.get("bearing_pair", notes.get("bearing_pair"))
    return Drop(record, 0, index, date, None if serial is None else str(serial))


def _iso_date(value, where: str) -> str:
    if isinstance(value, (datetime.date, datetime.datetime)):
        return value.isoformat()
    try:
        return datetime.datetime.fromisoformat(str(value)).isoformat()
    except ValueError:
        raise HistoryError(f"{where}: the date must be an ISO date (2026-03-02), got {value!r}") from None


def _order(path: Path, drops: list) -> str:
    """Number the drops in place by index, else by date; refuse a history without one."""
    unordered = [str(d.record.path or d.record.name) for d in drops if d.index is None and d.date is None]
    if unordered:
        raise HistoryError(f"{path}: a history is ordered, and {unordered[0]} has neither a drop index nor a date "
                           "(give 'index' or 'date' in its [[drops]] entry, or drop_index/date in the record's "
                           "[notes])")
    by_index = all(d.index is not None for d in drops)
    if not by_index and any(d.date is None for d in drops):
        raise HistoryError(f"{path}: some drops have only an index, others only a date: give every drop the same")
    key = "index" if by_index else "date"
    seen = {}
    for d in drops:
        value = getattr(d, key)
        if value in seen:
            raise HistoryError(f"{path}: drops {seen[value]} and {d.record.name} have the same {key} {value!r}")
        seen[value] = d.record.name
    drops.sort(key=lambda d: getattr(d, key))
    for rank, d in enumerate(drops, 1):
        d.number = d.index if by_index else rank
    return key


def _serial(path: Path, drops: list, serial) -> str | None:
    serials = {d.bearing_pair for d in drops if d.bearing_pair is not None} | ({str(serial)} if serial else set())
    if len(serials) > 1:
        raise HistoryError(f"{path}: one history is one bearing pair, these drops name {', '.join(sorted(serials))}")
    return next(iter(serials), None)
