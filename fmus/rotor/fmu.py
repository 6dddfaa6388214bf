"""FMI face of the rotor (FMI 2.0 co-simulation, built with pythonfmu).

Ports are documented in docs/ports.md; the physics lives in ``model.RotorModel``.
The geometry (shaft sections with their materials, rigid disks with their offsets) is
not a parameter: it is ``resources/rotor_geometry.json``, written by ``fmus.build`` and
read here when the model is built (``fmus.rotor.geometry``).  The tunable scalars are
parameters.
"""
from fmus.fmi_face import PortedSlave
from fmus.physics_terms import bind, packed_terms, term_ports
from fmus.rotor.geometry import geometry_in
from fmus.rotor.model import STATIONS, RotorModel, RotorParameters

SCALAR_PARAMETERS = {  # name: (unit, description)
    "damping_beta": ("s", "stiffness-proportional shaft damping, C = beta K"),
    "max_element_length": ("m", "longest Timoshenko element of the mesh"),
    "flexible": ("1", "1: flexible FE rotor (rotor_flexibility); 0: rigid rotor"),
    "mode_cutoff": ("Hz", "highest free-free mode kept in the modal reduction"),
    "gravity": ("m/s2", "gravitational acceleration along -y"),
    "speed0": ("rad/s", "spin held by the drive until t_fail"),
    "t_fail": ("s", "instant the drive and AMBs let go"),
    "support_stiffness": ("N/m", "AMB stiffness used for the initial static equilibrium"),
    "unbalance": ("kg.m", "unbalance u at the load node (unbalance); 0 = off"),
    "unbalance_phase": ("rad", "unbalance phase"),
    "side_load_x": ("N", "constant side load x at the load node (side_load); 0 = off"),
    "side_load_y": ("N", "constant side load y at the load node (side_load); 0 = off"),
    "windage": ("N.m.s", "windage spin drag b_w after t_fail (windage); 0 = off"),
    "load_z": ("m", "axial position of the load (flywheel) node"),
}
STATION_Z = {"bearing_A": 0.04, "bearing_B": 0.56, "amb_A": 0.12, "amb_B": 0.48,
             "sensor_A": 0.04, "sensor_B": 0.56}
MOTION_OUTPUTS = (("x", "m", "displacement"), ("y", "m", "displacement"),
                  ("vx", "m/s", "velocity"), ("vy", "m/s", "velocity"),
                  ("ax", "m/s2", "acceleration (with the forces of the last step held)"),
                  ("ay", "m/s2", "acceleration (with the forces of the last step held)"))


class RotorFmu(PortedSlave):
    model_name = "rotordrop_rotor"
    description = ("Flexible (Timoshenko FE, modally reduced) or rigid rotor with gyroscopics, "
                   "spin-down dynamics, unbalance, side load and windage (rotordrop)")

    def setup(self):
        defaults = RotorParameters()
        for name, (unit, text) in SCALAR_PARAMETERS.items():
            self.add_parameter(name, float(getattr(defaults, name)), unit, text)
        for station, z in STATION_Z.items():
            self.add_parameter(f"{station}.z", z, "m", f"axial position of the {station} station")
        # physics plugins packed into resources/physics_plugins (fmus.build): <term>.<parameter>
        self.physics_terms = packed_terms(getattr(self, "resources", None), "rotor")
        for port, parameter in term_ports(self.physics_terms):
            self.add_parameter(port, parameter.off, parameter.unit,
                               f"physics plugin: {parameter.description or parameter.name} (off = {parameter.off:g})")
        for station in ("bearing_A", "bearing_B"):
            self.add_input(f"{station}.force_x", "N", f"force on the rotor at {station}, x, held over the step")
            self.add_input(f"{station}.force_y", "N", f"force on the rotor at {station}, y, held over the step")
            self.add_input(f"{station}.torque", "N.m", f"torque on the rotor spin from {station}, held over the step")
        for station in ("amb_A", "amb_B"):
            self.add_input(f"{station}.force_x", "N", f"force on the rotor at {station}, x, held over the step")
            self.add_input(f"{station}.force_y", "N", f"force on the rotor at {station}, y, held over the step")
        for station in STATIONS:
            for suffix, unit, what in MOTION_OUTPUTS:
                self.add_output(f"{station}.{suffix}", unit, f"rotor {what} {suffix[-1]} at the {station} node")
        for station in ("bearing_A", "bearing_B"):
            self.add_output(f"{station}.effective_mass", "kg",
                            f"apparent mass of the rotor to a force at {station} (1 / instantaneous compliance)")
        for plane in ("sensor_A", "sensor_B"):
            for axis in "xy":
                self.add_output(f"{plane}.{axis}", "m", f"true journal centre {axis} at {plane}")
            for axis in "xy":
                self.add_output(f"{plane}.v{axis}", "m/s", f"true journal centre velocity {axis} at {plane}")
        self.add_output("spin", "rad/s", "rotor spin speed Omega")
        self.add_output("spin_angle", "rad", "rotor angle phi (integral of Omega)")
        self.add_output("lateral_kinetic_energy", "J", "lateral kinetic energy of the rotor")
        self.add_output("energy", "J", "lateral kinetic + strain + gravitational energy")

    def build_model(self):
        v = self.values
        geometry = geometry_in(getattr(self, "resources", None))
        scalars = {n: v[n] for n in SCALAR_PARAMETERS}
        scalars["flexible"] = scalars["flexible"] >= 0.5
        params = RotorParameters(**scalars, sections=geometry.sections, disks=geometry.disks,
                                 bearing_z=(v["bearing_A.z"], v["bearing_B.z"]),
                                 amb_z=(v["amb_A.z"], v["amb_B.z"]),
                                 sensor_z=(v["sensor_A.z"], v["sensor_B.z"]))
        return RotorModel(params, terms=bind(self.physics_terms, v))

    def compute(self, t, h):
        model, v = self.model, self.values
        model.station_forces[:] = [v[f"{s}.force_{a}"] for s in STATIONS for a in "xy"]
        model.station_torques[:] = [v["bearing_A.torque"], v["bearing_B.torque"]]
        model.step(t, h)
        self.update_outputs(t + h)

    def update_outputs(self, t):
        model = self.model
        outputs = {}
        for station, motion in zip(STATIONS, model.station_motion(t)):
            for suffix, _, _ in MOTION_OUTPUTS:
                outputs[f"{station}.{suffix}"] = getattr(motion, suffix)
        outputs["bearing_A.effective_mass"], outputs["bearing_B.effective_mass"] = model.effective_mass[[0, 2]]
        xa, ya, xb, yb = model.sensor_positions()
        vxa, vya, vxb, vyb = model.sensor_velocities()
        outputs.update({"sensor_A.x": xa, "sensor_A.y": ya, "sensor_B.x": xb, "sensor_B.y": yb,
                        "sensor_A.vx": vxa, "sensor_A.vy": vya, "sensor_B.vx": vxb, "sensor_B.vy": vyb,
                        "spin": model.spin, "spin_angle": model.spin_angle,
                        "lateral_kinetic_energy": model.lateral_kinetic_energy(), "energy": model.energy()})
        self.write(outputs)
