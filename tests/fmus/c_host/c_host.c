/*
 * A bare FMI 2.0 co-simulation host in C, without libpython: how a C tool (the FMU Compliance
 * Checker, ecos, ...) sees our FMUs. Compiled by tests/fmus/test_launcher.py with gcc -ldl.
 *
 * usage: c_host <unzipped FMU> <modelIdentifier> <guid> <steps> <input vr or -1> <input value> <output vr>
 *               [mode]
 *
 * Loads binaries/linux64/<modelIdentifier>.so, instantiates (resources as a file:// URI), sets up
 * at t = 0, enters and exits initialization, sets the input (if any), does <steps> steps of 1 ms,
 * prints "output <vr> = <value>", terminates, frees, instantiates again, frees, dlcloses, exits 0.
 * It prints "instantiate took <s> s" (wall time of the first fmi2Instantiate). Every logged message
 * is printed as "log <status> <category>: <message>". Modes, each a wrong use of the FMU (exit 0 if
 * every call answers as it must):
 *   expect-null, expect-null-quiet: fmi2Instantiate (loggingOn true / false) must return NULL;
 *   resource-null, resource-empty, resource-relative, resource-http, resource-missing,
 *   resource-file, resource-not-fmu: fmi2Instantiate with such a resource location must return NULL;
 *   free-twice: fmi2FreeInstance twice; after-free: calls on a freed instance; null-component:
 *   calls with a NULL component; wrong-state: calls in a state FMI 2.0 does not allow them in.
 * In the last four, each call is printed as "call <function> -> <status>" and must give fmi2Error.
 * Exit codes: 0 ok, 2 usage, 3 load, 4 call failed, 5 output not finite, 6 unexpected instance,
 * 7 a wrong call not answered with fmi2Error.
 */
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

typedef void *fmi2Component;
typedef unsigned int fmi2ValueReference;
typedef int fmi2Status;
typedef void (*Logger)(void *, const char *, fmi2Status, const char *, const char *, ...);
typedef struct {
    Logger logger;
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(void *, fmi2Status);
    void *componentEnvironment;
} Callbacks;

typedef fmi2Component (*Instantiate)(const char *, int, const char *, const char *, const Callbacks *, int, int);
typedef void (*FreeInstance)(fmi2Component);
typedef fmi2Status (*SetupExperiment)(fmi2Component, int, double, double, int, double);
typedef fmi2Status (*Mode)(fmi2Component);
typedef fmi2Status (*SetReal)(fmi2Component, const fmi2ValueReference *, size_t, const double *);
typedef fmi2Status (*GetReal)(fmi2Component, const fmi2ValueReference *, size_t, double *);
typedef fmi2Status (*DoStep)(fmi2Component, double, double, int);

static void logger(void *env, const char *name, fmi2Status status, const char *category, const char *format, ...) {
    va_list args;
    (void)env;
    (void)name;
    printf("log %d %s: ", status, category ? category : "");
    va_start(args, format);
    vprintf(format, args);
    va_end(args);
    printf("\n");
    fflush(stdout);
}

static void *symbol(void *library, const char *name) {
    void *found = dlsym(library, name);
    if (found == NULL) {
        fprintf(stderr, "missing %s\n", name);
        exit(3);
    }
    return found;
}

static int wrong_calls = 0;   /* wrong calls not answered with fmi2Error (3) */

/* A wrong call: print its status, count it unless it is fmi2Error. */
#define WRONG(call)                                                    \
    do {                                                               \
        fmi2Status status_ = (call);                                   \
        printf("call %s -> %d\n", #call, status_);                     \
        fflush(stdout);                                                \
        if (status_ != 3) wrong_calls++;                               \
    } while (0)

static double seconds(void) {
    struct timespec now;
    clock_gettime(CLOCK_MONOTONIC, &now);
    return now.tv_sec + 1e-9 * now.tv_nsec;
}

#define CHECK(call)                                                    \
    do {                                                               \
        fmi2Status status_ = (call);                                   \
        if (status_ > 1) {                                             \
            fprintf(stderr, "%s returned %d\n", #call, status_);       \
            return 4;                                                  \
        }                                                              \
    } while (0)

int main(int argc, char **argv) {
    char path[4096], uri[4096], other[4096];
    const Callbacks callbacks = {logger, calloc, free, NULL, NULL};
    void *library;
    fmi2Component c;
    int steps;
    const char *mode, *location;
    double started;
    long input;
    double input_value, output = NAN;
    fmi2ValueReference input_vr, output_vr;

    if (argc < 8) {
        fprintf(stderr, "usage: c_host dir modelIdentifier guid steps input_vr input_value output_vr [expect-null]\n");
        return 2;
    }
    steps = atoi(argv[4]);
    input = atol(argv[5]);
    input_value = atof(argv[6]);
    output_vr = (fmi2ValueReference)strtoul(argv[7], NULL, 10);
    mode = argc > 8 ? argv[8] : "run";
    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", argv[1], argv[2]);
    snprintf(uri, sizeof uri, "file://%s/resources", argv[1]);
    location = uri;
    if (strcmp(mode, "resource-null") == 0) location = NULL;
    else if (strcmp(mode, "resource-empty") == 0) location = "";
    else if (strcmp(mode, "resource-relative") == 0) location = "resources";
    else if (strcmp(mode, "resource-http") == 0) location = "http://localhost/resources";
    else if (strcmp(mode, "resource-missing") == 0) location = "file:///no/such/folder/resources";
    else if (strcmp(mode, "resource-file") == 0) {
        snprintf(other, sizeof other, "file://%s/modelDescription.xml", argv[1]);
        location = other;
    } else if (strcmp(mode, "resource-not-fmu") == 0) {
        snprintf(other, sizeof other, "file://%s", argv[1]);
        location = other;
    }

    library = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (library == NULL) {
        fprintf(stderr, "dlopen failed: %s\n", dlerror());
        return 3;
    }
    Instantiate instantiate = (Instantiate)symbol(library, "fmi2Instantiate");
    FreeInstance free_instance = (FreeInstance)symbol(library, "fmi2FreeInstance");
    SetupExperiment setup = (SetupExperiment)symbol(library, "fmi2SetupExperiment");
    Mode enter = (Mode)symbol(library, "fmi2EnterInitializationMode");
    Mode exit_init = (Mode)symbol(library, "fmi2ExitInitializationMode");
    Mode terminate = (Mode)symbol(library, "fmi2Terminate");
    SetReal set_real = (SetReal)symbol(library, "fmi2SetReal");
    GetReal get_real = (GetReal)symbol(library, "fmi2GetReal");
    DoStep do_step = (DoStep)symbol(library, "fmi2DoStep");

    if (strcmp(mode, "null-component") == 0) {
        WRONG(setup(NULL, 0, 0.0, 0.0, 0, 0.0));
        WRONG(enter(NULL));
        WRONG(do_step(NULL, 0.0, 1e-3, 1));
        WRONG(get_real(NULL, &output_vr, 1, &output));
        WRONG(terminate(NULL));
        free_instance(NULL);
        printf("done\n");
        return wrong_calls ? 7 : 0;
    }
    started = seconds();
    c = instantiate("c_host", 1 /* fmi2CoSimulation */, argv[3], location, &callbacks, 0,
                    strcmp(mode, "expect-null-quiet") != 0);
    printf("instantiate took %.6f s\n", seconds() - started);
    if (strcmp(mode, "run") != 0 && strcmp(mode, "free-twice") != 0 && strcmp(mode, "after-free") != 0 &&
        strcmp(mode, "wrong-state") != 0) {
        printf("instantiate returned %s\n", c == NULL ? "NULL" : "an instance");
        dlclose(library);
        return c == NULL ? 0 : 6;
    }
    if (c == NULL) {
        fprintf(stderr, "fmi2Instantiate returned NULL\n");
        return 4;
    }
    if (strcmp(mode, "free-twice") == 0 || strcmp(mode, "after-free") == 0) {
        free_instance(c);
        if (strcmp(mode, "free-twice") == 0) free_instance(c);
        else {
            WRONG(setup(c, 0, 0.0, 0.0, 0, 0.0));
            WRONG(enter(c));
            WRONG(do_step(c, 0.0, 1e-3, 1));
            WRONG(get_real(c, &output_vr, 1, &output));
            WRONG(set_real(c, &output_vr, 1, &output));
            WRONG(terminate(c));
        }
        /* a new instance after that works */
        c = instantiate("c_host_again", 1, argv[3], uri, &callbacks, 0, 1);
        if (c == NULL) return 4;
        CHECK(setup(c, 0, 0.0, 0.0, 0, 0.0));
        CHECK(enter(c));
        CHECK(exit_init(c));
        CHECK(do_step(c, 0.0, 1e-3, 1));
        CHECK(terminate(c));
        free_instance(c);
        printf("done\n");
        return wrong_calls ? 7 : 0;
    }
    if (strcmp(mode, "wrong-state") == 0) {
        WRONG(exit_init(c));                       /* before fmi2EnterInitializationMode */
        WRONG(terminate(c));                       /* before initialization */
        WRONG(do_step(c, 0.0, 1e-3, 1));           /* before initialization */
        CHECK(setup(c, 0, 0.0, 0.0, 0, 0.0));
        CHECK(enter(c));
        WRONG(enter(c));                           /* twice */
        WRONG(setup(c, 0, 0.0, 0.0, 0, 0.0));      /* in Initialization Mode */
        CHECK(exit_init(c));
        WRONG(exit_init(c));                       /* twice */
        CHECK(do_step(c, 0.0, 1e-3, 1));
        CHECK(terminate(c));
        WRONG(terminate(c));                       /* twice */
        WRONG(do_step(c, 1e-3, 1e-3, 1));          /* after fmi2Terminate */
        free_instance(c);
        printf("done\n");
        return wrong_calls ? 7 : 0;
    }
    CHECK(setup(c, 0, 0.0, 0.0, 0, 0.0));
    CHECK(enter(c));
    CHECK(exit_init(c));
    if (input >= 0) {
        input_vr = (fmi2ValueReference)input;
        CHECK(set_real(c, &input_vr, 1, &input_value));
    }
    for (int i = 0; i < steps; i++) CHECK(do_step(c, i * 1e-3, 1e-3, 1));
    CHECK(get_real(c, &output_vr, 1, &output));
    printf("output %u = %.17g\n", output_vr, output);
    CHECK(terminate(c));
    free_instance(c);
    c = instantiate("c_host_again", 1, argv[3], uri, &callbacks, 0, 1);
    if (c == NULL) {
        fprintf(stderr, "the second fmi2Instantiate returned NULL\n");
        return 4;
    }
    free_instance(c);
    dlclose(library);
    printf("done\n");
    return isfinite(output) ? 0 : 5;
}
