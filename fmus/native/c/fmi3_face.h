/* What the two halves of the FMI 3.0 face (fmi3_face.c: life cycle, values, stepping;
 * fmi3_state.c: FMU state and the functions a co-simulation FMU of Float64 variables
 * refuses) share: the instance (the face's state beside the component's is
 * face_common.h's, as for FMI 2.0). */
#ifndef ROTORDROP_FMI3_FACE_H
#define ROTORDROP_FMI3_FACE_H

#include <stdint.h>

#include "face_common.h"
#include "fmi3Functions.h"
#include "model_events.h"

typedef enum { MODE_INSTANTIATED, MODE_INITIALIZATION, MODE_EVENT, MODE_STEPPING, MODE_TERMINATED } Mode;

typedef struct {
    char name[MESSAGE_SIZE];
    fmi3LogMessageCallback logger;
    fmi3IntermediateUpdateCallback intermediate_update;
    fmi3InstanceEnvironment environment;
    int logging_on, event_mode_used, early_return_allowed;
    Mode mode;
    FaceState face;
    ComponentState* component;
    ComponentState* step_start;   /* scratch: the component at the start of a located step */
    double step_start_values[N_VARIABLES];
} Instance;

void fmi3_face_log(const Instance* instance, fmi3Status status, const char* format, ...);
#define FAIL(instance, status, ...) (fmi3_face_log((instance), (status), __VA_ARGS__), (status))

#endif
