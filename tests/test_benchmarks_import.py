"""Every benchmark script imports: they are run by hand, not by the suite, so a name moved
in the package (0.9.0 moved ``form_lines`` to ``fitting.forms.text`` and
benchmarks/forms.py stopped importing unseen) must break a test, not the next
measurement.  One interpreter loads them all as modules (their ``main`` not run), so
the effects some register at import stay out of the suite's catalog."""
import subprocess
import sys
from pathlib import Path

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"

LOAD_ALL = """
import importlib.util, sys, traceback
OPTIONAL = {"ross"}     # ross_reference.py runs in a venv of its own (its docstring), not the project's
failed = []
for path in sys.argv[1:]:
    name = "benchmark_" + path.rsplit("/", 1)[-1][:-3]
    spec = importlib.util.spec_from_file_location(name, path)
    module = sys.modules[name] = importlib.util.module_from_spec(spec)   # dataclasses look their module up
    try:
        spec.loader.exec_module(module)
    except ModuleNotFoundError as err:
        if err.name not in OPTIONAL:
            failed.append(path + ": " + repr(err))
    except BaseException:
        failed.append(path + ": " + traceback.format_exc(limit=1).strip().splitlines()[-1])
print("\\n".join(failed))
sys.exit(1 if failed else 0)
"""


def test_every_benchmark_script_imports():
    scripts = sorted(str(p) for p in BENCHMARKS.glob("*.py"))
    assert len(scripts) >= 20
    done = subprocess.run([sys.executable, "-c", LOAD_ALL, *scripts], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr[-2000:]
