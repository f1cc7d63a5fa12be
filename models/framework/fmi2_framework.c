/*
 * fmi2_framework.c -- the FMI 2.0 Co-Simulation API, implemented once for every block.
 *
 * It names no model: the block comes in through config.h (MODEL_IDENTIFIER, INSTANTIATION_TOKEN,
 * ModelData), the generated variables.c (cfg_*) and the block's model.c (model_*).
 *
 * State machine: every API function has a mask of the instance states it may be called in
 * (FMI 2.0 sec. 4.2.4, as in the Modelica Reference-FMUs). A call outside its mask, or any call
 * that ends with fmi2Error, logs a message naming the function and the state and puts the
 * instance into STATE_ERROR, where only getters, status queries, fmi2SetFMUstate (restore a state
 * saved earlier, FMI 2.0 sec. 2.1.3), fmi2FreeFMUstate, fmi2SetDebugLogging, fmi2Reset and
 * fmi2FreeInstance are accepted.
 *
 * Logging: messages go to the host's logger with the category name; the text starts with
 * "[instanceName] function: ". Errors (logStatusError) are always passed to the logger, so every
 * fmi2Error carries a message; other categories only when enabled (loggingOn at instantiation
 * enables logEvents, logStatusWarning, logStatusError; fmi2SetDebugLogging selects any subset,
 * "logAll" = all four).
 *
 * No global mutable state: everything lives in the ModelInstance.
 */
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "framework.h"

/* ------------------------------------------------------------------ state masks */

#define ALL_STATES (STATE_INSTANTIATED | STATE_INITIALIZATION_MODE | STATE_STEP_COMPLETE | \
                    STATE_STEP_FAILED | STATE_TERMINATED | STATE_ERROR)
#define NOT_ERROR (STATE_INSTANTIATED | STATE_INITIALIZATION_MODE | STATE_STEP_COMPLETE | \
                   STATE_STEP_FAILED | STATE_TERMINATED)

#define MASK_SetDebugLogging ALL_STATES
#define MASK_FreeInstance (ALL_STATES | STATE_FATAL)
#define MASK_SetupExperiment STATE_INSTANTIATED
#define MASK_EnterInitializationMode STATE_INSTANTIATED
#define MASK_ExitInitializationMode STATE_INITIALIZATION_MODE
#define MASK_Terminate (STATE_STEP_COMPLETE | STATE_STEP_FAILED)
#define MASK_Reset ALL_STATES
#define MASK_Get (STATE_INITIALIZATION_MODE | STATE_STEP_COMPLETE | STATE_STEP_FAILED | \
                  STATE_TERMINATED | STATE_ERROR)
#define MASK_Set (STATE_INSTANTIATED | STATE_INITIALIZATION_MODE | STATE_STEP_COMPLETE)
#define MASK_GetFMUstate NOT_ERROR
#define MASK_SetFMUstate ALL_STATES
#define MASK_FreeFMUstate ALL_STATES
#define MASK_SerializedFMUstateSize NOT_ERROR
#define MASK_SerializeFMUstate NOT_ERROR
#define MASK_DeSerializeFMUstate NOT_ERROR
#define MASK_GetDirectionalDerivative (STATE_INITIALIZATION_MODE | STATE_STEP_COMPLETE | \
                                       STATE_STEP_FAILED | STATE_TERMINATED)
#define MASK_SetRealInputDerivatives (STATE_INSTANTIATED | STATE_INITIALIZATION_MODE | STATE_STEP_COMPLETE)
#define MASK_GetRealOutputDerivatives (STATE_STEP_COMPLETE | STATE_STEP_FAILED | STATE_TERMINATED)
#define MASK_DoStep STATE_STEP_COMPLETE
#define MASK_CancelStep 0u /* only while an asynchronous step is pending: never here */
#define MASK_GetStatus (STATE_STEP_COMPLETE | STATE_STEP_FAILED | STATE_TERMINATED | STATE_ERROR)

static const char *const category_names[LOG_N_CATEGORIES] = {
    "logEvents", "logStatusWarning", "logStatusError", "logCalls"};

const char *fmu_state_name(InstanceState s)
{
    switch (s) {
    case STATE_INSTANTIATED: return "Instantiated";
    case STATE_INITIALIZATION_MODE: return "InitializationMode";
    case STATE_STEP_COMPLETE: return "StepComplete";
    case STATE_STEP_FAILED: return "StepFailed";
    case STATE_TERMINATED: return "Terminated";
    case STATE_ERROR: return "Error";
    case STATE_FATAL: return "Fatal";
    default: return "Unknown";
    }
}

/* ------------------------------------------------------------------ logging */

static bool category_enabled(const ModelInstance *m, LogCategory cat)
{
    if (cat == LOG_STATUS_ERROR) return true; /* every fmi2Error carries a message */
    return m->loggingOn && (m->logMask & (1u << cat));
}

static void log_va(ModelInstance *m, fmi2Status status, LogCategory cat, const char *fmt, va_list ap)
{
    char buf[1024];
    int n;
    if (!m || !m->cb.logger || (int)cat < 0 || cat >= LOG_N_CATEGORIES || !category_enabled(m, cat))
        return;
    n = snprintf(buf, sizeof buf, "[%s] ", m->instanceName ? m->instanceName : "?");
    if (n < 0 || (size_t)n >= sizeof buf) n = 0;
    vsnprintf(buf + n, sizeof buf - (size_t)n, fmt, ap);
    m->cb.logger(m->cb.componentEnvironment, m->instanceName, status, category_names[cat], buf);
}

void fmu_log(ModelInstance *m, fmi2Status status, LogCategory cat, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    log_va(m, status, cat, fmt, ap);
    va_end(ap);
}

/* Logging before an instance exists (fmi2Instantiate failures). */
static void log_no_instance(const fmi2CallbackFunctions *f, fmi2String name, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;
static void log_no_instance(const fmi2CallbackFunctions *f, fmi2String name, const char *fmt, ...)
{
    char buf[1024];
    va_list ap;
    int n;
    if (!f || !f->logger) return;
    n = snprintf(buf, sizeof buf, "[%s] ", name ? name : "(null)");
    if (n < 0 || (size_t)n >= sizeof buf) n = 0;
    va_start(ap, fmt);
    vsnprintf(buf + n, sizeof buf - (size_t)n, fmt, ap);
    va_end(ap);
    f->logger(f->componentEnvironment, name ? name : "", fmi2Error, "logStatusError", buf);
}

/* ------------------------------------------------------------------ memory */

/* The host's allocateMemory/freeMemory are used when it provides both (FMI 2.0 requires both);
 * otherwise calloc/free. */
static bool host_memory(const fmi2CallbackFunctions *cb)
{
    return cb && cb->allocateMemory && cb->freeMemory;
}

static void *mem_alloc(const fmi2CallbackFunctions *cb, size_t n, size_t size)
{
    void *p;
    if (host_memory(cb)) {
        p = cb->allocateMemory(n, size);
        if (p) memset(p, 0, n * size); /* allocateMemory must act like calloc; make sure */
        return p;
    }
    return calloc(n, size);
}

static void mem_free(const fmi2CallbackFunctions *cb, void *p)
{
    if (!p) return;
    if (host_memory(cb)) cb->freeMemory(p);
    else free(p);
}

/* ------------------------------------------------------------------ helpers */

/* The FMU state: the plain-data tail of ModelInstance, from `state` to the end. */
#define STATE_OFFSET offsetof(ModelInstance, state)
#define STATE_SIZE (sizeof(ModelInstance) - STATE_OFFSET)

static void reset_instance(ModelInstance *m)
{
    memset((char *)m + STATE_OFFSET, 0, STATE_SIZE);
    m->state = STATE_INSTANTIATED;
    m->startTime = 0.0;
    m->stopTime = 0.0;
    m->stopTimeDefined = false;
    m->time = 0.0;
    m->paramsDirty = true;
    m->outputsDirty = true;
    m->lastStepStatus = fmi2OK;
    cfg_set_defaults(&m->d);
}

/* An fmi2Error (or worse) moves the instance to the error state. */
static fmi2Status finish(ModelInstance *m, fmi2Status s)
{
    if (s == fmi2Fatal) m->state = STATE_FATAL;
    else if (s == fmi2Error) m->state = STATE_ERROR;
    return s;
}

static fmi2Status fail(ModelInstance *m, const char *fn, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;
static fmi2Status fail(ModelInstance *m, const char *fn, const char *fmt, ...)
{
    char buf[768];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    fmu_log_error(m, "%s: %s", fn, buf);
    return finish(m, fmi2Error);
}

/* Checks the instance pointer and that `fn` may be called in its state. */
static bool allowed(ModelInstance *m, const char *fn, unsigned mask)
{
    if (!m) return false;
    if (m->state & mask) {
        /* logCalls is off by default: test it here, not after a variadic call per API call */
        if (category_enabled(m, LOG_CALLS)) fmu_log(m, fmi2OK, LOG_CALLS, "%s", fn);
        return true;
    }
    fmu_log_error(m, "%s: not allowed in state %s", fn, fmu_state_name(m->state));
    finish(m, fmi2Error);
    return false;
}

/* Run model_check + model_init if parameters changed (initialization mode only). */
static fmi2Status ensure_initialized(ModelInstance *m, const char *fn)
{
    fmi2Status s;
    if (!m->paramsDirty) return fmi2OK;
    s = model_check(m);
    if (s >= fmi2Error) return fail(m, fn, "parameter consistency check (model_check) failed");
    s = fmu_worst(s, model_init(m));
    if (s >= fmi2Error) return fail(m, fn, "model initialization (model_init) failed");
    m->paramsDirty = false;
    m->outputsDirty = true;
    fmu_log_event(m, "%s: initialized at t = %g", fn, m->startTime);
    return s;
}

/* Make outputs consistent before a getter reads them (lazy evaluation). */
static fmi2Status refresh_outputs(ModelInstance *m, const char *fn)
{
    fmi2Status s = fmi2OK;
    if (m->state == STATE_INITIALIZATION_MODE) {
        s = ensure_initialized(m, fn);
        if (s >= fmi2Error) return s;
    }
    if (m->outputsDirty && (m->state & (STATE_INITIALIZATION_MODE | STATE_STEP_COMPLETE |
                                        STATE_STEP_FAILED | STATE_TERMINATED))) {
        model_outputs(m, m->time);
        m->outputsDirty = false;
    }
    return s;
}

static bool args_ok(ModelInstance *m, const char *fn, const fmi2ValueReference vr[], size_t nvr,
                    const void *value)
{
    if (nvr > 0 && (!vr || !value)) {
        fail(m, fn, "NULL value reference or value array with nvr = %lu", (unsigned long)nvr);
        return false;
    }
    return true;
}

static double tolerance(double t) { return 1e-9 * fmax(1.0, fabs(t)); }

/* ------------------------------------------------------------------ inquiry */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    ModelInstance *m = (ModelInstance *)c;
    fmi2Status status = fmi2OK;
    size_t i;
    if (!allowed(m, "fmi2SetDebugLogging", MASK_SetDebugLogging)) return fmi2Error;
    if (nCategories == 0) {
        m->logMask = loggingOn ? (1u << LOG_N_CATEGORIES) - 1u : 0u;
    } else {
        if (!categories) return fail(m, "fmi2SetDebugLogging", "categories is NULL with nCategories = %lu",
                                     (unsigned long)nCategories);
        for (i = 0; i < nCategories; i++) {
            unsigned bits = 0;
            int k;
            if (categories[i] && strcmp(categories[i], "logAll") == 0) bits = (1u << LOG_N_CATEGORIES) - 1u;
            for (k = 0; k < LOG_N_CATEGORIES && !bits; k++)
                if (categories[i] && strcmp(categories[i], category_names[k]) == 0) bits = 1u << k;
            if (!bits) {
                fmu_log_warning(m, "fmi2SetDebugLogging: unknown log category '%s' ignored (known: "
                                "logEvents, logStatusWarning, logStatusError, logCalls, logAll)",
                                categories[i] ? categories[i] : "(null)");
                status = fmu_worst(status, fmi2Warning);
                continue;
            }
            if (loggingOn) m->logMask |= bits;
            else m->logMask &= ~bits;
        }
    }
    m->loggingOn = m->logMask != 0;
    return status;
}

/* ------------------------------------------------------------------ creation */

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    ModelInstance *m;
    size_t len;
    (void)fmuResourceLocation;
    (void)visible;
    if (!instanceName || !*instanceName) {
        log_no_instance(functions, instanceName, "fmi2Instantiate: instanceName must be a non-empty string");
        return NULL;
    }
    if (fmuType != fmi2CoSimulation) {
        log_no_instance(functions, instanceName,
                        "fmi2Instantiate: %s supports Co-Simulation only (fmuType = %d, expected "
                        "fmi2CoSimulation = %d)", MODEL_IDENTIFIER, (int)fmuType, (int)fmi2CoSimulation);
        return NULL;
    }
    if (!fmuGUID || strcmp(fmuGUID, INSTANTIATION_TOKEN) != 0) {
        log_no_instance(functions, instanceName,
                        "fmi2Instantiate: GUID '%s' does not match %s's guid '%s' (modelDescription.xml "
                        "and binary from different builds?)", fmuGUID ? fmuGUID : "(null)",
                        MODEL_IDENTIFIER, INSTANTIATION_TOKEN);
        return NULL;
    }
    m = (ModelInstance *)mem_alloc(functions, 1, sizeof(ModelInstance));
    if (!m) {
        log_no_instance(functions, instanceName, "fmi2Instantiate: out of memory");
        return NULL;
    }
    if (functions) memcpy((void *)&m->cb, functions, sizeof m->cb);
    len = strlen(instanceName);
    m->instanceName = (char *)mem_alloc(functions, len + 1, 1);
    if (!m->instanceName) {
        log_no_instance(functions, instanceName, "fmi2Instantiate: out of memory");
        mem_free(functions, m);
        return NULL;
    }
    memcpy(m->instanceName, instanceName, len + 1);
    m->loggingOn = loggingOn ? true : false;
    m->logMask = loggingOn ? ((1u << LOG_EVENTS) | (1u << LOG_STATUS_WARNING) | (1u << LOG_STATUS_ERROR)) : 0u;
    reset_instance(m);
    fmu_log_event(m, "fmi2Instantiate: %s instantiated (guid %s)", MODEL_IDENTIFIER, INSTANTIATION_TOKEN);
    return m;
}

void fmi2FreeInstance(fmi2Component c)
{
    ModelInstance *m = (ModelInstance *)c;
    fmi2CallbackFunctions cb;
    if (!m) return;
    fmu_log(m, fmi2OK, LOG_CALLS, "fmi2FreeInstance");
    memcpy((void *)&cb, (const void *)&m->cb, sizeof cb);
    mem_free(&cb, m->instanceName);
    mem_free(&cb, m);
}

/* ------------------------------------------------------------------ initialization */

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance_,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    ModelInstance *m = (ModelInstance *)c;
    const char *fn = "fmi2SetupExperiment";
    (void)toleranceDefined;
    (void)tolerance_;
    if (!allowed(m, fn, MASK_SetupExperiment)) return fmi2Error;
    if (!isfinite(startTime)) return fail(m, fn, "startTime = %g is not finite", startTime);
    if (stopTimeDefined && !isfinite(stopTime)) return fail(m, fn, "stopTime = %g is not finite", stopTime);
    if (stopTimeDefined && stopTime < startTime)
        return fail(m, fn, "stopTime = %g is before startTime = %g", stopTime, startTime);
    m->startTime = startTime;
    m->time = startTime;
    m->stopTimeDefined = stopTimeDefined ? true : false;
    m->stopTime = stopTimeDefined ? stopTime : 0.0;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    ModelInstance *m = (ModelInstance *)c;
    if (!allowed(m, "fmi2EnterInitializationMode", MASK_EnterInitializationMode)) return fmi2Error;
    m->state = STATE_INITIALIZATION_MODE;
    m->time = m->startTime;
    m->paramsDirty = true; /* model_init runs at least once */
    m->outputsDirty = true;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    ModelInstance *m = (ModelInstance *)c;
    fmi2Status s;
    if (!allowed(m, "fmi2ExitInitializationMode", MASK_ExitInitializationMode)) return fmi2Error;
    s = ensure_initialized(m, "fmi2ExitInitializationMode");
    if (s >= fmi2Error) return s;
    m->state = STATE_STEP_COMPLETE;
    m->outputsDirty = true;
    return s;
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    ModelInstance *m = (ModelInstance *)c;
    if (!allowed(m, "fmi2Terminate", MASK_Terminate)) return fmi2Error;
    m->state = STATE_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c)
{
    ModelInstance *m = (ModelInstance *)c;
    if (!allowed(m, "fmi2Reset", MASK_Reset)) return fmi2Error;
    reset_instance(m);
    fmu_log_event(m, "fmi2Reset: back to Instantiated with the declared start values");
    return fmi2OK;
}

/* ------------------------------------------------------------------ get / set */

#define DEFINE_GET(FN, CTYPE, CFG)                                                              \
    fmi2Status FN(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, CTYPE value[])   \
    {                                                                                           \
        ModelInstance *m = (ModelInstance *)c;                                                  \
        fmi2Status s;                                                                           \
        size_t i;                                                                               \
        if (!allowed(m, #FN, MASK_Get)) return fmi2Error;                                       \
        if (!args_ok(m, #FN, vr, nvr, value)) return fmi2Error;                                 \
        if (nvr == 0) return fmi2OK;                                                            \
        s = refresh_outputs(m, #FN);                                                            \
        if (s >= fmi2Error) return s;                                                           \
        for (i = 0; i < nvr; i++) {                                                             \
            s = fmu_worst(s, CFG(m, vr[i], &value[i]));                                         \
            if (s >= fmi2Error) return finish(m, s);                                            \
        }                                                                                       \
        return s;                                                                               \
    }

#define DEFINE_SET(FN, CTYPE, CFG)                                                              \
    fmi2Status FN(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const CTYPE value[]) \
    {                                                                                           \
        ModelInstance *m = (ModelInstance *)c;                                                  \
        fmi2Status s = fmi2OK;                                                                  \
        size_t i;                                                                               \
        if (!allowed(m, #FN, MASK_Set)) return fmi2Error;                                       \
        if (!args_ok(m, #FN, vr, nvr, value)) return fmi2Error;                                 \
        for (i = 0; i < nvr; i++) {                                                             \
            s = fmu_worst(s, CFG(m, vr[i], value[i]));                                          \
            if (s >= fmi2Error) return finish(m, s);                                            \
        }                                                                                       \
        return s;                                                                               \
    }

DEFINE_GET(fmi2GetReal, fmi2Real, cfg_get_real)
DEFINE_GET(fmi2GetInteger, fmi2Integer, cfg_get_integer)
DEFINE_GET(fmi2GetBoolean, fmi2Boolean, cfg_get_boolean)
DEFINE_SET(fmi2SetReal, fmi2Real, cfg_set_real)
DEFINE_SET(fmi2SetInteger, fmi2Integer, cfg_set_integer)
DEFINE_SET(fmi2SetBoolean, fmi2Boolean, cfg_set_boolean)

static fmi2Status no_strings(ModelInstance *m, const char *fn, const fmi2ValueReference vr[], size_t nvr)
{
    const char *type = NULL;
    const char *name;
    if (nvr == 0) return fmi2OK;
    if (!vr) return fail(m, fn, "NULL value reference array with nvr = %lu", (unsigned long)nvr);
    name = cfg_variable_name(vr[0], &type);
    if (name)
        return fail(m, fn, "value reference %u (%s) is a %s variable, not a String (this FMU has no "
                    "String variables)", (unsigned)vr[0], name, type);
    return fail(m, fn, "unknown value reference %u (this FMU has no String variables)", (unsigned)vr[0]);
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[])
{
    ModelInstance *m = (ModelInstance *)c;
    (void)value;
    if (!allowed(m, "fmi2GetString", MASK_Get)) return fmi2Error;
    return no_strings(m, "fmi2GetString", vr, nvr);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[])
{
    ModelInstance *m = (ModelInstance *)c;
    (void)value;
    if (!allowed(m, "fmi2SetString", MASK_Set)) return fmi2Error;
    return no_strings(m, "fmi2SetString", vr, nvr);
}

/* ------------------------------------------------------------------ FMU state */

#define FMU_STATE_MAGIC 0x464d5553u /* "FMUS" */

typedef struct {
    uint32_t magic;
    uint32_t size;                 /* STATE_SIZE of the FMU that made it */
    char token[64];                /* INSTANTIATION_TOKEN of the FMU that made it */
    unsigned char data[STATE_SIZE];
} FmuStateCopy;

static bool state_copy_ok(const FmuStateCopy *s)
{
    return s && s->magic == FMU_STATE_MAGIC && s->size == (uint32_t)STATE_SIZE &&
           strncmp(s->token, INSTANTIATION_TOKEN, sizeof s->token) == 0;
}

static void state_copy_fill(FmuStateCopy *s, const ModelInstance *m)
{
    s->magic = FMU_STATE_MAGIC;
    s->size = (uint32_t)STATE_SIZE;
    memset(s->token, 0, sizeof s->token);
    strncpy(s->token, INSTANTIATION_TOKEN, sizeof s->token - 1);
    memcpy(s->data, (const char *)m + STATE_OFFSET, STATE_SIZE);
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    ModelInstance *m = (ModelInstance *)c;
    FmuStateCopy *s;
    const char *fn = "fmi2GetFMUstate";
    if (!allowed(m, fn, MASK_GetFMUstate)) return fmi2Error;
    if (!FMUstate) return fail(m, fn, "FMUstate pointer is NULL");
    s = (FmuStateCopy *)*FMUstate;
    if (s && !state_copy_ok(s)) return fail(m, fn, "*FMUstate is not NULL and not a state of this FMU");
    if (!s) s = (FmuStateCopy *)mem_alloc(&m->cb, 1, sizeof(FmuStateCopy));
    if (!s) return fail(m, fn, "out of memory");
    state_copy_fill(s, m);
    *FMUstate = s;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate)
{
    ModelInstance *m = (ModelInstance *)c;
    const FmuStateCopy *s = (const FmuStateCopy *)FMUstate;
    const char *fn = "fmi2SetFMUstate";
    if (!allowed(m, fn, MASK_SetFMUstate)) return fmi2Error;
    if (!state_copy_ok(s)) return fail(m, fn, "FMUstate is NULL or not a state of this FMU");
    memcpy((char *)m + STATE_OFFSET, s->data, STATE_SIZE);
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    ModelInstance *m = (ModelInstance *)c;
    const char *fn = "fmi2FreeFMUstate";
    if (!allowed(m, fn, MASK_FreeFMUstate)) return fmi2Error;
    if (!FMUstate) return fail(m, fn, "FMUstate pointer is NULL");
    if (!*FMUstate) return fmi2OK;
    if (!state_copy_ok((const FmuStateCopy *)*FMUstate))
        return fail(m, fn, "*FMUstate is not a state of this FMU");
    ((FmuStateCopy *)*FMUstate)->magic = 0;
    mem_free(&m->cb, *FMUstate);
    *FMUstate = NULL;
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size)
{
    ModelInstance *m = (ModelInstance *)c;
    const char *fn = "fmi2SerializedFMUstateSize";
    if (!allowed(m, fn, MASK_SerializedFMUstateSize)) return fmi2Error;
    if (!size) return fail(m, fn, "size pointer is NULL");
    if (!state_copy_ok((const FmuStateCopy *)FMUstate)) return fail(m, fn, "FMUstate is NULL or not a state of this FMU");
    *size = sizeof(FmuStateCopy);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size)
{
    ModelInstance *m = (ModelInstance *)c;
    const char *fn = "fmi2SerializeFMUstate";
    if (!allowed(m, fn, MASK_SerializeFMUstate)) return fmi2Error;
    if (!state_copy_ok((const FmuStateCopy *)FMUstate)) return fail(m, fn, "FMUstate is NULL or not a state of this FMU");
    if (!serializedState) return fail(m, fn, "serializedState is NULL");
    if (size != sizeof(FmuStateCopy))
        return fail(m, fn, "size = %lu, expected %lu (from fmi2SerializedFMUstateSize)", (unsigned long)size,
                    (unsigned long)sizeof(FmuStateCopy));
    memcpy(serializedState, FMUstate, sizeof(FmuStateCopy));
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate)
{
    ModelInstance *m = (ModelInstance *)c;
    FmuStateCopy tmp, *s;
    const char *fn = "fmi2DeSerializeFMUstate";
    if (!allowed(m, fn, MASK_DeSerializeFMUstate)) return fmi2Error;
    if (!serializedState || !FMUstate) return fail(m, fn, "serializedState or FMUstate is NULL");
    if (size != sizeof(FmuStateCopy))
        return fail(m, fn, "size = %lu, expected %lu: not a serialized state of %s", (unsigned long)size,
                    (unsigned long)sizeof(FmuStateCopy), MODEL_IDENTIFIER);
    memcpy(&tmp, serializedState, sizeof tmp);
    if (!state_copy_ok(&tmp))
        return fail(m, fn, "the byte vector is not a serialized state of this FMU (magic, size or "
                    "instantiation token differ)");
    s = (FmuStateCopy *)mem_alloc(&m->cb, 1, sizeof(FmuStateCopy));
    if (!s) return fail(m, fn, "out of memory");
    memcpy(s, &tmp, sizeof tmp);
    *FMUstate = s;
    return fmi2OK;
}

/* ------------------------------------------------------------------ not provided */

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[])
{
    ModelInstance *m = (ModelInstance *)c;
    (void)vUnknown_ref; (void)nUnknown; (void)vKnown_ref; (void)nKnown; (void)dvKnown; (void)dvUnknown;
    if (!allowed(m, "fmi2GetDirectionalDerivative", MASK_GetDirectionalDerivative)) return fmi2Error;
    return fail(m, "fmi2GetDirectionalDerivative", "not provided (providesDirectionalDerivative = false)");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[])
{
    ModelInstance *m = (ModelInstance *)c;
    (void)vr; (void)nvr; (void)order; (void)value;
    if (!allowed(m, "fmi2SetRealInputDerivatives", MASK_SetRealInputDerivatives)) return fmi2Error;
    return fail(m, "fmi2SetRealInputDerivatives", "not supported (canInterpolateInputs = false)");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[])
{
    ModelInstance *m = (ModelInstance *)c;
    (void)vr; (void)nvr; (void)order; (void)value;
    if (!allowed(m, "fmi2GetRealOutputDerivatives", MASK_GetRealOutputDerivatives)) return fmi2Error;
    return fail(m, "fmi2GetRealOutputDerivatives", "not supported (maxOutputDerivativeOrder = 0)");
}

/* ------------------------------------------------------------------ stepping */

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    ModelInstance *m = (ModelInstance *)c;
    const char *fn = "fmi2DoStep";
    double t = currentCommunicationPoint, h = communicationStepSize;
    fmi2Status s;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!allowed(m, fn, MASK_DoStep)) return fmi2Error;
    if (!isfinite(t)) return fail(m, fn, "currentCommunicationPoint = %g is not finite", t);
    if (fabs(t - m->time) > tolerance(m->time))
        return fail(m, fn, "currentCommunicationPoint = %.17g differs from the instance's time %.17g",
                    t, m->time);
    if (!isfinite(h) || !(h > 0.0))
        return fail(m, fn, "communicationStepSize = %g must be finite and > 0", h);
    if (m->stopTimeDefined && t + h > m->stopTime + tolerance(m->stopTime))
        return fail(m, fn, "step to t = %.17g would pass stopTime = %.17g", t + h, m->stopTime);
    s = model_step(m, t, h);
    if (s >= fmi2Error) return fail(m, fn, "model_step failed at t = %g, h = %g", t, h);
    if (s == fmi2Discard) {
        m->state = STATE_STEP_FAILED;
        m->lastStepStatus = s;
        fmu_log_warning(m, "%s: step from t = %g with h = %g discarded", fn, t, h);
        return s;
    }
    m->time = t + h; /* from the master's communication point: no accumulated rounding */
    m->outputsDirty = true;
    m->lastStepStatus = s;
    return s;
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
    ModelInstance *m = (ModelInstance *)c;
    if (!m) return fmi2Error;
    return fail(m, "fmi2CancelStep", "no asynchronous step is pending (this FMU never returns fmi2Pending); "
                "not allowed in state %s", fmu_state_name(m->state));
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    ModelInstance *m = (ModelInstance *)c;
    const char *fn = "fmi2GetStatus";
    if (!allowed(m, fn, MASK_GetStatus)) return fmi2Error;
    if (!value) return fail(m, fn, "value is NULL");
    if (s != fmi2DoStepStatus) return fail(m, fn, "status kind %d is not a fmi2Status kind (use fmi2DoStepStatus)", (int)s);
    *value = m->lastStepStatus; /* steps are synchronous: never pending */
    return fmi2OK;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    ModelInstance *m = (ModelInstance *)c;
    const char *fn = "fmi2GetRealStatus";
    if (!allowed(m, fn, MASK_GetStatus)) return fmi2Error;
    if (!value) return fail(m, fn, "value is NULL");
    if (s != fmi2LastSuccessfulTime) return fail(m, fn, "status kind %d is not a Real kind (use fmi2LastSuccessfulTime)", (int)s);
    *value = m->time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    ModelInstance *m = (ModelInstance *)c;
    const char *fn = "fmi2GetIntegerStatus";
    (void)value;
    if (!allowed(m, fn, MASK_GetStatus)) return fmi2Error;
    return fail(m, fn, "status kind %d: FMI 2.0 defines no Integer status", (int)s);
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    ModelInstance *m = (ModelInstance *)c;
    const char *fn = "fmi2GetBooleanStatus";
    if (!allowed(m, fn, MASK_GetStatus)) return fmi2Error;
    if (!value) return fail(m, fn, "value is NULL");
    if (s != fmi2Terminated) return fail(m, fn, "status kind %d is not a Boolean kind (use fmi2Terminated)", (int)s);
    *value = fmi2False; /* the FMU never asks the master to terminate */
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    ModelInstance *m = (ModelInstance *)c;
    const char *fn = "fmi2GetStringStatus";
    (void)value;
    if (!allowed(m, fn, MASK_GetStatus)) return fmi2Error;
    return fail(m, fn, "status kind %d: fmi2PendingStatus is only defined while a step is pending, "
                "and this FMU never returns fmi2Pending", (int)s);
}
