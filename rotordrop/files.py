"""File helpers every reader and writer uses: TOML reading with one-line errors that
name the file, and atomic writes (a temporary file in the target's folder, then
``os.replace``), so a file is written completely or not at all."""
from __future__ import annotations

import os
import tempfile
import tomllib
from contextlib import contextmanager
from pathlib import Path


def read_toml(path: Path, error: type[Exception], kind: str) -> dict:
    """Parse a TOML file; raise ``error`` naming the file for every way it can fail."""
    try:
        return tomllib.loads(Path(path).read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise error(f"{path}: {kind} file not found") from None
    except IsADirectoryError:
        raise error(f"{path}: is a folder, not a {kind} .toml") from None
    except tomllib.TOMLDecodeError as err:
        raise error(f"{path}: not valid TOML ({' '.join(str(err).split())})") from None
    except (OSError, UnicodeDecodeError) as err:
        raise error(f"{path}: cannot be read ({' '.join(str(err).split())})") from None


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


DEFAULT_ARCHIVE_LIMIT = 2 * 1024 ** 3   # bytes, uncompressed


def archive_limit() -> int:
    """Largest uncompressed size accepted for an FMU or SSP archive, bytes
    (``$ROTORDROP_MAX_ARCHIVE_BYTES`` overrides the default of 2 GiB)."""
    value = os.environ.get("ROTORDROP_MAX_ARCHIVE_BYTES")
    return int(value) if value else DEFAULT_ARCHIVE_LIMIT


def unsafe_archive_member(name: str) -> bool:
    """A zip member that would land outside the extraction folder."""
    parts = name.replace("\\", "/").split("/")
    return name.startswith(("/", "\\")) or ":" in parts[0] or ".." in parts
