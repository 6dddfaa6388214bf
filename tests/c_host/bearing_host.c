/* A minimal FMI 2.0 co-simulation host in C, with no Python in it: it loads the
 * backup-bearing FMU's binary (a .so; a .dll when built with mingw-w64), drives the
 * journal along a prescribed path (straight down at a constant speed into the race, then
 * held there) and prints the contact force.  tests/test_other_tools.py compiles it and
 * runs it in an empty environment; tests/test_native_*.py run it in a chroot without
 * Python and, built with mingw-w64, on the win64 binary under wine.
 *
 *   bearing_host <binary.so> <resource URI> <GUID> <steps> <step size>
 *                <vr journal.y> <vr journal.vy> <vr journal.spin> <vr force.y> <vr normal_force>
 *
 * Value references come from the model description (the test reads it), so the host
 * needs no XML parser.  Output: one "step" line per 100 steps and a last "final" line,
 * numbers printed to round trip (%.17g).  Exit status: 0 when every call succeeded.
 */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

#include "fmi2FunctionTypes.h"

#include "host_library.h"

static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status, fmi2String category,
                   fmi2String message, ...)
{
    va_list args;
    va_start(args, message);
    fprintf(stderr, "[%s %s %d] ", instance ? instance : "", category ? category : "", status);
    vfprintf(stderr, message, args);
    fprintf(stderr, "\n");
    va_end(args);
}

#define CHECK(call) \
    if ((call) > fmi2Warning) { \
        fprintf(stderr, "%s failed\n", #call); \
        return 3; \
    }

int main(int argc, char** argv)
{
    if (argc != 11) {
        fprintf(stderr, "usage: %s binary resources guid steps h vr_y vr_vy vr_spin vr_force_y vr_normal\n", argv[0]);
        return 1;
    }
    const int steps = atoi(argv[4]);
    const double h = atof(argv[5]);
    fmi2ValueReference inputs[3] = {(unsigned)atoi(argv[6]), (unsigned)atoi(argv[7]), (unsigned)atoi(argv[8])};
    fmi2ValueReference outputs[2] = {(unsigned)atoi(argv[9]), (unsigned)atoi(argv[10])};

    void* library = open_library(argv[1]);
    if (library == NULL) {
        fprintf(stderr, "dlopen: %s\n", library_error());
        return 2;
    }
    fmi2InstantiateTYPE* instantiate = (fmi2InstantiateTYPE*)symbol(library, "fmi2Instantiate");
    fmi2SetupExperimentTYPE* setup = (fmi2SetupExperimentTYPE*)symbol(library, "fmi2SetupExperiment");
    fmi2EnterInitializationModeTYPE* enter = (fmi2EnterInitializationModeTYPE*)symbol(library, "fmi2EnterInitializationMode");
    fmi2ExitInitializationModeTYPE* leave = (fmi2ExitInitializationModeTYPE*)symbol(library, "fmi2ExitInitializationMode");
    fmi2SetRealTYPE* set_real = (fmi2SetRealTYPE*)symbol(library, "fmi2SetReal");
    fmi2GetRealTYPE* get_real = (fmi2GetRealTYPE*)symbol(library, "fmi2GetReal");
    fmi2DoStepTYPE* do_step = (fmi2DoStepTYPE*)symbol(library, "fmi2DoStep");
    fmi2TerminateTYPE* terminate = (fmi2TerminateTYPE*)symbol(library, "fmi2Terminate");
    fmi2FreeInstanceTYPE* free_instance = (fmi2FreeInstanceTYPE*)symbol(library, "fmi2FreeInstance");

    const fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    fmi2Component bearing = instantiate("bearing", fmi2CoSimulation, argv[3], argv[2], &callbacks, fmi2False, fmi2False);
    if (bearing == NULL) {
        fprintf(stderr, "fmi2Instantiate failed\n");
        return 3;
    }
    CHECK(setup(bearing, fmi2False, 0.0, 0.0, fmi2False, 0.0))
    CHECK(enter(bearing))
    CHECK(leave(bearing))
    double force[2] = {0.0, 0.0}, peak = 0.0;
    for (int n = 0; n < steps; ++n) {
        const double t = n * h;
        double journal[3] = {-DROP_SPEED * t, -DROP_SPEED, SPIN};   /* y, vy, spin at the step start */
        if (journal[0] < -DEPTH) {
            journal[0] = -DEPTH;
            journal[1] = 0.0;
        }
        CHECK(set_real(bearing, inputs, 3, journal))
        CHECK(do_step(bearing, t, h, fmi2True))
        CHECK(get_real(bearing, outputs, 2, force))
        if (force[0] > peak) peak = force[0];
        if ((n + 1) % 100 == 0) printf("step %d t %.17g force.y %.17g normal_force %.17g\n", n + 1, t + h, force[0], force[1]);
    }
    printf("final force.y %.17g normal_force %.17g peak %.17g\n", force[0], force[1], peak);
    CHECK(terminate(bearing))
    free_instance(bearing);
    close_library(library);
    return 0;
}
