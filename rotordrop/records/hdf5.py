"""HDF5 files (from Python or MATLAB v7.3 acquisition code) opened as channels, with
h5py: a channel is a dataset, named by its path ("drop/x_A"; a leading "/" is optional).
A dataset's attributes may state its ``unit`` and its own timing (``wf_increment``,
``wf_start_offset``, s, as LabVIEW names them)."""
from __future__ import annotations

from pathlib import Path

from .channels import Channel, as_vector, matching_name, shown
from .drop_record import RecordError

KIND = "HDF5"


class Hdf5Channels:
    """The datasets of an HDF5 file; each is read when asked for."""
    def __init__(self, path: str | Path, kind: str = KIND):
        import h5py   # imported on use: every rotordrop command imports the records package
        self._h5py = h5py
        self.path = Path(path)
        self.kind = kind
        self._names = []
        with self._open() as handle:
            handle.visititems(lambda name, item: self._names.append(name)
                              if isinstance(item, h5py.Dataset) else None)
        if not self._names:
            raise RecordError(f"{self.path}: no datasets in this HDF5 file")
        self.metadata = {}

    def _open(self):
        try:
            return self._h5py.File(self.path, "r")
        except FileNotFoundError:
            raise RecordError(f"{self.path}: data file not found") from None
        except OSError as err:
            raise RecordError(f"{self.path}: not a readable HDF5 file ({' '.join(str(err).split())})") from None

    def names(self) -> list[str]:
        return list(self._names)

    def channel(self, name: str) -> Channel:
        found = matching_name(self._names, name.lstrip("/"))
        if found is None:
            raise RecordError(f"{self.path}: no HDF5 dataset {name!r} (datasets: {shown(self._names)})")
        with self._open() as handle:
            dataset = handle[found]
            values = as_vector(dataset[()], str(self.path), found)
            attrs = dict(dataset.attrs)
        return Channel(found, values, unit=_text(attrs.get("unit", attrs.get("units"))),
                       start=_number(attrs.get("wf_start_offset")), increment=_number(attrs.get("wf_increment")))


def is_hdf5_file(path: Path) -> bool:
    """Whether ``path`` starts with the HDF5 signature (as MATLAB v7.3 files do)."""
    with open(path, "rb") as handle:
        return handle.read(8) == b"\x89HDF\r\n\x1a\n"


def _text(value) -> str | None:
    if isinstance(value, bytes):
        value = value.decode("utf-8", errors="replace")
    return value if isinstance(value, str) and value else None


def _number(value) -> float | None:
    try:
        return None if value is None else float(value)
    except (TypeError, ValueError):
        return None
