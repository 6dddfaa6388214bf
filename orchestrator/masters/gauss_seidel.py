"""Fixed-step Gauss-Seidel master: the force providers (bearings, AMBs) step first from
the rotor's state at t_n, with their in-step prediction of its motion; the rotor then
steps holding the mean forces of *this* step, so the impulse it receives is the one
the bearings computed.

Error behaviour: second order in h where the bearing's prediction of the journal is
good (free flight, AMB levitation); during impacts the local error is the prediction
defect times k_c h^2/m_eff, and the global error falls roughly as h^2 (measured in the
benchmark table).
"""
from .base import MasterAlgorithm


def default_order(system) -> list[str]:
    """Components that only receive state (the force providers) first, the rotor last:
    taken from the system's annotation when it gives one."""
    order = system.description.annotations.get("gauss_seidel_order")
    if order:
        return list(order)
    providers = [n for n in system.names if n != "rotor"]
    return providers + [n for n in system.names if n == "rotor"]


class GaussSeidelMaster(MasterAlgorithm):
    name = "gauss-seidel"

    def __init__(self, system, t_end, step_size=1e-5, probes=None, order=None, output_interval=None):
        super().__init__(system, t_end, step_size, probes, output_interval)
        self.order = list(order) if order else default_order(system)

    def _advance(self, h):
        self._step_all(self.order, self.t, h)
        for name in self.order:
            self.system.push(name)
        return h
