"""The ready-to-run examples (issue 32 item 7): examples/campaign/ is a campaign over the
shipped drops C01-C04 with the baseline model, and `rotordrop campaign example DIR`
writes the same campaign anywhere (from an installed package); examples/import/ is a
DAQ export of a shipped drop in another layout (ms, mV, rev/s, a reversed probe, a fault
line) whose map gives the drop back within the export's resolution through the real
`rotordrop import`."""
import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from rotordrop.campaign.campaign_file import read_campaign
from rotordrop.cli import main
from rotordrop.model_file import ModelSpec, read_model
from rotordrop.records import read_record

REPO = Path(__file__).resolve().parent.parent
CAMPAIGN = REPO / "examples" / "campaign"
IMPORT = REPO / "examples" / "import"
SHIPPED = REPO / "rotordrop" / "data" / "independent" / "campaign"


def test_the_example_campaign_names_the_shipped_records_and_starts_from_the_baseline():
    baseline = read_model(CAMPAIGN / "baseline.toml")
    assert (baseline.rig, baseline.effects, baseline.parameters, baseline.rigid) == ("reference", {}, {}, False)
    campaign = read_campaign(CAMPAIGN / "campaign.toml")
    assert campaign.names == ("C01", "C02", "C03", "C04")
    assert [Path(r.path).resolve() for r in campaign.records] == [(SHIPPED / f"{n}.toml").resolve()
                                                                   for n in campaign.names]
    assert campaign.effects == ["contact_friction", "side_load"] and campaign.parameters == []
    assert campaign.model.effects == {} and campaign.model.rig == "reference"
    assert sorted(r.speed0 for r in campaign.records) == pytest.approx([500.0, 700.0, 900.0, 1047.2], abs=1.0)


def test_campaign_example_writes_the_same_campaign_with_its_records_beside_it(tmp_path, capsys):
    assert main(["campaign", "example", str(tmp_path / "ex")]) == 0
    assert "campaign calibrate" in capsys.readouterr().out
    written = read_campaign(tmp_path / "ex" / "campaign.toml")
    repo = read_campaign(CAMPAIGN / "campaign.toml")
    assert (written.name, written.names, written.effects, written.parameters) == \
        (repo.name, repo.names, repo.effects, repo.parameters)
    assert written.model == read_model(tmp_path / "ex" / "baseline.toml")
    assert (written.model.rig, written.model.effects) == ("reference", {})
    for mine, theirs in zip(written.records, repo.records):
        assert Path(mine.path).parent == tmp_path / "ex"
        np.testing.assert_array_equal(mine.x["A"], theirs.x["A"])
    # a second time into the same folder: refused, nothing overwritten
    assert main(["campaign", "example", str(tmp_path / "ex")]) == 2
    assert "already exists" in capsys.readouterr().err


def make_example_module():
    spec = importlib.util.spec_from_file_location("make_example", IMPORT / "make_example.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_shipped_import_example_is_what_its_script_writes(tmp_path):
    maker = make_example_module()
    data, column_map = maker.write_example(tmp_path)
    assert data.read_bytes() == (IMPORT / data.name).read_bytes()
    assert column_map.read_bytes() == (IMPORT / column_map.name).read_bytes()


def test_the_import_example_gives_back_the_drop_within_its_resolution(tmp_path):
    maker = make_example_module()
    out = tmp_path / "D01_window.toml"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")])}
    run = subprocess.run([sys.executable, "-m", "rotordrop.cli", "import", "probe_export.txt", "--map",
                          "probe_export.map.toml", "--out", str(out)], cwd=IMPORT, env=env,
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    record = read_record(out)
    columns, t_fail, rate = maker.source_drop()
    got = record.columns()
    assert set(got) == {"t", "x_A", "y_A", "x_B", "y_B", "speed"}
    tolerance = {"t": maker.RESOLUTION["t"], "speed": maker.RESOLUTION["speed"]}
    for name, values in got.items():
        limit = tolerance.get(name, maker.RESOLUTION["position"]) * (1 + 1e-6)
        assert np.max(np.abs(values - columns[name])) <= limit, name
    assert len(record.t) == 600 and record.rig == "reference"
    assert record.rate == pytest.approx(rate, rel=1e-6)
    assert abs(record.t_fail - t_fail) <= 1.0 / rate        # a fault line's edge: within one sample
