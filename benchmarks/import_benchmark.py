"""Time to import a DAQ file into a drop record, per format, on the whole of D01 (0.45 s
at 20 kHz, 9000 samples, 6 to 10 channels) repeated ``--repeat`` times end to end (so
``--repeat 10`` is 90 000 samples), written as tests/helpers/import_examples writes its
20 ms examples.  Run on purpose:

    python benchmarks/import_benchmark.py [--repeat 10]
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from rotordrop.records import import_record, read_record

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))   # the example writers of the tests
from tests.helpers.import_examples import D01, WRITERS  # noqa: E402


def long_drop(repeat: int):
    record = read_record(D01)
    columns = record.columns()
    n = record.n_samples
    out = {name: np.tile(values, repeat) for name, values in columns.items()}
    out["t"] = np.arange(n * repeat) / record.rate
    return out, record.t_fail


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=1)
    args = parser.parse_args()
    columns, t_fail = long_drop(args.repeat)
    print(f"{columns['t'].size} samples")
    with tempfile.TemporaryDirectory() as folder:
        for kind, write in WRITERS.items():
            data, column_map = write(Path(folder), columns, t_fail)
            started = time.perf_counter()
            record = import_record(data, column_map)
            elapsed = time.perf_counter() - started
            print(f"{kind:5s} {data.stat().st_size / 1e6:7.2f} MB  {elapsed * 1e3:8.1f} ms  "
                  f"({record.n_samples} samples, {len(record.columns())} columns)")


if __name__ == "__main__":
    main()
