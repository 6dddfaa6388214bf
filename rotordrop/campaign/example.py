"""The example campaign, ready to run (``rotordrop campaign example DIR``): the four
shipped drops C01-C04 of the independent simulator (rotordrop/data/independent/campaign,
one machine at 500, 700, 900 and 1047.2 rad/s), a campaign file over them and the
baseline model of the reference rig to start from.  The repository's
examples/campaign/ is the same campaign with its records referred to where they ship;
this writes it anywhere, from an installed package, with the records beside it::

    rotordrop campaign example my-campaign/
    rotordrop campaign calibrate my-campaign/baseline.toml my-campaign/campaign.toml \\
        --effect contact_friction --effect side_load --out fitted.toml
"""
from __future__ import annotations

import shutil
from importlib import resources
from pathlib import Path

from ..errors import InputError
from ..model_file import ModelSpec, write_model

RECORDS = ("C01", "C02", "C03", "C04")
SHARED_EFFECTS = ("contact_friction", "side_load")
CAMPAIGN_FILE, MODEL_FILE = "campaign.toml", "baseline.toml"
NAME = "independent campaign C01-C04"


def shipped_records_folder() -> Path:
    folder = Path(str(resources.files("rotordrop") / "data" / "independent" / "campaign"))
    if not all((folder / f"{name}.toml").is_file() for name in RECORDS):
        raise InputError(f"{folder}: the example campaign's records are not installed with the package")
    return folder


def campaign_text(record_paths: list[str]) -> str:
    """The campaign file over ``record_paths`` (relative to the file)."""
    records = "".join(f'    "{path}",\n' for path in record_paths)
    effects = ", ".join(f'"{name}"' for name in SHARED_EFFECTS)
    return ("# A campaign of the four shipped drops C01-C04 of one machine at 500, 700, 900 and\n"
            "# 1047.2 rad/s (written by an independent simulator; docs/campaigns.md).\n"
            'format = "rotordrop-campaign/1"\n'
            f'name = "{NAME}"\n'
            f'model = "{MODEL_FILE}"\n'
            f"records = [\n{records}]\n\n"
            "[shared]                       # what `campaign calibrate` fits when no --effect is given\n"
            f"effects = [{effects}]\n"
            "parameters = []\n")


def write_example(folder: str | Path) -> Path:
    """Write the example into ``folder`` (created; files already there are not
    overwritten: an `InputError` names the first); returns the campaign file."""
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise InputError(f"{folder}: not a folder")
    source = shipped_records_folder()
    names = [CAMPAIGN_FILE, MODEL_FILE] + [f"{name}{suffix}" for name in RECORDS for suffix in (".toml", ".csv")]
    taken = [name for name in names if (folder / name).exists()]
    if taken:
        raise InputError(f"{folder / taken[0]}: already exists; give an empty or new folder")
    folder.mkdir(parents=True, exist_ok=True)
    for name in names[2:]:
        shutil.copyfile(source / name, folder / name)
    write_model(ModelSpec(name="baseline"), folder / MODEL_FILE)
    path = folder / CAMPAIGN_FILE
    path.write_text(campaign_text([f"{name}.toml" for name in RECORDS]), encoding="utf-8")
    return path
