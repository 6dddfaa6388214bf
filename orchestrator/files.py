"""File rules every orchestrator reader and writer follows: atomic writes (a temporary
file in the target's folder, then ``os.replace``, so a file is written completely or not
at all) and the one rule for zip members (FMU and SSP archives) that would escape their
extraction folder, with the archive size limit."""
from __future__ import annotations

import os
import re
import tempfile
from contextlib import contextmanager
from pathlib import Path

DEFAULT_ARCHIVE_LIMIT = 2 * 1024 ** 3   # bytes, uncompressed
ARCHIVE_LIMIT_VARIABLE = "ROTORDROP_MAX_ARCHIVE_BYTES"
_DRIVE = re.compile(r"^[A-Za-z]:")


@contextmanager
def atomic_output(path: str | Path, mode: str = "w"):
    """Open a temporary file beside ``path`` for writing; on success it replaces
    ``path`` in one rename, on any error it is removed and ``path`` is untouched."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, mode) as handle:
            os.fchmod(handle.fileno(), 0o644)   # mkstemp makes 0600; these are ordinary files
            yield handle
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def archive_limit() -> int:
    """Largest uncompressed size accepted for an FMU or SSP archive, bytes
    (``$ROTORDROP_MAX_ARCHIVE_BYTES`` overrides the default of 2 GiB)."""
    value = os.environ.get(ARCHIVE_LIMIT_VARIABLE)
    return int(value) if value else DEFAULT_ARCHIVE_LIMIT


def unsafe_archive_member(name: str) -> bool:
    """A zip member name that could land outside the extraction folder: empty, absolute
    (``/``, ``\\`` or a drive letter), holding a backslash (zip names use ``/``; a
    backslash is a separator on Windows) or a ``..`` component."""
    if not name or name.startswith(("/", "\\")) or "\\" in name or _DRIVE.match(name):
        return True
    parts = name.split("/")
    return ":" in parts[0] or ".." in parts
