/* The FMI 3.0 face, second half: FMU state save/restore and serialisation (as the FMI 2.0
 * face's, fmi2_face.c), and the functions these FMUs refuse: they have Float64
 * variables only, no clocks, no derivatives, no model exchange. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3_face.h"

#define SERIAL_MAGIC "RDNATIV3"   /* 8 bytes opening a serialised state */
#define SERIAL_FORMAT 1

typedef struct {
    char magic[8];
    uint32_t format;
    uint32_t payload_size;
    char token[64];
} SerialHeader;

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

fmi3Status fmi3GetFMUState(fmi3Instance c, fmi3FMUState* state)
{
    Instance* instance = c;
    Snapshot* snapshot = *state ? (Snapshot*)*state : new_snapshot();   /* FMI: reuse a given one */
    if (snapshot == NULL) return FAIL(instance, fmi3Error, "fmi3GetFMUState: out of memory");
    snapshot->face = instance->face;
    memcpy(snapshot->component, instance->component, component_state_size());
    *state = snapshot;
    return fmi3OK;
}

fmi3Status fmi3SetFMUState(fmi3Instance c, fmi3FMUState state)
{
    Instance* instance = c;
    const Snapshot* snapshot = state;
    if (snapshot == NULL) return FAIL(instance, fmi3Error, "fmi3SetFMUState: no state given");
    instance->face = snapshot->face;
    memcpy(instance->component, snapshot->component, component_state_size());
    if (instance->face.built) instance->mode = MODE_STEPPING;
    return fmi3OK;
}

fmi3Status fmi3FreeFMUState(fmi3Instance c, fmi3FMUState* state)
{
    Snapshot* snapshot = state ? *state : NULL;
    if (snapshot != NULL) {
        free(snapshot->component);
        free(snapshot);
        *state = NULL;
    }
    return fmi3OK;
}

/* Serialised form: SerialHeader, then FaceState and the component's struct as bytes of
 * this platform (little-endian IEEE doubles on x86_64 Linux and Windows); the header's
 * instantiation token ties the bytes to the build that wrote them. */
fmi3Status fmi3SerializedFMUStateSize(fmi3Instance c, fmi3FMUState state, size_t* size)
{
    *size = sizeof(SerialHeader) + fmi3_snapshot_bytes();
    return fmi3OK;
}

fmi3Status fmi3SerializeFMUState(fmi3Instance c, fmi3FMUState state, fmi3Byte bytes[], size_t size)
{
    const Snapshot* snapshot = state;
    SerialHeader header = {{0}, SERIAL_FORMAT, (uint32_t)fmi3_snapshot_bytes(), {0}};
    if (snapshot == NULL) return FAIL(c, fmi3Error, "fmi3SerializeFMUState: no state given");
    if (size < sizeof header + fmi3_snapshot_bytes())
        return FAIL(c, fmi3Error, "fmi3SerializeFMUState: buffer of %zu bytes, %zu needed", size,
                    sizeof header + fmi3_snapshot_bytes());
    memcpy(header.magic, SERIAL_MAGIC, 8);
    snprintf(header.token, sizeof header.token, "%s", MODEL_GUID);
    memcpy(bytes, &header, sizeof header);
    memcpy(bytes + sizeof header, &snapshot->face, sizeof(FaceState));
    memcpy(bytes + sizeof header + sizeof(FaceState), snapshot->component, component_state_size());
    return fmi3OK;
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance c, const fmi3Byte bytes[], size_t size, fmi3FMUState* state)
{
    SerialHeader header;
    if (size < sizeof header) return FAIL(c, fmi3Error, "fmi3DeserializeFMUState: %zu bytes is too short", size);
    memcpy(&header, bytes, sizeof header);
    if (memcmp(header.magic, SERIAL_MAGIC, 8) != 0 || header.format != SERIAL_FORMAT)
        return FAIL(c, fmi3Error, "fmi3DeserializeFMUState: not a state serialised by %s (FMI 3.0)", MODEL_IDENTIFIER);
    if (strncmp(header.token, MODEL_GUID, sizeof header.token) != 0 || header.payload_size != fmi3_snapshot_bytes()
        || size != sizeof header + fmi3_snapshot_bytes())
        return FAIL(c, fmi3Error, "fmi3DeserializeFMUState: state of another build (token %.40s, %zu bytes)",
                    header.token, size);
    Snapshot* snapshot = *state ? (Snapshot*)*state : new_snapshot();
    if (snapshot == NULL) return FAIL(c, fmi3Error, "fmi3DeserializeFMUState: out of memory");
    memcpy(&snapshot->face, bytes + sizeof header, sizeof(FaceState));
    memcpy(snapshot->component, bytes + sizeof header + sizeof(FaceState), component_state_size());
    *state = snapshot;
    return fmi3OK;
}

/* ----- what these FMUs do not have ----------------------------------------------------- */

#define NO_SUCH_TYPE(Type, ctype)                                                                             \
    fmi3Status fmi3Get##Type(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, ctype value[],        \
                             size_t n_values)                                                                \
    { return nvr == 0 ? fmi3OK : FAIL(c, fmi3Error, "fmi3Get" #Type ": this FMU has Float64 variables only"); } \
    fmi3Status fmi3Set##Type(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const ctype value[],  \
                             size_t n_values)                                                                \
    { return nvr == 0 ? fmi3OK : FAIL(c, fmi3Error, "fmi3Set" #Type ": this FMU has Float64 variables only"); }

NO_SUCH_TYPE(Float32, fmi3Float32)
NO_SUCH_TYPE(Int8, fmi3Int8)
NO_SUCH_TYPE(UInt8, fmi3UInt8)
NO_SUCH_TYPE(Int16, fmi3Int16)
NO_SUCH_TYPE(UInt16, fmi3UInt16)
NO_SUCH_TYPE(Int32, fmi3Int32)
NO_SUCH_TYPE(UInt32, fmi3UInt32)
NO_SUCH_TYPE(Int64, fmi3Int64)
NO_SUCH_TYPE(UInt64, fmi3UInt64)
NO_SUCH_TYPE(Boolean, fmi3Boolean)
NO_SUCH_TYPE(String, fmi3String)

fmi3Status fmi3GetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, size_t sizes[],
                         fmi3Binary value[], size_t n_values)
{ return nvr == 0 ? fmi3OK : FAIL(c, fmi3Error, "fmi3GetBinary: this FMU has Float64 variables only"); }
fmi3Status fmi3SetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const size_t sizes[],
                         const fmi3Binary value[], size_t n_values)
{ return nvr == 0 ? fmi3OK : FAIL(c, fmi3Error, "fmi3SetBinary: this FMU has Float64 variables only"); }

#define REFUSED(call, ...) \
    fmi3Status call(fmi3Instance c, __VA_ARGS__) { return FAIL(c, fmi3Error, #call ": not supported by this FMU"); }
#define REFUSED_0(call) fmi3Status call(fmi3Instance c) { return FAIL(c, fmi3Error, #call ": not supported by this FMU"); }

REFUSED(fmi3GetClock, const fmi3ValueReference vr[], size_t nvr, fmi3Clock value[])
REFUSED(fmi3SetClock, const fmi3ValueReference vr[], size_t nvr, const fmi3Clock value[])
REFUSED(fmi3GetNumberOfVariableDependencies, fmi3ValueReference vr, size_t* n)
REFUSED(fmi3GetVariableDependencies, fmi3ValueReference dependent, size_t element_of_dependent[],
        fmi3ValueReference independents[], size_t element_of_independents[], fmi3DependencyKind kinds[], size_t n)
REFUSED(fmi3GetDirectionalDerivative, const fmi3ValueReference unknowns[], size_t n_unknowns,
        const fmi3ValueReference knowns[], size_t n_knowns, const fmi3Float64 seed[], size_t n_seed,
        fmi3Float64 sensitivity[], size_t n_sensitivity)
REFUSED(fmi3GetAdjointDerivative, const fmi3ValueReference unknowns[], size_t n_unknowns,
        const fmi3ValueReference knowns[], size_t n_knowns, const fmi3Float64 seed[], size_t n_seed,
        fmi3Float64 sensitivity[], size_t n_sensitivity)
REFUSED_0(fmi3EnterConfigurationMode)
REFUSED_0(fmi3ExitConfigurationMode)
REFUSED(fmi3GetIntervalDecimal, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 intervals[],
        fmi3IntervalQualifier qualifiers[])
REFUSED(fmi3GetIntervalFraction, const fmi3ValueReference vr[], size_t nvr, fmi3UInt64 counters[],
        fmi3UInt64 resolutions[], fmi3IntervalQualifier qualifiers[])
REFUSED(fmi3GetShiftDecimal, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 shifts[])
REFUSED(fmi3GetShiftFraction, const fmi3ValueReference vr[], size_t nvr, fmi3UInt64 counters[],
        fmi3UInt64 resolutions[])
REFUSED(fmi3SetIntervalDecimal, const fmi3ValueReference vr[], size_t nvr, const fmi3Float64 intervals[])
REFUSED(fmi3SetIntervalFraction, const fmi3ValueReference vr[], size_t nvr, const fmi3UInt64 counters[],
        const fmi3UInt64 resolutions[])
REFUSED(fmi3SetShiftDecimal, const fmi3ValueReference vr[], size_t nvr, const fmi3Float64 shifts[])
REFUSED(fmi3SetShiftFraction, const fmi3ValueReference vr[], size_t nvr, const fmi3UInt64 counters[],
        const fmi3UInt64 resolutions[])
REFUSED_0(fmi3EvaluateDiscreteStates)
REFUSED_0(fmi3EnterContinuousTimeMode)
REFUSED(fmi3CompletedIntegratorStep, fmi3Boolean no_set_prior_state, fmi3Boolean* enter_event_mode,
        fmi3Boolean* terminate)
REFUSED(fmi3SetTime, fmi3Float64 time)
REFUSED(fmi3SetContinuousStates, const fmi3Float64 states[], size_t n)
REFUSED(fmi3GetContinuousStateDerivatives, fmi3Float64 derivatives[], size_t n)
REFUSED(fmi3GetEventIndicators, fmi3Float64 indicators[], size_t n)
REFUSED(fmi3GetContinuousStates, fmi3Float64 states[], size_t n)
REFUSED(fmi3GetNominalsOfContinuousStates, fmi3Float64 nominals[], size_t n)
REFUSED(fmi3GetNumberOfEventIndicators, size_t* n)
REFUSED(fmi3GetNumberOfContinuousStates, size_t* n)
REFUSED(fmi3GetOutputDerivatives, const fmi3ValueReference vr[], size_t nvr, const fmi3Int32 orders[],
        fmi3Float64 values[], size_t n_values)
REFUSED(fmi3ActivateModelPartition, fmi3ValueReference clock, fmi3Float64 activation_time)
