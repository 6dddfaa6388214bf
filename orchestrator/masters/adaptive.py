"""Variable-step master with error estimation, step rejection and rollback.

Each step is a Gauss-Seidel step (force providers first, then the rotor).  Its error is
estimated from the *coupling defect*: every FMU that predicts its inputs inside a step
reports where its prediction ended (outputs ``predicted.<input>``), and the master
compares that with the value the connected FMU actually reached.  In free flight and
levitation the journal moves as predicted and the defect is ~0, so steps grow to
``max_step``; at impacts the defect grows and steps shrink.  A step whose defect
exceeds the tolerance, or in which a contact indicator (an output named ``gap``) goes
from open to penetrated by more than ``onset_tolerance``, is rejected: every FMU is
rolled back with fmi2SetFMUstate and the step retried, smaller — for a contact onset,
sized to land on the onset itself, so no step ever steps over one.

Early return (FMI 3.0): an FMU that can end a step early at an event inside it (a
contact onset) is allowed to, unless ``early_return=False``.  The step then ends at that
instant for every FMU: the ones after it in the order step only that far; the ones
before it, which went past it, are taken again (from the step's saved state) to the
instant.  No FMU steps over the event, and no rollback of the whole system is needed to
land on it.  The statistics count ``early_returns``.

Error behaviour: the local coupling error is the defect times k_c h^2/m_eff, and the
defect of the quadratic, effective-mass-corrected prediction falls as h^3; the step
controller keeps the defect at ``tolerance``, so the global error scales with it
(see docs/masters.md for the measured table).
"""
from __future__ import annotations


import numpy as np

from ..coupling import CONTACT_INDICATOR
from .gauss_seidel import GaussSeidelMaster
from .step_control import DEFAULT_TOLERANCE, STEP_CONSTANTS, StepControl, growth_factor  # noqa: F401 (DEFAULT_TOLERANCE: its old home)


class StepSizeTooSmall(RuntimeError):
    pass


class AdaptiveMaster(GaussSeidelMaster):
    """``control`` (a ``StepControl``) holds the step control's options; any of them may
    also be given by name (``tolerance=1e-8``), replacing control's."""
    name = "adaptive"

    def __init__(self, system, t_end, step_size=1e-4, probes=None, order=None, output_interval=None,
                 control: StepControl | None = None, **control_options):
        control = StepControl.of(control, **control_options)
        super().__init__(system, t_end, step_size, probes, order, output_interval)
        self.control = control
        self._predictions = system.prediction_pairs()
        self._gaps = system.outputs_named(CONTACT_INDICATOR)
        self.step_size = min(step_size, control.max_step)
        self._returning_early = [n for n in self.order if control.early_return and n not in self._pieced
                                 and system.instances[n].can_return_early]
        for name in self._returning_early:
            system.instances[name].accept_early_return = True

    def _gap_values(self) -> np.ndarray:
        return np.array([self.system.read(n, g)[0] for n, g in self._gaps])

    def _defect(self) -> float:
        worst = 0.0
        for name, group, index in self._predictions:
            predicted = self.system.read(name, group)
            actual = self.system.inputs(name)[index]
            worst = max(worst, float(np.max(np.abs(predicted - actual))))
        return worst

    def _advance(self, h):
        system, t, control = self.system, self.t, self.control
        gaps_before = self._gap_values()
        saved = system.save()
        try:
            for _ in range(control.max_rejections):
                if self._returning_early:
                    h = self._sweep(t, h, saved)
                else:
                    self._step_all(self.order, t, h)
                for name in self.order:
                    system.push(name)
                onset_step = self._onset_step(gaps_before, h)
                defect = self._defect()
                error = defect / control.tolerance
                if onset_step is None and error <= 1.0:
                    self.step_size = min(control.max_step, h * growth_factor(error))
                    return h
                self.stats.rejected += 1
                if onset_step is not None:
                    self.stats.rejected_at_onset += 1
                system.restore(saved, t)
                if onset_step is not None:
                    h_retry = onset_step
                else:
                    h_retry = h * max(STEP_CONSTANTS.min_shrink, growth_factor(error))
                if h_retry < control.min_step:
                    raise StepSizeTooSmall(f"adaptive master: step {h_retry:.3g} s below {control.min_step:.1g} s "
                                           f"at t = {t:.9g} s")
                h = h_retry
            raise StepSizeTooSmall(f"adaptive master: {control.max_rejections} rejections in a row at t = {t:.9g} s")
        finally:
            system.free(saved)

    def _sweep(self, t, h, saved) -> float:
        """The Gauss-Seidel step of _step_all, ended where an FMU returned early; the
        step's size."""
        self._pending = []
        first = 0
        while True:
            ended = self._step_from(first, t, h)
            if ended is None:
                return h
            index, h = ended
            self.stats.early_returns += 1
            if index == 0:   # nothing went past the instant: the others step to it
                first = 1
            else:            # the ones before it did: take the step again, to the instant
                self.system.restore(saved, t)
                self._pending, first = [], 0

    def _step_from(self, first, t, h):
        """Step the components of the order from index ``first``; (index, step to the
        instant) of the first that returned early, or None."""
        system = self.system
        for index in range(first, len(self.order)):
            name = self.order[index]
            system.push(name)
            self._step_component(name, t, h)
            system.exchange(name)
            self.stats.fmu_steps += 1
            instance = system.instances[name]
            if instance.returned_early and instance.time < t + h:
                return index, instance.time - t
        return None

    def _onset_step(self, gaps_before, h):
        """A shorter step that lands on a contact onset inside this one, or None."""
        if not self._gaps:
            return None
        gaps_after = self._gap_values()
        opening = (gaps_before > 0.0) & (gaps_after < -self.control.onset_tolerance)
        if not np.any(opening):
            return None
        # linear interpolation of the gap; aim a little short, never at zero length
        fractions = gaps_before[opening] / (gaps_before[opening] - gaps_after[opening])
        return max(self.control.min_step, h * float(np.min(fractions)) * STEP_CONSTANTS.onset_aim)
