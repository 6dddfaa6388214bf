/* A minimal FMI 3.0 co-simulation host in C, with no Python in it: bearing_host.c's drive
 * (the journal straight down at a constant speed into the race, then held there) through
 * the FMI 3.0 functions of the backup-bearing FMU's binary.  tests/test_fmi3_hosts.py runs
 * it in a chroot without Python and, built with mingw-w64, on the win64 binary under wine.
 *
 *   bearing_host3 <binary> <resource path> <token> <steps> <step size> <early return 0/1>
 *                 <vr journal.y> <vr journal.vy> <vr journal.spin> <vr force.y> <vr normal_force> <vr gap>
 *
 * With early return 1 the host instantiates with event mode and early return allowed and
 * no intermediate-update callback: at a contact onset the FMU ends its step there; the
 * host then passes through event mode and steps on from the FMU's last successful time
 * to its grid, printing one "early" line per early return (the instant, and the gap read
 * there with the journal inputs of that instant).  Output otherwise as bearing_host.c's.
 * Exit status: 0 when every call succeeded. */
#include <stdio.h>
#include <stdlib.h>

#include "fmi3FunctionTypes.h"

#include "host_library.h"

static void logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message)
{
    fprintf(stderr, "[%s %d] %s\n", category ? category : "", (int)status, message ? message : "");
}

#define CHECK(call) \
    if ((call) > fmi3Warning) { \
        fprintf(stderr, "%s failed\n", #call); \
        return 3; \
    }
#define FUNCTION(type, name) type##TYPE* name = (type##TYPE*)symbol(library, #type)

static void journal_at(double t, double journal[3])   /* y, vy, spin */
{
    journal[0] = -DROP_SPEED * t;
    journal[1] = -DROP_SPEED;
    journal[2] = SPIN;
    if (journal[0] < -DEPTH) {
        journal[0] = -DEPTH;
        journal[1] = 0.0;
    }
}

int main(int argc, char** argv)
{
    if (argc != 13) {
        fprintf(stderr, "usage: %s binary resources token steps h early vr_y vr_vy vr_spin vr_force_y vr_normal "
                "vr_gap\n", argv[0]);
        return 1;
    }
    const int steps = atoi(argv[4]), early = atoi(argv[6]);
    const double h = atof(argv[5]);
    const fmi3ValueReference inputs[3] = {(unsigned)atoi(argv[7]), (unsigned)atoi(argv[8]), (unsigned)atoi(argv[9])};
    const fmi3ValueReference outputs[2] = {(unsigned)atoi(argv[10]), (unsigned)atoi(argv[11])};
    const fmi3ValueReference gap_reference = (unsigned)atoi(argv[12]);
    void* library = open_library(argv[1]);
    if (library == NULL) {
        fprintf(stderr, "dlopen: %s\n", library_error());
        return 2;
    }
    FUNCTION(fmi3InstantiateCoSimulation, instantiate);
    FUNCTION(fmi3EnterInitializationMode, enter);
    FUNCTION(fmi3ExitInitializationMode, leave);
    FUNCTION(fmi3EnterEventMode, enter_event_mode);
    FUNCTION(fmi3UpdateDiscreteStates, update_discrete_states);
    FUNCTION(fmi3EnterStepMode, enter_step_mode);
    FUNCTION(fmi3SetFloat64, set_float64);
    FUNCTION(fmi3GetFloat64, get_float64);
    FUNCTION(fmi3DoStep, do_step);
    FUNCTION(fmi3Terminate, terminate);
    FUNCTION(fmi3FreeInstance, free_instance);

    fmi3Instance bearing = instantiate("bearing", argv[3], argv[2], fmi3False, fmi3False, early, early, NULL, 0,
                                       NULL, logger, NULL);
    if (bearing == NULL) {
        fprintf(stderr, "fmi3InstantiateCoSimulation failed\n");
        return 3;
    }
    fmi3Boolean need_update, terminate_now, nominals, values, event_time_defined;
    fmi3Float64 next_event;
    CHECK(enter(bearing, fmi3False, 0.0, 0.0, fmi3False, 0.0))
    CHECK(leave(bearing))
    if (early) {   /* with event mode, initialisation ends in event mode */
        CHECK(update_discrete_states(bearing, &need_update, &terminate_now, &nominals, &values, &event_time_defined,
                                     &next_event))
        CHECK(enter_step_mode(bearing))
    }
    double force[2] = {0.0, 0.0}, peak = 0.0, journal[3], t = 0.0;
    for (int n = 0; n < steps; ++n) {
        const double grid_end = (n + 1) * h;
        while (t < grid_end) {   /* one grid step, in pieces where the FMU returns early */
            fmi3Boolean event = fmi3False, stop = fmi3False, returned_early = fmi3False;
            fmi3Float64 reached = t;
            journal_at(t, journal);
            CHECK(set_float64(bearing, inputs, 3, journal, 3))
            const double step = t == n * h ? h : grid_end - t;   /* a whole step: h, as bearing_host.c's */
            CHECK(do_step(bearing, t, step, fmi3True, &event, &stop, &returned_early, &reached))
            CHECK(get_float64(bearing, outputs, 2, force, 2))
            if (force[0] > peak) peak = force[0];
            if (!returned_early) {
                t = grid_end;
                break;
            }
            double gap = 0.0;
            journal_at(reached, journal);
            CHECK(set_float64(bearing, inputs, 3, journal, 3))
            CHECK(get_float64(bearing, &gap_reference, 1, &gap, 1))
            printf("early t %.17g gap %.17g event %d\n", reached, gap, (int)event);
            if (event) {
                CHECK(enter_event_mode(bearing))
                CHECK(update_discrete_states(bearing, &need_update, &terminate_now, &nominals, &values,
                                             &event_time_defined, &next_event))
                CHECK(enter_step_mode(bearing))
            }
            t = reached;
        }
        if ((n + 1) % 100 == 0) printf("step %d t %.17g force.y %.17g normal_force %.17g\n", n + 1, t, force[0], force[1]);
    }
    printf("final force.y %.17g normal_force %.17g peak %.17g\n", force[0], force[1], peak);
    CHECK(terminate(bearing))
    free_instance(bearing);
    close_library(library);
    return 0;
}
