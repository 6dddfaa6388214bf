"""`rotordrop compare --model M.toml` keeps every comparison in M's history."""
import json

from rotordrop.cli import main
from rotordrop.output.history import read_history


def test_compare_with_a_model_file_appends_to_its_history(tmp_path, fmu_paths):
    record = tmp_path / "drop.toml"
    assert main(["simulate", "--t-end", "0.07", "--effect", "contact_friction:mu=0.1", "--out", str(record)]) == 0
    model = tmp_path / "model.toml"
    assert main(["model", "add-effect", str(model), "contact_friction", "mu=0.02"]) == 0
    assert main(["compare", str(record), "--model", str(model), "--json", str(tmp_path / "a.json")]) == 0
    assert main(["model", "add-effect", str(model), "contact_friction", "mu=0.1"]) == 0
    assert main(["compare", str(record), "--model", str(model), "--json", str(tmp_path / "b.json")]) == 0
    entries = read_history(model)
    assert [e["version"] for e in entries] == [1, 2]
    assert entries[1]["error"] < 0.5 * entries[0]["error"]     # the right mu explains the record
    assert entries[1]["error"] == json.loads((tmp_path / "b.json").read_text())["error"]
