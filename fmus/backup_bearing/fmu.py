"""FMI face of one backup bearing (FMI 2.0 co-simulation, built with pythonfmu).

Ports are documented in docs/ports.md.  The physics lives in ``model.BackupBearing``;
this class only maps ports to it.
"""
from fmus.backup_bearing.model import BackupBearing, BackupBearingParameters, JournalPrediction
from fmus.fmi_face import PortedSlave
from fmus.physics_terms import bind, packed_terms, term_ports

PARAMETERS = {  # name: (unit, description)
    "clearance": ("m", "radial clearance R_airgap between journal and inner-race bore"),
    "journal_radius": ("m", "rotor landing-surface radius R_j"),
    "contact_stiffness": ("N/m", "contact stiffness k_c (linear, compression only)"),
    "contact_damping": ("N.s/m", "contact damping c_c"),
    "inner_mass": ("kg", "mass m_b of inner race, balls and cage"),
    "bearing_stiffness": ("N/m", "stiffness k_b from inner race to outer race"),
    "bearing_damping": ("N.s/m", "damping c_b from inner race to outer race"),
    "mount_mass": ("kg", "mass m_mt of outer race and mount"),
    "mount_stiffness": ("N/m", "stiffness k_mt from mount to ground"),
    "mount_damping": ("N.s/m", "damping c_mt from mount to ground"),
    "inner_race_inertia": ("kg.m2", "spin inertia J_ir of the inner race"),
    "inner_race_drag_torque": ("N.m", "Coulomb drag torque T_d on the inner-race spin"),
    "inner_race_viscous_drag": ("N.m.s", "viscous drag b_ir on the inner-race spin"),
    "friction_coefficient": ("1", "Coulomb friction coefficient mu (contact_friction); 0 = off"),
    "anchor_x": ("m", "housing anchor x offset (bb_offset); 0 = on the sensor axis"),
    "anchor_y": ("m", "housing anchor y offset (bb_offset); 0 = on the sensor axis"),
    "gravity": ("m/s2", "gravitational acceleration along -y"),
    # the forms (forms.py, docs/forms.md), 0 = off
    "friction_load_c1": ("1", "form: mu + c1 (F_n / 100 N) + c2 (F_n / 100 N)^2, coefficient c1"),
    "friction_load_c2": ("1", "form: mu + c1 (F_n / 100 N) + c2 (F_n / 100 N)^2, coefficient c2"),
    "friction_slip_c1": ("1", "form: mu + c1 (|s| / 10 m/s) + c2 (|s| / 10 m/s)^2, coefficient c1"),
    "friction_slip_c2": ("1", "form: mu + c1 (|s| / 10 m/s) + c2 (|s| / 10 m/s)^2, coefficient c2"),
    "contact_form_c1": ("1", "form: F_n + k_c 1e-5 m (c1 x + c2 x^2), x = delta / 1e-5 m, coefficient c1"),
    "contact_form_c2": ("1", "form: F_n + k_c 1e-5 m (c1 x + c2 x^2), x = delta / 1e-5 m, coefficient c2"),
    "mount_form_c1": ("1", "form: mount force + k_mt c1 u per axis (a mount stiffer or softer than the rig's)"),
    "mount_form_c3": ("1", "form: mount force + 250 N c3 (u / 5e-6 m)^3 per axis (the load cell reads it)"),
    "race_drag_c1": ("1", "form: race drag + 0.005 N m (c1 v + c2 v^2) against the spin, v = |w_b| / 1000 rad/s, "
                          "coefficient c1"),
    "race_drag_c2": ("1", "form: race drag + 0.005 N m (c1 v + c2 v^2) against the spin, v = |w_b| / 1000 rad/s, "
                          "coefficient c2"),
    **{f"mount_{axis}_form_c{k}": ("1", f"form: mount_form_c{k} along {axis} only, on top of mount_form_c{k} "
                                        f"(a mount stiffer or stiffening {'horizontally' if axis == 'x' else 'vertically'})")
       for axis in "xy" for k in (1, 3)},
    **{f"contact_rate_c{k}": ("1", f"form: F_n + c_c 0.1 m/s (c1 w + c2 w |w|), w = delta' / 0.1 m/s (the penetration's "
                                   f"rate), coefficient c{k}") for k in (1, 2)},
}
JOURNAL_INPUTS = ("journal.x", "journal.y", "journal.vx", "journal.vy")
ALL_INPUTS = JOURNAL_INPUTS + ("journal.ax", "journal.ay", "journal.spin", "journal.effective_mass")


class BackupBearingFmu(PortedSlave):
    model_name = "rotordrop_backup_bearing"
    description = ("Backup (touchdown) bearing: compression-only contact with Coulomb friction, "
                   "inner race + balls + cage, outer race + mount, inner-race spin (rotordrop)")

    def setup(self):
        defaults = BackupBearingParameters()
        for name, (unit, text) in PARAMETERS.items():
            self.add_parameter(name, getattr(defaults, name), unit, text)
        self.add_parameter("relative_tolerance", 1e-4, "1", "relative tolerance of the internal stiff integrator")
        # physics plugins packed into resources/physics_plugins (fmus.build): <term>.<parameter>
        self.physics_terms = packed_terms(getattr(self, "resources", None), "backup_bearing")
        for port, parameter in term_ports(self.physics_terms):
            self.add_parameter(port, parameter.off, parameter.unit,
                               f"physics plugin: {parameter.description or parameter.name} (off = {parameter.off:g})")
        self.add_input("journal.x", "m", "journal centre x at the bearing plane, at the step start")
        self.add_input("journal.y", "m", "journal centre y at the bearing plane, at the step start")
        self.add_input("journal.vx", "m/s", "journal centre velocity x at the step start")
        self.add_input("journal.vy", "m/s", "journal centre velocity y at the step start")
        self.add_input("journal.ax", "m/s2", "journal acceleration x at the step start, for the in-step prediction (0: linear)")
        self.add_input("journal.ay", "m/s2", "journal acceleration y at the step start, for the in-step prediction (0: linear)")
        self.add_input("journal.spin", "rad/s", "rotor spin speed Omega")
        self.add_input("journal.effective_mass", "kg",
                       "rotor's apparent mass at the bearing plane; the in-step prediction then reacts to the contact force (0: off)")
        self.add_output("force.x", "N", "contact force on the journal x, mean over the last step (impulse / step)")
        self.add_output("force.y", "N", "contact force on the journal y, mean over the last step (impulse / step)")
        self.add_output("torque", "N.m", "friction torque on the rotor spin, mean over the last step")
        self.add_output("force_now.x", "N", "contact force on the journal x at the step end", ALL_INPUTS)
        self.add_output("force_now.y", "N", "contact force on the journal y at the step end", ALL_INPUTS)
        self.add_output("normal_force", "N", "contact normal force F_n at the step end", ALL_INPUTS)
        self.add_output("gap", "m", "clearance minus journal-to-race distance at the step end (negative: penetration)", ALL_INPUTS)
        self.add_output("min_gap", "m", "smallest gap over the last step")
        self.add_output("predicted.journal.x", "m", "journal x the in-step prediction reached at the step end (coupling-error estimate)")
        self.add_output("predicted.journal.y", "m", "journal y the in-step prediction reached at the step end (coupling-error estimate)")
        self.add_output("mount_force.x", "N", "load-cell force k_mt (r_m - o) + c_mt v_m, x")
        self.add_output("mount_force.y", "N", "load-cell force k_mt (r_m - o) + c_mt v_m, y")
        self.add_output("race.x", "m", "inner-race centre x")
        self.add_output("race.y", "m", "inner-race centre y")
        self.add_output("race.spin", "rad/s", "inner-race spin speed omega_b")
        self.add_output("mount.x", "m", "outer-race/mount centre x")
        self.add_output("mount.y", "m", "outer-race/mount centre y")
        self.add_output("energy", "J", "kinetic + elastic + gravitational energy of race, mount and race spin, "
                        "and the contact spring's 1/2 k_c delta^2", ALL_INPUTS[:2])

    def build_model(self):
        values = self.parameter_values()
        params = BackupBearingParameters(**{n: values[n] for n in PARAMETERS})
        return BackupBearing(params, rtol=values["relative_tolerance"], terms=bind(self.physics_terms, values))

    def _prediction(self) -> JournalPrediction:
        v = self.values
        return JournalPrediction(v["journal.x"], v["journal.y"], v["journal.vx"], v["journal.vy"],
                                 v["journal.ax"], v["journal.ay"], v["journal.spin"],
                                 v["journal.effective_mass"])

    def compute(self, t, h):
        result = self.model.step(h, self._prediction())
        self.write({"force.x": result.mean_force_x, "force.y": result.mean_force_y,
                    "torque": result.mean_torque, "min_gap": result.min_gap,
                    "predicted.journal.x": result.predicted_journal[0],
                    "predicted.journal.y": result.predicted_journal[1]})
        self._write_state_outputs()

    def update_outputs(self, t):
        contact = self._contact_now()
        self.write({"force.x": contact.force_x, "force.y": contact.force_y,
                    "torque": contact.torque, "min_gap": contact.gap,
                    "predicted.journal.x": self.values["journal.x"], "predicted.journal.y": self.values["journal.y"]})
        self._write_state_outputs()

    def _contact_now(self):
        p = self._prediction()
        return self.model.contact(self.model.state, p.x, p.y, p.vx, p.vy, p.spin)

    def live_output(self, name):
        contact = self._contact_now()
        if name == "energy":
            return self.model.energy(self.values["journal.x"], self.values["journal.y"])
        return {"force_now.x": contact.force_x, "force_now.y": contact.force_y,
                "normal_force": contact.normal_force, "gap": contact.gap}[name]

    def _write_state_outputs(self):
        state = self.model.state
        mount_fx, mount_fy = self.model.mount_force()
        self.write({"mount_force.x": mount_fx, "mount_force.y": mount_fy,
                    "race.x": state[0], "race.y": state[1], "race.spin": state[8],
                    "mount.x": state[4], "mount.y": state[5]})
