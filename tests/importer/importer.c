/* A minimal FMI 2.0 Co-Simulation importer, ours, for the platform tests: loads an FMU's shared library
 * (LoadLibrary on Windows, dlopen elsewhere), runs a fixed-step Co-Simulation and prints the results.
 * The same source is compiled natively (runs binaries/linux64) and for Windows (runs binaries/win64 and
 * binaries/win32 under wine), so the tests compare the platforms through one importer.
 *
 * Usage: importer BINARY GUID RESOURCE_URI STEP NSTEPS [-r VR=VALUE]... [-i VR=VALUE]... [-o VR]...
 *   -r / -i  set a Real / Integer variable before initialization (parameters, inputs held constant)
 *   -o       record a Real variable at every communication point t_k = k STEP, k = 0..NSTEPS
 * Output: one line per communication point, "k" then the IEEE-754 bit pattern of each recorded value as
 * 16 hex digits (exact, independent of the C library's printf of doubles). Errors: one line on stderr
 * naming the failing call, exit status 1. */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "fmi2Functions.h"

#ifdef _WIN32
#include <windows.h>
typedef HMODULE Library;
static Library open_library(const char *path) { return LoadLibraryA(path); }
static void *symbol(Library lib, const char *name) { return (void *)(intptr_t)GetProcAddress(lib, name); }
static void close_library(Library lib) { FreeLibrary(lib); }
#else
#include <dlfcn.h>
typedef void *Library;
static Library open_library(const char *path) { return dlopen(path, RTLD_NOW | RTLD_LOCAL); }
static void *symbol(Library lib, const char *name) { return dlsym(lib, name); }
static void close_library(Library lib) { dlclose(lib); }
#endif

#define MAX_VARS 64

typedef struct {
    fmi2GetTypesPlatformTYPE *getTypesPlatform;
    fmi2GetVersionTYPE *getVersion;
    fmi2InstantiateTYPE *instantiate;
    fmi2FreeInstanceTYPE *freeInstance;
    fmi2SetupExperimentTYPE *setupExperiment;
    fmi2EnterInitializationModeTYPE *enterInitializationMode;
    fmi2ExitInitializationModeTYPE *exitInitializationMode;
    fmi2SetRealTYPE *setReal;
    fmi2SetIntegerTYPE *setInteger;
    fmi2GetRealTYPE *getReal;
    fmi2DoStepTYPE *doStep;
    fmi2TerminateTYPE *terminate;
} Api;

static void fail(const char *what, const char *detail)
{
    fprintf(stderr, "importer: %s%s%s\n", what, detail ? ": " : "", detail ? detail : "");
    exit(1);
}

static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status, fmi2String category,
                   fmi2String message, ...)
{
    (void)env;
    if (status < fmi2Warning) return;
    va_list ap;
    va_start(ap, message);
    fprintf(stderr, "[%s %s] ", instance ? instance : "?", category ? category : "?");
    vfprintf(stderr, message, ap);
    fputc('\n', stderr);
    va_end(ap);
}

static void *load(Library lib, const char *name)
{
    void *f = symbol(lib, name);
    if (!f) fail("the binary does not export", name);
    return f;
}

static void check(fmi2Status status, const char *call)
{
    if (status > fmi2Warning) fail(call, "failed");
}

static void print_bits(double x)
{
    unsigned long long bits;
    memcpy(&bits, &x, sizeof bits);
    printf(" %016llx", bits);
}

int main(int argc, char **argv)
{
    if (argc < 6) fail("usage", "importer BINARY GUID RESOURCE_URI STEP NSTEPS [-r VR=V]... [-i VR=V]... [-o VR]...");
    const char *binary = argv[1], *guid = argv[2], *resources = argv[3];
    double h = strtod(argv[4], NULL);
    long n = strtol(argv[5], NULL, 10);
    if (!(h > 0.0) || n < 1) fail("STEP and NSTEPS must be positive", argv[4]);

    fmi2ValueReference rvr[MAX_VARS], ivr[MAX_VARS], ovr[MAX_VARS];
    fmi2Real rval[MAX_VARS], out[MAX_VARS];
    fmi2Integer ival[MAX_VARS];
    size_t nr = 0, ni = 0, no = 0;
    for (int a = 6; a < argc; a++) {
        if (a + 1 >= argc) fail("option without a value", argv[a]);
        const char *opt = argv[a], *arg = argv[++a];
        char *end;
        unsigned long vr = strtoul(arg, &end, 10);
        if (nr == MAX_VARS || ni == MAX_VARS || no == MAX_VARS) fail("too many variables", arg);
        if (strcmp(opt, "-o") == 0 && *end == '\0') {
            ovr[no++] = (fmi2ValueReference)vr;
        } else if (strcmp(opt, "-r") == 0 && *end == '=') {
            rvr[nr] = (fmi2ValueReference)vr;
            rval[nr++] = strtod(end + 1, NULL);
        } else if (strcmp(opt, "-i") == 0 && *end == '=') {
            ivr[ni] = (fmi2ValueReference)vr;
            ival[ni++] = (fmi2Integer)strtol(end + 1, NULL, 10);
        } else {
            fail("bad option (want -r VR=VALUE, -i VR=VALUE or -o VR)", arg);
        }
    }

    Library lib = open_library(binary);
    if (!lib) fail("cannot load", binary);
    Api api = {
        (fmi2GetTypesPlatformTYPE *)load(lib, "fmi2GetTypesPlatform"),
        (fmi2GetVersionTYPE *)load(lib, "fmi2GetVersion"),
        (fmi2InstantiateTYPE *)load(lib, "fmi2Instantiate"),
        (fmi2FreeInstanceTYPE *)load(lib, "fmi2FreeInstance"),
        (fmi2SetupExperimentTYPE *)load(lib, "fmi2SetupExperiment"),
        (fmi2EnterInitializationModeTYPE *)load(lib, "fmi2EnterInitializationMode"),
        (fmi2ExitInitializationModeTYPE *)load(lib, "fmi2ExitInitializationMode"),
        (fmi2SetRealTYPE *)load(lib, "fmi2SetReal"),
        (fmi2SetIntegerTYPE *)load(lib, "fmi2SetInteger"),
        (fmi2GetRealTYPE *)load(lib, "fmi2GetReal"),
        (fmi2DoStepTYPE *)load(lib, "fmi2DoStep"),
        (fmi2TerminateTYPE *)load(lib, "fmi2Terminate"),
    };
    if (strcmp(api.getVersion(), fmi2Version) != 0) fail("fmi2GetVersion is not 2.0", api.getVersion());
    if (strcmp(api.getTypesPlatform(), fmi2TypesPlatform) != 0)
        fail("fmi2GetTypesPlatform is not default", api.getTypesPlatform());

    fmi2CallbackFunctions cb = { logger, calloc, free, NULL, NULL };
    fmi2Component c = api.instantiate("importer", fmi2CoSimulation, guid, resources, &cb, fmi2False, fmi2False);
    if (!c) fail("fmi2Instantiate", "returned NULL");
    check(api.setupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0), "fmi2SetupExperiment");
    if (nr) check(api.setReal(c, rvr, nr, rval), "fmi2SetReal");
    if (ni) check(api.setInteger(c, ivr, ni, ival), "fmi2SetInteger");
    check(api.enterInitializationMode(c), "fmi2EnterInitializationMode");
    check(api.exitInitializationMode(c), "fmi2ExitInitializationMode");

    for (long k = 0; k <= n; k++) {
        if (no) check(api.getReal(c, ovr, no, out), "fmi2GetReal");
        printf("%ld", k);
        for (size_t j = 0; j < no; j++) print_bits(out[j]);
        putchar('\n');
        if (k < n) check(api.doStep(c, (double)k * h, h, fmi2True), "fmi2DoStep");
    }
    check(api.terminate(c), "fmi2Terminate");
    api.freeInstance(c);
    close_library(lib);
    return 0;
}
