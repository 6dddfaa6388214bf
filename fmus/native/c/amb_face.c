/* The AMB behind the FMI face: maps ports (model_ports.h) to the physics, as
 * fmus/amb/fmu.py (AmbFmu) does. */
#include <math.h>
#include <stdio.h>

#include "amb_model.h"
#include "component.h"

#define NO_EVENT 1e300   /* s, next_event_time when none is coming */

struct ComponentState {
    AmbParameters p;
};

size_t component_state_size(void) { return sizeof(struct ComponentState); }

int component_build(ComponentState* state, const double* values, char* why, int why_size)
{
    /* t_fail may be +inf (an AMB that never fails); nothing may be NaN */
    const unsigned finite[] = {VR_stiffness, VR_damping, VR_lift_x, VR_lift_y, VR_decay_time, VR_negative_stiffness,
                               VR_residual_c1, VR_residual_c2};
    for (size_t k = 0; k < sizeof finite / sizeof finite[0]; ++k)
        if (!isfinite(values[finite[k]])) {
            snprintf(why, why_size, "%s = %g is not a finite number", PORT_NAME[finite[k]], values[finite[k]]);
            return -1;
        }
    if (isnan(values[VR_t_fail])) {
        snprintf(why, why_size, "t_fail is not a number");
        return -1;
    }
    const AmbParameters p = {values[VR_stiffness], values[VR_damping], values[VR_lift_x], values[VR_lift_y],
                             values[VR_t_fail], values[VR_decay_time], values[VR_negative_stiffness],
                             values[VR_residual_c1], values[VR_residual_c2]};
    state->p = p;
    return 0;
}

static RotorMotion motion_of(const double* values)
{
    const RotorMotion m = {values[VR_rotor_x], values[VR_rotor_y], values[VR_rotor_vx], values[VR_rotor_vy],
                           values[VR_rotor_ax], values[VR_rotor_ay]};
    return m;
}

static double event_after(const ComponentState* state, double t)
{
    const double event = amb_next_event_time(&state->p, t);
    return isinf(event) ? NO_EVENT : event;
}

void component_initial_outputs(const ComponentState* state, double* values, double t)
{
    values[VR_force_x] = component_live_output(state, values, t, VR_force_now_x);
    values[VR_force_y] = component_live_output(state, values, t, VR_force_now_y);
    values[VR_predicted_rotor_x] = values[VR_rotor_x];
    values[VR_predicted_rotor_y] = values[VR_rotor_y];
    values[VR_next_event_time] = event_after(state, t);
}

int component_do_step(ComponentState* state, double* values, double t, double h, char* why, int why_size)
{
    for (unsigned vr = 0; vr < N_VARIABLES; ++vr)
        if (PORT_CAUSALITY[vr] == 'i' && !isfinite(values[vr])) {
            snprintf(why, why_size, "input %s = %g is not a finite number", PORT_NAME[vr], values[vr]);
            return -1;
        }
    const RotorMotion m = motion_of(values);
    amb_mean_force(&state->p, t, h, &m, &values[VR_force_x], &values[VR_force_y]);
    motion_position_at(&m, h, &values[VR_predicted_rotor_x], &values[VR_predicted_rotor_y]);
    values[VR_next_event_time] = event_after(state, t + h);
    return 0;
}

double component_live_output(const ComponentState* state, const double* values, double time, unsigned vr)
{
    const RotorMotion m = motion_of(values);
    double fx, fy;
    amb_force(&state->p, time, m.x, m.y, m.vx, m.vy, &fx, &fy);
    return vr == VR_force_now_x ? fx : fy;
}

void component_statistics(const ComponentState* state, char* text, int text_size) { text[0] = '\0'; }
