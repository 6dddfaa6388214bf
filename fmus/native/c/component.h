/* The interface between the generic FMI 2.0 face (fmi2_face.c) and one component (the
 * bearing or the AMB).  The component's state is a plain struct of component_state_size()
 * bytes: the face saves, restores and serialises it by copying those bytes.
 *
 * values[] holds every variable by value reference (model_ports.h, generated from the
 * Python face's port table): parameters and inputs as the host set them, outputs as the
 * last step or the initialisation wrote them. */
#ifndef ROTORDROP_COMPONENT_H
#define ROTORDROP_COMPONENT_H

#include <stddef.h>

#include "model_ports.h"

typedef struct ComponentState ComponentState;

size_t component_state_size(void);
/* build the physics from the parameter values; 0, or -1 with the reason in why */
int component_build(ComponentState* state, const double* values, char* why, int why_size);
/* write the outputs for the state just built (end of initialisation) at time t (s) */
void component_initial_outputs(const ComponentState* state, double* values, double t);
/* advance from t by h (s), reading inputs and writing outputs; 0, or -1 with the reason */
int component_do_step(ComponentState* state, double* values, double t, double h, char* why, int why_size);
/* a feedthrough output for the inputs as set now, at the current time (s) */
double component_live_output(const ComponentState* state, const double* values, double time, unsigned vr);
/* a one-line summary of the work done so far (logged at fmi2Terminate), or "" */
void component_statistics(const ComponentState* state, char* text, int text_size);

#endif
