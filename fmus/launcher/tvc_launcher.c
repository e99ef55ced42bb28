/*
 * tvc_launcher.c: the binary of every tvc-cosim pythonfmu FMU (linux64).
 *
 * Installed by cosim.tools.launcher as binaries/linux64/<modelIdentifier>.so; pythonfmu's own
 * binary lies beside it as <modelIdentifier>_pythonfmu.so. Every FMI 2.0 Co-Simulation function
 * is exported and forwarded to that binary, which is dlopen'ed from this file's own folder.
 * The launcher adds two things:
 *
 * 1. Python for hosts that have none. pythonfmu's binary needs libpython's symbols in the
 *    process. If Py_IsInitialized is already visible (a Python host, or a preloaded libpython),
 *    nothing is loaded; otherwise libpython is dlopen'ed (RTLD_NOW | RTLD_GLOBAL) from the path
 *    recorded at build time in resources/tvc_python.txt, or from $TVC_COSIM_LIBPYTHON.
 *    If the interpreter is not initialized yet, the launcher initializes it (Py_InitializeEx(0)),
 *    adds the recorded site-packages to sys.path and releases the GIL, all before pythonfmu's
 *    first instance: pythonfmu then finds an initialized interpreter and never finalizes it.
 *    The launcher never calls Py_Finalize either. pythonfmu 0.7, when it initializes Python
 *    itself, finalizes it from a library destructor at unload or exit, after instances were
 *    freed, and that is what crashes C hosts at exit. An interpreter left alive at exit is torn
 *    down by the operating system with the process. libpython and pythonfmu's binary are never
 *    unloaded (extension modules such as numpy keep threads and pointers into them).
 *
 *    pythonfmu 0.7 also destroys its global interpreter guard (a std::shared_ptr<PyState>
 *    created by every fmi2Instantiate) twice at exit: once as a C++ static object (atexit), then
 *    again, already freed, in its ELF destructor (finalizePythonInterpreter), which corrupts the
 *    heap; a later free() at exit aborts ("free(): corrupted unsorted chunks", seen in
 *    libgfortran's destructor). No pythonfmu instance holds a reference to that guard (the
 *    reference is assigned to a moved-from copy), so the launcher drops it right after each
 *    instantiation by calling pythonfmu's exported finalizePythonInterpreter: with the
 *    interpreter initialized beforehand, that only joins pythonfmu's idle worker thread, and the
 *    two destructions at exit then find an empty pointer.
 *
 * 2. FMI 2.0 call rules answered with fmi2Error (pythonfmu itself can only signal fmi2Fatal):
 *    fmi2DoStep before fmi2ExitInitializationMode, after fmi2Terminate, or with a step size
 *    that is not finite and > 0; fmi2Set<Type> of a variable that may not be set in the current
 *    state (resources/tvc_rules.txt: one line "type vr causality variability" per variable).
 *    Each violation is logged through the host's logger with category "logStatusError".
 *
 * Everything else is forwarded unchanged, each function by the one macro FORWARD. The FMI types
 * and prototypes are the standard FMI 2.0 headers (fmi2Functions.h, which declares every function
 * exported; cosim.tools.launcher compiles with -I to the copy fmpy ships). Python's C API is
 * resolved with dlsym only: the launcher does not link libpython. C99 + POSIX (dladdr, a GNU
 * extension).
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <limits.h>
#include <math.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <wchar.h>

#include "fmi2Functions.h"

#if defined(__GNUC__) && !defined(__clang__)
/* Messages and paths are cut to their buffers on purpose (snprintf): no warning for that. */
#pragma GCC diagnostic ignored "-Wformat-truncation"
#endif

/* The one environment variable: path of the libpython to load (instead of the recorded one). */
#define LIBPYTHON_VARIABLE "TVC_COSIM_LIBPYTHON"
#define PYTHON_FILE "tvc_python.txt"
#define RULES_FILE "tvc_rules.txt"
#define INNER_SUFFIX "_pythonfmu.so"
#define MESSAGE_SIZE 2048
#define MAX_SITE_PATHS 32   /* "path" lines of tvc_python.txt read; more are ignored */

/* ------------------------------------------------------------------ the pythonfmu binary */
/* The FMI 2.0 Co-Simulation functions the launcher takes from pythonfmu's binary (X-macro). */
#define FMI2_FUNCTIONS(X)                                                                                      \
    X(GetTypesPlatform) X(GetVersion) X(SetDebugLogging) X(Instantiate) X(FreeInstance) X(SetupExperiment)       \
    X(EnterInitializationMode) X(ExitInitializationMode) X(Terminate) X(Reset) X(GetReal) X(GetInteger)          \
    X(GetBoolean) X(GetString) X(SetReal) X(SetInteger) X(SetBoolean) X(SetString) X(GetFMUstate)                \
    X(SetFMUstate) X(FreeFMUstate) X(SerializedFMUstateSize) X(SerializeFMUstate) X(DeSerializeFMUstate)        \
    X(GetDirectionalDerivative) X(SetRealInputDerivatives) X(GetRealOutputDerivatives) X(DoStep) X(CancelStep)  \
    X(GetStatus) X(GetRealStatus) X(GetIntegerStatus) X(GetBooleanStatus) X(GetStringStatus)

typedef struct {
#define POINTER(name) fmi2##name##TYPE *name;
    FMI2_FUNCTIONS(POINTER)
#undef POINTER
    void (*dropGuard)(void);   /* pythonfmu's finalizePythonInterpreter, if it has one */
} Inner;

/* ------------------------------------------------------------------ variable rules */
enum { T_REAL, T_INTEGER, T_BOOLEAN, T_STRING, T_OTHER };
enum { C_PARAMETER, C_CALCULATED, C_INPUT, C_OUTPUT, C_LOCAL, C_INDEPENDENT };
enum { V_CONSTANT, V_FIXED, V_TUNABLE, V_DISCRETE, V_CONTINUOUS };

typedef struct {
    int type;
    unsigned int vr;
    int causality;
    int variability;
} Rule;

/* Instance states of the FMI 2.0 co-simulation state machine, as far as the rules need them. */
typedef enum { S_INSTANTIATED, S_INITIALIZATION, S_STEP, S_TERMINATED, S_FATAL } State;
static const char *const STATE_NAMES[] = {"Instantiated", "Initialization Mode", "Step Mode",
                                          "Terminated", "fatal error"};

typedef struct {
    fmi2Component inner;
    State state;
    fmi2CallbackLogger logger;
    fmi2CallbackFreeMemory freeMemory;
    fmi2ComponentEnvironment environment;
    char *name;
} Instance;

/* ------------------------------------------------------------------ process-wide state */
static pthread_mutex_t setup_lock = PTHREAD_MUTEX_INITIALIZER;
static pthread_mutex_t instantiate_lock = PTHREAD_MUTEX_INITIALIZER;
static int ready = 0;         /* Python available and the pythonfmu binary loaded */
static Inner inner;
static Rule *rules = NULL;
static size_t n_rules = 0;

/* Python's C API, resolved with dlsym. */
typedef void PyObject;
typedef void PyThreadState;

static void log_to(const fmi2CallbackFunctions *functions, fmi2String name, fmi2Status status, const char *category,
                   const char *format, ...) __attribute__((format(printf, 5, 6)));

static void log_to(const fmi2CallbackFunctions *functions, fmi2String name, fmi2Status status, const char *category,
                   const char *format, ...) {
    char message[MESSAGE_SIZE];
    va_list args;
    if (functions == NULL || functions->logger == NULL) return;
    va_start(args, format);
    vsnprintf(message, sizeof message, format, args);
    va_end(args);
    /* the message is an argument: a '%' in a path or name is never read as a format */
    functions->logger(functions->componentEnvironment, name ? name : "", status, category, "%s", message);
}

static void instance_error(Instance *instance, const char *format, ...) __attribute__((format(printf, 2, 3)));

static void instance_error(Instance *instance, const char *format, ...) {
    char message[MESSAGE_SIZE];
    va_list args;
    if (instance->logger == NULL) return;
    va_start(args, format);
    vsnprintf(message, sizeof message, format, args);
    va_end(args);
    instance->logger(instance->environment, instance->name, fmi2Error, "logStatusError", "%s", message);
}

/* The folder of this shared object (binaries/linux64), without trailing slash, and its file name. */
static int own_location(char *folder, size_t size, char *file, size_t file_size) {
    Dl_info info;
    char resolved[PATH_MAX];
    const char *slash;
    if (dladdr((void *)&own_location, &info) == 0 || info.dli_fname == NULL) return -1;
    if (realpath(info.dli_fname, resolved) == NULL) {
        if (strlen(info.dli_fname) >= sizeof resolved) return -1;
        strcpy(resolved, info.dli_fname);
    }
    slash = strrchr(resolved, '/');
    if (slash == NULL) return -1;
    if ((size_t)(slash - resolved) >= size || strlen(slash + 1) >= file_size) return -1;
    memcpy(folder, resolved, (size_t)(slash - resolved));
    folder[slash - resolved] = '\0';
    strcpy(file, slash + 1);
    return 0;
}

static void chomp(char *line) {
    size_t n = strlen(line);
    while (n > 0 && (line[n - 1] == '\n' || line[n - 1] == '\r')) line[--n] = '\0';
}

static int lookup(const char *word, const char *const *names, int count) {
    for (int i = 0; i < count; i++)
        if (strcmp(word, names[i]) == 0) return i;
    return -1;
}

static int compare_rules(const void *a, const void *b) {
    const Rule *x = a, *y = b;
    if (x->type != y->type) return x->type < y->type ? -1 : 1;
    return x->vr < y->vr ? -1 : x->vr > y->vr;
}

/* Read resources/tvc_rules.txt; 0 on success, else a message in error. */
static int load_rules(const char *path, char *error, size_t error_size) {
    static const char *const types[] = {"Real", "Integer", "Boolean", "String", "Enumeration"};
    static const char *const causalities[] = {"parameter", "calculatedParameter", "input", "output", "local",
                                              "independent"};
    static const char *const variabilities[] = {"constant", "fixed", "tunable", "discrete", "continuous"};
    char line[512], type[64], causality[64], variability[64];
    unsigned int vr;
    size_t capacity = 64;
    FILE *file = fopen(path, "r");
    if (file == NULL) {
        snprintf(error, error_size, "cannot read the variable rules %s", path);
        return -1;
    }
    rules = malloc(capacity * sizeof *rules);
    n_rules = 0;
    while (rules != NULL && fgets(line, sizeof line, file) != NULL) {
        Rule rule;
        if (line[0] == '#' || line[0] == '\n') continue;
        if (sscanf(line, "%63s %u %63s %63s", type, &vr, causality, variability) != 4 ||
            (rule.causality = lookup(causality, causalities, 6)) < 0 ||
            (rule.variability = lookup(variability, variabilities, 5)) < 0) {
            chomp(line);
            snprintf(error, error_size, "%s: unreadable line '%s'", path, line);
            fclose(file);
            return -1;
        }
        rule.type = lookup(type, types, 5);
        if (rule.type < 0) rule.type = T_OTHER;
        if (rule.type == 4) rule.type = T_INTEGER;  /* Enumerations are set with fmi2SetInteger */
        rule.vr = vr;
        if (n_rules == capacity) {
            Rule *grown = realloc(rules, 2 * capacity * sizeof *rules);
            if (grown == NULL) break;
            rules = grown;
            capacity *= 2;
        }
        rules[n_rules++] = rule;
    }
    fclose(file);
    if (rules == NULL) {
        snprintf(error, error_size, "out of memory reading %s", path);
        return -1;
    }
    qsort(rules, n_rules, sizeof *rules, compare_rules);
    return 0;
}

static const Rule *find_rule(int type, unsigned int vr) {
    Rule key;
    key.type = type;
    key.vr = vr;
    return bsearch(&key, rules, n_rules, sizeof *rules, compare_rules);
}

/* Python: make an interpreter available. 0 on success, else a message in error. */
static int setup_python(const char *resources, char *error, size_t error_size) {
    /* static, not on the stack (MAX_SITE_PATHS x PATH_MAX = 128 KiB): setup_python runs once, under setup_lock */
    static char paths[MAX_SITE_PATHS][PATH_MAX];
    char config_path[PATH_MAX], line[PATH_MAX + 16], recorded[PATH_MAX] = "", home[PATH_MAX] = "";
    int n_paths = 0;
    const char *wanted;
    void *library = RTLD_DEFAULT;
    FILE *file;
    int (*is_initialized)(void);

    snprintf(config_path, sizeof config_path, "%s/%s", resources, PYTHON_FILE);
    file = fopen(config_path, "r");
    if (file != NULL) {
        while (fgets(line, sizeof line, file) != NULL) {
            chomp(line);
            if (strncmp(line, "libpython ", 10) == 0) snprintf(recorded, sizeof recorded, "%s", line + 10);
            else if (strncmp(line, "home ", 5) == 0) snprintf(home, sizeof home, "%s", line + 5);
            else if (strncmp(line, "path ", 5) == 0 && n_paths < MAX_SITE_PATHS)
                snprintf(paths[n_paths++], PATH_MAX, "%s", line + 5);
        }
        fclose(file);
    }
    wanted = getenv(LIBPYTHON_VARIABLE);
    if (wanted != NULL && wanted[0] != '\0') home[0] = '\0';   /* another Python: its own home */
    else wanted = recorded;

    is_initialized = (int (*)(void))dlsym(RTLD_DEFAULT, "Py_IsInitialized");
    if (is_initialized == NULL) {
        if (wanted[0] == '\0') {
            snprintf(error, error_size, "this process has no Python and %s records no libpython; set %s to the "
                     "path of a libpython3 shared library", config_path, LIBPYTHON_VARIABLE);
            return -1;
        }
        library = dlopen(wanted, RTLD_NOW | RTLD_GLOBAL | RTLD_NODELETE);
        if (library == NULL) {
            const char *reason = dlerror();
            snprintf(error, error_size, "cannot load libpython %s (%s; the path is that of %s, or of the "
                     "environment variable %s if set): %s", wanted,
                     wanted == recorded ? "recorded at build time" : "from " LIBPYTHON_VARIABLE,
                     config_path, LIBPYTHON_VARIABLE, reason ? reason : "unknown error");
            return -1;
        }
        is_initialized = (int (*)(void))dlsym(library, "Py_IsInitialized");
        if (is_initialized == NULL) {
            snprintf(error, error_size, "%s is not a libpython: it has no Py_IsInitialized", wanted);
            return -1;
        }
    } else if (home[0] != '\0') {
        /* Python is already in the process (preloaded): set its home only if it is the recorded one */
        Dl_info info;
        char running[PATH_MAX], built[PATH_MAX];
        if (dladdr((void *)is_initialized, &info) == 0 || info.dli_fname == NULL ||
            realpath(info.dli_fname, running) == NULL || realpath(recorded, built) == NULL ||
            strcmp(running, built) != 0)
            home[0] = '\0';
    }
    if (is_initialized()) return 0;   /* a Python host: its interpreter, its sys.path */

    {
        void (*initialize)(int) = (void (*)(int))dlsym(library, "Py_InitializeEx");
        PyThreadState *(*save_thread)(void) = (PyThreadState * (*)(void)) dlsym(library, "PyEval_SaveThread");
        PyObject *(*sys_get)(const char *) = (PyObject * (*)(const char *)) dlsym(library, "PySys_GetObject");
        PyObject *(*decode)(const char *) = (PyObject * (*)(const char *)) dlsym(library, "PyUnicode_DecodeFSDefault");
        int (*insert)(PyObject *, long, PyObject *) = (int (*)(PyObject *, long, PyObject *))dlsym(library, "PyList_Insert");
        long (*size)(PyObject *) = (long (*)(PyObject *))dlsym(library, "PyList_Size");
        PyObject *(*item)(PyObject *, long) = (PyObject * (*)(PyObject *, long)) dlsym(library, "PyList_GetItem");
        const char *(*as_utf8)(PyObject *) = (const char *(*)(PyObject *))dlsym(library, "PyUnicode_AsUTF8");
        void (*decref)(PyObject *) = (void (*)(PyObject *))dlsym(library, "Py_DecRef");
        void (*clear)(void) = (void (*)(void))dlsym(library, "PyErr_Clear");
        void (*set_home)(const wchar_t *) = (void (*)(const wchar_t *))dlsym(library, "Py_SetPythonHome");
        wchar_t *(*decode_locale)(const char *, size_t *) =
            (wchar_t * (*)(const char *, size_t *)) dlsym(library, "Py_DecodeLocale");
        PyObject *sys_path;
        long position;

        if (!initialize || !save_thread || !sys_get || !decode || !insert || !size || !item || !as_utf8 || !decref ||
            !clear) {
            snprintf(error, error_size, "the libpython in this process lacks a function of Python's C API the "
                     "launcher needs");
            return -1;
        }
        if (home[0] != '\0' && set_home != NULL && decode_locale != NULL) {
            /* kept for the life of the process, as Py_SetPythonHome requires */
            wchar_t *wide = decode_locale(home, NULL);
            if (wide != NULL) set_home(wide);
        }
        initialize(0);   /* no signal handlers: the host owns them */
        /* the recorded site-packages (numpy, ...) go before the interpreter's own site-packages */
        sys_path = sys_get("path");
        if (sys_path != NULL) {
            long n = size(sys_path);
            for (position = 0; position < n; position++) {
                const char *entry = as_utf8(item(sys_path, position));
                size_t length = entry ? strlen(entry) : 0;
                if (entry == NULL) clear();
                else if ((length >= 13 && strcmp(entry + length - 13, "site-packages") == 0) ||
                         (length >= 13 && strcmp(entry + length - 13, "dist-packages") == 0))
                    break;
            }
            for (int i = 0; i < n_paths; i++) {
                PyObject *text = decode(paths[i]);
                if (text == NULL) {
                    clear();
                    continue;
                }
                if (insert(sys_path, position + i, text) != 0) clear();
                decref(text);
            }
        }
        /* Release the GIL: pythonfmu takes it with PyGILState_Ensure in every call. The thread
         * state is never restored and Py_Finalize never called (see the head of this file). */
        (void)save_thread();
    }
    return 0;
}

#define RESOLVE(name)                                                     \
    *(void **)(&inner.name) = dlsym(handle, "fmi2" #name);                \
    if (inner.name == NULL) {                                             \
        snprintf(error, error_size, "%s has no fmi2" #name, path);        \
        return -1;                                                        \
    }

static int load_inner(const char *path, char *error, size_t error_size) {
    void *handle = dlopen(path, RTLD_NOW | RTLD_LOCAL | RTLD_NODELETE);
    if (handle == NULL) {
        const char *reason = dlerror();
        snprintf(error, error_size, "cannot load pythonfmu's binary %s: %s", path, reason ? reason : "unknown error");
        return -1;
    }
    FMI2_FUNCTIONS(RESOLVE)
    *(void **)(&inner.dropGuard) = dlsym(handle, "finalizePythonInterpreter");
    return 0;
}

/* Once per process: the rules, Python, the pythonfmu binary. 0 on success, else a message in error. */
static int setup(char *error, size_t error_size) {
    char folder[PATH_MAX], file[256], resources[PATH_MAX], path[PATH_MAX + 300];
    int result = 0;
    pthread_mutex_lock(&setup_lock);
    if (!ready) {
        size_t stem;
        if (own_location(folder, sizeof folder, file, sizeof file) != 0) {
            snprintf(error, error_size, "the launcher cannot find its own file (dladdr)");
            result = -1;
        } else {
            snprintf(resources, sizeof resources, "%s/../../resources", folder);
            snprintf(path, sizeof path, "%s/%s", resources, RULES_FILE);
            result = rules != NULL ? 0 : load_rules(path, error, error_size);
            if (result == 0) result = setup_python(resources, error, error_size);
            if (result == 0) {
                stem = strlen(file);
                if (stem > 3 && strcmp(file + stem - 3, ".so") == 0) stem -= 3;
                snprintf(path, sizeof path, "%s/%.*s%s", folder, (int)stem, file, INNER_SUFFIX);
                result = load_inner(path, error, error_size);
            }
            ready = result == 0;
        }
    }
    pthread_mutex_unlock(&setup_lock);
    return result;
}

/* ------------------------------------------------------------------ rules */
static const char *type_names[] = {"Real", "Integer", "Boolean", "String", "?"};

static fmi2Status refuse_after_fatal(Instance *instance, const char *function) {
    instance_error(instance, "%s: not allowed after the instance returned fmi2Fatal", function);
    return fmi2Error;
}

static fmi2Status status_of(Instance *instance, fmi2Status status) {
    if (status == fmi2Fatal) instance->state = S_FATAL;
    return status;
}

/* 1 if the variable (type, vr) may be set in the instance's state, else logs why and returns 0. */
static int may_set(Instance *instance, const char *function, int type, fmi2ValueReference vr) {
    const Rule *rule = find_rule(type, vr);
    const char *why = NULL;
    State state = instance->state;
    if (rule == NULL) {
        instance_error(instance, "%s: there is no %s variable with value reference %u", function,
                       type_names[type], vr);
        return 0;
    }
    if (state == S_TERMINATED) why = "after fmi2Terminate";
    else if (rule->causality == C_INPUT) why = NULL;
    else if (rule->causality == C_PARAMETER && rule->variability == V_TUNABLE) why = NULL;
    else if (rule->causality == C_PARAMETER && rule->variability == V_FIXED)
        why = state == S_STEP ? "a fixed parameter, after fmi2ExitInitializationMode" : NULL;
    else if (rule->causality == C_OUTPUT) why = "an output";
    else if (rule->causality == C_LOCAL) why = "a local variable";
    else if (rule->causality == C_CALCULATED) why = "a calculated parameter";
    else if (rule->causality == C_INDEPENDENT) why = "the independent variable";
    else why = "a constant";
    if (rule->variability == V_CONSTANT && why == NULL) why = "a constant";
    if (why != NULL) {
        instance_error(instance, "%s: value reference %u may not be set (%s; the instance is in %s)", function, vr,
                       why, STATE_NAMES[state]);
        return 0;
    }
    return 1;
}

static int may_set_all(Instance *instance, const char *function, int type, const fmi2ValueReference vr[],
                       size_t nvr) {
    if (nvr > 0 && vr == NULL) {
        instance_error(instance, "%s: no value references", function);
        return 0;
    }
    for (size_t i = 0; i < nvr; i++)
        if (!may_set(instance, function, type, vr[i])) return 0;
    return 1;
}

/* 1 if fmi2DoStep may run in the instance's state with this step size [s], else logs why and returns 0. */
static int may_step(Instance *instance, fmi2Real step_size) {
    if (instance->state != S_STEP) {
        instance_error(instance, "fmi2DoStep: not allowed %s (the instance is in %s)",
                       instance->state == S_TERMINATED ? "after fmi2Terminate" : "before fmi2ExitInitializationMode",
                       STATE_NAMES[instance->state]);
        return 0;
    }
    if (!isfinite(step_size) || !(step_size > 0.0)) {
        instance_error(instance, "fmi2DoStep: the communication step size must be finite and > 0, not %g", step_size);
        return 0;
    }
    return 1;
}

/* ------------------------------------------------------------------ exported FMI functions */
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    char error[MESSAGE_SIZE];
    Instance *instance;
    size_t name_length = instanceName ? strlen(instanceName) : 0;
    if (setup(error, sizeof error) != 0) {
        log_to(functions, instanceName, fmi2Fatal, "logStatusFatal", "%s", error);
        return NULL;
    }
    if (functions != NULL && functions->allocateMemory != NULL && functions->freeMemory != NULL)
        instance = functions->allocateMemory(1, sizeof *instance + name_length + 1);
    else
        instance = calloc(1, sizeof *instance + name_length + 1);
    if (instance == NULL) {
        log_to(functions, instanceName, fmi2Fatal, "logStatusFatal", "out of memory");
        return NULL;
    }
    memset(instance, 0, sizeof *instance);
    instance->name = (char *)(instance + 1);
    if (instanceName) memcpy(instance->name, instanceName, name_length);
    instance->name[name_length] = '\0';
    if (functions != NULL) {
        instance->logger = functions->logger;
        if (functions->allocateMemory != NULL && functions->freeMemory != NULL)
            instance->freeMemory = functions->freeMemory;
        instance->environment = functions->componentEnvironment;
    }
    instance->state = S_INSTANTIATED;
    /* serialized: pythonfmu creates its guard without a lock that the drop below would take */
    pthread_mutex_lock(&instantiate_lock);
    instance->inner = inner.Instantiate(instanceName, fmuType, fmuGUID, fmuResourceLocation, functions, visible,
                                        loggingOn);
    if (inner.dropGuard != NULL) inner.dropGuard();   /* see the head of this file */
    pthread_mutex_unlock(&instantiate_lock);
    if (instance->inner == NULL) {
        if (instance->freeMemory) instance->freeMemory(instance);
        else free(instance);
        return NULL;
    }
    return instance;
}

void fmi2FreeInstance(fmi2Component c) {
    Instance *instance = c;
    if (instance == NULL) return;
    /* after fmi2Fatal pythonfmu's instance is half torn down: it is not freed a second time */
    if (instance->state != S_FATAL) inner.FreeInstance(instance->inner);
    if (instance->freeMemory) instance->freeMemory(instance);
    else free(instance);
}

/* fmi2<name> with the given parameters: refused with fmi2Error after fmi2Fatal or when `allowed` is
 * false (which logs why); otherwise forwarded to pythonfmu's binary with `arguments`, and a result of
 * fmi2OK or fmi2Warning moves the instance to the state `next`. */
#define FORWARD(name, parameters, arguments, allowed, next)                                  \
    fmi2Status fmi2##name parameters {                                                       \
        Instance *instance = c;                                                              \
        fmi2Status status;                                                                   \
        if (instance == NULL) return fmi2Error;                                              \
        if (instance->state == S_FATAL) return refuse_after_fatal(instance, "fmi2" #name);   \
        if (!(allowed)) return fmi2Error;                                                    \
        status = inner.name arguments;                                                       \
        if (status <= fmi2Warning) instance->state = (next);                                 \
        return status_of(instance, status);                                                  \
    }
#define ALWAYS 1
#define SAME instance->state
#define VALUES(type) (fmi2Component c, const fmi2ValueReference vr[], size_t nvr, type value[])
#define STATUS(type) (fmi2Component c, const fmi2StatusKind s, type *value)

FORWARD(SetDebugLogging, (fmi2Component c, fmi2Boolean loggingOn, size_t nCategories, const fmi2String categories[]),
        (instance->inner, loggingOn, nCategories, categories), ALWAYS, SAME)
FORWARD(SetupExperiment, (fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance, fmi2Real startTime,
                          fmi2Boolean stopTimeDefined, fmi2Real stopTime),
        (instance->inner, toleranceDefined, tolerance, startTime, stopTimeDefined, stopTime), ALWAYS, SAME)
FORWARD(EnterInitializationMode, (fmi2Component c), (instance->inner), ALWAYS, S_INITIALIZATION)
FORWARD(ExitInitializationMode, (fmi2Component c), (instance->inner), ALWAYS, S_STEP)
FORWARD(Terminate, (fmi2Component c), (instance->inner), ALWAYS, S_TERMINATED)
FORWARD(Reset, (fmi2Component c), (instance->inner), ALWAYS, S_INSTANTIATED)
FORWARD(GetReal, VALUES(fmi2Real), (instance->inner, vr, nvr, value), ALWAYS, SAME)
FORWARD(GetInteger, VALUES(fmi2Integer), (instance->inner, vr, nvr, value), ALWAYS, SAME)
FORWARD(GetBoolean, VALUES(fmi2Boolean), (instance->inner, vr, nvr, value), ALWAYS, SAME)
FORWARD(GetString, VALUES(fmi2String), (instance->inner, vr, nvr, value), ALWAYS, SAME)
FORWARD(SetReal, VALUES(const fmi2Real), (instance->inner, vr, nvr, value),
        may_set_all(instance, "fmi2SetReal", T_REAL, vr, nvr), SAME)
FORWARD(SetInteger, VALUES(const fmi2Integer), (instance->inner, vr, nvr, value),
        may_set_all(instance, "fmi2SetInteger", T_INTEGER, vr, nvr), SAME)
FORWARD(SetBoolean, VALUES(const fmi2Boolean), (instance->inner, vr, nvr, value),
        may_set_all(instance, "fmi2SetBoolean", T_BOOLEAN, vr, nvr), SAME)
FORWARD(SetString, VALUES(const fmi2String), (instance->inner, vr, nvr, value),
        may_set_all(instance, "fmi2SetString", T_STRING, vr, nvr), SAME)
FORWARD(GetFMUstate, (fmi2Component c, fmi2FMUstate *state), (instance->inner, state), ALWAYS, SAME)
FORWARD(SetFMUstate, (fmi2Component c, fmi2FMUstate state), (instance->inner, state), ALWAYS, SAME)
FORWARD(FreeFMUstate, (fmi2Component c, fmi2FMUstate *state), (instance->inner, state), ALWAYS, SAME)
FORWARD(SerializedFMUstateSize, (fmi2Component c, fmi2FMUstate state, size_t *size), (instance->inner, state, size),
        ALWAYS, SAME)
FORWARD(SerializeFMUstate, (fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size),
        (instance->inner, state, bytes, size), ALWAYS, SAME)
FORWARD(DeSerializeFMUstate, (fmi2Component c, const fmi2Byte bytes[], size_t size, fmi2FMUstate *state),
        (instance->inner, bytes, size, state), ALWAYS, SAME)
FORWARD(GetDirectionalDerivative, (fmi2Component c, const fmi2ValueReference vUnknown[], size_t nUnknown,
                                   const fmi2ValueReference vKnown[], size_t nKnown, const fmi2Real dvKnown[],
                                   fmi2Real dvUnknown[]),
        (instance->inner, vUnknown, nUnknown, vKnown, nKnown, dvKnown, dvUnknown), ALWAYS, SAME)
FORWARD(SetRealInputDerivatives, (fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                  const fmi2Integer order[], const fmi2Real value[]),
        (instance->inner, vr, nvr, order, value), ALWAYS, SAME)
FORWARD(GetRealOutputDerivatives, (fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                   const fmi2Integer order[], fmi2Real value[]),
        (instance->inner, vr, nvr, order, value), ALWAYS, SAME)
FORWARD(DoStep, (fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                 fmi2Boolean noSetFMUStatePriorToCurrentPoint),
        (instance->inner, currentCommunicationPoint, communicationStepSize, noSetFMUStatePriorToCurrentPoint),
        may_step(instance, communicationStepSize), SAME)
FORWARD(CancelStep, (fmi2Component c), (instance->inner), ALWAYS, SAME)
FORWARD(GetStatus, STATUS(fmi2Status), (instance->inner, s, value), ALWAYS, SAME)
FORWARD(GetRealStatus, STATUS(fmi2Real), (instance->inner, s, value), ALWAYS, SAME)
FORWARD(GetIntegerStatus, STATUS(fmi2Integer), (instance->inner, s, value), ALWAYS, SAME)
FORWARD(GetBooleanStatus, STATUS(fmi2Boolean), (instance->inner, s, value), ALWAYS, SAME)
FORWARD(GetStringStatus, STATUS(fmi2String), (instance->inner, s, value), ALWAYS, SAME)
