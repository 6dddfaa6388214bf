"""File helpers every reader and writer uses: TOML reading with one-line errors that
name the file, the check every reader makes of a table's keys (``check_keys``: an
unknown key is refused, naming the file, the dotted key and the nearest known one), and
atomic writes (``orchestrator.files.atomic_output``, re-exported: a
temporary file in the target's folder, then ``os.replace``), so a file is written
completely or not at all."""
from __future__ import annotations

import tomllib
from pathlib import Path

from orchestrator.files import atomic_output

__all__ = ["atomic_output", "check_keys", "nearest", "read_toml", "write_text_atomically"]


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


def nearest(name: str, known) -> str:
    """"did you mean 'X'?" for the known name closest to ``name`` (difflib, ignoring
    case), else "known: A, B, ..." (every known name), for a one-line error."""
    import difflib   # here: only an error's message needs it, and it costs ~1.5 ms at start-up
    known = [str(k) for k in known]
    folded = {k.casefold(): k for k in known}
    close = difflib.get_close_matches(str(name).casefold(), list(folded), n=1, cutoff=0.6)
    if close:
        return f"did you mean '{folded[close[0]]}'?"
    return f"known: {', '.join(known) if known else 'none'}"


def check_keys(table: dict, known, where: str, error: type[Exception], prefix: str = "") -> None:
    """Refuse the first key of ``table`` that is not in ``known``: ``error`` with one line
    naming ``where`` (the file), the dotted key (``prefix`` + key, e.g. "units.x_a") and
    the nearest known key (or the known keys when none is close).  Every reader calls
    this on every table that is not free-form by design, so a misspelt key is an error,
    never silently ignored (docs/decisions.md, "Never silently wrong")."""
    known = tuple(known)
    for key in table:
        if key not in known:
            raise error(f"{where}: unknown key '{prefix}{key}' ({nearest(key, known)})")


def write_text_atomically(path: str | Path, text: str, error: type[Exception]) -> Path:
    """Write ``text`` to ``path`` completely or not at all; a missing output folder is
    ``error`` naming it."""
    path = Path(path)
    if not path.parent.exists():
        raise error(f"{path}: the output folder {path.parent} does not exist")
    with atomic_output(path) as handle:
        handle.write(text)
    return path
