"""The adaptive master's step control in one place: the constants of its step-size
controller (``STEP_CONSTANTS``), its growth factor, and the options a run sets
(``StepControl``).

Both implementations of the adaptive master read the constants from here: the Python
``AdaptiveMaster`` directly, the compiled loop (orchestrator/native_master/master_loop.c)
through the C header generated from this table when the loop is built
(orchestrator/native_master/layout.py), so the two cannot drift apart.  A constant is
written into C as ``repr(value)``, which parses back to the same double, so both loops
compute the same steps to the bit.
"""
from __future__ import annotations

from dataclasses import dataclass, field, fields, replace

DEFAULT_TOLERANCE = 1e-7   # m, allowed prediction defect per step (docs/masters.md)


def _constant(value: float, why: str):
    return field(default=value, metadata={"why": why})


@dataclass(frozen=True)
class StepConstants:
    """The step-size controller's constants; ``metadata["why"]`` of each field says what
    it is (and becomes its comment in the generated C header)."""
    safety: float = _constant(0.9, "the next step is this fraction of the one the defect law predicts at the tolerance")
    max_growth: float = _constant(2.0, "largest factor a step grows by (also after a zero defect)")
    min_shrink: float = _constant(0.2, "smallest factor a step shrinks by, after a rejection too")
    defect_order: float = _constant(3.0, "the coupling defect of the quadratic prediction falls as h^3 (docs/masters.md)")
    onset_aim: float = _constant(0.999, "a retried step aims this fraction of the way to the interpolated contact "
                                        "onset: a little short, so it lands before it")

    def c_macros(self) -> list[tuple[str, float, str]]:
        """(C macro name, value, why) of every constant: ``safety`` is ``STEP_SAFETY``."""
        return [(f"STEP_{f.name.upper()}", getattr(self, f.name), f.metadata["why"]) for f in fields(self)]


STEP_CONSTANTS = StepConstants()


def growth_factor(error: float) -> float:
    """The factor the next step (or a rejected step's retry) is scaled by, for an error
    (the prediction defect over the tolerance; <= 1 accepted)."""
    c = STEP_CONSTANTS
    if error <= 0.0:
        return c.max_growth
    return min(c.max_growth, max(c.min_shrink, c.safety * error ** (-1.0 / c.defect_order)))


@dataclass(frozen=True)
class StepControl:
    """The options of an adaptive run (keyword options of ``run_system`` and the drop's
    ``simulate``: ``tolerance=``, ``max_step=``, ...)."""
    tolerance: float = DEFAULT_TOLERANCE   # m, allowed prediction defect per step
    onset_tolerance: float = 2e-8          # m, allowed penetration at a contact onset
    min_step: float = 1e-8                 # s, a smaller step is an error (StepSizeTooSmall)
    max_step: float = 1e-3                 # s
    max_rejections: int = 60               # rejections of one step in a row, then an error
    early_return: bool = True              # let an FMI 3.0 FMU end a step early at an event inside it

    @classmethod
    def of(cls, control: StepControl | None = None, **options) -> StepControl:
        """``control`` (default the defaults) with ``options`` replaced; a TypeError
        names an option that is none."""
        unknown = sorted(set(options) - {f.name for f in fields(cls)})
        if unknown:
            raise TypeError(f"the adaptive master has no option {', '.join(map(repr, unknown))}; its options: "
                            f"step_size, probes, order, output_interval, {', '.join(f.name for f in fields(cls))}")
        return replace(control or cls(), **options)
