"""File helpers every reader and writer uses: TOML reading with one-line errors that
name the file, and atomic writes (``orchestrator.files.atomic_output``, re-exported: a
temporary file in the target's folder, then ``os.replace``), so a file is written
completely or not at all."""
from __future__ import annotations

import tomllib
from pathlib import Path

from orchestrator.files import atomic_output

__all__ = ["atomic_output", "read_toml"]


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
