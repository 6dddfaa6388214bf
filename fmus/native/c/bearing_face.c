/* The backup bearing behind the FMI face: maps ports (model_ports.h) to the physics, as
 * fmus/backup_bearing/fmu.py (BackupBearingFmu) does. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "bearing_model.h"
#include "component.h"

struct ComponentState {
    Bearing bearing;
    Ros2Stats stats;   /* internal steps taken to reach this state */
};

size_t component_state_size(void) { return sizeof(struct ComponentState); }

/* the parameters in BearingParameters' field order (a struct of doubles only) */
static const unsigned PARAMETER_VRS[] = {
    VR_clearance, VR_journal_radius, VR_contact_stiffness, VR_contact_damping, VR_inner_mass,
    VR_bearing_stiffness, VR_bearing_damping, VR_mount_mass, VR_mount_stiffness, VR_mount_damping,
    VR_inner_race_inertia, VR_inner_race_drag_torque, VR_inner_race_viscous_drag, VR_friction_coefficient,
    VR_anchor_x, VR_anchor_y, VR_gravity, VR_friction_load_c1, VR_friction_load_c2, VR_friction_slip_c1,
    VR_friction_slip_c2, VR_contact_form_c1, VR_contact_form_c2, VR_mount_form_c1, VR_mount_form_c3, VR_race_drag_c1, VR_race_drag_c2,
    VR_mount_x_form_c1, VR_mount_x_form_c3, VR_mount_y_form_c1, VR_mount_y_form_c3, VR_contact_rate_c1,
    VR_contact_rate_c2};
/* the physical ranges (a zero mass, a negative stiffness ...) are the face's, from
 * fmus/parameter_ranges.py (face_check_ranges), checked before the build */
#define COUNT(array) (sizeof(array) / sizeof((array)[0]))
typedef char parameters_are_all_listed[sizeof(BearingParameters) == COUNT(PARAMETER_VRS) * sizeof(double) ? 1 : -1];

static int check_parameters(const double* values, char* why, int why_size)
{
    for (size_t k = 0; k < COUNT(PARAMETER_VRS); ++k)
        if (!isfinite(values[PARAMETER_VRS[k]])) {
            snprintf(why, why_size, "%s = %g is not a finite number", PORT_NAME[PARAMETER_VRS[k]],
                     values[PARAMETER_VRS[k]]);
            return -1;
        }
    return 0;
}

int component_build(ComponentState* state, const double* values, char* why, int why_size)
{
    double packed[COUNT(PARAMETER_VRS)];
    BearingParameters p;
    if (check_parameters(values, why, why_size) != 0) return -1;
    for (size_t k = 0; k < COUNT(PARAMETER_VRS); ++k) packed[k] = values[PARAMETER_VRS[k]];
    memcpy(&p, packed, sizeof p);
    bearing_init(&state->bearing, &p, values[VR_relative_tolerance]);
    state->stats.steps = state->stats.rejected = 0;
    return 0;
}

static JournalPrediction prediction_of(const double* values)
{
    const JournalPrediction prediction = {values[VR_journal_x], values[VR_journal_y], values[VR_journal_vx],
                                          values[VR_journal_vy], values[VR_journal_ax], values[VR_journal_ay],
                                          values[VR_journal_spin], values[VR_journal_effective_mass]};
    return prediction;
}

static Contact contact_now(const ComponentState* state, const double* values)
{
    const JournalPrediction j = prediction_of(values);
    return bearing_contact(&state->bearing.p, state->bearing.state, j.x, j.y, j.vx, j.vy, j.spin);
}

static void write_state_outputs(const ComponentState* state, double* values)
{
    const double* s = state->bearing.state;
    bearing_mount_force(&state->bearing, &values[VR_mount_force_x], &values[VR_mount_force_y]);
    values[VR_race_x] = s[XB];
    values[VR_race_y] = s[YB];
    values[VR_race_spin] = s[WB];
    values[VR_mount_x] = s[XM];
    values[VR_mount_y] = s[YM];
}

void component_initial_outputs(const ComponentState* state, double* values, double t)
{
    const Contact c = contact_now(state, values);
    values[VR_force_x] = c.force_x;
    values[VR_force_y] = c.force_y;
    values[VR_torque] = c.torque;
    values[VR_min_gap] = c.gap;
    values[VR_predicted_journal_x] = values[VR_journal_x];
    values[VR_predicted_journal_y] = values[VR_journal_y];
    write_state_outputs(state, values);
}

/* a NaN or infinite input would only surface as a step-size underflow: name it instead */
static int check_inputs(const double* values, char* why, int why_size)
{
    for (unsigned vr = 0; vr < N_VARIABLES; ++vr)
        if (PORT_CAUSALITY[vr] == 'i' && !isfinite(values[vr]) && vr != VR_journal_effective_mass) {
            snprintf(why, why_size, "input %s = %g is not a finite number", PORT_NAME[vr], values[vr]);
            return -1;
        }
    if (isnan(values[VR_journal_effective_mass])) {   /* inf is allowed: a rotor that does not yield */
        snprintf(why, why_size, "input journal.effective_mass is not a number");
        return -1;
    }
    return 0;
}

int component_do_step(ComponentState* state, double* values, double t, double h, char* why, int why_size)
{
    if (check_inputs(values, why, why_size) != 0) return -1;
    const JournalPrediction prediction = prediction_of(values);
    BearingStepResult result;
    if (bearing_step(&state->bearing, h, &prediction, &result, &state->stats, why, why_size) != 0) return -1;
    values[VR_force_x] = result.mean_force_x;
    values[VR_force_y] = result.mean_force_y;
    values[VR_torque] = result.mean_torque;
    values[VR_min_gap] = result.min_gap;
    values[VR_predicted_journal_x] = result.predicted_x;
    values[VR_predicted_journal_y] = result.predicted_y;
    write_state_outputs(state, values);
    return 0;
}

double component_live_output(const ComponentState* state, const double* values, double time, unsigned vr)
{
    if (vr == VR_energy) return bearing_energy(&state->bearing, 1, values[VR_journal_x], values[VR_journal_y]);
    const Contact c = contact_now(state, values);
    switch (vr) {
    case VR_force_now_x: return c.force_x;
    case VR_force_now_y: return c.force_y;
    case VR_normal_force: return c.normal_force;
    case VR_gap: return c.gap;
    default: return NAN;   /* not a feedthrough output (the port table says which are) */
    }
}

void component_statistics(const ComponentState* state, char* text, int text_size)
{
    snprintf(text, text_size, "integrator: %lld internal steps accepted, %lld rejected", state->stats.steps,
             state->stats.rejected);
}
