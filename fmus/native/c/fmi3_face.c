/* The FMI 3.0 co-simulation face shared by the native FMUs, over the same physics as the
 * FMI 2.0 face (component.h): instance life cycle, Float64 access by value reference,
 * FMU state save/restore and serialisation, event mode and early return.
 *
 * Conventions are the FMI 2.0 face's (fmi2_face.c): parameters and inputs are stored
 * values, the physics is built at fmi3ExitInitializationMode, feedthrough outputs are
 * evaluated when read, a failed step leaves the instance dead with its reason logged.
 *
 * Early return (model_events.h): a component with an onset indicator (the bearing's
 * min_gap: the smallest of a quantity over the last step, whose fall through zero
 * starts a contact) may end a step at the onset.  When the host allowed early return
 * at instantiation and a step takes the indicator from > 0 to below -ONSET_TOLERANCE,
 * the face re-takes the step from its start, shorter, until the indicator ends within
 * [-ONSET_TOLERANCE, -ONSET_TOLERANCE / 2] (regula falsi, Illinois), and returns there with earlyReturn
 * set.  A host that gave an intermediate-update callback is asked first (the onset is
 * an intermediate point; it returns early only if the host requests it). */
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3_face.h"

#define ONSET_ITERATIONS 60   /* bound on the re-takes locating one onset */

void fmi3_face_log(const Instance* instance, fmi3Status status, const char* format, ...)
{
    static const char* const categories[] = {"logAll", "logStatusWarning", "logStatusDiscard", "logStatusError",
                                             "logStatusFatal"};
    if (instance->logger == NULL || (status == fmi3OK && !instance->logging_on)) return;
    char text[2 * MESSAGE_SIZE];
    va_list args;
    va_start(args, format);
    vsnprintf(text, sizeof text, format, args);
    va_end(args);
    instance->logger(instance->environment, status, categories[status], text);   /* FMI 3: plain text */
}

static void reset_face(Instance* instance)
{
    face_reset(&instance->face, instance->component);
    instance->mode = MODE_INSTANTIATED;
}

/* ----- life cycle ------------------------------------------------------------------- */

const char* fmi3GetVersion(void) { return fmi3Version; }

fmi3Instance fmi3InstantiateCoSimulation(fmi3String name, fmi3String token, fmi3String resources, fmi3Boolean visible,
                                         fmi3Boolean logging_on, fmi3Boolean event_mode_used,
                                         fmi3Boolean early_return_allowed, const fmi3ValueReference required[],
                                         size_t n_required, fmi3InstanceEnvironment environment,
                                         fmi3LogMessageCallback logger,
                                         fmi3IntermediateUpdateCallback intermediate_update)
{
    Instance probe;   /* enough of an instance to log through */
    memset(&probe, 0, sizeof probe);
    probe.logger = logger;
    probe.environment = environment;
    probe.logging_on = 1;
    snprintf(probe.name, sizeof probe.name, "%s", name ? name : "");
    if (token == NULL || strcmp(token, MODEL_GUID) != 0) {
        fmi3_face_log(&probe, fmi3Error, "instantiation token %s does not match this binary's %s (a modelDescription.xml "
             "of another build?)", token ? token : "(null)", MODEL_GUID);
        return NULL;
    }
    if (event_mode_used && !HAS_EVENT_MODE) {   /* FMI 3.0: eventModeUsed needs hasEventMode */
        fmi3_face_log(&probe, fmi3Error, "eventModeUsed: " MODEL_IDENTIFIER " has no event mode (hasEventMode is "
                      "false: it has no events a host must handle)");
        return NULL;
    }
    Instance* instance = calloc(1, sizeof *instance);
    if (instance == NULL) return NULL;
    *instance = probe;
    instance->logging_on = logging_on;
    instance->event_mode_used = event_mode_used;
    instance->early_return_allowed = early_return_allowed;
    instance->intermediate_update = intermediate_update;
    instance->component = calloc(1, component_state_size());
    instance->step_start = calloc(1, component_state_size());
    if (instance->component == NULL || instance->step_start == NULL) {
        free(instance->component);
        free(instance->step_start);
        free(instance);
        return NULL;
    }
    reset_face(instance);
    return instance;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String name, fmi3String token, fmi3String resources,
                                          fmi3Boolean visible, fmi3Boolean logging_on,
                                          fmi3InstanceEnvironment environment, fmi3LogMessageCallback logger)
{
    if (logger) logger(environment, fmi3Error, "logStatusError", MODEL_IDENTIFIER " is a co-simulation FMU only");
    return NULL;
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String name, fmi3String token, fmi3String resources,
                                               fmi3Boolean visible, fmi3Boolean logging_on,
                                               fmi3InstanceEnvironment environment, fmi3LogMessageCallback logger,
                                               fmi3ClockUpdateCallback clock_update,
                                               fmi3LockPreemptionCallback lock, fmi3UnlockPreemptionCallback unlock)
{
    if (logger) logger(environment, fmi3Error, "logStatusError", MODEL_IDENTIFIER " is a co-simulation FMU only");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance c)
{
    Instance* instance = c;
    if (instance == NULL) return;
    free(instance->component);
    free(instance->step_start);
    free(instance);
}

fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean on, size_t n, const fmi3String categories[])
{
    ((Instance*)c)->logging_on = on;
    return fmi3OK;
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean tolerance_defined, fmi3Float64 tolerance,
                                       fmi3Float64 start_time, fmi3Boolean stop_time_defined, fmi3Float64 stop_time)
{
    Instance* instance = c;
    instance->face.time = start_time;
    instance->mode = MODE_INITIALIZATION;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance c)
{
    Instance* instance = c;
    char why[REASON_SIZE];
    instance->mode = instance->event_mode_used ? MODE_EVENT : MODE_STEPPING;
    if (face_check_ranges(instance->face.values, why, sizeof why) != 0
        || component_build(instance->component, instance->face.values, why, sizeof why) != 0) {
        instance->face.failed = 1;
        snprintf(instance->face.failure, MESSAGE_SIZE, "initialisation failed: %s", why);
        return FAIL(instance, fmi3Error, "%s", instance->face.failure);
    }
    instance->face.built = 1;
    component_initial_outputs(instance->component, instance->face.values, instance->face.time);
    return fmi3OK;
}

fmi3Status fmi3EnterEventMode(fmi3Instance c)
{
    ((Instance*)c)->mode = MODE_EVENT;
    return fmi3OK;
}

/* the next scheduled instant (s) after the current time (not within TIME_EVENT_RESOLUTION
 * of it: a host landing on it an ulp short has reached it), or NO_TIME_EVENT: the
 * component's time-event output (model_events.h; the AMB's next_event_time, t_fail until
 * the failure), as its last step or its initialisation wrote it */
static double next_time_event(const Instance* instance)
{
    if (TIME_EVENT_OUTPUT < 0 || !instance->face.built || instance->face.failed) return NO_TIME_EVENT;
    const double next = instance->face.values[TIME_EVENT_OUTPUT];
    return next > instance->face.time + TIME_EVENT_RESOLUTION && next < NO_TIME_EVENT ? next : NO_TIME_EVENT;
}

/* the components have no discrete states: an event (a contact onset, a scheduled instant
 * reached) changes no value, it only marks where a step ended.  What is returned is the
 * next time event: the instant a host must step onto and enter event mode at (the AMB's
 * t_fail while it is ahead; none after, and none for the bearing, whose contact onsets are
 * state events, or the rotor, which splits its own step at t_fail) */
fmi3Status fmi3UpdateDiscreteStates(fmi3Instance c, fmi3Boolean* need_update, fmi3Boolean* terminate,
                                    fmi3Boolean* nominals_changed, fmi3Boolean* values_changed,
                                    fmi3Boolean* next_event_time_defined, fmi3Float64* next_event_time)
{
    const double next = next_time_event(c);
    *need_update = *terminate = *nominals_changed = *values_changed = fmi3False;
    *next_event_time_defined = next < NO_TIME_EVENT ? fmi3True : fmi3False;
    *next_event_time = *next_event_time_defined ? next : 0.0;
    return fmi3OK;
}

fmi3Status fmi3EnterStepMode(fmi3Instance c)
{
    ((Instance*)c)->mode = MODE_STEPPING;
    return fmi3OK;
}

fmi3Status fmi3Terminate(fmi3Instance c)
{
    Instance* instance = c;
    char text[MESSAGE_SIZE] = "";
    if (instance->face.built) component_statistics(instance->component, text, sizeof text);
    if (text[0]) fmi3_face_log(instance, fmi3OK, "%s", text);
    instance->mode = MODE_TERMINATED;
    return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance c)
{
    reset_face((Instance*)c);
    return fmi3OK;
}

/* ----- values ----------------------------------------------------------------------- */

static fmi3Status check_reference(Instance* instance, fmi3ValueReference vr, const char* function)
{
    if (vr < N_VARIABLES) return fmi3OK;
    return FAIL(instance, fmi3Error, "%s: value reference %u does not exist (this FMU has 0 .. %d)", function,
                (unsigned)vr, N_VARIABLES);
}

static fmi3Status live_value(Instance* instance, fmi3ValueReference vr, double* value)
{
    char why[MESSAGE_SIZE];
    if (face_live_value(&instance->face, instance->component, vr, value, why, sizeof why) != 0)
        return FAIL(instance, fmi3Error, "%s", why);
    return fmi3OK;
}

fmi3Status fmi3GetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 value[],
                          size_t n_values)
{
    Instance* instance = c;
    fmi3Status status = fmi3OK;
    if (n_values < nvr) return FAIL(instance, fmi3Error, "fmi3GetFloat64: %zu values for %zu references", n_values, nvr);
    for (size_t k = 0; k < nvr; ++k) {
        if (vr[k] == VR_TIME) {
            value[k] = instance->face.time;
            continue;
        }
        if (check_reference(instance, vr[k], "fmi3GetFloat64") != fmi3OK) return fmi3Error;
        if (PORT_FEEDTHROUGH[vr[k]]) {
            if (live_value(instance, vr[k], &value[k]) != fmi3OK) status = fmi3Error;
        } else {
            value[k] = instance->face.values[vr[k]];
        }
    }
    return status;
}

fmi3Status fmi3SetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3Float64 value[],
                          size_t n_values)
{
    Instance* instance = c;
    if (n_values < nvr) return FAIL(instance, fmi3Error, "fmi3SetFloat64: %zu values for %zu references", n_values, nvr);
    for (size_t k = 0; k < nvr; ++k) {
        if (check_reference(instance, vr[k], "fmi3SetFloat64") != fmi3OK) return fmi3Error;
        const char causality = PORT_CAUSALITY[vr[k]];
        if (causality == 'o')
            return FAIL(instance, fmi3Error, "fmi3SetFloat64: %s is an output and cannot be set", PORT_NAME[vr[k]]);
        if (causality == 'p' && instance->mode != MODE_INSTANTIATED && instance->mode != MODE_INITIALIZATION)
            return FAIL(instance, fmi3Error, "fmi3SetFloat64: parameter %s is fixed: set it before "
                        "fmi3ExitInitializationMode", PORT_NAME[vr[k]]);
        instance->face.values[vr[k]] = value[k];
    }
    return fmi3OK;
}

/* ----- stepping --------------------------------------------------------------------- */

static int take_step(Instance* instance, double t, double h, char* why)
{
    return component_do_step(instance->component, instance->face.values, t, h, why, REASON_SIZE);
}

/* take the step again from its start (step_start), with size h (s); 0, or -1 with the reason */
static int restart(Instance* instance, double t, double h, char* why)
{
    memcpy(instance->component, instance->step_start, component_state_size());
    memcpy(instance->face.values, instance->step_start_values, sizeof instance->face.values);
    return take_step(instance, t, h, why);
}

/* re-take the step from its start with size h (s); the onset indicator it ends with */
static double retake(Instance* instance, double t, double h, char* why, int* failed)
{
    *failed = restart(instance, t, h, why) != 0;
    return instance->face.values[ONSET_INDICATOR];
}

/* the step of size h (s) from t crossed an onset: shorten it to end just past the onset,
 * the indicator in [-ONSET_TOLERANCE, -ONSET_TOLERANCE / 2] (so that a host reading the
 * indicator from its own, slightly different, state finds the contact begun, not about
 * to begin); the step taken, or -1 with the reason in why */
static double locate_onset(Instance* instance, double t, double h, double start_indicator, double end_indicator,
                           char* why, int* retakes)
{
    const double aim = 0.75 * ONSET_TOLERANCE;   /* the root sought: indicator = -aim */
    double a = 0.0, fa = start_indicator + aim, b = h, fb = end_indicator + aim;
    int side = 0, failed = 0;
    for (int k = 0; k < ONSET_ITERATIONS; ++k) {
        double x = b - fb * (b - a) / (fb - fa);
        if (!(x > a && x < b)) x = 0.5 * (a + b);
        const double fx = retake(instance, t, x, why, &failed);
        *retakes = k + 1;
        if (failed) return -1.0;
        if (fx <= -0.5 * ONSET_TOLERANCE && fx >= -ONSET_TOLERANCE) return x;
        if (fx + aim > 0.0) {
            a = x, fa = fx + aim;
            if (side == -1) fb *= 0.5;   /* Illinois: halve the end that stayed */
            side = -1;
        } else {
            b = x, fb = fx + aim;
            if (side == 1) fa *= 0.5;
            side = 1;
        }
    }
    if (!(a > 0.0)) return h;   /* nothing found before the onset: the full step stands */
    retake(instance, t, a, why, &failed);   /* not located to the tolerance: end before the onset */
    return failed ? -1.0 : a;
}

/* may this step end early at its onset?  the host's intermediate-update callback decides
 * where it gave one, else the instantiation flag alone */
static int host_wants_early_return(Instance* instance, double onset_time)
{
    if (instance->intermediate_update == NULL) return 1;
    fmi3Boolean requested = fmi3False;
    fmi3Float64 requested_time = onset_time;
    instance->intermediate_update(instance->environment, onset_time, fmi3False, fmi3True, fmi3True, fmi3True,
                                  &requested, &requested_time);
    return requested;
}

static int onset_possible(const Instance* instance)
{
    return ONSET_INDICATOR >= 0 && instance->early_return_allowed;
}

/* does a step of h (s) from t pass the time event at `event` (s)?  (ending on it, within
 * TIME_EVENT_RESOLUTION, is reaching it, not passing it) */
static int passes_time_event(double t, double h, double event)
{
    return event < NO_TIME_EVENT && event > t + TIME_EVENT_RESOLUTION && t + h > event + TIME_EVENT_RESOLUTION;
}

/* the step of h (s) from t passes the time event at `event`: take it to the instant (the
 * AMB's physics may not straddle t_fail, amb_model.c) and end it there if the host agrees
 * (asked, as at an onset, through its intermediate-update callback at the instant); else
 * the full step; the step taken, or -1 with the reason in why */
static double end_at_time_event(Instance* instance, double t, double h, double event, char* why)
{
    const double to_event = event - t;
    if (restart(instance, t, to_event, why) != 0) return -1.0;
    if (host_wants_early_return(instance, t + to_event)) return to_event;
    return restart(instance, t, h, why) != 0 ? -1.0 : h;
}

/* the step of h (s) from t crossed an onset: end it there if the host agrees, else keep
 * the full step; the step taken, or -1 with the reason in why */
static double end_at_onset(Instance* instance, double t, double h, double start_indicator, char* why, int* retakes)
{
    ComponentState* full = malloc(component_state_size());   /* the full step, if the host declines */
    double full_values[N_VARIABLES];
    if (full == NULL) {
        snprintf(why, REASON_SIZE, "out of memory");
        return -1.0;
    }
    memcpy(full, instance->component, component_state_size());
    memcpy(full_values, instance->face.values, sizeof full_values);
    double taken = locate_onset(instance, t, h, start_indicator, instance->face.values[ONSET_INDICATOR], why, retakes);
    if (taken >= 0.0 && (taken >= h || !host_wants_early_return(instance, t + taken))) {
        memcpy(instance->component, full, component_state_size());
        memcpy(instance->face.values, full_values, sizeof full_values);
        taken = h;
    }
    free(full);
    return taken;
}

fmi3Status fmi3DoStep(fmi3Instance c, fmi3Float64 t, fmi3Float64 h, fmi3Boolean no_set_prior_state,
                      fmi3Boolean* event_handling_needed, fmi3Boolean* terminate, fmi3Boolean* early_return,
                      fmi3Float64* last_successful_time)
{
    Instance* instance = c;
    char why[REASON_SIZE];
    *event_handling_needed = *terminate = *early_return = fmi3False;
    *last_successful_time = instance->face.time;
    if (instance->face.failed) return FAIL(instance, fmi3Error, "%s", instance->face.failure);
    if (instance->mode != MODE_STEPPING)
        return FAIL(instance, fmi3Error, "fmi3DoStep outside step mode (before fmi3ExitInitializationMode, in "
                    "event mode without fmi3EnterStepMode, or after fmi3Terminate)");
    if (!(h > 0.0)) return FAIL(instance, fmi3Error, "do_step with non-positive step size %g", h);
    double start_indicator = 0.0, taken = h;
    int retakes = 0;
    const double event = next_time_event(instance);   /* the time event ahead (s), or NO_TIME_EVENT */
    const int to_time_event = instance->early_return_allowed && passes_time_event(t, h, event);
    if (onset_possible(instance))
        start_indicator = component_live_output(instance->component, instance->face.values, t, ONSET_START);
    if (onset_possible(instance) || to_time_event) {
        memcpy(instance->step_start, instance->component, component_state_size());
        memcpy(instance->step_start_values, instance->face.values, sizeof instance->face.values);
    }
    int failed;
    if (to_time_event) {
        taken = end_at_time_event(instance, t, h, event, why);
        failed = taken < 0.0;
    } else {
        failed = take_step(instance, t, h, why) != 0;
    }
    if (!failed && onset_possible(instance) && start_indicator > 0.0
        && instance->face.values[ONSET_INDICATOR] < -ONSET_TOLERANCE) {
        taken = end_at_onset(instance, t, taken, start_indicator, why, &retakes);
        failed = taken < 0.0;
    }
    if (failed) {
        instance->face.failed = 1;
        snprintf(instance->face.failure, MESSAGE_SIZE, "step from t = %.9g s failed: %s", t, why);
        return FAIL(instance, fmi3Error, "%s", instance->face.failure);
    }
    instance->face.time = t + taken;
    *last_successful_time = instance->face.time;
    /* FMI 3.0: an event encountered at lastSuccessfulTime asks an event-mode host into event
     * mode; the time event when the step ended on it (or, declined early, past it) */
    const int time_event_reached = event < NO_TIME_EVENT && t + taken >= event - TIME_EVENT_RESOLUTION;
    if (time_event_reached && instance->event_mode_used) *event_handling_needed = fmi3True;
    if (taken < h) {
        *early_return = fmi3True;
        *event_handling_needed = instance->event_mode_used ? fmi3True : fmi3False;
        if (retakes == 0)
            fmi3_face_log(instance, fmi3OK, "returned early at the time event t = %.12g s (step of %.6g s asked)",
                          instance->face.time, h);
        else
            fmi3_face_log(instance, fmi3OK, "returned early at the onset t = %.12g s (step of %.6g s asked; onset "
                          "located in %d re-takes)", instance->face.time, h, retakes);
    }
    return fmi3OK;
}
