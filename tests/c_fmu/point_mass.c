/* A test FMU (FMI 2.0 co-simulation, C): a point mass in a plane under gravity and two
 * input forces, that can be told to fail.  Used to run the compiled master loop on a
 * system that is not a rotor (tests/test_compiled_master.py).
 *
 * Over a step the forces are held, so the motion is exact for constant acceleration.
 * From t_fault on (a step ending after it), mode 1 returns fmi2Error, mode 2 outputs a
 * NaN position, mode 3 discards the step; mode 0 is healthy.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

enum { MASS, GRAVITY, MODE, T_FAULT, FAX, FAY, FBX, FBY, X, Y, VX, VY, AX, AY, EFFECTIVE_MASS, N_VARIABLES };

typedef struct {
    double values[N_VARIABLES];
    fmi2CallbackFunctions callbacks;
    char name[64];
} Mass;

static void accelerations(Mass *m) {
    double *v = m->values;
    v[AX] = (v[FAX] + v[FBX]) / v[MASS];
    v[AY] = (v[FAY] + v[FBY]) / v[MASS] - v[GRAVITY];
    v[EFFECTIVE_MASS] = v[MASS];
}

static fmi2Status say(Mass *m, fmi2Status status, const char *message) {
    if (m->callbacks.logger) m->callbacks.logger(m->callbacks.componentEnvironment, m->name, status, "test", message);
    return status;
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String categories[]) { return fmi2OK; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String location,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible, fmi2Boolean logging) {
    Mass *m = calloc(1, sizeof(Mass));
    if (!m) return NULL;
    m->callbacks = *functions;
    strncpy(m->name, name, sizeof m->name - 1);
    m->values[MASS] = 1.0;
    m->values[GRAVITY] = 9.81;
    m->values[T_FAULT] = 1.0;
    return m;
}

void fmi2FreeInstance(fmi2Component c) { free(c); }
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolerance_defined, fmi2Real tolerance, fmi2Real start,
                               fmi2Boolean stop_defined, fmi2Real stop) { return fmi2OK; }
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { accelerations(c); return fmi2OK; }
fmi2Status fmi2Terminate(fmi2Component c) { return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) { return fmi2Error; }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real value[]) {
    Mass *m = c;
    accelerations(m);
    for (size_t k = 0; k < n; k++) {
        if (vr[k] >= N_VARIABLES) return say(m, fmi2Error, "no such variable");
        value[k] = m->values[vr[k]];
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real value[]) {
    Mass *m = c;
    for (size_t k = 0; k < n; k++) {
        if (vr[k] >= N_VARIABLES) return say(m, fmi2Error, "no such variable");
        m->values[vr[k]] = value[k];
    }
    return fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_set_prior_state) {
    Mass *m = c;
    double *v = m->values;
    int failing = t + h > v[T_FAULT];
    if (failing && v[MODE] == 1.0) return say(m, fmi2Error, "injected error");
    if (failing && v[MODE] == 3.0) return say(m, fmi2Discard, "injected discard");
    accelerations(m);
    v[X] += v[VX] * h + 0.5 * v[AX] * h * h;
    v[Y] += v[VY] * h + 0.5 * v[AY] * h * h;
    v[VX] += v[AX] * h;
    v[VY] += v[AY] * h;
    if (failing && v[MODE] == 2.0) v[X] = NAN;
    return fmi2OK;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state) {
    if (!*state) *state = malloc(sizeof(Mass));
    if (!*state) return fmi2Error;
    memcpy(*state, c, sizeof(Mass));
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) { memcpy(c, state, sizeof(Mass)); return fmi2OK; }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state) { free(*state); *state = NULL; return fmi2OK; }

/* not used by the masters */
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) { return fmi2Error; }
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) { return fmi2Error; }
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) { return fmi2Error; }
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) { return fmi2Error; }
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) { return fmi2Error; }
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) { return fmi2Error; }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *size) { return fmi2Error; }
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t size) { return fmi2Error; }
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t size, fmi2FMUstate *s) { return fmi2Error; }
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz, const fmi2Real dv[], fmi2Real d[]) {
    return fmi2Error;
}
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real value[]) { return fmi2Error; }
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real value[]) { return fmi2Error; }
fmi2Status fmi2CancelStep(fmi2Component c) { return fmi2Error; }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) { return fmi2Discard; }
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) { return fmi2Discard; }
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) { return fmi2Discard; }
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) { return fmi2Discard; }
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) { return fmi2Discard; }
