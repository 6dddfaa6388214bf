"""Helpers of the strict-input tests (tests/test_strict_inputs.py, tests/test_strict_ranges.py):
run the command line expecting a one-line refusal, and copies of shipped files to spoil."""
from __future__ import annotations

import shutil
from pathlib import Path

from rotordrop.cli import main

ROOT = Path(__file__).resolve().parent.parent.parent
DATA = ROOT / "rotordrop" / "data"
IMPORT = ROOT / "tests" / "data" / "import"
CAMPAIGN = DATA / "independent" / "campaign"
REFERENCE_RIG = (ROOT / "rotordrop" / "rigs" / "reference.toml").read_text()


def refused(capsys, argv, *fragments) -> str:
    """Run the command line; it must exit 2 with one line holding every fragment."""
    status = main([str(a) for a in argv])
    err = capsys.readouterr().err.strip()
    assert status == 2, err
    assert "\n" not in err and "Traceback" not in err, err
    for fragment in fragments:
        assert fragment in err, f"{fragment!r} not in {err!r}"
    return err


def copy_record(folder: Path, name: str = "D01", source: Path = DATA / "independent") -> Path:
    for suffix in (".toml", ".csv"):
        shutil.copy(source / f"{name}{suffix}", folder / f"{name}{suffix}")
    return folder / f"{name}.toml"


def edit(path: Path, old: str, new: str) -> Path:
    text = path.read_text()
    assert old in text, f"{old!r} not in {path}"
    path.write_text(text.replace(old, new, 1))
    return path


def rig_file(folder: Path, old: str = "", new: str = "") -> Path:
    path = folder / "my_rig.toml"
    path.write_text(REFERENCE_RIG.replace(old, new, 1) if old else REFERENCE_RIG)
    return path


def campaign_file(folder: Path, extra: str = "", records=("C01.toml", "C02.toml")) -> Path:
    for name in records:
        copy_record(folder, Path(name).stem, CAMPAIGN)
    path = folder / "campaign.toml"
    path.write_text('format = "rotordrop-campaign/1"\n'
                    f"records = [{', '.join(repr(r) for r in records)}]\n{extra}")
    return path


def baseline_model(folder: Path) -> Path:
    from rotordrop.model_file import ModelSpec, write_model
    return write_model(ModelSpec(name="fitted"), folder / "fitted.toml")


CALIBRATION = {"format": "rotordrop-calibration/1", "parts": [{"kind": "effect", "name": "contact_friction"}],
               "z": [0.0], "covariance_z": [[0.01]], "values": {"contact_friction": {"mu": 0.1}},
               "drops": [{"record": "C01", "speed0": 800.0, "t_fail": 0.05, "t_fail_offset": 0.0}]}


def set_line(path: Path, start: str, line: str) -> None:
    """Replace the line of ``path`` that starts with ``start`` by ``line``."""
    lines = path.read_text().splitlines()
    index = next(i for i, text in enumerate(lines) if text.startswith(start))
    path.write_text("\n".join(lines[:index] + [line] + lines[index + 1:]) + "\n")
