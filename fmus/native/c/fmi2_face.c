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

#include "component.h"
#include "fmi2Functions.h"

#define MESSAGE_SIZE 256
#define REASON_SIZE 160   /* a component's reason, quoted inside a MESSAGE_SIZE message */
#define SERIAL_MAGIC "RDNATIVE"   /* 8 bytes opening a serialised state */
#define SERIAL_FORMAT 1

typedef enum { MODE_INSTANTIATED, MODE_INITIALIZATION, MODE_STEPPING, MODE_TERMINATED } Mode;

/* everything that a saved FMU state holds besides the component's own struct */
typedef struct {
    double values[N_VARIABLES];
    double time;                 /* s, the end of the last step */
    int built;                   /* the physics was built at the end of initialisation */
    int failed;
    char failure[MESSAGE_SIZE];
} FaceState;

typedef struct {
    FaceState face;
    ComponentState* component;   /* component_state_size() bytes */
} Snapshot;

typedef struct {
    char name[MESSAGE_SIZE];
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment environment;
    int logging_on;
    Mode mode;
    FaceState face;
    ComponentState* component;
} Instance;

typedef struct {
    char magic[8];
    uint32_t format;
    uint32_t payload_size;
    char guid[64];
} SerialHeader;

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

static size_t snapshot_bytes(void) { return sizeof(FaceState) + component_state_size(); }

static void reset_face(Instance* instance)
{
    memset(&instance->face, 0, sizeof instance->face);
    memcpy(instance->face.values, PORT_START, sizeof instance->face.values);
    memset(instance->component, 0, component_state_size());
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
    if (component_build(instance->component, instance->face.values, why, sizeof why) != 0) {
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
    if (instance->face.failed) {
        *value = NAN;
        return fail(instance, fmi2Error, "%s", instance->face.failure);
    }
    if (instance->face.built) {
        *value = component_live_output(instance->component, instance->face.values, instance->face.time, vr);
        return fmi2OK;
    }
    /* FMI 2.0 lets a host read outputs in initialisation mode: answer from a provisional
     * build from the parameters as set so far (the real one is made on exit) */
    ComponentState* provisional = calloc(1, component_state_size());
    char why[REASON_SIZE];
    fmi2Status status = fmi2OK;
    if (provisional == NULL) return fail(instance, fmi2Error, "out of memory");
    if (component_build(provisional, instance->face.values, why, sizeof why) != 0) {
        *value = NAN;
        status = fail(instance, fmi2Error, "reading %s: %s", PORT_NAME[vr], why);
    } else {
        *value = component_live_output(provisional, instance->face.values, instance->face.time, vr);
    }
    free(provisional);
    return status;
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

static Snapshot* new_snapshot(void)
{
    Snapshot* snapshot = calloc(1, sizeof *snapshot);
    if (snapshot == NULL) return NULL;
    snapshot->component = calloc(1, component_state_size());
    if (snapshot->component == NULL) {
        free(snapshot);
        return NULL;
    }
    return snapshot;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate* state)
{
    Instance* instance = c;
    Snapshot* snapshot = *state ? (Snapshot*)*state : new_snapshot();   /* FMI: reuse a given one */
    if (snapshot == NULL) return fail(instance, fmi2Error, "fmi2GetFMUstate: out of memory");
    snapshot->face = instance->face;
    memcpy(snapshot->component, instance->component, component_state_size());
    *state = snapshot;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state)
{
    Instance* instance = c;
    const Snapshot* snapshot = state;
    if (snapshot == NULL) return fail(instance, fmi2Error, "fmi2SetFMUstate: no state given");
    instance->face = snapshot->face;
    memcpy(instance->component, snapshot->component, component_state_size());
    if (instance->face.built) instance->mode = MODE_STEPPING;
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate* state)
{
    Snapshot* snapshot = state ? *state : NULL;
    if (snapshot != NULL) {
        free(snapshot->component);
        free(snapshot);
        *state = NULL;
    }
    return fmi2OK;
}

/* Serialised form: SerialHeader, then FaceState and the component's struct as bytes of
 * this platform (little-endian IEEE doubles on linux64 and win64).  The header's GUID
 * ties the bytes to the build that wrote them. */
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t* size)
{
    *size = sizeof(SerialHeader) + snapshot_bytes();
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size)
{
    const Snapshot* snapshot = state;
    SerialHeader header = {{0}, SERIAL_FORMAT, (uint32_t)snapshot_bytes(), {0}};
    if (snapshot == NULL) return fail(c, fmi2Error, "fmi2SerializeFMUstate: no state given");
    if (size < sizeof header + snapshot_bytes())
        return fail(c, fmi2Error, "fmi2SerializeFMUstate: buffer of %zu bytes, %zu needed", size,
                    sizeof header + snapshot_bytes());
    memcpy(header.magic, SERIAL_MAGIC, 8);
    snprintf(header.guid, sizeof header.guid, "%s", MODEL_GUID);
    memcpy(bytes, &header, sizeof header);
    memcpy(bytes + sizeof header, &snapshot->face, sizeof(FaceState));
    memcpy(bytes + sizeof header + sizeof(FaceState), snapshot->component, component_state_size());
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size, fmi2FMUstate* state)
{
    SerialHeader header;
    if (size < sizeof header) return fail(c, fmi2Error, "fmi2DeSerializeFMUstate: %zu bytes is too short", size);
    memcpy(&header, bytes, sizeof header);
    if (memcmp(header.magic, SERIAL_MAGIC, 8) != 0 || header.format != SERIAL_FORMAT)
        return fail(c, fmi2Error, "fmi2DeSerializeFMUstate: not a state serialised by %s", MODEL_IDENTIFIER);
    if (strncmp(header.guid, MODEL_GUID, sizeof header.guid) != 0 || header.payload_size != snapshot_bytes()
        || size != sizeof header + snapshot_bytes())
        return fail(c, fmi2Error, "fmi2DeSerializeFMUstate: state of another build (GUID %.40s, %zu bytes)",
                    header.guid, size);
    Snapshot* snapshot = *state ? (Snapshot*)*state : new_snapshot();
    if (snapshot == NULL) return fail(c, fmi2Error, "fmi2DeSerializeFMUstate: out of memory");
    memcpy(&snapshot->face, bytes + sizeof header, sizeof(FaceState));
    memcpy(snapshot->component, bytes + sizeof header + sizeof(FaceState), component_state_size());
    *state = snapshot;
    return fmi2OK;
}
