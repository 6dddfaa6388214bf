"""Reading an SSP archive, a plain ``.ssd`` or an unpacked SSP folder into a validated
``SystemDescription`` (``read_ssp``): where the SSD and the files it names are, an
archive unpacked first, refusing members that escape the folder and archives over the
size limit.  The SSD itself is read by ssd.py's ``SsdReader``."""
from __future__ import annotations

import shutil
import tempfile
import zipfile
import zlib
from pathlib import Path

from ..files import archive_limit, unsafe_archive_member
from ..system import SystemDescription
from .ssd import SsdReader
from .values import SSD_NAME, SspError, one_line

DEFAULT_MAX_UNCOMPRESSED_BYTES = None   # None: orchestrator.files.archive_limit()


def _extract(archive: zipfile.ZipFile, label: str, destination: Path, limit: int):
    """Extract every member, refusing (before anything is written) paths that escape
    ``destination`` and archives whose uncompressed size exceeds ``limit``."""
    infos = archive.infolist()
    root = destination.resolve()
    total = 0
    for info in infos:
        if unsafe_archive_member(info.filename):
            raise SspError(f"{label}: member {info.filename!r} has a path that escapes the extraction folder")
        target = (root / info.filename).resolve()
        if target != root and not target.is_relative_to(root):
            raise SspError(f"{label}: member {info.filename!r} has a path that escapes the extraction folder")
        total += info.file_size
    if total > limit:
        raise SspError(f"{label}: archive unpacks to {total} bytes, over the limit of {limit} bytes")
    written = 0
    for info in infos:
        target = root / info.filename
        if info.is_dir():
            target.mkdir(parents=True, exist_ok=True)
            continue
        target.parent.mkdir(parents=True, exist_ok=True)
        try:
            with archive.open(info) as source, open(target, "wb") as sink:
                while True:
                    chunk = source.read(1 << 20)
                    if not chunk:
                        break
                    written += len(chunk)
                    if written > limit:   # the headers lied about the sizes
                        raise SspError(f"{label}: archive unpacks to more than the limit of {limit} bytes")
                    sink.write(chunk)
        except (zipfile.BadZipFile, zlib.error, EOFError, NotImplementedError, RuntimeError) as e:
            raise SspError(f"{label}: member {info.filename!r} is damaged: {one_line(e)}") from None


def read_ssp(path: str | Path, extract_dir: str | Path | None = None, *,
             max_uncompressed_bytes: int | None = DEFAULT_MAX_UNCOMPRESSED_BYTES) -> SystemDescription:
    """Read an SSP archive, a plain ``.ssd`` file (FMU paths relative to it) or an
    unpacked SSP folder into a validated ``SystemDescription``.

    An archive is extracted to ``extract_dir`` (or a new temporary folder, which the
    caller owns: the returned ``fmu_paths`` point into it).
    """
    path = Path(path)
    label = str(path)
    if path.is_dir():
        ssd = path / SSD_NAME
        if not ssd.is_file():
            raise SspError(f"{label}: folder holds no {SSD_NAME}")
        return SsdReader(label, path, confined=False).read(ssd.read_bytes())
    if not path.is_file():
        raise SspError(f"{label}: no such file")
    if path.suffix.lower() == ".ssd":
        return SsdReader(label, path.parent, confined=False, ssd_name=None).read(path.read_bytes())
    if not zipfile.is_zipfile(path):
        raise SspError(f"{label}: not a zip archive (an .ssp is a zip holding {SSD_NAME})")
    try:
        with zipfile.ZipFile(path) as archive:
            names = set(archive.namelist())
            if SSD_NAME not in names:
                raise SspError(f"{label}: the archive holds no {SSD_NAME}")
            created = extract_dir is None
            destination = Path(tempfile.mkdtemp(prefix="rotordrop_ssp_")) if created else Path(extract_dir)
            try:
                destination.mkdir(parents=True, exist_ok=True)
                _extract(archive, label, destination, max_uncompressed_bytes or archive_limit())
                return SsdReader(label, destination, confined=True).read((destination / SSD_NAME).read_bytes())
            except BaseException:
                if created:
                    shutil.rmtree(destination, ignore_errors=True)
                raise
    except zipfile.BadZipFile as e:
        raise SspError(f"{label}: damaged zip archive: {one_line(e)}") from None

