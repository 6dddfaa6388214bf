"""Fixed-step Jacobi master: every FMU steps from the same exchanged values at t_n.

Error behaviour: the rotor holds the force its bearings averaged over the *previous*
step, a lag of one step, so the coupling is first order in h; it is explicit, so the
stiff contact (k_c against the journal's apparent mass) bounds the stable step.
"""
from .base import FmuStepDiscarded, MasterAlgorithm


class JacobiMaster(MasterAlgorithm):
    name = "jacobi"

    def _advance(self, h):
        system, t = self.system, self.t
        for name in system.names:
            if not system.step(name, t, h):
                raise FmuStepDiscarded(name, t, h)
        for name in system.names:
            system.exchange(name)
        for name in system.names:   # inputs at t + h set now, so feedthrough outputs are current
            system.push(name)
        self.stats.fmu_steps += len(system.names)
        return h
