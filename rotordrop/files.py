"""File helpers every reader and writer uses: TOML reading with one-line errors that
name the file, and atomic writes (``orchestrator.files.atomic_output``, re-exported: a
temporary file in the target's folder, then ``os.replace``), so a file is written
completely or not at all."""
from __future__ import annotations

import tomllib
from pathlib import Path

from orchestrator.files import atomic_output

__all__ = ["atomic_output", "read_toml", "write_text_atomically"]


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


def write_text_atomically(path: str | Path, text: str, error: type[Exception]) -> Path:
    """Write ``text`` to ``path`` completely or not at all; a missing output folder is
    ``error`` naming it."""
    path = Path(path)
    if not path.parent.exists():
        raise error(f"{path}: the output folder {path.parent} does not exist")
    with atomic_output(path) as handle:
        handle.write(text)
    return path
