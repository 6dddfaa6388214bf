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
