"""What every HTML page of rotordrop shares (the comparison report, the rig, prediction and
validation pages): matplotlib on its Agg backend, the colours, a figure as an embedded
PNG, a table, the page's head and style, and the atomic writing of a page into its
folder.  Importing this module imports matplotlib: the pages import it inside the
functions that draw, so that a command that draws nothing never loads it."""
from __future__ import annotations

import base64
import html
import io
import math
import os
import shutil
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402,F401  (the backend must be chosen first; the pages draw with it)
import numpy as np  # noqa: E402

from ..errors import InputError  # noqa: E402

MEASURED_COLOUR = "#1f4e9c"
MODEL_COLOUR = "#d9480f"
UM = 1e6   # plots show positions in micrometres


class ReportError(InputError):
    """A page cannot be written where asked (e.g. DIR is a file)."""


def figure_png(fig) -> str:
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=90, bbox_inches="tight")
    plt.close(fig)
    return base64.b64encode(buffer.getvalue()).decode("ascii")


def image_tag(data: str, alt: str) -> str:
    return f'<img alt="{html.escape(alt)}" src="data:image/png;base64,{data}">'


def cell_text(value) -> str:
    """A table cell's HTML: numbers to 4 significant digits, a dash for none or not finite."""
    if value is None:
        return "&ndash;"
    if isinstance(value, bool):
        return str(value)
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        if not math.isfinite(value):
            return "&ndash;"
        return f"{value:.4g}"
    return html.escape(str(value))


def html_table(header: list[str], rows: list[list], css: str = "") -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{cell_text(v)}</td>" for v in row) + "</tr>" for row in rows)
    return f'<table class="{css}"><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>'


STYLE = """
body{font-family:sans-serif;margin:1.5em auto;max-width:1150px;color:#222}
h1{font-size:1.4em} h2{font-size:1.15em;border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:1.6em}
table{border-collapse:collapse;margin:.6em 0;font-size:.9em}
th,td{border:1px solid #ccc;padding:.25em .6em;text-align:right}
th{background:#f0f0f0} td:first-child,th:first-child{text-align:left}
img{max-width:100%} .note{color:#555;font-size:.9em}
"""


def check_page_folder(folder: str | Path, option: str) -> Path:
    """``folder`` can take a page: a folder or nothing yet, in a folder that exists."""
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise ReportError(f"{folder}: {option} must be a folder, this is a file")
    if not folder.parent.exists():
        raise ReportError(f"{folder}: the parent folder {folder.parent} does not exist")
    return folder


def page_head(title: str) -> str:
    """The opening of a self-contained page with the report style."""
    return (f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>"
            f"<style>{STYLE}</style></head><body>")


def write_page(page: str, folder: str | Path, name: str) -> Path:
    """Write ``page`` as ``folder/name`` (folder created if needed) and return its path.
    Atomic: written in a temporary folder next to ``folder`` and renamed into place."""
    folder = Path(folder)
    folder.mkdir(exist_ok=True)
    staging = Path(tempfile.mkdtemp(dir=folder.parent, prefix=f".{folder.name}.tmp-"))
    try:
        staged = staging / name
        staged.write_text(page, encoding="utf-8")
        os.chmod(staged, 0o644)
        target = folder / name
        os.replace(staged, target)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return target
