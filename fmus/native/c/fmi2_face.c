/* The FMI 2.0 co-simulation face shared by the native FMUs: instance life cycle, value
 * access by value reference, FMU state save/restore and serialisation.  It mirrors
 * fmus/fmi_face.py (PortedSlave); the physics is behind component.h.
 *
 * Conventions kept from the Python face: parameters and inputs are plain stored values;
 * the physics is built from the parameters at fmi2ExitInitializationMode; feedthrough
 * outputs are evaluated from the inputs when read (before initialisation ends, from a
 * provisional build); a failed step or initialisation leaves the instance dead, with
 * the reason logged at every later call. */
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "face_common.h"
#include "fmi2Functions.h"

#define SERIAL_MAGIC "RDNATIVE"   /* 8 bytes opening a serialised state */

typedef enum { MODE_INSTANTIATED, MODE_INITIALIZATION, MODE_STEPPING, MODE_TERMINATED } Mode;

typedef struct {
    char name[MESSAGE_SIZE];
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment environment;
    int logging_on;
    Mode mode;
    FaceState face;
    ComponentState* component;
} Instance;

static void log_message(const Instance* instance, fmi2Status status, const char* format, ...)
{
    static const char* const categories[] = {"logAll", "logStatusWarning", "logStatusDiscard", "logStatusError",
                                             "logStatusFatal", "logAll"};
    if (instance->logger == NULL || (status == fmi2OK && !instance->logging_on)) return;
    char text[2 * MESSAGE_SIZE];
    va_list args;
    va_start(args, format);
    vsnprintf(text, sizeof text, format, args);
    va_end(args);
    /* the logger takes a printf format, but hosts that cannot format (ctypes-based ones
     * such as fmpy) show it as it is: pass the text itself, with any '%' doubled */
    char escaped[4 * MESSAGE_SIZE];
    size_t out = 0;
    for (const char* c = text; *c && out + 2 < sizeof escaped; ++c) {
        if (*c == '%') escaped[out++] = '%';
        escaped[out++] = *c;
    }
    escaped[out] = '\0';
    instance->logger(instance->environment, instance->name, status, categories[status], escaped);
}

static fmi2Status fail(Instance* instance, fmi2Status status, const char* format, ...)
{
    char text[MESSAGE_SIZE];
    va_list args;
    va_start(args, format);
    vsnprintf(text, sizeof text, format, args);
    va_end(args);
    log_message(instance, status, "%s", text);
    return status;
}

static void reset_face(Instance* instance)
{
    face_reset(&instance->face, instance->component);
    instance->mode = MODE_INSTANTIATED;
}

/* ----- life cycle ------------------------------------------------------------------- */

const char* fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char* fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                              const fmi2CallbackFunctions* callbacks, fmi2Boolean visible, fmi2Boolean logging_on)
{
    Instance probe;   /* enough of an instance to log through */
    memset(&probe, 0, sizeof probe);
    probe.logger = callbacks ? callbacks->logger : NULL;
    probe.environment = callbacks ? callbacks->componentEnvironment : NULL;
    probe.logging_on = 1;
    snprintf(probe.name, sizeof probe.name, "%s", name ? name : "");
    if (type != fmi2CoSimulation) {
        fail(&probe, fmi2Error, "%s is a co-simulation FMU only (fmi2Instantiate asked for model exchange)",
             MODEL_IDENTIFIER);
        return NULL;
    }
    if (guid == NULL || strcmp(guid, MODEL_GUID) != 0) {
        fail(&probe, fmi2Error, "GUID %s does not match this binary's %s (a modelDescription.xml of another build?)",
             guid ? guid : "(null)", MODEL_GUID);
        return NULL;
    }
    Instance* instance = calloc(1, sizeof *instance);
    if (instance == NULL) return NULL;
    *instance = probe;
    instance->logging_on = logging_on;
    instance->component = calloc(1, component_state_size());
    if (instance->component == NULL) {
        free(instance);
        return NULL;
    }
    reset_face(instance);
    return instance;
}

void fmi2FreeInstance(fmi2Component c)
{
    Instance* instance = c;
    if (instance == NULL) return;
    free(instance->component);
    free(instance);
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String categories[])
{
    ((Instance*)c)->logging_on = on;
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolerance_defined, fmi2Real tolerance,
                               fmi2Real start_time, fmi2Boolean stop_time_defined, fmi2Real stop_time)
{
    ((Instance*)c)->face.time = start_time;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    ((Instance*)c)->mode = MODE_INITIALIZATION;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    Instance* instance = c;
    char why[REASON_SIZE];
    instance->mode = MODE_STEPPING;
    if (face_check_ranges(instance->face.values, why, sizeof why) != 0
        || component_build(instance->component, instance->face.values, why, sizeof why) != 0) {
        instance->face.failed = 1;
        snprintf(instance->face.failure, MESSAGE_SIZE, "initialisation failed: %s", why);
        return fail(instance, fmi2Error, "%s", instance->face.failure);
    }
    instance->face.built = 1;
    component_initial_outputs(instance->component, instance->face.values, instance->face.time);
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    Instance* instance = c;
    char text[MESSAGE_SIZE] = "";
    if (instance->face.built) component_statistics(instance->component, text, sizeof text);
    if (text[0]) log_message(instance, fmi2OK, "%s", text);
    instance->mode = MODE_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c)
{
    reset_face((Instance*)c);
    return fmi2OK;
}

/* ----- values ----------------------------------------------------------------------- */

static fmi2Status check_reference(Instance* instance, fmi2ValueReference vr, const char* function)
{
    if (vr < N_VARIABLES) return fmi2OK;
    return fail(instance, fmi2Error, "%s: value reference %u does not exist (this FMU has 0 .. %d)", function,
                (unsigned)vr, N_VARIABLES - 1);
}

static fmi2Status live_value(Instance* instance, fmi2ValueReference vr, double* value)
{
    char why[MESSAGE_SIZE];
    if (face_live_value(&instance->face, instance->component, vr, value, why, sizeof why) != 0)
        return fail(instance, fmi2Error, "%s", why);
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    Instance* instance = c;
    fmi2Status status = fmi2OK;
    for (size_t k = 0; k < nvr; ++k) {
        if (check_reference(instance, vr[k], "fmi2GetReal") != fmi2OK) return fmi2Error;
        if (PORT_FEEDTHROUGH[vr[k]]) {
            if (live_value(instance, vr[k], &value[k]) != fmi2OK) status = fmi2Error;
        } else {
            value[k] = instance->face.values[vr[k]];
        }
    }
    return status;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[])
{
    Instance* instance = c;
    for (size_t k = 0; k < nvr; ++k) {
        if (check_reference(instance, vr[k], "fmi2SetReal") != fmi2OK) return fmi2Error;
        const char causality = PORT_CAUSALITY[vr[k]];
        if (causality == 'o')
            return fail(instance, fmi2Error, "fmi2SetReal: %s is an output and cannot be set", PORT_NAME[vr[k]]);
        if (causality == 'p' && instance->mode != MODE_INSTANTIATED && instance->mode != MODE_INITIALIZATION)
            return fail(instance, fmi2Error, "fmi2SetReal: parameter %s is fixed: set it before "
                        "fmi2ExitInitializationMode", PORT_NAME[vr[k]]);
        instance->face.values[vr[k]] = value[k];
    }
    return fmi2OK;
}

static fmi2Status no_such_type(fmi2Component c, const char* function, size_t nvr)
{
    if (nvr == 0) return fmi2OK;
    return fail(c, fmi2Error, "%s: this FMU has Real variables only", function);
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[])
{ return no_such_type(c, "fmi2GetInteger", nvr); }
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[])
{ return no_such_type(c, "fmi2GetBoolean", nvr); }
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[])
{ return no_such_type(c, "fmi2GetString", nvr); }
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[])
{ return no_such_type(c, "fmi2SetInteger", nvr); }
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[])
{ return no_such_type(c, "fmi2SetBoolean", nvr); }
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[])
{ return no_such_type(c, "fmi2SetString", nvr); }

/* ----- stepping --------------------------------------------------------------------- */

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_set_prior_state)
{
    Instance* instance = c;
    char why[REASON_SIZE];
    if (instance->face.failed) return fail(instance, fmi2Error, "%s", instance->face.failure);
    if (instance->mode != MODE_STEPPING)
        return fail(instance, fmi2Error, "fmi2DoStep before fmi2ExitInitializationMode or after fmi2Terminate");
    if (!(h > 0.0)) return fail(instance, fmi2Error, "do_step with non-positive step size %g", h);
    if (component_do_step(instance->component, instance->face.values, t, h, why, sizeof why) != 0) {
        instance->face.failed = 1;
        snprintf(instance->face.failure, MESSAGE_SIZE, "step from t = %.9g s failed: %s", t, why);
        return fail(instance, fmi2Error, "%s", instance->face.failure);
    }
    instance->face.time = t + h;
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) { return fail(c, fmi2Error, "fmi2CancelStep: steps are synchronous"); }

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[])
{ return fail(c, fmi2Error, "input derivatives are not supported: set journal.ax/ay (rotor.ax/ay) instead"); }

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[])
{ return fail(c, fmi2Error, "output derivatives are not supported"); }

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference unknowns[], size_t n_unknowns,
                                        const fmi2ValueReference knowns[], size_t n_knowns, const fmi2Real dv_known[],
                                        fmi2Real dv_unknown[])
{ return fail(c, fmi2Error, "directional derivatives are not supported"); }

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status* value)
{ return fail(c, fmi2Discard, "fmi2GetStatus: steps are synchronous, there is no pending status"); }
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real* value)
{
    if (s != fmi2LastSuccessfulTime) return fail(c, fmi2Discard, "fmi2GetRealStatus: only fmi2LastSuccessfulTime");
    *value = ((Instance*)c)->face.time;
    return fmi2OK;
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer* value)
{ return fail(c, fmi2Discard, "fmi2GetIntegerStatus: no integer status"); }
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean* value)
{ return fail(c, fmi2Discard, "fmi2GetBooleanStatus: no boolean status"); }
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String* value)
{ return fail(c, fmi2Discard, "fmi2GetStringStatus: no string status"); }

/* ----- FMU state -------------------------------------------------------------------- */

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate* state)
{
    Instance* instance = c;
    Snapshot* snapshot = *state ? (Snapshot*)*state : face_snapshot_new();   /* FMI: reuse a given one */
    if (snapshot == NULL) return fail(instance, fmi2Error, "fmi2GetFMUstate: out of memory");
    face_snapshot_take(snapshot, &instance->face, instance->component);
    *state = snapshot;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state)
{
    Instance* instance = c;
    const Snapshot* snapshot = state;
    if (snapshot == NULL) return fail(instance, fmi2Error, "fmi2SetFMUstate: no state given");
    face_snapshot_put(snapshot, &instance->face, instance->component);
    if (instance->face.built) instance->mode = MODE_STEPPING;
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate* state)
{
    if (state != NULL) {
        face_snapshot_free(*state);
        *state = NULL;
    }
    return fmi2OK;
}

/* Serialised form: face_common.h's, opening with SERIAL_MAGIC */
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t* size)
{
    *size = face_serialized_size();
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size)
{
    char why[MESSAGE_SIZE];
    if (state == NULL) return fail(c, fmi2Error, "fmi2SerializeFMUstate: no state given");
    if (face_serialize(state, SERIAL_MAGIC, (unsigned char*)bytes, size, why, sizeof why) != 0)
        return fail(c, fmi2Error, "fmi2SerializeFMUstate: %s", why);
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size, fmi2FMUstate* state)
{
    char why[MESSAGE_SIZE];
    Snapshot* snapshot = *state ? (Snapshot*)*state : face_snapshot_new();
    if (snapshot == NULL) return fail(c, fmi2Error, "fmi2DeSerializeFMUstate: out of memory");
    if (face_deserialize((const unsigned char*)bytes, size, SERIAL_MAGIC, snapshot, why, sizeof why) != 0) {
        if (snapshot != *state) face_snapshot_free(snapshot);
        return fail(c, fmi2Error, "fmi2DeSerializeFMUstate: %s", why);
    }
    *state = snapshot;
    return fmi2OK;
}
