/*
 * A bare FMI 2.0 co-simulation host in C, without libpython: how a C tool (the FMU Compliance
 * Checker, ecos, ...) sees our FMUs. Compiled by tests/fmus/test_launcher.py with gcc -ldl.
 *
 * usage: c_host <unzipped FMU> <modelIdentifier> <guid> <steps> <input vr or -1> <input value> <output vr>
 *               [expect-null]
 *
 * Loads binaries/linux64/<modelIdentifier>.so, instantiates (resources as a file:// URI), sets up
 * at t = 0, enters and exits initialization, sets the input (if any), does <steps> steps of 1 ms,
 * prints "output <vr> = <value>", terminates, frees, instantiates again, frees, dlcloses, exits 0.
 * With "expect-null" the first fmi2Instantiate must return NULL: the host then dlcloses and exits
 * 0. Every logged message is printed as "log <status> <category>: <message>".
 * Exit codes: 0 ok, 2 usage, 3 load, 4 call failed, 5 output not finite, 6 unexpected instance.
 */
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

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

#define CHECK(call)                                                    \
    do {                                                               \
        fmi2Status status_ = (call);                                   \
        if (status_ > 1) {                                             \
            fprintf(stderr, "%s returned %d\n", #call, status_);       \
            return 4;                                                  \
        }                                                              \
    } while (0)

int main(int argc, char **argv) {
    char path[4096], uri[4096];
    const Callbacks callbacks = {logger, calloc, free, NULL, NULL};
    void *library;
    fmi2Component c;
    int steps, expect_null;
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
    expect_null = argc > 8 && strcmp(argv[8], "expect-null") == 0;
    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", argv[1], argv[2]);
    snprintf(uri, sizeof uri, "file://%s/resources", argv[1]);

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

    c = instantiate("c_host", 1 /* fmi2CoSimulation */, argv[3], uri, &callbacks, 0, 1);
    if (expect_null) {
        printf("instantiate returned %s\n", c == NULL ? "NULL" : "an instance");
        dlclose(library);
        return c == NULL ? 0 : 6;
    }
    if (c == NULL) {
        fprintf(stderr, "fmi2Instantiate returned NULL\n");
        return 4;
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
