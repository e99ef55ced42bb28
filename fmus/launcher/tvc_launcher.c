/*
 * tvc_launcher.c: the binary of every tvc-cosim pythonfmu FMU (linux64).
 *
 * Installed by cosim.tools.launcher as binaries/linux64/<modelIdentifier>.so; pythonfmu's own
 * binary lies beside it as <modelIdentifier>_pythonfmu.so. Every FMI 2.0 Co-Simulation function
 * is exported and forwarded to that binary, which is dlopen'ed from this file's own folder.
 * The launcher adds two things:
 *
 * 1. Python for hosts that have none. pythonfmu's binary needs libpython's symbols in the
 *    process. If an initialized Python is already there (a Python host), nothing is loaded. A
 *    libpython already loaded but not initialized (preloaded) is used. Otherwise the first of these
 *    that loads and is of the Python major.minor recorded in resources/tvc_python.txt is dlopen'ed:
 *    $TVC_COSIM_LIBPYTHON (when set, the only one tried); resources/python/lib/libpython3.X.so.1.0
 *    (a self-contained FMU, with that folder as its home); the libpython recorded at build time, if
 *    it and its recorded site-packages (numpy) still exist; the python3 found by the shell (PATH),
 *    asked for its libpython, home and site-packages. A recorded site-packages is only used with
 *    the recorded libpython. The launcher initializes the interpreter (Py_InitializeEx(0)), puts
 *    the chosen site-packages before the interpreter's own, imports numpy and checks its version
 *    against the recorded one (at least that), and releases the GIL, all before pythonfmu's first
 *    instance: pythonfmu then finds an initialized interpreter and never finalizes it. If none fits,
 *    fmi2Instantiate logs one fmi2Fatal message naming every place looked at and the fix (also
 *    with logging off), returns NULL, and gives the same answer to every later call.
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
 *    fmi2SetupExperiment and fmi2EnterInitializationMode only when Instantiated,
 *    fmi2ExitInitializationMode only in Initialization Mode, fmi2Terminate only in Step Mode;
 *    fmi2DoStep before fmi2ExitInitializationMode, after fmi2Terminate, or with a step size
 *    that is not finite and > 0; fmi2Set<Type> of a variable that may not be set in the current
 *    state (resources/tvc_rules.txt: one line "type vr causality variability" per variable).
 *    Each violation is logged through the host's logger with category "logStatusError".
 *
 * 3. A host that calls wrongly is not taken down. fmi2Instantiate checks its arguments (callbacks
 *    with a logger, a name, Co-Simulation, a GUID, a resource location that is a file URI of a
 *    folder with slavemodule.txt) and returns NULL with an fmi2Error message otherwise. Every
 *    instance handed out stays in a registry for the life of the process, its memory kept after
 *    fmi2FreeInstance: a NULL component, a pointer never handed out, or a freed instance gets
 *    fmi2Error (fmi2FreeInstance: nothing) and one line on stderr (the host's logger is not
 *    called: it may be gone with the instance).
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
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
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
typedef enum { S_INSTANTIATED, S_INITIALIZATION, S_STEP, S_TERMINATED, S_FATAL, S_FREED } State;
static const char *const STATE_NAMES[] = {"Instantiated", "Initialization Mode", "Step Mode",
                                          "Terminated", "fatal error", "freed"};

typedef struct {
    fmi2Component inner;
    State state;
    fmi2CallbackLogger logger;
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

static void remember_refusal(const char *message);

static void log_to(const fmi2CallbackFunctions *functions, fmi2String name, fmi2Status status, const char *category,
                   const char *format, ...) {
    char message[MESSAGE_SIZE];
    va_list args;
    if (functions == NULL || functions->logger == NULL) return;
    va_start(args, format);
    vsnprintf(message, sizeof message, format, args);
    va_end(args);
    remember_refusal(message);   /* only fmi2Instantiate logs through log_to */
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
        snprintf(error, error_size, "cannot read the variable rules %s: the FMU is incomplete (extract the whole "
                 ".fmu again, or rebuild it with tvc-cosim build)", path);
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

/* ------------------------------------------------------------------ finding an interpreter */
/* What resources/tvc_python.txt records of the building interpreter. */
typedef struct {
    char libpython[PATH_MAX];   /* its shared libpython */
    char home[PATH_MAX];        /* its sys.base_prefix */
    char version[16];           /* its major.minor: the only one the FMU runs with */
    char numpy[32];             /* the numpy version the FMU was built with: the least it runs with */
    int n_paths;                /* its site-packages folders (numpy's first), in site_paths */
} Recorded;

/* A libpython to try: where it came from, its home ("" = its own) and the site-packages it needs. */
typedef struct {
    const char *origin;
    char libpython[PATH_MAX];
    char home[PATH_MAX];
    char (*paths)[PATH_MAX];
    int n_paths;
} Candidate;

/* static, not on the stack (MAX_SITE_PATHS x PATH_MAX = 128 KiB each): used once, under setup_lock */
static char site_paths[MAX_SITE_PATHS][PATH_MAX];
static char found_paths[MAX_SITE_PATHS][PATH_MAX];
static char bundled_paths[1][PATH_MAX];

/* Append to the buffer `text` (of `size`), keeping it terminated. */
static void append(char *text, size_t size, const char *format, ...) __attribute__((format(printf, 3, 4)));

static void append(char *text, size_t size, const char *format, ...) {
    size_t used = strlen(text);
    va_list args;
    if (used + 1 >= size) return;
    va_start(args, format);
    vsnprintf(text + used, size - used, format, args);
    va_end(args);
}

static int is_file(const char *path) {
    struct stat status;
    return stat(path, &status) == 0 && S_ISREG(status.st_mode);
}

static int is_folder(const char *path) {
    struct stat status;
    return stat(path, &status) == 0 && S_ISDIR(status.st_mode);
}

static int same_file(const char *a, const char *b) {
    char x[PATH_MAX], y[PATH_MAX];
    return realpath(a, x) != NULL && realpath(b, y) != NULL && strcmp(x, y) == 0;
}

/* "major.minor.micro" -> a number that orders versions; missing parts count as 0. */
static long version_number(const char *text) {
    int major = 0, minor = 0, micro = 0;
    sscanf(text, "%d.%d.%d", &major, &minor, &micro);
    return (long)major * 1000000L + (long)minor * 1000L + micro;
}

/* Read resources/tvc_python.txt into `recorded`; 0 on success, else a message in error. */
static int read_recorded(const char *path, Recorded *recorded, char *error, size_t error_size) {
    char line[PATH_MAX + 16];
    FILE *file = fopen(path, "r");
    memset(recorded, 0, sizeof *recorded);
    if (file == NULL) {
        snprintf(error, error_size, "cannot read %s: the FMU is incomplete (extract the whole .fmu again, or "
                 "rebuild it with tvc-cosim build)", path);
        return -1;
    }
    while (fgets(line, sizeof line, file) != NULL) {
        chomp(line);
        if (strncmp(line, "libpython ", 10) == 0) snprintf(recorded->libpython, PATH_MAX, "%s", line + 10);
        else if (strncmp(line, "home ", 5) == 0) snprintf(recorded->home, PATH_MAX, "%s", line + 5);
        else if (strncmp(line, "version ", 8) == 0) snprintf(recorded->version, sizeof recorded->version, "%s", line + 8);
        else if (strncmp(line, "numpy ", 6) == 0) snprintf(recorded->numpy, sizeof recorded->numpy, "%s", line + 6);
        else if (strncmp(line, "path ", 5) == 0 && recorded->n_paths < MAX_SITE_PATHS)
            snprintf(site_paths[recorded->n_paths++], PATH_MAX, "%s", line + 5);
    }
    fclose(file);
    if (recorded->version[0] == '\0' || recorded->numpy[0] == '\0') {
        snprintf(error, error_size, "%s records no 'version' or 'numpy' line: the FMU was built by an older "
                 "tvc-cosim; rebuild it with tvc-cosim build", path);
        return -1;
    }
    return 0;
}

/* The python3 on PATH (or the shell's default path), asked for its libpython, home, version, numpy
 * version and site-packages. 0 with `candidate` filled, else the reason in `why`. */
static int ask_python3(Candidate *candidate, char *numpy, size_t numpy_size, char *why, size_t why_size) {
    static const char *const command =
        "python3 -c \"import sys, sysconfig, site, os\n"
        "d = sysconfig.get_config_var('LIBDIR') or ''\n"
        "names = [sysconfig.get_config_var(n) for n in ('INSTSONAME', 'LDLIBRARY')]\n"
        "m = sysconfig.get_config_var('MULTIARCH')\n"
        "found = [os.path.join(f, n) for n in names if n for f in (d, os.path.join(d, m or '')) "
        "if os.path.isfile(os.path.join(f, n)) and not n.endswith('.a')]\n"
        "print('libpython', found[0] if found else '')\n"
        "print('home', sys.base_prefix)\n"
        "print('version', '%d.%d' % sys.version_info[:2])\n"
        "try:\n import numpy; print('numpy', numpy.__version__); print('path', os.path.dirname(os.path.dirname("
        "os.path.realpath(numpy.__file__))))\n"
        "except Exception: print('numpy -')\n"
        "[print('path', p) for p in site.getsitepackages() + [site.getusersitepackages()] if os.path.isdir(p)]\n"
        "\" 2>/dev/null";
    char line[PATH_MAX + 16];
    FILE *pipe = popen(command, "r");
    int status;
    candidate->libpython[0] = candidate->home[0] = '\0';
    candidate->n_paths = 0;
    candidate->paths = found_paths;
    numpy[0] = '\0';
    if (pipe == NULL) {
        snprintf(why, why_size, "cannot run a shell to look for it");
        return -1;
    }
    while (fgets(line, sizeof line, pipe) != NULL) {
        chomp(line);
        if (strncmp(line, "libpython ", 10) == 0) snprintf(candidate->libpython, PATH_MAX, "%s", line + 10);
        else if (strncmp(line, "home ", 5) == 0) snprintf(candidate->home, PATH_MAX, "%s", line + 5);
        else if (strncmp(line, "numpy ", 6) == 0) snprintf(numpy, numpy_size, "%s", line + 6);
        else if (strncmp(line, "path ", 5) == 0 && candidate->n_paths < MAX_SITE_PATHS)
            snprintf(found_paths[candidate->n_paths++], PATH_MAX, "%s", line + 5);
    }
    status = pclose(pipe);
    if (status != 0 || candidate->home[0] == '\0') {
        snprintf(why, why_size, "none that runs");
        return -1;
    }
    if (candidate->libpython[0] == '\0') {
        snprintf(why, why_size, "the one of %s has no shared libpython", candidate->home);
        return -1;
    }
    if (strcmp(numpy, "-") == 0 || numpy[0] == '\0') {
        snprintf(why, why_size, "%s: it cannot import numpy", candidate->libpython);
        return -1;
    }
    return 0;   /* numpy's version is checked by the caller */
}

/* dlopen `path` privately and check it is a libpython of the recorded major.minor. The handle, or NULL
 * with the reason in `why`. */
static void *open_libpython(const char *path, const Recorded *recorded, char *why, size_t why_size) {
    const char *(*get_version)(void);
    const char *reason, *version;
    size_t length = strlen(recorded->version);
    void *library = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (library == NULL) {
        reason = dlerror();
        snprintf(why, why_size, "%s: cannot be loaded (%s)", path, reason ? reason : "unknown error");
        return NULL;
    }
    get_version = (const char *(*)(void))dlsym(library, "Py_GetVersion");
    if (get_version == NULL) {
        snprintf(why, why_size, "%s: not a libpython (no Py_GetVersion)", path);
        dlclose(library);
        return NULL;
    }
    version = get_version();
    if (strncmp(version, recorded->version, length) != 0 || version[length] != '.') {
        snprintf(why, why_size, "%s: Python %.*s, not %s", path, (int)strcspn(version, " "), version,
                 recorded->version);
        dlclose(library);
        return NULL;
    }
    return library;
}

/* Initialize the interpreter of `library`: its home, the candidate's site-packages before the
 * interpreter's own, numpy imported and new enough; the GIL released. 0, else a message in error. */
static int start_python(void *library, const Candidate *candidate, const Recorded *recorded, char *error,
                        size_t error_size) {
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
    void (*fetch)(PyObject **, PyObject **, PyObject **) =
        (void (*)(PyObject **, PyObject **, PyObject **))dlsym(library, "PyErr_Fetch");
    PyObject *(*import)(const char *) = (PyObject * (*)(const char *)) dlsym(library, "PyImport_ImportModule");
    PyObject *(*attribute)(PyObject *, const char *) =
        (PyObject * (*)(PyObject *, const char *)) dlsym(library, "PyObject_GetAttrString");
    PyObject *(*to_text)(PyObject *) = (PyObject * (*)(PyObject *)) dlsym(library, "PyObject_Str");
    void (*set_home)(const wchar_t *) = (void (*)(const wchar_t *))dlsym(library, "Py_SetPythonHome");
    wchar_t *(*decode_locale)(const char *, size_t *) =
        (wchar_t * (*)(const char *, size_t *)) dlsym(library, "Py_DecodeLocale");
    PyObject *sys_path, *numpy, *version;
    long position = 0;

    if (!initialize || !save_thread || !sys_get || !decode || !insert || !size || !item || !as_utf8 || !decref ||
        !clear || !fetch || !import || !attribute || !to_text) {
        snprintf(error, error_size, "the libpython %s lacks a function of Python's C API the launcher needs",
                 candidate->libpython);
        return -1;
    }
    if (candidate->home[0] != '\0' && set_home != NULL && decode_locale != NULL) {
        /* kept for the life of the process, as Py_SetPythonHome requires */
        wchar_t *wide = decode_locale(candidate->home, NULL);
        if (wide != NULL) set_home(wide);
    }
    initialize(0);   /* no signal handlers: the host owns them */
    /* the candidate's site-packages (numpy, ...) go before the interpreter's own site-packages */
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
        for (int i = 0; i < candidate->n_paths; i++) {
            PyObject *text = decode(candidate->paths[i]);
            if (text == NULL) {
                clear();
                continue;
            }
            if (insert(sys_path, position + i, text) != 0) clear();
            decref(text);
        }
    }
    numpy = import("numpy");
    if (numpy == NULL) {
        PyObject *type = NULL, *value = NULL, *traceback = NULL, *text;
        const char *reason = NULL;
        fetch(&type, &value, &traceback);
        text = value ? to_text(value) : NULL;
        if (text != NULL) reason = as_utf8(text);
        snprintf(error, error_size, "the Python %s (%s, home %s) cannot import numpy: %s", candidate->libpython,
                 candidate->origin, candidate->home[0] ? candidate->home : "its own",
                 reason ? reason : "unknown error");
        clear();
        (void)save_thread();
        return -1;
    }
    version = attribute(numpy, "__version__");
    if (version == NULL || as_utf8(version) == NULL ||
        version_number(as_utf8(version)) < version_number(recorded->numpy)) {
        snprintf(error, error_size, "the Python %s (%s) imports numpy %s, older than the numpy %s this FMU was "
                 "built with", candidate->libpython, candidate->origin,
                 version && as_utf8(version) ? as_utf8(version) : "of unknown version", recorded->numpy);
        clear();
        (void)save_thread();
        return -1;
    }
    decref(version);
    decref(numpy);
    /* Release the GIL: pythonfmu takes it with PyGILState_Ensure in every call. The thread
     * state is never restored and Py_Finalize never called (see the head of this file). */
    (void)save_thread();
    return 0;
}

/* Python: make an interpreter available, from the first candidate that loads and is of the recorded
 * version (the search order is at the head of this file). 0 on success, else a message in error. */
static int setup_python(const char *resources, char *error, size_t error_size) {
    static Recorded recorded;
    static Candidate candidate;
    char config_path[PATH_MAX], why[MESSAGE_SIZE], looked[MESSAGE_SIZE] = "";
    const char *wanted = getenv(LIBPYTHON_VARIABLE);
    void *library = NULL;
    int (*is_initialized)(void);

    snprintf(config_path, sizeof config_path, "%s/%s", resources, PYTHON_FILE);
    if (read_recorded(config_path, &recorded, error, error_size) != 0) return -1;
    is_initialized = (int (*)(void))dlsym(RTLD_DEFAULT, "Py_IsInitialized");
    if (is_initialized != NULL && is_initialized()) return 0;   /* a Python host: its interpreter, its sys.path */

    if (is_initialized != NULL) {
        /* a libpython already in the process (preloaded): it is the one; the recorded home and
         * site-packages only if it is the recorded libpython */
        Dl_info info;
        candidate.origin = "already loaded in this process";
        candidate.paths = site_paths;
        if (dladdr((void *)is_initialized, &info) == 0 || info.dli_fname == NULL) {
            snprintf(error, error_size, "the launcher cannot find the file of the libpython in this process");
            return -1;
        }
        snprintf(candidate.libpython, PATH_MAX, "%s", info.dli_fname);
        library = open_libpython(candidate.libpython, &recorded, why, sizeof why);
        if (library == NULL) {
            snprintf(error, error_size, "the libpython already loaded in this process does not fit: %s", why);
            return -1;
        }
        if (same_file(candidate.libpython, recorded.libpython)) {
            snprintf(candidate.home, PATH_MAX, "%s", recorded.home);
            candidate.n_paths = recorded.n_paths;
        }
    } else if (wanted != NULL && wanted[0] != '\0') {
        /* the user's choice is the only candidate; its own home and site-packages (and PYTHONPATH) */
        candidate.origin = "from " LIBPYTHON_VARIABLE;
        candidate.paths = site_paths;
        snprintf(candidate.libpython, PATH_MAX, "%s", wanted);
        if (same_file(wanted, recorded.libpython)) {
            snprintf(candidate.home, PATH_MAX, "%s", recorded.home);
            candidate.n_paths = recorded.n_paths;
        }
        library = open_libpython(wanted, &recorded, why, sizeof why);
        if (library == NULL) {
            snprintf(error, error_size, "%s=%s does not fit: %s. Fix: point %s at the shared libpython%s of a "
                     "Python %s with numpy >= %s, or unset it to let the FMU search", LIBPYTHON_VARIABLE, wanted, why,
                     LIBPYTHON_VARIABLE, recorded.version, recorded.version, recorded.numpy);
            return -1;
        }
    } else {
        /* 1. the interpreter this FMU carries (tvc-cosim build --self-contained) */
        candidate.origin = "carried by this FMU";
        snprintf(candidate.home, PATH_MAX, "%s/python", resources);
        snprintf(candidate.libpython, PATH_MAX, "%s/lib/libpython%s.so.1.0", candidate.home, recorded.version);
        snprintf(bundled_paths[0], PATH_MAX, "%s/lib/python%s/site-packages", candidate.home, recorded.version);
        candidate.paths = bundled_paths;
        candidate.n_paths = 1;
        if (!is_file(candidate.libpython))
            append(looked, sizeof looked, "%s: none (the FMU was not built with --self-contained)",
                   candidate.libpython);
        else if ((library = open_libpython(candidate.libpython, &recorded, why, sizeof why)) == NULL)
            append(looked, sizeof looked, "%s", why);
        /* 2. the interpreter recorded at build time, with its own site-packages */
        if (library == NULL) {
            char numpy_init[PATH_MAX + 32];
            candidate.origin = "recorded at build time";
            snprintf(candidate.libpython, PATH_MAX, "%s", recorded.libpython);
            snprintf(candidate.home, PATH_MAX, "%s", recorded.home);
            candidate.paths = site_paths;
            candidate.n_paths = recorded.n_paths;
            snprintf(numpy_init, sizeof numpy_init, "%s/numpy/__init__.py", recorded.n_paths ? site_paths[0] : "");
            if (!is_file(recorded.libpython))
                append(looked, sizeof looked, "; %s (recorded at build time): no longer there", recorded.libpython);
            else if (!is_file(numpy_init))
                append(looked, sizeof looked, "; %s (recorded at build time): its numpy %s is no longer there",
                       recorded.libpython, numpy_init);
            else if ((library = open_libpython(recorded.libpython, &recorded, why, sizeof why)) == NULL)
                append(looked, sizeof looked, "; %s (recorded at build time)", why);
        }
        /* 3. a python3 found at run time (PATH), with its own site-packages */
        if (library == NULL) {
            candidate.origin = "python3 on PATH";
            char numpy[32];
            if (ask_python3(&candidate, numpy, sizeof numpy, why, sizeof why) != 0)
                append(looked, sizeof looked, "; python3 on PATH: %s", why);
            else if (version_number(numpy) < version_number(recorded.numpy))
                append(looked, sizeof looked, "; python3 on PATH (%s): its numpy %s is older than %s",
                       candidate.libpython, numpy, recorded.numpy);
            else if ((library = open_libpython(candidate.libpython, &recorded, why, sizeof why)) == NULL)
                append(looked, sizeof looked, "; python3 on PATH: %s", why);
        }
        if (library == NULL) {
            snprintf(error, error_size, "no usable Python %s with numpy >= %s for this FMU. Looked for: %s; %s: not "
                     "set. Fix: set %s to the shared libpython%s.so of a Python %s that imports numpy >= %s, or use "
                     "FMUs built with tvc-cosim build --self-contained", recorded.version, recorded.numpy, looked,
                     LIBPYTHON_VARIABLE, LIBPYTHON_VARIABLE, recorded.version, recorded.version, recorded.numpy);
            return -1;
        }
    }
    /* make the chosen libpython's symbols visible to pythonfmu's binary, for the life of the process */
    if (dlopen(candidate.libpython, RTLD_NOW | RTLD_GLOBAL | RTLD_NOLOAD | RTLD_NODELETE) == NULL) {
        snprintf(error, error_size, "cannot make the symbols of %s global", candidate.libpython);
        return -1;
    }
    if (start_python(library, &candidate, &recorded, error, error_size) != 0) {
        append(error, error_size, ". Fix: install numpy >= %s for that Python, set %s to the libpython of another "
               "Python %s, or use FMUs built with tvc-cosim build --self-contained", recorded.numpy,
               LIBPYTHON_VARIABLE, recorded.version);
        return -1;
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
        snprintf(error, error_size, "cannot load pythonfmu's binary %s: %s (extract the whole .fmu again, or "
                 "rebuild it with tvc-cosim build)", path, reason ? reason : "unknown error");
        return -1;
    }
    FMI2_FUNCTIONS(RESOLVE)
    *(void **)(&inner.dropGuard) = dlsym(handle, "finalizePythonInterpreter");
    return 0;
}

/* Once per process: the rules, Python, the pythonfmu binary. 0 on success, else a message in error.
 * A failure is final: every later call gives the same message (Python cannot be set up twice). */
static int setup(char *error, size_t error_size) {
    static char failure[MESSAGE_SIZE] = "";
    char folder[PATH_MAX], file[256], resources[PATH_MAX], path[PATH_MAX + 300];
    int result = 0;
    pthread_mutex_lock(&setup_lock);
    if (!ready && failure[0] == '\0') {
        size_t stem;
        if (own_location(folder, sizeof folder, file, sizeof file) != 0) {
            snprintf(failure, sizeof failure, "the launcher cannot find its own file (dladdr)");
        } else {
            snprintf(path, sizeof path, "%s/../../resources", folder);
            if (realpath(path, resources) == NULL) snprintf(resources, sizeof resources, "%s", path);
            snprintf(path, sizeof path, "%s/%s", resources, RULES_FILE);
            result = rules != NULL ? 0 : load_rules(path, failure, sizeof failure);
            if (result == 0) result = setup_python(resources, failure, sizeof failure);
            if (result == 0) {
                stem = strlen(file);
                if (stem > 3 && strcmp(file + stem - 3, ".so") == 0) stem -= 3;
                snprintf(path, sizeof path, "%s/%.*s%s", folder, (int)stem, file, INNER_SUFFIX);
                result = load_inner(path, failure, sizeof failure);
            }
            ready = result == 0;
            if (ready) failure[0] = '\0';
        }
    }
    if (!ready) snprintf(error, error_size, "%s", failure);
    pthread_mutex_unlock(&setup_lock);
    return ready ? 0 : -1;
}

/* ------------------------------------------------------------------ the instances handed out */
/* Every instance ever handed out, also after fmi2FreeInstance: its memory is kept (a few hundred
 * bytes) so that a freed pointer is recognised and never reused for another instance. */
static pthread_mutex_t registry_lock = PTHREAD_MUTEX_INITIALIZER;
static Instance **registry = NULL;   /* open addressing, by pointer; NULL = empty slot */
/* Why the last fmi2Instantiate returned NULL: told once on stderr with the first call on a NULL
 * component (hosts that go on with NULL often do not show the FMU's log, e.g. ecos below debug). */
static char refused[MESSAGE_SIZE] = "";
static int refusal_told = 0;
static size_t registry_size = 0, registry_count = 0;

static void remember_refusal(const char *message) {
    pthread_mutex_lock(&registry_lock);
    snprintf(refused, sizeof refused, "%s", message);
    refusal_told = 0;
    pthread_mutex_unlock(&registry_lock);
}

static size_t slot_of(const void *pointer, size_t size) {
    uintptr_t key = (uintptr_t)pointer;
    key ^= key >> 17;
    key *= (uintptr_t)0x9E3779B97F4A7C15ull;
    return (size_t)(key >> 7) & (size - 1);
}

/* Add `instance` to the registry; 0, or -1 out of memory. Under registry_lock. */
static int register_instance(Instance *instance) {
    if (2 * (registry_count + 1) > registry_size) {
        size_t size = registry_size ? 2 * registry_size : 64;
        Instance **grown = calloc(size, sizeof *grown);
        if (grown == NULL) return -1;
        for (size_t i = 0; i < registry_size; i++)
            if (registry[i] != NULL) {
                size_t slot = slot_of(registry[i], size);
                while (grown[slot] != NULL) slot = (slot + 1) & (size - 1);
                grown[slot] = registry[i];
            }
        free(registry);
        registry = grown;
        registry_size = size;
    }
    size_t slot = slot_of(instance, registry_size);
    while (registry[slot] != NULL) slot = (slot + 1) & (registry_size - 1);
    registry[slot] = instance;
    registry_count++;
    return 0;
}

static int is_registered(const void *pointer) {
    int found = 0;
    pthread_mutex_lock(&registry_lock);
    if (registry_size > 0)
        for (size_t slot = slot_of(pointer, registry_size); registry[slot] != NULL;
             slot = (slot + 1) & (registry_size - 1))
            if (registry[slot] == pointer) {
                found = 1;
                break;
            }
    pthread_mutex_unlock(&registry_lock);
    return found;
}

/* The instance `c`, or NULL after writing why to stderr: a NULL component, a pointer this FMU never
 * handed out, or an instance already freed. The host's logger is not called then: it belongs to an
 * instance that does not exist (or no longer does). */
static Instance *live_instance(fmi2Component c, const char *function) {
    Instance *instance = c;
    if (c == NULL) {
        pthread_mutex_lock(&registry_lock);
        if (refused[0] != '\0' && !refusal_told) {
            fprintf(stderr, "tvc-cosim FMU: %s: the component is NULL; nothing done (fmi2Error); fmi2Instantiate "
                    "returned NULL: %s\n", function, refused);
            refusal_told = 1;
        } else {
            fprintf(stderr, "tvc-cosim FMU: %s: the component is NULL; nothing done (fmi2Error)\n", function);
        }
        pthread_mutex_unlock(&registry_lock);
        return NULL;
    }
    if (!is_registered(c)) {
        fprintf(stderr, "tvc-cosim FMU: %s: %p is not an instance of this FMU; nothing done (fmi2Error)\n", function,
                c);
        return NULL;
    }
    if (instance->state == S_FREED) {
        fprintf(stderr, "tvc-cosim FMU: %s: the instance '%s' was freed by fmi2FreeInstance; nothing done "
                "(fmi2Error)\n", function, instance->name);
        return NULL;
    }
    return instance;
}

/* 0 if the arguments of fmi2Instantiate can be used, with the resource location as pythonfmu reads it
 * (file:// and the decoded absolute path) in uri; else a message in error. */
static int check_arguments(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                           fmi2String fmuResourceLocation, char *uri, size_t uri_size, char *error,
                           size_t error_size) {
    char path[PATH_MAX], marker[PATH_MAX + 32];
    const char *location = fmuResourceLocation, *rest;
    size_t n = 0;
    if (instanceName == NULL || instanceName[0] == '\0') {
        snprintf(error, error_size, "fmi2Instantiate: the instance name is %s; give a non-empty name",
                 instanceName ? "empty" : "NULL");
        return -1;
    }
    if (fmuType != fmi2CoSimulation) {
        snprintf(error, error_size, "fmi2Instantiate: this FMU is for Co-Simulation only (fmuType %d is not "
                 "fmi2CoSimulation)", (int)fmuType);
        return -1;
    }
    if (fmuGUID == NULL) {
        snprintf(error, error_size, "fmi2Instantiate: the GUID is NULL; pass the guid of modelDescription.xml");
        return -1;
    }
    if (location == NULL || location[0] == '\0') {
        snprintf(error, error_size, "fmi2Instantiate: the resource location is %s; pass the file URI of the "
                 "resources folder of the extracted FMU, e.g. file:///tmp/fmu/resources",
                 location ? "empty" : "NULL");
        return -1;
    }
    if (strncmp(location, "file:", 5) != 0) {
        snprintf(error, error_size, "fmi2Instantiate: the resource location '%s' is not a file URI; pass e.g. "
                 "file:///tmp/fmu/resources", location);
        return -1;
    }
    rest = location + 5;   /* file:///p, file://localhost/p, file:/p */
    if (strncmp(rest, "//localhost/", 12) == 0) rest += 11;
    else if (strncmp(rest, "///", 3) == 0) rest += 2;
    else if (strncmp(rest, "//", 2) == 0) {
        snprintf(error, error_size, "fmi2Instantiate: the resource location '%s' names another host; pass a local "
                 "file URI, e.g. file:///tmp/fmu/resources", location);
        return -1;
    }
    if (rest[0] != '/') {
        snprintf(error, error_size, "fmi2Instantiate: the resource location '%s' is not an absolute file URI; pass "
                 "e.g. file:///tmp/fmu/resources", location);
        return -1;
    }
    for (; *rest != '\0' && n + 1 < sizeof path; rest++) {   /* percent-decoding */
        unsigned int byte;
        if (rest[0] == '%' && sscanf(rest + 1, "%2x", &byte) == 1 && byte != 0) {
            path[n++] = (char)byte;
            rest += 2;
        } else {
            path[n++] = *rest;
        }
    }
    path[n] = '\0';
    snprintf(marker, sizeof marker, "%s/slavemodule.txt", path);
    if (!is_folder(path)) {
        snprintf(error, error_size, "fmi2Instantiate: the resource location '%s' is not a folder (%s); pass the "
                 "resources folder of the extracted FMU", location, path);
        return -1;
    }
    if (!is_file(marker)) {
        snprintf(error, error_size, "fmi2Instantiate: the resource location '%s' is not the resources folder of this "
                 "FMU (it has no slavemodule.txt)", location);
        return -1;
    }
    snprintf(uri, uri_size, "file://%s", path);
    return 0;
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

/* 1 if the instance is in one of the `states` (a bit mask of 1 << State), else logs why and returns 0. */
static int may_call(Instance *instance, const char *function, unsigned int states) {
    char allowed[256] = "";
    if (states & (1u << instance->state)) return 1;
    for (int state = S_INSTANTIATED; state <= S_TERMINATED; state++)
        if (states & (1u << state)) append(allowed, sizeof allowed, "%s%s", allowed[0] ? ", " : "", STATE_NAMES[state]);
    instance_error(instance, "%s: not allowed in %s (only in %s)", function, STATE_NAMES[instance->state], allowed);
    return 0;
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
    char error[MESSAGE_SIZE], uri[PATH_MAX + 8];
    Instance *instance;
    size_t name_length;
    if (functions == NULL || functions->logger == NULL) {
        fprintf(stderr, "tvc-cosim FMU: fmi2Instantiate: no %s; FMI 2.0 requires the callback functions with a "
                "logger (nothing instantiated)\n", functions == NULL ? "callback functions" : "logger");
        return NULL;
    }
    if (check_arguments(instanceName, fmuType, fmuGUID, fmuResourceLocation, uri, sizeof uri, error,
                        sizeof error) != 0) {
        log_to(functions, instanceName, fmi2Error, "logStatusError", "%s", error);
        return NULL;
    }
    if (setup(error, sizeof error) != 0) {
        log_to(functions, instanceName, fmi2Fatal, "logStatusFatal", "%s", error);
        return NULL;
    }
    /* the launcher's own memory, not the host's: it is kept after fmi2FreeInstance (the registry) */
    name_length = strlen(instanceName);
    instance = calloc(1, sizeof *instance + name_length + 1);
    if (instance == NULL) {
        log_to(functions, instanceName, fmi2Fatal, "logStatusFatal", "out of memory");
        return NULL;
    }
    instance->name = (char *)(instance + 1);
    memcpy(instance->name, instanceName, name_length + 1);
    instance->logger = functions->logger;
    instance->environment = functions->componentEnvironment;
    instance->state = S_INSTANTIATED;
    /* serialized: pythonfmu creates its guard without a lock that the drop below would take */
    pthread_mutex_lock(&instantiate_lock);
    instance->inner = inner.Instantiate(instanceName, fmuType, fmuGUID, uri, functions, visible, loggingOn);
    if (inner.dropGuard != NULL) inner.dropGuard();   /* see the head of this file */
    pthread_mutex_unlock(&instantiate_lock);
    if (instance->inner == NULL) {
        free(instance);
        return NULL;
    }
    pthread_mutex_lock(&registry_lock);
    if (register_instance(instance) != 0) {
        pthread_mutex_unlock(&registry_lock);
        inner.FreeInstance(instance->inner);
        free(instance);
        log_to(functions, instanceName, fmi2Fatal, "logStatusFatal", "out of memory");
        return NULL;
    }
    pthread_mutex_unlock(&registry_lock);
    return instance;
}

void fmi2FreeInstance(fmi2Component c) {
    Instance *instance;
    if (c == NULL) return;   /* like free(NULL) */
    instance = live_instance(c, "fmi2FreeInstance");
    if (instance == NULL) return;
    /* after fmi2Fatal pythonfmu's instance is half torn down: it is not freed a second time */
    if (instance->state != S_FATAL) inner.FreeInstance(instance->inner);
    instance->inner = NULL;
    instance->state = S_FREED;   /* the memory stays: see the registry */
}

/* fmi2<name> with the given parameters: refused with fmi2Error for a component that is not a live
 * instance, after fmi2Fatal, or when `allowed` is false (which logs why); otherwise forwarded to
 * pythonfmu's binary with `arguments`, and a result of fmi2OK or fmi2Warning moves the instance to
 * the state `next`. */
#define FORWARD(name, parameters, arguments, allowed, next)                                  \
    fmi2Status fmi2##name parameters {                                                       \
        Instance *instance = live_instance(c, "fmi2" #name);                                 \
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
#define IN(function, states) may_call(instance, function, states)
#define VALUES(type) (fmi2Component c, const fmi2ValueReference vr[], size_t nvr, type value[])
#define STATUS(type) (fmi2Component c, const fmi2StatusKind s, type *value)

FORWARD(SetDebugLogging, (fmi2Component c, fmi2Boolean loggingOn, size_t nCategories, const fmi2String categories[]),
        (instance->inner, loggingOn, nCategories, categories), ALWAYS, SAME)
FORWARD(SetupExperiment, (fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance, fmi2Real startTime,
                          fmi2Boolean stopTimeDefined, fmi2Real stopTime),
        (instance->inner, toleranceDefined, tolerance, startTime, stopTimeDefined, stopTime),
        IN("fmi2SetupExperiment", 1u << S_INSTANTIATED), SAME)
FORWARD(EnterInitializationMode, (fmi2Component c), (instance->inner),
        IN("fmi2EnterInitializationMode", 1u << S_INSTANTIATED), S_INITIALIZATION)
FORWARD(ExitInitializationMode, (fmi2Component c), (instance->inner),
        IN("fmi2ExitInitializationMode", 1u << S_INITIALIZATION), S_STEP)
FORWARD(Terminate, (fmi2Component c), (instance->inner), IN("fmi2Terminate", 1u << S_STEP), S_TERMINATED)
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
