/* The binary of a rotordrop FMU: brings up Python in the host process, then forwards
 * every FMI 2.0 co-simulation function to pythonfmu's own library, packed beside this
 * one as "pythonfmu_runtime.so".
 *
 * Why: pythonfmu's library leaves the libpython symbols unresolved, so a host that is
 * not a Python process cannot load it ("undefined symbol: _Py_NoneStruct"); with
 * LD_PRELOAD it loads, but then pythonfmu initialises the interpreter itself and
 * finalises it at unload, which with numpy/scipy loaded corrupts the heap at exit about
 * every other run.  Here:
 *
 *  - If the process already has a Python interpreter (fmpy, libcosimpy, our orchestrator),
 *    nothing is done to Python: its symbols are global already.  Loading a second
 *    libpython there would be fatal, so the interpreter is looked up first.
 *  - Otherwise the libpython recorded at build time is dlopen'ed with RTLD_GLOBAL (so
 *    pythonfmu's library and numpy's extension modules resolve against it), the
 *    interpreter is configured as the build's `python` executable would be (same
 *    sys.prefix, venv and site-packages found by Python's own path computation), the GIL
 *    is released for pythonfmu, which takes it per call from whatever thread the host
 *    uses, and the interpreter is never finalised: pythonfmu sees it initialised and
 *    leaves it alone, and the process's exit ends it.
 *
 * Everything runs on first use (not in a library constructor, so never under the
 * dynamic loader's lock), once per process.  libpython is never closed.
 *
 * pythonfmu's library is never closed either (dlclose could not: its GNU_UNIQUE C++
 * symbols make glibc keep it loaded), but its clean-up is done early, by us.  Left to
 * the exit handlers it corrupts the heap: its destructor function
 * (finalizePythonInterpreter) resets a static shared_ptr that the C++ exit handlers have
 * already destroyed (valgrind: "invalid read ... in finalizePythonInterpreter", then
 * "free(): corrupted unsorted chunks" in whatever frees next, e.g. scipy's libgfortran;
 * every run of a C host here).  Calling that same exported function before the C++
 * exit handlers run empties the shared_ptr while it is alive; the later calls then find
 * it empty and touch no heap.
 */
#define _GNU_SOURCE
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <dlfcn.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#define RUNTIME_NAME "pythonfmu_runtime.so"

/* ----- libpython, through pointers --------------------------------------------------- */

#define PY_POINTER(name) static __typeof__(&name) py_##name
PY_POINTER(Py_IsInitialized);
PY_POINTER(Py_GetVersion);
PY_POINTER(PyConfig_InitPythonConfig);
PY_POINTER(PyConfig_SetBytesString);
PY_POINTER(PyConfig_Clear);
PY_POINTER(Py_InitializeFromConfig);
PY_POINTER(PyStatus_Exception);
PY_POINTER(PyRun_SimpleString);
PY_POINTER(PyEval_SaveThread);
PY_POINTER(PyGILState_Ensure);
PY_POINTER(PyGILState_Release);

static void* python_symbol(void* handle, const char* name, char* error, size_t size)
{
    void* symbol = dlsym(handle, name);
    if (symbol == NULL && error[0] == '\0') {
        snprintf(error, size, "libpython has no symbol %s", name);
    }
    return symbol;
}

static int bind_python(void* handle, char* error, size_t size)
{
#define BIND(name) py_##name = (__typeof__(py_##name))python_symbol(handle, #name, error, size)
    BIND(Py_IsInitialized);
    BIND(Py_GetVersion);
    BIND(PyConfig_InitPythonConfig);
    BIND(PyConfig_SetBytesString);
    BIND(PyConfig_Clear);
    BIND(Py_InitializeFromConfig);
    BIND(PyStatus_Exception);
    BIND(PyRun_SimpleString);
    BIND(PyEval_SaveThread);
    BIND(PyGILState_Ensure);
    BIND(PyGILState_Release);
#undef BIND
    return error[0] == '\0';
}

static int start_interpreter(char* error, size_t size)
{
    PyConfig config;
    py_PyConfig_InitPythonConfig(&config);
    /* the host owns the process's signals, and its environment is not ours to read:
       a PYTHONHOME or PYTHONPATH meant for another Python must not redirect the FMU */
    config.install_signal_handlers = 0;
    config.use_environment = 0;
    config.parse_argv = 0;
    PyStatus status = py_PyConfig_SetBytesString(&config, &config.program_name, ROTORDROP_PYTHON_EXECUTABLE);
    if (!py_PyStatus_Exception(status)) {
        status = py_Py_InitializeFromConfig(&config);
    }
    py_PyConfig_Clear(&config);
    if (py_PyStatus_Exception(status)) {
        snprintf(error, size, "Python did not start: %s", status.err_msg ? status.err_msg : "(no message)");
        return 0;
    }
    if (py_PyRun_SimpleString(ROTORDROP_SITE_SETUP) != 0) {
        snprintf(error, size, "the site set-up of the FMU's Python failed (traceback on stderr)");
        return 0;
    }
    py_PyEval_SaveThread();   /* pythonfmu takes the GIL per call, from any thread */
    return 1;
}

/* ----- pythonfmu's library, through pointers ----------------------------------------- */

static struct {
    fmi2InstantiateTYPE* Instantiate;
    fmi2FreeInstanceTYPE* FreeInstance;
    fmi2SetDebugLoggingTYPE* SetDebugLogging;
    fmi2SetupExperimentTYPE* SetupExperiment;
    fmi2EnterInitializationModeTYPE* EnterInitializationMode;
    fmi2ExitInitializationModeTYPE* ExitInitializationMode;
    fmi2TerminateTYPE* Terminate;
    fmi2ResetTYPE* Reset;
    fmi2GetRealTYPE* GetReal;
    fmi2GetIntegerTYPE* GetInteger;
    fmi2GetBooleanTYPE* GetBoolean;
    fmi2GetStringTYPE* GetString;
    fmi2SetRealTYPE* SetReal;
    fmi2SetIntegerTYPE* SetInteger;
    fmi2SetBooleanTYPE* SetBoolean;
    fmi2SetStringTYPE* SetString;
    fmi2GetFMUstateTYPE* GetFMUstate;
    fmi2SetFMUstateTYPE* SetFMUstate;
    fmi2FreeFMUstateTYPE* FreeFMUstate;
    fmi2SerializedFMUstateSizeTYPE* SerializedFMUstateSize;
    fmi2SerializeFMUstateTYPE* SerializeFMUstate;
    fmi2DeSerializeFMUstateTYPE* DeSerializeFMUstate;
    fmi2GetDirectionalDerivativeTYPE* GetDirectionalDerivative;
    fmi2SetRealInputDerivativesTYPE* SetRealInputDerivatives;
    fmi2GetRealOutputDerivativesTYPE* GetRealOutputDerivatives;
    fmi2DoStepTYPE* DoStep;
    fmi2CancelStepTYPE* CancelStep;
    fmi2GetStatusTYPE* GetStatus;
    fmi2GetRealStatusTYPE* GetRealStatus;
    fmi2GetIntegerStatusTYPE* GetIntegerStatus;
    fmi2GetBooleanStatusTYPE* GetBooleanStatus;
    fmi2GetStringStatusTYPE* GetStringStatus;
} runtime;

static int bind_runtime(void* handle, char* error, size_t size)
{
#define BIND(name) \
    if ((*(void**)&runtime.name = dlsym(handle, "fmi2" #name)) == NULL) { \
        snprintf(error, size, "%s has no function fmi2" #name, RUNTIME_NAME); \
        return 0; \
    }
    BIND(Instantiate) BIND(FreeInstance) BIND(SetDebugLogging) BIND(SetupExperiment)
    BIND(EnterInitializationMode) BIND(ExitInitializationMode) BIND(Terminate) BIND(Reset)
    BIND(GetReal) BIND(GetInteger) BIND(GetBoolean) BIND(GetString)
    BIND(SetReal) BIND(SetInteger) BIND(SetBoolean) BIND(SetString)
    BIND(GetFMUstate) BIND(SetFMUstate) BIND(FreeFMUstate)
    BIND(SerializedFMUstateSize) BIND(SerializeFMUstate) BIND(DeSerializeFMUstate)
    BIND(GetDirectionalDerivative) BIND(SetRealInputDerivatives) BIND(GetRealOutputDerivatives)
    BIND(DoStep) BIND(CancelStep) BIND(GetStatus) BIND(GetRealStatus) BIND(GetIntegerStatus)
    BIND(GetBooleanStatus) BIND(GetStringStatus)
#undef BIND
    return 1;
}

/* ----- bring-up, once per process ----------------------------------------------------------- */

static pthread_once_t bring_up_once = PTHREAD_ONCE_INIT;
static int brought_up = 0;
static char bring_up_error[8192] = "";
static void (*runtime_clean_up)(void) = NULL;   /* pythonfmu's finalizePythonInterpreter */

/* Registered with atexit right after pythonfmu's library is loaded, so it runs before
   that library's own C++ exit handlers (they run last-in first-out); this shared object
   is pinned, so it never runs earlier, at a dlclose.
   With the interpreter started by us or the host, pythonfmu's clean-up only drops its
   bookkeeping object: it does not finalise Python. */
static void clean_up_runtime_early(void)
{
    brought_up = 0;
    if (runtime_clean_up != NULL) runtime_clean_up();
}

static void bring_up(void)
{
    char* error = bring_up_error;
    const size_t size = sizeof bring_up_error;
    /* a Python already in the process: use it, never load a second one */
    void* python = RTLD_DEFAULT;
    if (dlsym(RTLD_DEFAULT, "Py_IsInitialized") == NULL) {
        python = dlopen(ROTORDROP_LIBPYTHON, RTLD_NOW | RTLD_GLOBAL);
        if (python == NULL) {
            snprintf(error, size, "cannot load the FMU's Python library %s: %s", ROTORDROP_LIBPYTHON, dlerror());
            return;
        }
    }
    if (!bind_python(python, error, size)) return;
    const char* version = py_Py_GetVersion();
    if (strncmp(version, ROTORDROP_PYTHON_VERSION, strlen(ROTORDROP_PYTHON_VERSION)) != 0) {
        snprintf(error, size, "the process runs Python %.20s, the FMU was built for Python %s", version,
                 ROTORDROP_PYTHON_VERSION);
        return;
    }
    if (!py_Py_IsInitialized() && !start_interpreter(error, size)) return;

    Dl_info self;
    if (!dladdr((void*)&bring_up, &self) || self.dli_fname == NULL) {
        snprintf(error, size, "cannot find the FMU's binaries folder");
        return;
    }
    char path[4096];
    const char* slash = strrchr(self.dli_fname, '/');
    const int folder_length = slash ? (int)(slash - self.dli_fname) : 1;
    snprintf(path, sizeof path, "%.*s/%s", folder_length, slash ? self.dli_fname : ".", RUNTIME_NAME);
    void* handle = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (handle == NULL) {
        snprintf(error, size, "cannot load pythonfmu's library %s: %s", path, dlerror());
        return;
    }
    /* optional: pythonfmu versions without it have no such exit-time clean-up.  This
       library is pinned first (RTLD_NODELETE): a host such as fmpy dlclose's it at every
       fmi2FreeInstance, and an atexit handler of an unloaded library runs at that
       dlclose, in mid-process, emptying pythonfmu's state under the FMUs still alive.
       Pinned, it stays loaded and its handler runs at process exit only. */
    if (dlopen(self.dli_fname, RTLD_NOW | RTLD_NOLOAD | RTLD_NODELETE) == NULL) {
        snprintf(error, size, "cannot pin the FMU's loader %s: %s", self.dli_fname, dlerror());
        return;
    }
    *(void**)&runtime_clean_up = dlsym(handle, "finalizePythonInterpreter");
    atexit(clean_up_runtime_early);
    brought_up = bind_runtime(handle, error, size);
}

static int ready(void)
{
    pthread_once(&bring_up_once, bring_up);
    return brought_up;
}

/* ----- the FMI 2.0 functions --------------------------------------------------------------- */

const char* fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char* fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions* functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    if (!ready()) {
        /* the host's logger if it gave one; stderr too, since many hosts ignore messages
           logged while an instantiation fails */
        fprintf(stderr, "%s: %s\n", instanceName ? instanceName : "FMU", bring_up_error);
        if (functions != NULL && functions->logger != NULL) {
            functions->logger(functions->componentEnvironment, instanceName, fmi2Fatal, "logStatusFatal", "%s",
                              bring_up_error);
        }
        return NULL;
    }
    return runtime.Instantiate(instanceName, fmuType, fmuGUID, fmuResourceLocation, functions, visible, loggingOn);
}

/* An instance exists only if fmi2Instantiate succeeded, which needs the runtime, so the
   other functions only guard against a host calling them without one. */
#define FORWARD(name, parameters, arguments) \
    fmi2Status fmi2##name parameters \
    { \
        if (!brought_up) return fmi2Error; \
        return runtime.name arguments; \
    }

void fmi2FreeInstance(fmi2Component c)
{
    if (brought_up) runtime.FreeInstance(c);
}

FORWARD(SetDebugLogging, (fmi2Component c, fmi2Boolean loggingOn, size_t nCategories, const fmi2String categories[]),
        (c, loggingOn, nCategories, categories))
FORWARD(SetupExperiment, (fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance, fmi2Real startTime,
                          fmi2Boolean stopTimeDefined, fmi2Real stopTime),
        (c, toleranceDefined, tolerance, startTime, stopTimeDefined, stopTime))
FORWARD(EnterInitializationMode, (fmi2Component c), (c))
FORWARD(ExitInitializationMode, (fmi2Component c), (c))
FORWARD(Terminate, (fmi2Component c), (c))
FORWARD(Reset, (fmi2Component c), (c))
FORWARD(GetReal, (fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]), (c, vr, nvr, value))
FORWARD(GetInteger, (fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]),
        (c, vr, nvr, value))
FORWARD(GetBoolean, (fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]),
        (c, vr, nvr, value))
FORWARD(GetString, (fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]),
        (c, vr, nvr, value))
FORWARD(SetReal, (fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]),
        (c, vr, nvr, value))
FORWARD(SetInteger, (fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]),
        (c, vr, nvr, value))
FORWARD(SetBoolean, (fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]),
        (c, vr, nvr, value))
FORWARD(SetString, (fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]),
        (c, vr, nvr, value))
FORWARD(GetFMUstate, (fmi2Component c, fmi2FMUstate* state), (c, state))
FORWARD(SetFMUstate, (fmi2Component c, fmi2FMUstate state), (c, state))
FORWARD(FreeFMUstate, (fmi2Component c, fmi2FMUstate* state), (c, state))
FORWARD(SerializedFMUstateSize, (fmi2Component c, fmi2FMUstate state, size_t* size), (c, state, size))
FORWARD(SerializeFMUstate, (fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size),
        (c, state, bytes, size))
FORWARD(DeSerializeFMUstate, (fmi2Component c, const fmi2Byte bytes[], size_t size, fmi2FMUstate* state),
        (c, bytes, size, state))
FORWARD(GetDirectionalDerivative, (fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                   const fmi2ValueReference vKnown_ref[], size_t nKnown, const fmi2Real dvKnown[],
                                   fmi2Real dvUnknown[]),
        (c, vUnknown_ref, nUnknown, vKnown_ref, nKnown, dvKnown, dvUnknown))
FORWARD(SetRealInputDerivatives, (fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                  const fmi2Integer order[], const fmi2Real value[]),
        (c, vr, nvr, order, value))
FORWARD(GetRealOutputDerivatives, (fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                   const fmi2Integer order[], fmi2Real value[]),
        (c, vr, nvr, order, value))
FORWARD(DoStep, (fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                 fmi2Boolean noSetFMUStatePriorToCurrentPoint),
        (c, currentCommunicationPoint, communicationStepSize, noSetFMUStatePriorToCurrentPoint))
FORWARD(CancelStep, (fmi2Component c), (c))
FORWARD(GetStatus, (fmi2Component c, const fmi2StatusKind s, fmi2Status* value), (c, s, value))
FORWARD(GetRealStatus, (fmi2Component c, const fmi2StatusKind s, fmi2Real* value), (c, s, value))
FORWARD(GetIntegerStatus, (fmi2Component c, const fmi2StatusKind s, fmi2Integer* value), (c, s, value))
FORWARD(GetBooleanStatus, (fmi2Component c, const fmi2StatusKind s, fmi2Boolean* value), (c, s, value))
FORWARD(GetStringStatus, (fmi2Component c, const fmi2StatusKind s, fmi2String* value), (c, s, value))
