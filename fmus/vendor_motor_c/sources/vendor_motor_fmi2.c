/*
 * VendorMotor: FMI 2.0 Co-Simulation interface (hand-written C, no code generator).
 *
 * Build: gcc -std=c99 -shared -fPIC -O2 -Wall -Wextra -I<FMI 2.0 headers> \
 *            vendor_motor_fmi2.c vendor_motor_model.c -lm -o vendor_motor.so
 * The FMI 2.0 headers (fmi2Functions.h, fmi2FunctionTypes.h, fmi2TypesPlatform.h) are not shipped
 * with the sources; fmpy ships them in fmpy/c-code.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "vendor_motor_model.h"

/* Must equal the guid attribute of modelDescription.xml. */
#define VM_GUID "{8c5b7e9e-2f43-4f0b-9d6e-6a1c3b7d0e52}"

#define VM_STATE_MAGIC   0x564D5331u /* "VMS1" */
#define VM_STATE_VERSION 1u

enum {
    VR_u_cmd = 0, VR_w_out = 1, VR_phi_out = 2,
    VR_T_out = 3, VR_i_a = 4, VR_w_m = 5, VR_T_m = 6, VR_u_term = 7,
    VR_R_a = 8, VR_L_a = 9, VR_k_t = 10, VR_k_e = 11, VR_J_m = 12, VR_b_v = 13, VR_T_c = 14,
    VR_w_eps = 15, VR_eta = 16, VR_n_gear = 17, VR_i_max = 18, VR_u_max = 19, VR_i_a0 = 20,
    VR_J_out = 21,
    VR_COUNT = 22
};

typedef enum {
    M_INSTANTIATED = 1 << 0,
    M_INIT         = 1 << 1,
    M_STEP         = 1 << 2,
    M_TERMINATED   = 1 << 3,
    M_ERROR        = 1 << 4,
    M_FATAL        = 1 << 5
} Mode;

#define M_ANY (M_INSTANTIATED | M_INIT | M_STEP | M_TERMINATED | M_ERROR)

/* Everything an FMU state holds; copied verbatim by Get/SetFMUstate and (de)serialization. */
typedef struct {
    unsigned int magic;
    unsigned int version;
    unsigned int size;
    int mode;
    vm_params p;
    vm_inputs in;
    double i_a;          /* state: armature current [A]              */
    double time;         /* [s] current communication point          */
    double start_time;   /* [s]                                      */
    int flags;           /* VM_* flags of the last step              */
    int exceeded_logged; /* limiter-exceeded warning already given   */
} ModelData;

enum { LOG_ERROR = 0, LOG_WARNING = 1, LOG_LIMITER = 2, LOG_CALLS = 3, LOG_N = 4 };
static const char *const LOG_NAMES[LOG_N] = {"logStatusError", "logStatusWarning", "logLimiter", "logCalls"};

typedef struct {
    ModelData d;
    char *name;
    fmi2CallbackFunctions cb;
    int logging_on;
    int category_on[LOG_N];
} Instance;

/* ------------------------------------------------------------------------------------ logging */

static void log_message(const Instance *inst, fmi2Status status, int category, const char *fmt, ...)
{
    char text[2048], escaped[4096];
    size_t k, j = 0;
    va_list args;
    if (inst == NULL || inst->cb.logger == NULL) {
        return;
    }
    /* Errors and warnings always reach the logger; other messages only when enabled. */
    if (status == fmi2OK && !(inst->logging_on && inst->category_on[category])) {
        return;
    }
    va_start(args, fmt);
    vsnprintf(text, sizeof(text), fmt, args);
    va_end(args);
    /* The logger treats the message as a printf format: pass it with '%' escaped, no arguments. */
    for (k = 0; text[k] != '\0' && j < sizeof(escaped) - 3; k++) {
        if (text[k] == '%') {
            escaped[j++] = '%';
        }
        escaped[j++] = text[k];
    }
    escaped[j] = '\0';
    inst->cb.logger(inst->cb.componentEnvironment, inst->name, status, LOG_NAMES[category], escaped);
}

static fmi2Status fail(Instance *inst, const char *fmt, const char *fname, const char *detail)
{
    log_message(inst, fmi2Error, LOG_ERROR, fmt, fname, detail);
    return fmi2Error;
}

/* Checks the instance pointer and that the call is legal in the present mode. */
static int allowed(Instance *inst, const char *fname, int modes)
{
    if (inst == NULL) {
        return 0;
    }
    if (!(inst->d.mode & modes)) {
        log_message(inst, fmi2Error, LOG_ERROR, "%s: not allowed in the present state (mode %d)",
                    fname, inst->d.mode);
        return 0;
    }
    log_message(inst, fmi2OK, LOG_CALLS, "%s", fname);
    return 1;
}

static fmi2Status error_mode(Instance *inst)
{
    inst->d.mode = M_ERROR;
    return fmi2Error;
}

/* ------------------------------------------------------------------------------- variable map */

static double *parameter_slot(Instance *inst, fmi2ValueReference vr)
{
    vm_params *p = &inst->d.p;
    switch (vr) {
    case VR_R_a: return &p->R_a;
    case VR_L_a: return &p->L_a;
    case VR_k_t: return &p->k_t;
    case VR_k_e: return &p->k_e;
    case VR_J_m: return &p->J_m;
    case VR_b_v: return &p->b_v;
    case VR_T_c: return &p->T_c;
    case VR_w_eps: return &p->w_eps;
    case VR_eta: return &p->eta;
    case VR_n_gear: return &p->n_gear;
    case VR_i_max: return &p->i_max;
    case VR_u_max: return &p->u_max;
    case VR_i_a0: return &p->i_a0;
    default: return NULL;
    }
}

static double *input_slot(Instance *inst, fmi2ValueReference vr)
{
    switch (vr) {
    case VR_u_cmd: return &inst->d.in.u_cmd;
    case VR_w_out: return &inst->d.in.w_out;
    case VR_phi_out: return &inst->d.in.phi_out;
    default: return NULL;
    }
}

static double present_current(const Instance *inst)
{
    /* Without inductance the current follows the present inputs (direct feed-through to T_out);
     * otherwise it is the state, before initialization is complete its start value. */
    if (inst->d.p.L_a == 0.0) {
        return vm_step_current(&inst->d.p, &inst->d.in, inst->d.i_a, 0.0, NULL);
    }
    return (inst->d.mode & (M_INSTANTIATED | M_INIT)) ? inst->d.p.i_a0 : inst->d.i_a;
}

static void reset_data(Instance *inst)
{
    memset(&inst->d, 0, sizeof(inst->d));
    inst->d.magic = VM_STATE_MAGIC;
    inst->d.version = VM_STATE_VERSION;
    inst->d.size = (unsigned int)sizeof(ModelData);
    inst->d.mode = M_INSTANTIATED;
    vm_default_params(&inst->d.p);
    inst->d.in.u_cmd = 0.0;
    inst->d.in.w_out = 0.0;
    inst->d.in.phi_out = 0.0;
    inst->d.i_a = inst->d.p.i_a0;
}

/* -------------------------------------------------------------------- inquire and logging */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    Instance *inst = (Instance *)c;
    size_t k;
    int j;
    if (!allowed(inst, "fmi2SetDebugLogging", M_ANY)) {
        return fmi2Error;
    }
    inst->logging_on = loggingOn ? 1 : 0;
    if (nCategories == 0) {
        for (j = 0; j < LOG_N; j++) {
            inst->category_on[j] = inst->logging_on;
        }
        return fmi2OK;
    }
    if (categories == NULL) {
        return fail(inst, "%s: %s", "fmi2SetDebugLogging", "categories is NULL");
    }
    for (k = 0; k < nCategories; k++) {
        int found = 0;
        for (j = 0; j < LOG_N; j++) {
            if (categories[k] != NULL && strcmp(categories[k], LOG_NAMES[j]) == 0) {
                inst->category_on[j] = inst->logging_on;
                found = 1;
            }
        }
        if (!found) {
            return fail(inst, "%s: unknown log category '%s'", "fmi2SetDebugLogging",
                        categories[k] ? categories[k] : "(null)");
        }
    }
    return fmi2OK;
}

/* ------------------------------------------------------------------- creation and destruction */

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    Instance tmp, *inst;
    size_t len;
    int j;
    (void)fmuResourceLocation;
    (void)visible;
    if (functions == NULL) {
        return NULL;
    }
    memset(&tmp, 0, sizeof(tmp));
    tmp.cb = *functions;
    tmp.name = (char *)(instanceName ? instanceName : "vendor_motor");
    if (functions->allocateMemory == NULL || functions->freeMemory == NULL) {
        log_message(&tmp, fmi2Error, LOG_ERROR,
                    "fmi2Instantiate: allocateMemory and freeMemory callbacks are required");
        return NULL;
    }
    if (instanceName == NULL || instanceName[0] == '\0') {
        log_message(&tmp, fmi2Error, LOG_ERROR, "fmi2Instantiate: missing instance name");
        return NULL;
    }
    if (fmuType != fmi2CoSimulation) {
        log_message(&tmp, fmi2Error, LOG_ERROR,
                    "fmi2Instantiate: only Co-Simulation is supported (fmuType = %d)", (int)fmuType);
        return NULL;
    }
    if (fmuGUID == NULL || strcmp(fmuGUID, VM_GUID) != 0) {
        log_message(&tmp, fmi2Error, LOG_ERROR, "fmi2Instantiate: wrong GUID %s, expected %s",
                    fmuGUID ? fmuGUID : "(null)", VM_GUID);
        return NULL;
    }
    inst = (Instance *)functions->allocateMemory(1, sizeof(Instance));
    if (inst == NULL) {
        log_message(&tmp, fmi2Error, LOG_ERROR, "fmi2Instantiate: out of memory");
        return NULL;
    }
    memset(inst, 0, sizeof(*inst));
    inst->cb = *functions;
    len = strlen(instanceName);
    inst->name = (char *)functions->allocateMemory(len + 1, 1);
    if (inst->name == NULL) {
        functions->freeMemory(inst);
        log_message(&tmp, fmi2Error, LOG_ERROR, "fmi2Instantiate: out of memory");
        return NULL;
    }
    memcpy(inst->name, instanceName, len + 1);
    inst->logging_on = loggingOn ? 1 : 0;
    for (j = 0; j < LOG_N; j++) {
        inst->category_on[j] = inst->logging_on;
    }
    reset_data(inst);
    log_message(inst, fmi2OK, LOG_CALLS, "fmi2Instantiate: %s", instanceName);
    return (fmi2Component)inst;
}

void fmi2FreeInstance(fmi2Component c)
{
    Instance *inst = (Instance *)c;
    fmi2CallbackFreeMemory release;
    if (inst == NULL) {
        return;
    }
    release = inst->cb.freeMemory;
    release(inst->name);
    inst->name = NULL;
    release(inst);
}

/* ------------------------------------------------------------------------------ initialization */

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    Instance *inst = (Instance *)c;
    (void)toleranceDefined;
    (void)tolerance;
    if (!allowed(inst, "fmi2SetupExperiment", M_INSTANTIATED)) {
        return fmi2Error;
    }
    if (!isfinite(startTime) || (stopTimeDefined && !(stopTime >= startTime))) {
        log_message(inst, fmi2Error, LOG_ERROR,
                    "fmi2SetupExperiment: invalid start time %.17g or stop time %.17g", startTime, stopTime);
        return fmi2Error;
    }
    inst->d.start_time = startTime;
    inst->d.time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    Instance *inst = (Instance *)c;
    if (!allowed(inst, "fmi2EnterInitializationMode", M_INSTANTIATED)) {
        return fmi2Error;
    }
    inst->d.time = inst->d.start_time;
    inst->d.mode = M_INIT;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    Instance *inst = (Instance *)c;
    char problems[1536];
    if (!allowed(inst, "fmi2ExitInitializationMode", M_INIT)) {
        return fmi2Error;
    }
    if (vm_check_params(&inst->d.p, problems, sizeof(problems)) > 0) {
        log_message(inst, fmi2Error, LOG_ERROR, "fmi2ExitInitializationMode: invalid parameters: %s",
                    problems);
        return error_mode(inst);
    }
    inst->d.i_a = inst->d.p.i_a0;
    inst->d.flags = 0;
    inst->d.exceeded_logged = 0;
    inst->d.mode = M_STEP;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    Instance *inst = (Instance *)c;
    if (!allowed(inst, "fmi2Terminate", M_STEP)) {
        return fmi2Error;
    }
    inst->d.mode = M_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c)
{
    Instance *inst = (Instance *)c;
    if (!allowed(inst, "fmi2Reset", M_ANY)) {
        return fmi2Error;
    }
    reset_data(inst);
    return fmi2OK;
}

/* ----------------------------------------------------------------------------- get and set */

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    Instance *inst = (Instance *)c;
    vm_outputs out;
    size_t k;
    if (!allowed(inst, "fmi2GetReal", M_INIT | M_STEP | M_TERMINATED | M_ERROR)) {
        return fmi2Error;
    }
    if (nvr > 0 && (vr == NULL || value == NULL)) {
        return fail(inst, "%s: %s", "fmi2GetReal", "NULL array");
    }
    vm_outputs_at(&inst->d.p, &inst->d.in, present_current(inst), &out);
    for (k = 0; k < nvr; k++) {
        double *slot = parameter_slot(inst, vr[k]);
        if (slot == NULL) {
            slot = input_slot(inst, vr[k]);
        }
        if (slot != NULL) {
            value[k] = *slot;
            continue;
        }
        switch (vr[k]) {
        case VR_T_out: value[k] = out.T_out; break;
        case VR_i_a: value[k] = out.i_a; break;
        case VR_w_m: value[k] = out.w_m; break;
        case VR_T_m: value[k] = out.T_m; break;
        case VR_u_term: value[k] = out.u_term; break;
        case VR_J_out: value[k] = vm_reflected_inertia(&inst->d.p); break;
        default:
            log_message(inst, fmi2Error, LOG_ERROR, "fmi2GetReal: unknown value reference %u", vr[k]);
            return fmi2Error;
        }
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[])
{
    Instance *inst = (Instance *)c;
    size_t k;
    if (!allowed(inst, "fmi2SetReal", M_INSTANTIATED | M_INIT | M_STEP)) {
        return fmi2Error;
    }
    if (nvr > 0 && (vr == NULL || value == NULL)) {
        return fail(inst, "%s: %s", "fmi2SetReal", "NULL array");
    }
    for (k = 0; k < nvr; k++) {
        double *slot = input_slot(inst, vr[k]);
        if (slot != NULL) {
            if (!isfinite(value[k])) {
                log_message(inst, fmi2Error, LOG_ERROR, "fmi2SetReal: input (value reference %u) = %g is not finite",
                            vr[k], value[k]);
                return error_mode(inst);
            }
            *slot = value[k];
            continue;
        }
        slot = parameter_slot(inst, vr[k]);
        if (slot != NULL) {
            if (!(inst->d.mode & (M_INSTANTIATED | M_INIT))) {
                log_message(inst, fmi2Error, LOG_ERROR,
                            "fmi2SetReal: parameter (value reference %u) is fixed after initialization", vr[k]);
                return fmi2Error;
            }
            *slot = value[k]; /* checked in fmi2ExitInitializationMode */
            continue;
        }
        if (vr[k] < VR_COUNT) {
            log_message(inst, fmi2Error, LOG_ERROR,
                        "fmi2SetReal: value reference %u is an output or calculated parameter", vr[k]);
        } else {
            log_message(inst, fmi2Error, LOG_ERROR, "fmi2SetReal: unknown value reference %u", vr[k]);
        }
        return fmi2Error;
    }
    return fmi2OK;
}

static fmi2Status no_such_variables(Instance *inst, const char *fname, size_t nvr, int modes)
{
    if (!allowed(inst, fname, modes)) {
        return fmi2Error;
    }
    if (nvr > 0) {
        return fail(inst, "%s: %s", fname, "the model has no variables of this type");
    }
    return fmi2OK;
}

#define GETSET_MODES (M_INSTANTIATED | M_INIT | M_STEP | M_TERMINATED | M_ERROR)

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[])
{
    (void)vr; (void)value;
    return no_such_variables((Instance *)c, "fmi2GetInteger", nvr, GETSET_MODES);
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[])
{
    (void)vr; (void)value;
    return no_such_variables((Instance *)c, "fmi2GetBoolean", nvr, GETSET_MODES);
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[])
{
    (void)vr; (void)value;
    return no_such_variables((Instance *)c, "fmi2GetString", nvr, GETSET_MODES);
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[])
{
    (void)vr; (void)value;
    return no_such_variables((Instance *)c, "fmi2SetInteger", nvr, GETSET_MODES);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[])
{
    (void)vr; (void)value;
    return no_such_variables((Instance *)c, "fmi2SetBoolean", nvr, GETSET_MODES);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[])
{
    (void)vr; (void)value;
    return no_such_variables((Instance *)c, "fmi2SetString", nvr, GETSET_MODES);
}

/* ---------------------------------------------------------------------------------- FMU state */

static int state_ok(const ModelData *d)
{
    return d != NULL && d->magic == VM_STATE_MAGIC && d->version == VM_STATE_VERSION &&
           d->size == (unsigned int)sizeof(ModelData);
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    Instance *inst = (Instance *)c;
    ModelData *copy;
    if (!allowed(inst, "fmi2GetFMUstate", M_ANY)) {
        return fmi2Error;
    }
    if (FMUstate == NULL) {
        return fail(inst, "%s: %s", "fmi2GetFMUstate", "FMUstate is NULL");
    }
    copy = (ModelData *)*FMUstate;
    if (copy == NULL) {
        copy = (ModelData *)inst->cb.allocateMemory(1, sizeof(ModelData));
        if (copy == NULL) {
            return fail(inst, "%s: %s", "fmi2GetFMUstate", "out of memory");
        }
    } else if (!state_ok(copy)) {
        return fail(inst, "%s: %s", "fmi2GetFMUstate", "the state to overwrite is not a VendorMotor state");
    }
    memcpy(copy, &inst->d, sizeof(ModelData));
    *FMUstate = copy;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate)
{
    Instance *inst = (Instance *)c;
    if (!allowed(inst, "fmi2SetFMUstate", M_ANY)) {
        return fmi2Error;
    }
    if (!state_ok((const ModelData *)FMUstate)) {
        return fail(inst, "%s: %s", "fmi2SetFMUstate", "not a VendorMotor state");
    }
    memcpy(&inst->d, FMUstate, sizeof(ModelData));
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    Instance *inst = (Instance *)c;
    if (!allowed(inst, "fmi2FreeFMUstate", M_ANY)) {
        return fmi2Error;
    }
    if (FMUstate == NULL) {
        return fmi2OK;
    }
    if (*FMUstate != NULL) {
        inst->cb.freeMemory(*FMUstate);
        *FMUstate = NULL;
    }
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size)
{
    Instance *inst = (Instance *)c;
    if (!allowed(inst, "fmi2SerializedFMUstateSize", M_ANY)) {
        return fmi2Error;
    }
    if (size == NULL || !state_ok((const ModelData *)FMUstate)) {
        return fail(inst, "%s: %s", "fmi2SerializedFMUstateSize", "invalid state or size pointer");
    }
    *size = sizeof(ModelData);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size)
{
    Instance *inst = (Instance *)c;
    if (!allowed(inst, "fmi2SerializeFMUstate", M_ANY)) {
        return fmi2Error;
    }
    if (serializedState == NULL || !state_ok((const ModelData *)FMUstate)) {
        return fail(inst, "%s: %s", "fmi2SerializeFMUstate", "invalid state or buffer");
    }
    if (size < sizeof(ModelData)) {
        return fail(inst, "%s: %s", "fmi2SerializeFMUstate", "buffer too small");
    }
    memcpy(serializedState, FMUstate, sizeof(ModelData));
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate)
{
    Instance *inst = (Instance *)c;
    ModelData incoming;
    if (!allowed(inst, "fmi2DeSerializeFMUstate", M_ANY)) {
        return fmi2Error;
    }
    if (serializedState == NULL || FMUstate == NULL || size != sizeof(ModelData)) {
        return fail(inst, "%s: %s", "fmi2DeSerializeFMUstate", "invalid buffer or size");
    }
    memcpy(&incoming, serializedState, sizeof(ModelData));
    if (!state_ok(&incoming)) {
        return fail(inst, "%s: %s", "fmi2DeSerializeFMUstate", "not a serialized VendorMotor state");
    }
    if (*FMUstate == NULL) {
        *FMUstate = inst->cb.allocateMemory(1, sizeof(ModelData));
        if (*FMUstate == NULL) {
            return fail(inst, "%s: %s", "fmi2DeSerializeFMUstate", "out of memory");
        }
    }
    memcpy(*FMUstate, &incoming, sizeof(ModelData));
    return fmi2OK;
}

/* ---------------------------------------------------------------- unsupported capabilities */

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[])
{
    (void)vUnknown_ref; (void)nUnknown; (void)vKnown_ref; (void)nKnown; (void)dvKnown; (void)dvUnknown;
    return fail((Instance *)c, "%s: %s", "fmi2GetDirectionalDerivative",
                "not provided (providesDirectionalDerivative = false)");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[])
{
    (void)vr; (void)nvr; (void)order; (void)value;
    return fail((Instance *)c, "%s: %s", "fmi2SetRealInputDerivatives",
                "not supported (canInterpolateInputs = false)");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[])
{
    (void)vr; (void)nvr; (void)order; (void)value;
    return fail((Instance *)c, "%s: %s", "fmi2GetRealOutputDerivatives",
                "not supported (maxOutputDerivativeOrder = 0)");
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
    return fail((Instance *)c, "%s: %s", "fmi2CancelStep", "not supported (canRunAsynchronuously = false)");
}

/* ------------------------------------------------------------------------------------ stepping */

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    Instance *inst = (Instance *)c;
    double i1;
    int flags = 0;
    fmi2Status status = fmi2OK;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!allowed(inst, "fmi2DoStep", M_STEP)) {
        return fmi2Error;
    }
    if (!isfinite(currentCommunicationPoint) || !isfinite(communicationStepSize) || communicationStepSize < 0.0) {
        log_message(inst, fmi2Error, LOG_ERROR, "fmi2DoStep: invalid communication point %.17g or step size %.17g",
                    currentCommunicationPoint, communicationStepSize);
        return fmi2Error;
    }
    if (fabs(currentCommunicationPoint - inst->d.time) > 1e-9 * (1.0 + fabs(inst->d.time))) {
        log_message(inst, fmi2OK, LOG_CALLS,
                    "fmi2DoStep: communication point %.17g differs from the FMU time %.17g; using the master's",
                    currentCommunicationPoint, inst->d.time);
    }
    i1 = vm_step_current(&inst->d.p, &inst->d.in, inst->d.i_a, communicationStepSize, &flags);
    if (!isfinite(i1)) {
        log_message(inst, fmi2Error, LOG_ERROR, "fmi2DoStep: armature current became %g at t = %.17g", i1,
                    currentCommunicationPoint);
        return error_mode(inst);
    }
    if ((flags & VM_LIMITER_ACTIVE) != (inst->d.flags & VM_LIMITER_ACTIVE)) {
        log_message(inst, fmi2OK, LOG_LIMITER, "current limiter %s at t = %.17g (i_a = %.6g A)",
                    (flags & VM_LIMITER_ACTIVE) ? "engaged" : "released",
                    currentCommunicationPoint + communicationStepSize, i1);
    }
    if (flags & VM_LIMITER_EXCEEDED) {
        if (!inst->d.exceeded_logged) {
            log_message(inst, fmi2Warning, LOG_WARNING,
                        "fmi2DoStep: motor back-driven beyond the drive's authority at t = %.17g "
                        "(w_m = %.6g rad/s): |i_a| = %.6g A exceeds i_max = %.6g A",
                        currentCommunicationPoint + communicationStepSize,
                        inst->d.p.n_gear * inst->d.in.w_out, fabs(i1), inst->d.p.i_max);
            inst->d.exceeded_logged = 1;
        }
        status = fmi2Warning;
    } else {
        inst->d.exceeded_logged = 0;
    }
    inst->d.i_a = i1;
    inst->d.flags = flags;
    inst->d.time = currentCommunicationPoint + communicationStepSize;
    return status;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    Instance *inst = (Instance *)c;
    (void)s;
    (void)value;
    if (!allowed(inst, "fmi2GetStatus", M_STEP | M_TERMINATED | M_ERROR)) {
        return fmi2Error;
    }
    return fmi2Discard; /* no asynchronous steps */
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    Instance *inst = (Instance *)c;
    if (!allowed(inst, "fmi2GetRealStatus", M_STEP | M_TERMINATED | M_ERROR)) {
        return fmi2Error;
    }
    if (s == fmi2LastSuccessfulTime && value != NULL) {
        *value = inst->d.time;
        return fmi2OK;
    }
    return fmi2Discard;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    Instance *inst = (Instance *)c;
    (void)s;
    (void)value;
    if (!allowed(inst, "fmi2GetIntegerStatus", M_STEP | M_TERMINATED | M_ERROR)) {
        return fmi2Error;
    }
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    Instance *inst = (Instance *)c;
    if (!allowed(inst, "fmi2GetBooleanStatus", M_STEP | M_TERMINATED | M_ERROR)) {
        return fmi2Error;
    }
    if (s == fmi2Terminated && value != NULL) {
        *value = fmi2False;
        return fmi2OK;
    }
    return fmi2Discard;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    Instance *inst = (Instance *)c;
    (void)s;
    (void)value;
    if (!allowed(inst, "fmi2GetStringStatus", M_STEP | M_TERMINATED | M_ERROR)) {
        return fmi2Error;
    }
    return fmi2Discard;
}
