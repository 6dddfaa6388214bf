"""The predicted value between the predicted speeds (``rotordrop predict --report``,
docs/predictions.md): one noise-free co-simulation of the model per speed of a dense
grid, the same run as a prediction's "value" run (``plan``, ``fitting.simulation_job``).

Only the value: a band at a speed needs that speed's own input, numerical and
predictability runs (2P + 8 simulations, where the value is one), so the page draws
bands only at the speeds a full prediction was made at, and never interpolates one
between them.  The value line itself is drawn through simulated points only."""
from __future__ import annotations

import numpy as np

from ..analysis.severity import DEFAULT_WINDOW
from ..fitting.simulation_job import IndicatorJob, SimulationJob
from ..model_file import ModelSpec
from ..rig import Scenario
from .indicators import indicator_values
from .plan import Run
from .run import run_all
from .settings import apply_settings

DENSE_POINTS = 16      # speeds between the lowest and the highest predicted one (1 simulation each)
SUMMARY_PREFIXES = ("D_val_a.", "V_val_a.", "impact_velocity_max", "impulse_max", "kinetic_energy_max",
                    "F_peak_max")   # the curves of the page (no per-window indicators)


def dense_speeds(computed: list[float], count: int = DENSE_POINTS) -> list[float]:
    """``count`` evenly spaced speeds strictly between the lowest and the highest of
    ``computed`` (none of them one already computed); none with fewer than two."""
    computed = sorted(set(float(s) for s in computed))
    if count < 1 or len(computed) < 2:
        return []
    grid = np.linspace(computed[0], computed[-1], count + 2)[1:-1]
    span = computed[-1] - computed[0]
    return [float(s) for s in grid if min(abs(s - c) for c in computed) > 1e-6 * span]


def value_curve(model: ModelSpec, scenario: Scenario, speeds: list[float], settings: dict | None = None,
                workers=None, window: float = DEFAULT_WINDOW, progress: bool = False) -> dict:
    """The model's value (``settings`` applied, as ``predict_many`` does) at each of
    ``speeds`` with ``scenario``'s t_fail and t_end: {"speeds", "indicators": {name:
    [value per speed]}, "simulations", "about"}; the page's summary indicators only."""
    base = apply_settings(model, dict(settings or {}))
    runs = [Run("value", IndicatorJob(SimulationJob(base, Scenario(speed, scenario.t_fail, scenario.t_end)),
                                      window)) for speed in speeds]
    outcomes = run_all([runs], workers, progress, label="dense curve")[0]
    values = [indicator_values(severity) for _, severity, _ in outcomes]
    names = sorted({n for v in values for n in v if n.startswith(SUMMARY_PREFIXES)})
    return {"speeds": [float(s) for s in speeds],
            "indicators": {name: [v.get(name) for v in values] for name in names},   # None: not in that run
            "simulations": len(runs),
            "about": "the model's value at each speed (one noise-free simulation each, as a prediction's "
                     "value run); no band: bands only where a full prediction was made"}
