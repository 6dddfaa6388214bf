"""``--system DROP.ssp`` of compare, diagnose and model calibrate: the FMUs of the SSP
(here the native bearings and AMBs of ``build-fmus --native``) run every simulation, with
the rig and the model's effects set as their parameters.  Short records (t_end 0.08 s)
keep the module fast."""
from __future__ import annotations

import json
from pathlib import Path

import pytest
from fmpy import read_model_description

from orchestrator.ssp import write_ssp
from orchestrator.system import Component, SystemDescription
from rotordrop.cli import main
from rotordrop.commands import model as model_command
from rotordrop.errors import InputError
from rotordrop.fitting import diagnose as diagnosis
from rotordrop.fitting.evaluator import Evaluator
from rotordrop.model_file import ModelSpec, read_model, write_model
from rotordrop.records import read_record, write_record
from rotordrop.simulation import cosim, scenario_for, simulate_record
from tests.native_fixtures import require_gcc

T_END = 0.08          # s: 30 ms of drop after the failure at 0.05 s
MU = 0.2              # friction coefficient of the record
NATIVE_TOOL = "rotordrop fmus/native"   # generationTool of the native FMUs


@pytest.fixture(scope="module")
def native_ssp(tmp_path_factory) -> Path:
    require_gcc()
    out = tmp_path_factory.mktemp("native_system")
    assert main(["build-fmus", "--native", "--out", str(out)]) == 0
    return out / "drop.ssp"


@pytest.fixture(scope="module")
def friction_record(tmp_path_factory, fmu_paths) -> Path:
    model = ModelSpec().with_effect("contact_friction", {"mu": MU})
    record = simulate_record(model, scenario_for(model, t_end=T_END), noise=True, seed=5, name="friction")
    return write_record(record, tmp_path_factory.mktemp("system_records") / "friction.toml")


@pytest.fixture
def used_fmus(monkeypatch) -> list[dict]:
    """Spy on the co-simulations of this process: per run, {FMU kind: (generationTool,
    folder of the file)}, read while the run has the files."""
    runs, run_system = [], cosim.run_system

    def spy(system, *args, **kwargs):
        runs.append({kind: (read_model_description(str(path)).generationTool, Path(path).parent)
                     for kind, path in system.fmu_paths.items()})
        return run_system(system, *args, **kwargs)
    monkeypatch.setattr(cosim, "run_system", spy)
    return runs


def compare_error(record: Path, out: Path, *options) -> float:
    # one worker: the simulations run in this process, where used_fmus sees them
    assert main(["compare", str(record), "--json", str(out), "--workers", "1", *options]) == 0
    return json.loads(out.read_text())["error"]


def test_compare_with_the_native_system_gives_the_python_error(tmp_path, native_ssp, friction_record, used_fmus,
                                                               monkeypatch):
    monkeypatch.setenv("ROTORDROP_FMUS", "python")    # the all-Python drop, not the default native one
    python = compare_error(friction_record, tmp_path / "python.json")
    first = len(used_fmus)       # a comparison's runs: its failure-instant fit and its floor too
    native = compare_error(friction_record, tmp_path / "native.json", "--system", str(native_ssp))
    assert native == pytest.approx(python, rel=1e-3)
    assert python > 0.05          # the baseline lacks the record's friction: a real difference to match
    python_runs, native_runs = used_fmus[:first], used_fmus[first:]
    assert python_runs and native_runs
    assert not any(run["backup_bearing"][0].startswith(NATIVE_TOOL) for run in python_runs)
    for kind in ("backup_bearing", "amb"):
        assert all(run[kind][0].startswith(NATIVE_TOOL) for run in native_runs), native_runs
    assert not native_runs[-1]["amb"][1].exists()   # the extracted SSP lived as long as the command


def test_a_drop_runs_with_the_native_fmus_by_default(tmp_path, friction_record, used_fmus, monkeypatch):
    """Without --system the drop uses the native rotor, bearing and AMB FMUs (built once,
    cached; the rotor reduced for the rig); ROTORDROP_FMUS=python asks for the Python ones.
    Same physics: the errors agree as the native system's do."""
    native = compare_error(friction_record, tmp_path / "native.json")
    first = len(used_fmus)
    monkeypatch.setenv("ROTORDROP_FMUS", "python")
    python = compare_error(friction_record, tmp_path / "python.json")
    assert native == pytest.approx(python, rel=1e-3)
    native_runs, python_runs = used_fmus[:first], used_fmus[first:]
    assert native_runs and python_runs
    for kind in ("rotor", "backup_bearing", "amb"):
        assert all(run[kind][0].startswith(NATIVE_TOOL) for run in native_runs), native_runs
        assert not any(run[kind][0].startswith(NATIVE_TOOL) for run in python_runs), python_runs


def recorded_evaluators(monkeypatch, module, stop: bool = False) -> list[Evaluator]:
    """Replace ``module``'s Evaluator by one that keeps its instances here; ``stop``:
    its first evaluation records which FMU files it has and ends the command."""
    evaluators = []

    class RecordedEvaluator(Evaluator):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            evaluators.append(self)

        def evaluate(self, model, keep=False):
            if not stop:
                return super().evaluate(model, keep)
            self.tools = {kind: read_model_description(path).generationTool for kind, path in self.fmu_paths.items()}
            raise InputError("stopped by the test")
    monkeypatch.setattr(module, "Evaluator", RecordedEvaluator)
    return evaluators


def test_calibrate_with_the_native_system_recovers_mu(tmp_path, native_ssp, friction_record, monkeypatch):
    evaluators = recorded_evaluators(monkeypatch, model_command)
    start, fitted = tmp_path / "start.toml", tmp_path / "fitted.toml"
    write_model(ModelSpec().with_effect("contact_friction", {"mu": 0.1}), start)
    assert main(["model", "calibrate", str(start), str(friction_record), "--effect", "contact_friction",
                 "--system", str(native_ssp), "--workers", "2", "--out", str(fitted)]) == 0
    assert read_model(fitted).effects["contact_friction"]["mu"] == pytest.approx(MU, rel=0.05)
    (evaluator,) = evaluators
    assert set(evaluator.fmu_paths) == {"rotor", "backup_bearing", "amb"}
    assert all(Path(path).name == f"{kind}.fmu" and "rotordrop_system_" in path   # the extracted SSP's
               for kind, path in evaluator.fmu_paths.items())
    assert not Path(evaluator.fmu_paths["amb"]).exists()   # removed with the command's end


def test_diagnose_with_the_native_system_evaluates_with_its_fmus(tmp_path, native_ssp, friction_record,
                                                                 monkeypatch, capsys):
    evaluators = recorded_evaluators(monkeypatch, diagnosis, stop=True)
    assert main(["diagnose", str(friction_record), "--system", str(native_ssp), "--json",
                 str(tmp_path / "d.json")]) == 2
    assert "stopped by the test" in capsys.readouterr().err
    (evaluator,) = evaluators
    assert evaluator.tools["backup_bearing"].startswith(NATIVE_TOOL) and evaluator.tools["amb"].startswith(NATIVE_TOOL)


def test_the_workers_simulate_with_the_evaluators_fmus(tmp_path, friction_record):
    """The FMU paths travel with each job into the worker processes: missing files fail
    there, naming the file (a job ignoring them would succeed with the Python FMUs)."""
    missing = {kind: str(tmp_path / f"missing_{kind}.fmu") for kind in ("rotor", "backup_bearing", "amb")}
    evaluator = Evaluator(read_record(friction_record), workers=2, fmu_paths=missing)
    with pytest.raises(InputError, match="missing_"):
        evaluator.evaluate(ModelSpec())


@pytest.mark.parametrize("system", ["no_such.ssp", "friction.toml"])
def test_diagnose_with_a_bad_system_exits_2_naming_the_file(tmp_path, friction_record, capsys, system):
    path = friction_record.parent / system   # a missing file; a file that is no SSP archive
    assert main(["diagnose", str(friction_record), "--system", str(path), "--json", str(tmp_path / "d.json")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and str(path) in err, err
    assert not (tmp_path / "d.json").exists()


def test_an_ssp_that_is_not_a_drop_system_is_bad_input(tmp_path, native_ssp, friction_record, capsys):
    bearing = native_ssp.parent / "backup_bearing.fmu"
    lone = write_ssp(SystemDescription("lone_bearing", [Component("bearing_A", "backup_bearing")], [],
                                       {"backup_bearing": bearing}), tmp_path / "lone.ssp")
    assert main(["compare", str(friction_record), "--system", str(lone), "--json", str(tmp_path / "c.json")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and str(lone) in err and "not a drop system" in err, err
