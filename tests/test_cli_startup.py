"""The command line starts at once: which modules building its parser imports (a
contract on imports, checked in a fresh interpreter; the time itself is measured by
benchmarks/master_loop_benchmark.py, never here)."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from rotordrop import cli

ROOT = Path(__file__).resolve().parents[1]
SLOW_TO_IMPORT = ("scipy.signal", "scipy.stats", "scipy.io", "matplotlib", "dask", "distributed")


def imported_by(code: str) -> set[str]:
    """The module names loaded in a fresh interpreter after running ``code``."""
    script = f"import sys, json\n{code}\nprint(json.dumps(sorted(sys.modules)))"
    done = subprocess.run([sys.executable, "-c", script], cwd=ROOT, capture_output=True, text=True, check=True)
    return set(json.loads(done.stdout.splitlines()[-1]))


def test_the_listing_imports_no_sub_command_nor_numpy():
    loaded = imported_by("import rotordrop, rotordrop.cli\nrotordrop.cli.build_parser(['--help'])")
    assert not [m for m in loaded if m.startswith("rotordrop.commands.")]
    assert not {"numpy", "fmpy", *SLOW_TO_IMPORT} & loaded


@pytest.mark.parametrize("command", ["simulate", "build-fmus"])
def test_a_simulation_command_imports_no_analysis_libraries(command):
    loaded = imported_by(f"import rotordrop.cli\nrotordrop.cli.build_parser([{command!r}, '--help'])")
    module = next(m for m, (name, _) in cli.SUMMARIES.items() if name == command)
    assert f"rotordrop.commands.{module}" in loaded
    assert not set(SLOW_TO_IMPORT) & loaded
    # nor scipy's interpolation and linear algebra (0.45 s): a drop with the native FMUs
    # needs neither the Python rotor's and bearing's integrators nor scipy's spline
    assert not {"scipy.interpolate", "scipy.linalg"} & loaded
    # nor the diagnosis policy, tqdm, nor (simulate) the SSP reader: the options and
    # terminals that ask for them import them (issue 33)
    assert not {"rotordrop.fitting.policy", "tqdm", *(["orchestrator.ssp"] if command == "simulate" else [])} & loaded


def test_a_redirected_simulation_never_imports_tqdm(tmp_path):
    """The drop's progress goes to a pipe here: plain lines, no bar, so no tqdm."""
    loaded = imported_by(f"import rotordrop.cli\nrotordrop.cli.main(['simulate', '--t-end', '0.06', "
                         f"'--out', {str(tmp_path / 'd.toml')!r}])")
    assert "rotordrop.simulation.cosim" in loaded and "tqdm" not in loaded


def test_a_noise_free_simulation_imports_only_what_it_uses(tmp_path):
    """Nor the noise's generator, the record readers, the FMU builder's XML, the Jacobi
    master's fractions, numpy.polynomial (the rotor's FE quadrature) or difflib (an
    error's suggestion): ~25 ms of the whole process (issue 33)."""
    loaded = imported_by(f"import rotordrop.cli\nrotordrop.cli.main(['simulate', '--no-noise', '--t-end', '0.06', "
                         f"'--out', {str(tmp_path / 'd.toml')!r}])")
    assert (tmp_path / "d.csv").is_file() and "rotordrop.records.writer" in loaded
    unused = {"numpy.random", "rotordrop.records.reader", "rotordrop.records.hdf5", "rotordrop.records.tdms",
              "rotordrop.records.channels", "xml.etree.ElementTree", "fractions", "numpy.polynomial", "difflib"}
    assert unused & loaded == set()


def test_the_listing_says_what_each_sub_command_says_of_itself():
    full = cli.build_parser()   # every sub-command module imported: its own help
    own = {action.dest: action.help for action in full._subparsers._group_actions[0]._choices_actions}
    assert own == dict(summary for module, summary in cli.SUMMARIES.items() if module in cli.COMMAND_MODULES)


def test_only_the_chosen_sub_command_parses_and_the_others_are_still_choices(capsys):
    argv = ["severity", "r.toml", "--json", "o.json"]
    args = cli.build_parser(argv).parse_args(argv)
    assert (args.command, str(args.record), str(args.json_out)) == ("severity", "r.toml", "o.json")
    with pytest.raises(SystemExit) as stop:
        cli.main(["simulat", "--out", "x.toml"])
    assert stop.value.code == 2
    assert "invalid choice: 'simulat'" in capsys.readouterr().err


def test_the_sampling_cubic_is_scipys_cubic_hermite_spline():
    """simulation.cosim samples the rotor's sensors with its own cubic Hermite (scipy's
    import would cost half of a whole simulate): the same polynomial, to round-off."""
    from scipy.interpolate import CubicHermiteSpline
    from rotordrop.simulation.cosim import cubic_hermite
    rng = np.random.default_rng(4)
    times = np.cumsum(rng.uniform(1e-6, 3e-5, 400))
    values, slopes = rng.normal(0, 1e-4, times.size), rng.normal(0, 1e-1, times.size)
    samples = np.concatenate([rng.uniform(times[0], times[-1], 2000), times])   # knots too
    expected = CubicHermiteSpline(times, values, slopes)(samples)
    assert np.max(np.abs(cubic_hermite(times, values, slopes, samples) - expected)) <= 1e-12 * np.max(np.abs(values))


@pytest.mark.parametrize("words", [[], *[[c] for _, (c, _) in sorted(cli.SUMMARIES.items())],
                                   ["campaign", "diagnose"], ["campaign", "calibrate"], ["campaign", "validate"],
                                   ["model", "calibrate"], ["rig", "check"]])
def test_every_help_prints(words, capsys):
    """`--help` of the command and of every sub-command prints its usage and exits 0 (a
    help string argparse cannot format, e.g. a bare '%', fails here)."""
    with pytest.raises(SystemExit) as done:
        cli.main([*words, "--help"])
    assert done.value.code == 0
    assert "usage: rotordrop" in capsys.readouterr().out


@pytest.mark.parametrize("asked", [None, "3"])
def test_the_command_line_runs_one_blas_thread_unless_the_environment_asks(asked):
    """Set before numpy loads (OpenBLAS starting its threads was ~55 ms of a whole
    simulate, issue 33); an explicit setting is the user's."""
    import os
    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
    if asked:
        env["OPENBLAS_NUM_THREADS"] = asked
    code = "import os, sys, rotordrop.cli; print(os.environ['OPENBLAS_NUM_THREADS'], 'numpy' in sys.modules)"
    done = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True, check=True)
    assert done.stdout.split() == [asked or "1", "False"]


@pytest.mark.parametrize("asked", [None, "2"])
def test_a_process_that_starts_a_worker_pool_runs_its_own_blas_on_one_thread_unless_asked(asked):
    """A script or notebook calling ``diagnose`` (not the command line, which sets one
    thread before numpy loads) had OpenBLAS's threads spinning against its own workers for
    the two cores; the pool's start limits them (workers.pool), and leaves an explicit
    setting alone."""
    import os
    env = {k: v for k, v in os.environ.items() if k not in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")}
    if asked:
        env["OPENBLAS_NUM_THREADS"] = asked
    code = ("import numpy; from threadpoolctl import threadpool_info; "
            "from rotordrop.workers.pool import simulation_pool, shutdown_pools; "
            "before = max(i['num_threads'] for i in threadpool_info() if i['user_api'] == 'blas'); "
            "simulation_pool(2); "
            "after = max(i['num_threads'] for i in threadpool_info() if i['user_api'] == 'blas'); "
            "shutdown_pools(); print(before, after)")
    done = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True, check=True)
    before, after = (int(v) for v in done.stdout.split())
    if asked:
        assert before == after == int(asked)
    else:
        assert after == 1 and (before > 1 or (os.cpu_count() or 1) == 1)
