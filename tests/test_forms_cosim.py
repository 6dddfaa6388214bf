"""The forms tier on co-simulated drops (docs/forms.md): a short drop whose friction
rises with the normal load, made with a physics plugin of this test's own (not the
forms' physics), is left unexplained by the catalog's constant mu; the tier proposes
friction vs load with the true law inside its interval and band; the drafted plugin runs
through ``model calibrate`` and ``compare``; a non-empty ``--draft`` folder is refused."""
import json

import numpy as np
import pytest

from rotordrop.cli import main
from rotordrop.effects import CATALOG
from rotordrop.fitting.diagnose import diagnose
from rotordrop.model_file import ModelSpec
from rotordrop.records.writer import write_record
from rotordrop.rig import Scenario
from rotordrop.simulation import simulate_record
from rotordrop.fitting.forms.draft import write_draft
from rotordrop.workers import plugins
from rotordrop.workers.pool import shutdown_pools
from tests.helpers.plugin_world import write_plugin_world

MU, LOAD = 0.10, 300.0            # the world's law: mu = MU (1 + F_n / LOAD)
SHORT_DROP = Scenario(speed0=1047.2, t_fail=0.01, t_end=0.09)

OWN_PHYSICS = '''
import math
from fmus.physics_terms import PhysicsTerm, TermParameter

def load_friction(state, params):
    """The whole friction, mu0 (1 + F_n / F0) F_n, on the plain normal force."""
    n = state.normal_force
    if n <= 0.0:
        return 0.0, 0.0, 0.0
    f = -params["mu0"] * (1.0 + n / params["f0"]) * n * math.tanh(state.slip / 1e-3)
    return -f * state.ny, f * state.nx, state.journal_radius * f

PHYSICS_TERMS = [PhysicsTerm("test_load_friction", "journal",
                             (TermParameter("mu0", "1", 0.0), TermParameter("f0", "N", 0.0)), load_friction)]
'''


@pytest.fixture(scope="module")
def world(tmp_path_factory, private_fmu_cache):
    folder = tmp_path_factory.mktemp("world")
    plugins.load_plugin(write_plugin_world(
        folder, "test_load_friction", "friction rising with load (the test's own world)", OWN_PHYSICS,
        [("mu0", "1", 0.0, 0.5, 0.0, 0.1), ("f0", "N", 1.0, 1e4, 0.0, 300.0)]))
    truth = ModelSpec().with_effect("test_load_friction", {"mu0": MU, "f0": LOAD})
    record = simulate_record(truth, SHORT_DROP, noise=True, seed=3001, name="load_friction")
    CATALOG.pop("test_load_friction")       # the diagnosis must not know the world's law
    path = write_record(record, folder / "load_friction.toml")
    # the catalog's detection limits are not computed: no test here reads them, and they never
    # change the verdict or the tier (tests/test_pair_search.py asserts them)
    diagnosis = diagnose(record, effects=["contact_friction"], parameters=("contact_stiffness",), limits=False)
    yield diagnosis, folder, path
    plugins._PLUGINS.remove(str((folder / "own_plugin.py").resolve()))
    shutdown_pools()


def test_the_catalog_leaves_it_unexplained_and_the_tier_proposes_friction_vs_load(world):
    diagnosis = world[0]
    assert diagnosis.unexplained
    proposed = diagnosis.form["proposed"]
    assert proposed is not None and proposed["form"] == "friction_vs_load"
    curve = proposed["curve"]
    x = np.asarray(curve["x"])
    truth = MU * (1.0 + x / LOAD)
    assert np.all((np.asarray(curve["low"]) <= truth) & (truth <= np.asarray(curve["high"])))
    slope = proposed["intervals"][proposed["effect"]]["c1"]      # mu0 100 N / F0 in the basis x = F_n / 100 N
    assert slope[0] <= MU * 100.0 / LOAD <= slope[1]
    assert proposed["whitened_after"] <= 2.5 < proposed["whitened_before"]
    assert "friction" in proposed["sentence"] and "normal load" in proposed["sentence"]
    assert json.dumps(diagnosis.to_json())          # the verdict's JSON carries it


def test_the_drafted_plugin_runs_through_model_calibrate_and_compare(world, tmp_path):
    diagnosis, _, record_path = world
    physics_file, plugin, model_file, picture = write_draft(diagnosis.form["proposed"], diagnosis.model,
                                                   diagnosis.record, tmp_path / "draft")
    assert "PHYSICS_TERMS" in physics_file.read_text() and "c1" in plugin.read_text() and picture.stat().st_size > 0
    out = tmp_path / "calibrated.toml"
    before = set(CATALOG)
    try:
        assert main(["model", "calibrate", str(model_file), str(record_path), "--plugin", str(plugin),
                     "--effect", plugin.stem, "--max-evaluations", "4", "--out", str(out)]) == 0
        result = tmp_path / "compare.json"
        assert main(["compare", str(record_path), "--model", str(out), "--plugin", str(plugin),
                     "--json", str(result)]) == 0
        compared = json.loads(result.read_text())
        assert compared["whitened_error"] <= 2.5      # the law added and calibrated: at the floor
    finally:
        for name in set(CATALOG) - before:            # the plugin's effects (the law, its term): not the next test's
            CATALOG.pop(name)


def test_a_non_empty_draft_folder_is_refused_with_exit_2(world, tmp_path):
    _, _, record_path = world
    folder = tmp_path / "taken"
    folder.mkdir()
    (folder / "keep.txt").write_text("mine")
    assert main(["diagnose", str(record_path), "--draft", str(folder), "--json", str(tmp_path / "d.json")]) == 2
    assert (folder / "keep.txt").read_text() == "mine" and not (tmp_path / "d.json").exists()
