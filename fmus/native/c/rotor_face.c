/* The rotor behind the FMI face: maps ports (model_ports.h) to the physics, as
 * fmus/rotor/fmu.py (RotorFmu) does.  The structural parameters (mesh, mode cutoff,
 * stations) are those the tables were reduced for: another value is refused. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "component.h"
#include "rotor_model.h"

#define COUNT(array) (sizeof(array) / sizeof((array)[0]))
#define STRUCTURAL_TOLERANCE 1e-12   /* relative: a value written and read back as text */

struct ComponentState {
    Rotor rotor;
};

size_t component_state_size(void) { return sizeof(struct ComponentState); }

/* RotorParameters' doubles in field order, then the flexible flag */
static const unsigned PARAMETER_VRS[] = {
    VR_damping_beta, VR_gravity, VR_speed0, VR_t_fail, VR_support_stiffness, VR_unbalance, VR_unbalance_phase,
    VR_side_load_x, VR_side_load_y, VR_windage};
static const unsigned FORCE_VRS[] = {   /* station order of rotor_model.h, x then y */
    VR_bearing_A_force_x, VR_bearing_A_force_y, VR_bearing_B_force_x, VR_bearing_B_force_y,
    VR_amb_A_force_x, VR_amb_A_force_y, VR_amb_B_force_x, VR_amb_B_force_y};
static const unsigned MOTION_VRS[ROTOR_STATIONS][6] = {
    {VR_bearing_A_x, VR_bearing_A_y, VR_bearing_A_vx, VR_bearing_A_vy, VR_bearing_A_ax, VR_bearing_A_ay},
    {VR_bearing_B_x, VR_bearing_B_y, VR_bearing_B_vx, VR_bearing_B_vy, VR_bearing_B_ax, VR_bearing_B_ay},
    {VR_amb_A_x, VR_amb_A_y, VR_amb_A_vx, VR_amb_A_vy, VR_amb_A_ax, VR_amb_A_ay},
    {VR_amb_B_x, VR_amb_B_y, VR_amb_B_vx, VR_amb_B_vy, VR_amb_B_ax, VR_amb_B_ay}};
static const unsigned SENSOR_POSITION_VRS[4] = {VR_sensor_A_x, VR_sensor_A_y, VR_sensor_B_x, VR_sensor_B_y};
static const unsigned SENSOR_VELOCITY_VRS[4] = {VR_sensor_A_vx, VR_sensor_A_vy, VR_sensor_B_vx, VR_sensor_B_vy};

static int port_of(const char* name)
{
    for (int vr = 0; vr < N_VARIABLES; ++vr)
        if (strcmp(PORT_NAME[vr], name) == 0) return vr;
    return -1;
}

static int check_structure(const double* values, char* why, int why_size)
{
    for (int k = 0; k < ROTOR_N_STRUCTURAL; ++k) {
        const int vr = port_of(ROTOR_STRUCTURAL_NAME[k]);
        const double built = ROTOR_STRUCTURAL_VALUE[k];
        if (vr < 0) {
            snprintf(why, why_size, "the tables name %s, which is no port", ROTOR_STRUCTURAL_NAME[k]);
            return -1;
        }
        if (!(fabs(values[vr] - built) <= STRUCTURAL_TOLERANCE * fmax(fabs(built), 1.0))) {
            snprintf(why, why_size, "%s = %.9g, but this native rotor was reduced for %.9g: build it for this "
                     "rig (rotordrop build-fmus --native --rig)", PORT_NAME[vr], values[vr], built);
            return -1;
        }
    }
    return 0;
}

int component_build(ComponentState* state, const double* values, char* why, int why_size)
{
    double packed[COUNT(PARAMETER_VRS)];
    for (size_t k = 0; k < COUNT(PARAMETER_VRS); ++k) {
        packed[k] = values[PARAMETER_VRS[k]];
        if (!isfinite(packed[k]) && PARAMETER_VRS[k] != VR_t_fail) {
            snprintf(why, why_size, "%s = %g is not a finite number", PORT_NAME[PARAMETER_VRS[k]], packed[k]);
            return -1;
        }
    }
    if (isnan(values[VR_t_fail])) {   /* t_fail may be +inf: a drive that never lets go */
        snprintf(why, why_size, "t_fail is not a number");
        return -1;
    }
    if (check_structure(values, why, why_size) != 0) return -1;
    RotorParameters p;
    memcpy(&p, packed, sizeof packed);
    p.flexible = values[VR_flexible] >= 0.5;
    return rotor_init(&state->rotor, &p, why, why_size);
}

static void write_outputs(const Rotor* rotor, double* values, double t)
{
    StationMotion motion[ROTOR_STATIONS];
    double position[4], velocity[4];
    rotor_station_motion(rotor, t, motion);
    for (int k = 0; k < ROTOR_STATIONS; ++k) {
        const double m[6] = {motion[k].x, motion[k].y, motion[k].vx, motion[k].vy, motion[k].ax, motion[k].ay};
        for (int j = 0; j < 6; ++j) values[MOTION_VRS[k][j]] = m[j];
    }
    values[VR_bearing_A_effective_mass] = rotor_tables(rotor)->effective_mass[0];
    values[VR_bearing_B_effective_mass] = rotor_tables(rotor)->effective_mass[2];
    rotor_sensors(rotor, position, velocity);
    for (int k = 0; k < 4; ++k) {
        values[SENSOR_POSITION_VRS[k]] = position[k];
        values[SENSOR_VELOCITY_VRS[k]] = velocity[k];
    }
    values[VR_spin] = rotor->spin;
    values[VR_spin_angle] = rotor->angle;
    values[VR_lateral_kinetic_energy] = rotor_lateral_kinetic_energy(rotor);
    values[VR_energy] = rotor_energy(rotor);
}

void component_initial_outputs(const ComponentState* state, double* values, double t)
{
    write_outputs(&state->rotor, values, t);   /* the forces are zero until the first step, as in Python */
}

int component_do_step(ComponentState* state, double* values, double t, double h, char* why, int why_size)
{
    for (unsigned vr = 0; vr < N_VARIABLES; ++vr)
        if (PORT_CAUSALITY[vr] == 'i' && !isfinite(values[vr])) {
            snprintf(why, why_size, "input %s = %g is not a finite number", PORT_NAME[vr], values[vr]);
            return -1;
        }
    Rotor* rotor = &state->rotor;
    for (size_t k = 0; k < COUNT(FORCE_VRS); ++k) rotor->forces[k] = values[FORCE_VRS[k]];
    rotor->torques[0] = values[VR_bearing_A_torque];
    rotor->torques[1] = values[VR_bearing_B_torque];
    rotor_step(rotor, t, h);
    write_outputs(rotor, values, t + h);
    return 0;
}

double component_live_output(const ComponentState* state, const double* values, double time, unsigned vr)
{
    return NAN;   /* the rotor has no feedthrough output */
}

void component_statistics(const ComponentState* state, char* text, int text_size)
{
    snprintf(text, text_size, "RK4 substep %.3g s (%s rotor, %d modal coordinates)", state->rotor.substep,
             state->rotor.p.flexible ? "flexible" : "rigid", rotor_tables(&state->rotor)->n);
}
