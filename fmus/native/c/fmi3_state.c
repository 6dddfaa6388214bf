/* The FMI 3.0 face, second half: FMU state save/restore and serialisation (face_common.c,
 * as for the FMI 2.0 face), and the functions these FMUs refuse: they have Float64
 * variables only, no clocks, no derivatives, no model exchange. */
#include "fmi3_face.h"

#define SERIAL_MAGIC "RDNATIV3"   /* 8 bytes opening a serialised state (FMI 2.0's: "RDNATIVE") */

fmi3Status fmi3GetFMUState(fmi3Instance c, fmi3FMUState* state)
{
    Instance* instance = c;
    Snapshot* snapshot = *state ? (Snapshot*)*state : face_snapshot_new();   /* FMI: reuse a given one */
    if (snapshot == NULL) return FAIL(instance, fmi3Error, "fmi3GetFMUState: out of memory");
    face_snapshot_take(snapshot, &instance->face, instance->component);
    *state = snapshot;
    return fmi3OK;
}

fmi3Status fmi3SetFMUState(fmi3Instance c, fmi3FMUState state)
{
    Instance* instance = c;
    if (state == NULL) return FAIL(instance, fmi3Error, "fmi3SetFMUState: no state given");
    face_snapshot_put(state, &instance->face, instance->component);
    if (instance->face.built) instance->mode = MODE_STEPPING;
    return fmi3OK;
}

fmi3Status fmi3FreeFMUState(fmi3Instance c, fmi3FMUState* state)
{
    if (state != NULL) {
        face_snapshot_free(*state);
        *state = NULL;
    }
    return fmi3OK;
}

/* Serialised form: face_common.h's, opening with SERIAL_MAGIC */
fmi3Status fmi3SerializedFMUStateSize(fmi3Instance c, fmi3FMUState state, size_t* size)
{
    *size = face_serialized_size();
    return fmi3OK;
}

fmi3Status fmi3SerializeFMUState(fmi3Instance c, fmi3FMUState state, fmi3Byte bytes[], size_t size)
{
    char why[MESSAGE_SIZE];
    if (state == NULL) return FAIL(c, fmi3Error, "fmi3SerializeFMUState: no state given");
    if (face_serialize(state, SERIAL_MAGIC, bytes, size, why, sizeof why) != 0)
        return FAIL(c, fmi3Error, "fmi3SerializeFMUState: %s", why);
    return fmi3OK;
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance c, const fmi3Byte bytes[], size_t size, fmi3FMUState* state)
{
    char why[MESSAGE_SIZE];
    Snapshot* snapshot = *state ? (Snapshot*)*state : face_snapshot_new();
    if (snapshot == NULL) return FAIL(c, fmi3Error, "fmi3DeserializeFMUState: out of memory");
    if (face_deserialize(bytes, size, SERIAL_MAGIC, snapshot, why, sizeof why) != 0) {
        if (snapshot != *state) face_snapshot_free(snapshot);
        return FAIL(c, fmi3Error, "fmi3DeserializeFMUState: %s (FMI 3.0)", why);
    }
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
