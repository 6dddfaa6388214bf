"""FMI face of one active magnetic bearing (FMI 2.0 co-simulation, built with pythonfmu).
Ports are documented in docs/ports.md; the physics lives in ``model.Amb``."""
from fmus.amb.model import Amb, AmbParameters, RotorMotion
from fmus.fmi_face import PortedSlave

PARAMETERS = {
    "stiffness": ("N/m", "AMB stiffness k_amb per axis (active before t_fail)"),
    "damping": ("N.s/m", "AMB damping c_amb per axis (active before t_fail)"),
    "lift_x": ("N", "static lift F_lift x (share of the rotor weight)"),
    "lift_y": ("N", "static lift F_lift y (share of the rotor weight)"),
    "t_fail": ("s", "AMB failure instant"),
    "decay_time": ("s", "decay time tau of the force after failure (amb_decay); 0 = instant loss"),
    "negative_stiffness": ("N/m", "residual negative stiffness k_neg after failure (amb_negative_stiffness); 0 = off"),
    # the residual form (model.py, docs/forms.md), 0 = off
    "residual_c1": ("1", "form: F += (1 - tau)^2 (c1 + c2 tau) (F_lift - k u - c u') after t_fail, "
                         "tau = (t - t_fail) / 0.02 s < 1, coefficient c1"),
    "residual_c2": ("1", "form: F += (1 - tau)^2 (c1 + c2 tau) (F_lift - k u - c u') after t_fail, "
                         "tau = (t - t_fail) / 0.02 s < 1, coefficient c2"),
}
ROTOR_INPUTS = ("rotor.x", "rotor.y", "rotor.vx", "rotor.vy", "rotor.ax", "rotor.ay")


class AmbFmu(PortedSlave):
    model_name = "rotordrop_amb"
    description = "Active magnetic bearing: spring-damper with static lift, failing at t_fail (rotordrop)"

    def setup(self):
        defaults = AmbParameters()
        for name, (unit, text) in PARAMETERS.items():
            self.add_parameter(name, getattr(defaults, name), unit, text)
        for axis in "xy":
            self.add_input(f"rotor.{axis}", "m", f"rotor displacement {axis} at the AMB node, at the step start")
        for axis in "xy":
            self.add_input(f"rotor.v{axis}", "m/s", f"rotor velocity {axis} at the AMB node, at the step start")
        for axis in "xy":
            self.add_input(f"rotor.a{axis}", "m/s2", f"rotor acceleration {axis} at the AMB node, for the in-step prediction (0: linear)")
        self.add_output("force.x", "N", "AMB force on the rotor x, mean over the last step")
        self.add_output("force.y", "N", "AMB force on the rotor y, mean over the last step")
        self.add_output("force_now.x", "N", "AMB force on the rotor x at the current time", ROTOR_INPUTS[:4])
        self.add_output("force_now.y", "N", "AMB force on the rotor y at the current time", ROTOR_INPUTS[:4])
        self.add_output("predicted.rotor.x", "m", "rotor x the in-step prediction reached at the step end (coupling-error estimate)")
        self.add_output("predicted.rotor.y", "m", "rotor y the in-step prediction reached at the step end (coupling-error estimate)")
        self.add_output("next_event_time", "s", "next instant where the force law jumps (t_fail), 1e300 if none")

    def build_model(self):
        return Amb(AmbParameters(**{n: v for n, v in self.parameter_values().items() if n in PARAMETERS}))

    def _motion(self) -> RotorMotion:
        return RotorMotion(*self.read(*ROTOR_INPUTS))

    def compute(self, t, h):
        motion = self._motion()
        mean_x, mean_y = self.model.mean_force(t, h, motion)
        self.write({"force.x": mean_x, "force.y": mean_y,
                    "predicted.rotor.x": motion.position_at(h)[0], "predicted.rotor.y": motion.position_at(h)[1],
                    "next_event_time": self._event_after(t + h)})

    def update_outputs(self, t):
        self.write({"force.x": self.live_output("force_now.x"), "force.y": self.live_output("force_now.y"),
                    "predicted.rotor.x": self.values["rotor.x"], "predicted.rotor.y": self.values["rotor.y"],
                    "next_event_time": self._event_after(t)})

    def live_output(self, name):
        m = self._motion()
        fx, fy = self.model.force(self.time, m.x, m.y, m.vx, m.vy)
        return fx if name == "force_now.x" else fy

    def _event_after(self, t):
        event = self.model.next_event_time(t)
        return event if event != float("inf") else 1e300
