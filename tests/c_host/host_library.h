/* What the tests' C hosts (bearing_host.c for FMI 2.0, bearing_host3.c for FMI 3.0) share:
 * loading the FMU's binary (a .so; a .dll when built with mingw-w64, run under wine),
 * finding its functions, and the journal path they drive the bearing along. */
#ifndef ROTORDROP_HOST_LIBRARY_H
#define ROTORDROP_HOST_LIBRARY_H

#include <stdio.h>
#include <stdlib.h>

#ifdef _WIN32   /* built with mingw-w64 to test the win64 binary, under wine */
#include <windows.h>
#define open_library(path) ((void*)LoadLibraryA(path))
#define find_symbol(library, name) ((void*)GetProcAddress((HMODULE)(library), name))
#define close_library(library) FreeLibrary((HMODULE)(library))
static const char* library_error(void) { return "LoadLibrary/GetProcAddress failed"; }
#else
#include <dlfcn.h>
#define open_library(path) dlopen(path, RTLD_NOW | RTLD_LOCAL)
#define find_symbol(library, name) dlsym(library, name)
#define close_library(library) dlclose(library)
#define library_error dlerror
#endif

#define DROP_SPEED 0.05   /* m/s, journal speed downwards */
#define DEPTH 260e-6      /* m, where the journal stops: 10 um past the 250 um clearance */
#define SPIN 500.0        /* rad/s */

static void* symbol(void* library, const char* name)
{
    void* found = find_symbol(library, name);
    if (found == NULL) {
        fprintf(stderr, "missing %s: %s\n", name, library_error());
        exit(2);
    }
    return found;
}

#endif
