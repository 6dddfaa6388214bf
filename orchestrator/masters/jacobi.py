"""Fixed-step Jacobi master: every FMU steps from the same exchanged values at t_n.

Error behaviour: the rotor holds the force its bearings averaged over the *previous*
step, a lag of one step, so the coupling is first order in h; it is explicit, so the
stiff contact (k_c against the journal's apparent mass) bounds the stable step.

Communication points: t_n = t_0 + n h, each rounded once from exact rational
arithmetic on the step as written (``repr(h)``: 1e-05 is 1/100000), never a running
sum.  A running sum t += h drifts (3e-13 s after 45 000 steps of 1e-5 s, and 44 968 of
those points differ from the exact grid in the last bits); fixed-step tools that count
time in integers (libcosim: nanoseconds) hand the FMUs the correctly rounded grid, and
an FMU's result depends on the t and h it is given, so only the exact grid reproduces
them to the bit.  Each step is then h_n = t_{n+1} - t_n, which differs from the nominal h
in the last bits, exactly as libcosim's (tests/test_other_tools.py, docs/other_tools.md).
"""
from .base import EVENT_EPSILON, MasterAlgorithm


class JacobiMaster(MasterAlgorithm):
    name = "jacobi"

    def __init__(self, system, t_end, step_size=1e-5, probes=None, output_interval=None):
        super().__init__(system, t_end, step_size=step_size, probes=probes, output_interval=output_interval)
        from fractions import Fraction   # here: only a Jacobi run needs it, and it costs ~2 ms at start-up
        self._step_exact = Fraction(repr(self.step_size))
        self._anchor, self._steps_from_anchor = Fraction(repr(self.t)), 0

    def _grid_point(self, n: int) -> float:
        return float(self._anchor + n * self._step_exact)

    def _advance(self, h):
        system, t = self.system, self.t
        grid_end = self._grid_point(self._steps_from_anchor + 1)
        if abs(t + h - grid_end) <= EVENT_EPSILON:
            # a full step (clipping to an event or the end time on the grid changes h by
            # round-off only): the step is the difference of two grid points, exact
            # (Sterbenz), so t + h lands on the grid; libcosim passes the same difference
            fmu_h = taken = grid_end - t
            self._steps_from_anchor += 1
        else:
            # a step cut short by an event or end time off the grid: the grid restarts there
            from fractions import Fraction   # here: as in __init__
            fmu_h = taken = h
            self._anchor, self._steps_from_anchor = Fraction(t + h), 0
        self._pending = []
        for name in system.names:
            self._step_component(name, t, fmu_h)
        for name in system.names:
            system.exchange(name)
        for name in system.names:   # inputs at t + h set now, so feedthrough outputs are current
            system.push(name)
        self.stats.fmu_steps += len(system.names)
        return taken
