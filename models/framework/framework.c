/*
 * framework.c -- what the FMI 2.0 and FMI 3.0 API layers (fmi2_framework.c, fmi3_framework.c)
 * share: logging with declared categories, the instance state helpers, lazy evaluation, the
 * checked step, initialization, reset and the FMU state copy. It names no model and no FMI
 * function table: the layer passes the name of the API function for messages, and provides
 * fmu_host_log, fmu_calloc and fmu_free.
 *
 * State machine: every API function has a mask of the instance states it may be called in
 * (the layers define the masks). A call outside its mask, or any call that ends with an error,
 * logs a message naming the function and the state and puts the instance into STATE_ERROR.
 *
 * Logging: messages go to the host's logger with the category name; the text starts with
 * "[instanceName] function: ". Errors (logStatusError) are always passed to the logger, so every
 * error carries a message; other categories only when enabled (loggingOn at instantiation
 * enables logEvents, logStatusWarning, logStatusError; SetDebugLogging selects any subset,
 * "logAll" = all four).
 *
 * No global mutable state: everything lives in the ModelInstance.
 */
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "framework.h"

static const char *const category_names[LOG_N_CATEGORIES] = {
    "logEvents", "logStatusWarning", "logStatusError", "logCalls"};

const char *fmu_state_name(InstanceState s)
{
    switch (s) {
    case STATE_INSTANTIATED: return "Instantiated";
    case STATE_INITIALIZATION_MODE: return "InitializationMode";
#if FMI_VERSION == 3
    case STATE_STEP_COMPLETE: return "StepMode";
    case STATE_STEP_FAILED: return "StepDiscarded";
#else
    case STATE_STEP_COMPLETE: return "StepComplete";
    case STATE_STEP_FAILED: return "StepFailed";
#endif
    case STATE_TERMINATED: return "Terminated";
    case STATE_ERROR: return "Error";
    case STATE_FATAL: return "Fatal";
    default: return "Unknown";
    }
}

/* ------------------------------------------------------------------ logging */

static bool category_enabled(const ModelInstance *m, LogCategory cat)
{
    if (cat == LOG_STATUS_ERROR) return true; /* every error carries a message */
    return m->loggingOn && (m->logMask & (1u << cat));
}

static void log_va(ModelInstance *m, fmi2Status status, LogCategory cat, const char *fmt, va_list ap)
{
    char buf[1024];
    int n;
    if (!m || (int)cat < 0 || cat >= LOG_N_CATEGORIES || !category_enabled(m, cat)) return;
    n = snprintf(buf, sizeof buf, "[%s] ", m->instanceName ? m->instanceName : "?");
    if (n < 0 || (size_t)n >= sizeof buf) n = 0;
    vsnprintf(buf + n, sizeof buf - (size_t)n, fmt, ap);
    fmu_host_log(m, status, category_names[cat], buf);
}

void fmu_log(ModelInstance *m, fmi2Status status, LogCategory cat, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    log_va(m, status, cat, fmt, ap);
    va_end(ap);
}

fmi2Status fmu_set_debug_logging(ModelInstance *m, const char *fn, bool loggingOn, size_t n,
                                 const char *const categories[])
{
    fmi2Status status = fmi2OK;
    size_t i;
    if (n == 0) {
        m->logMask = loggingOn ? (1u << LOG_N_CATEGORIES) - 1u : 0u;
    } else {
        if (!categories) return fmu_fail(m, fn, "categories is NULL with nCategories = %lu", (unsigned long)n);
        for (i = 0; i < n; i++) {
            unsigned bits = 0;
            int k;
            if (categories[i] && strcmp(categories[i], "logAll") == 0) bits = (1u << LOG_N_CATEGORIES) - 1u;
            for (k = 0; k < LOG_N_CATEGORIES && !bits; k++)
                if (categories[i] && strcmp(categories[i], category_names[k]) == 0) bits = 1u << k;
            if (!bits) {
                fmu_log_warning(m, "%s: unknown log category '%s' ignored (known: logEvents, "
                                "logStatusWarning, logStatusError, logCalls, logAll)", fn,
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

/* ------------------------------------------------------------------ instance */

void fmu_reset(ModelInstance *m)
{
    memset((char *)m + FMU_STATE_OFFSET, 0, FMU_STATE_SIZE);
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

fmi2Status fmu_reset_logged(ModelInstance *m, const char *fn)
{
    fmu_reset(m);
    fmu_log_event(m, "%s: back to Instantiated with the declared start values", fn);
    return fmi2OK;
}

fmi2Status fmu_terminate(ModelInstance *m)
{
    m->state = STATE_TERMINATED;
    return fmi2OK;
}

void fmu_start(ModelInstance *m, bool loggingOn)
{
    m->loggingOn = loggingOn;
    m->logMask = loggingOn ? ((1u << LOG_EVENTS) | (1u << LOG_STATUS_WARNING) | (1u << LOG_STATUS_ERROR)) : 0u;
    fmu_reset(m);
}

fmi2Status fmu_finish(ModelInstance *m, fmi2Status s)
{
    if (s == fmi2Fatal) m->state = STATE_FATAL;
    else if (s == fmi2Error) m->state = STATE_ERROR;
    return s;
}

fmi2Status fmu_fail(ModelInstance *m, const char *fn, const char *fmt, ...)
{
    char buf[768];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    fmu_log_error(m, "%s: %s", fn, buf);
    return fmu_finish(m, fmi2Error);
}

bool fmu_allowed(ModelInstance *m, const char *fn, unsigned mask)
{
    if (!m) return false;
    if (m->state & mask) {
        /* logCalls is off by default: test it here, not after a variadic call per API call */
        if (category_enabled(m, LOG_CALLS)) fmu_log(m, fmi2OK, LOG_CALLS, "%s", fn);
        return true;
    }
    fmu_log_error(m, "%s: not allowed in state %s", fn, fmu_state_name(m->state));
    fmu_finish(m, fmi2Error);
    return false;
}

bool fmu_args_ok(ModelInstance *m, const char *fn, const void *vr, size_t nvr, const void *value)
{
    if (nvr > 0 && (!vr || !value)) {
        fmu_fail(m, fn, "NULL value reference or value array with nvr = %lu", (unsigned long)nvr);
        return false;
    }
    return true;
}

static double tolerance(double t) { return 1e-9 * fmax(1.0, fabs(t)); }

/* ------------------------------------------------------------------ initialization */

/* Run model_check + model_init if parameters changed (initialization mode only). */
static fmi2Status ensure_initialized(ModelInstance *m, const char *fn)
{
    fmi2Status s;
    if (!m->paramsDirty) return fmi2OK;
    s = model_check(m);
    if (s >= fmi2Error) return fmu_fail(m, fn, "parameter consistency check (model_check) failed");
    s = fmu_worst(s, model_init(m));
    if (s >= fmi2Error) return fmu_fail(m, fn, "model initialization (model_init) failed");
    m->paramsDirty = false;
    m->outputsDirty = true;
    fmu_log_event(m, "%s: initialized at t = %g", fn, m->startTime);
    return s;
}

fmi2Status fmu_refresh_outputs(ModelInstance *m, const char *fn)
{
    fmi2Status s = fmi2OK;
    if (m->state == STATE_INITIALIZATION_MODE) {
        s = ensure_initialized(m, fn);
        if (s >= fmi2Error) return s;
    }
    if (m->outputsDirty && (m->state & (STATE_INITIALIZATION_MODE | STATE_STEP_COMPLETE |
                                        STATE_STEP_FAILED | STATE_TERMINATED))) {
        char why[160];
        model_outputs(m, m->time);
        m->outputsDirty = false;
        /* an overflow (e.g. a huge gain times a huge input) must not reach the host as inf/NaN */
        if (cfg_check_outputs(&m->d, why, sizeof why))
            return fmu_fail(m, fn, "at t = %g the model's outputs are not valid: %s (inputs or parameters "
                            "too large?)", m->time, why);
    }
    return s;
}

fmi2Status fmu_setup_experiment(ModelInstance *m, const char *fn, double startTime,
                                bool stopTimeDefined, double stopTime)
{
    if (!isfinite(startTime)) return fmu_fail(m, fn, "startTime = %g is not finite", startTime);
    if (stopTimeDefined && !isfinite(stopTime)) return fmu_fail(m, fn, "stopTime = %g is not finite", stopTime);
    if (stopTimeDefined && stopTime < startTime)
        return fmu_fail(m, fn, "stopTime = %g is before startTime = %g", stopTime, startTime);
    m->startTime = startTime;
    m->time = startTime;
    m->stopTimeDefined = stopTimeDefined;
    m->stopTime = stopTimeDefined ? stopTime : 0.0;
    return fmi2OK;
}

void fmu_enter_initialization(ModelInstance *m)
{
    m->state = STATE_INITIALIZATION_MODE;
    m->time = m->startTime;
    m->paramsDirty = true; /* model_init runs at least once */
    m->outputsDirty = true;
}

fmi2Status fmu_exit_initialization(ModelInstance *m, const char *fn)
{
    fmi2Status s = ensure_initialized(m, fn);
    if (s >= fmi2Error) return s;
    m->state = STATE_STEP_COMPLETE;
    m->outputsDirty = true;
    return s;
}

/* ------------------------------------------------------------------ step */

fmi2Status fmu_do_step(ModelInstance *m, const char *fn, double t, double h)
{
    fmi2Status s;
    if (!isfinite(t)) return fmu_fail(m, fn, "currentCommunicationPoint = %g is not finite", t);
    if (fabs(t - m->time) > tolerance(m->time))
        return fmu_fail(m, fn, "currentCommunicationPoint = %.17g differs from the instance's time %.17g",
                        t, m->time);
    if (!isfinite(h) || !(h > 0.0))
        return fmu_fail(m, fn, "communicationStepSize = %g must be finite and > 0", h);
    if (!isfinite(t + h))
        return fmu_fail(m, fn, "the step from t = %g with h = %g ends at a time that is not finite", t, h);
    if (m->stopTimeDefined && t + h > m->stopTime + tolerance(m->stopTime))
        return fmu_fail(m, fn, "step to t = %.17g would pass stopTime = %.17g", t + h, m->stopTime);
    s = model_step(m, t, h);
    if (s >= fmi2Error) return fmu_fail(m, fn, "model_step failed at t = %g, h = %g", t, h);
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

/* ------------------------------------------------------------------ variables */

fmi2Status fmu_no_variables_of_type(ModelInstance *m, const char *fn, const char *type,
                                    const fmi2ValueReference vr[], size_t nvr)
{
    const char *actual = NULL;
    const char *name;
    if (nvr == 0) return fmi2OK;
    if (!vr) return fmu_fail(m, fn, "NULL value reference array with nvr = %lu", (unsigned long)nvr);
    name = cfg_variable_name(vr[0], &actual);
    if (name)
        return fmu_fail(m, fn, "value reference %u (%s) is a %s variable, not a %s (this FMU has no "
                        "%s variables)", (unsigned)vr[0], name, actual, type, type);
    return fmu_fail(m, fn, "unknown value reference %u (this FMU has no %s variables)", (unsigned)vr[0], type);
}

/* ------------------------------------------------------------------ FMU state */

/* An FMU state (in memory, from GetFMUstate or DeSerializeFMUstate): a header naming the FMU that
 * made it and a copy of the instance's plain-data tail.
 * Serialized: the same header and data, then a 64-bit FNV-1a checksum of both, so that a
 * truncated, corrupted or foreign byte vector is refused before any of it is used; a byte vector
 * that passes the checksum is then checked field by field (instance state, times, flags, and every
 * declared variable by the generated cfg_check_data). The format is this build's memory layout:
 * it moves between instances of one FMU binary, not between platforms. */
#define FMU_STATE_MAGIC 0x464d5553u /* "FMUS" */
#define FMU_STATE_VERSION 2u        /* 1 was the layout without version field and checksum */

typedef struct {
    uint32_t magic;
    uint32_t version;
    uint64_t size;                 /* FMU_STATE_SIZE of the FMU that made it */
    char token[64];                /* INSTANTIATION_TOKEN of the FMU that made it */
} StateHeader;

typedef struct {
    StateHeader h;
    unsigned char data[FMU_STATE_SIZE];
} FmuStateCopy;

#define SERIALIZED_SIZE (sizeof(StateHeader) + FMU_STATE_SIZE + sizeof(uint64_t))

/* state_data_problem reads the two enums of the state as these integer types */
typedef char instance_state_is_unsigned_sized[sizeof(InstanceState) == sizeof(unsigned) ? 1 : -1];
typedef char status_is_int_sized[sizeof(fmi2Status) == sizeof(int) ? 1 : -1];

static void header_fill(StateHeader *h)
{
    memset(h, 0, sizeof *h);
    h->magic = FMU_STATE_MAGIC;
    h->version = FMU_STATE_VERSION;
    h->size = (uint64_t)FMU_STATE_SIZE;
    strncpy(h->token, INSTANTIATION_TOKEN, sizeof h->token - 1);
}

static bool state_copy_ok(const FmuStateCopy *s)
{
    return s && s->h.magic == FMU_STATE_MAGIC && s->h.version == FMU_STATE_VERSION &&
           s->h.size == (uint64_t)FMU_STATE_SIZE && strncmp(s->h.token, INSTANTIATION_TOKEN, sizeof s->h.token) == 0;
}

static void state_copy_fill(FmuStateCopy *s, const ModelInstance *m)
{
    header_fill(&s->h);
    memcpy(s->data, (const char *)m + FMU_STATE_OFFSET, FMU_STATE_SIZE);
}

static uint64_t checksum(const unsigned char *p, size_t n)
{
    uint64_t h = 0xcbf29ce484222325ull; /* 64-bit FNV-1a */
    size_t i;
    for (i = 0; i < n; i++) {
        h ^= p[i];
        h *= 0x100000001b3ull;
    }
    return h;
}

/* The byte of `field` in the FMU-state data (bool fields are read as bytes: a forged value
 * other than 0/1 must be refused, not loaded as a bool). */
#define STATE_BYTE(data, field) ((data)[offsetof(ModelInstance, field) - FMU_STATE_OFFSET])

/* Why the deserialized data (checksum already verified) cannot be a state of this FMU, or NULL.
 * `tmp` is a scratch instance the data is copied into, so that its fields are read aligned. */
static const char *state_data_problem(ModelInstance *tmp, const unsigned char *data, char *why, size_t n)
{
    unsigned st;
    int ls;
    memcpy((char *)tmp + FMU_STATE_OFFSET, data, FMU_STATE_SIZE);
    memcpy(&st, (const char *)tmp + offsetof(ModelInstance, state), sizeof st);
    if (st != STATE_INSTANTIATED && st != STATE_INITIALIZATION_MODE && st != STATE_STEP_COMPLETE &&
        st != STATE_STEP_FAILED && st != STATE_TERMINATED && st != STATE_ERROR) {
        snprintf(why, n, "instance state %u is not one of the FMI states", st);
        return why;
    }
    if (STATE_BYTE(data, stopTimeDefined) > 1 || STATE_BYTE(data, paramsDirty) > 1 ||
        STATE_BYTE(data, outputsDirty) > 1)
        return "a flag (stopTimeDefined, paramsDirty, outputsDirty) is neither 0 nor 1";
    if (!isfinite(tmp->startTime) || !isfinite(tmp->stopTime) || !isfinite(tmp->time)) {
        snprintf(why, n, "startTime = %g, stopTime = %g, time = %g: not all finite", tmp->startTime,
                 tmp->stopTime, tmp->time);
        return why;
    }
    if (tmp->stopTimeDefined && tmp->stopTime < tmp->startTime) {
        snprintf(why, n, "stopTime = %g is before startTime = %g", tmp->stopTime, tmp->startTime);
        return why;
    }
    memcpy(&ls, (const char *)tmp + offsetof(ModelInstance, lastStepStatus), sizeof ls);
    if (ls < (int)fmi2OK || ls > (int)fmi2Pending) {
        snprintf(why, n, "last step status %d is not a status code", ls);
        return why;
    }
    if (cfg_check_data(&tmp->d, why, n)) return why;
    return NULL;
}

fmi2Status fmu_get_state(ModelInstance *m, const char *fn, void **FMUstate)
{
    FmuStateCopy *s;
    if (!FMUstate) return fmu_fail(m, fn, "FMUstate pointer is NULL");
    s = (FmuStateCopy *)*FMUstate;
    if (s && !state_copy_ok(s)) return fmu_fail(m, fn, "*FMUstate is not NULL and not a state of this FMU");
    if (!s) s = (FmuStateCopy *)fmu_calloc(m, 1, sizeof(FmuStateCopy));
    if (!s) return fmu_fail(m, fn, "out of memory");
    state_copy_fill(s, m);
    *FMUstate = s;
    return fmi2OK;
}

fmi2Status fmu_set_state(ModelInstance *m, const char *fn, const void *FMUstate)
{
    const FmuStateCopy *s = (const FmuStateCopy *)FMUstate;
    if (!state_copy_ok(s)) return fmu_fail(m, fn, "FMUstate is NULL or not a state of this FMU");
    memcpy((char *)m + FMU_STATE_OFFSET, s->data, FMU_STATE_SIZE);
    return fmi2OK;
}

fmi2Status fmu_free_state(ModelInstance *m, const char *fn, void **FMUstate)
{
    if (!FMUstate) return fmu_fail(m, fn, "FMUstate pointer is NULL");
    if (!*FMUstate) return fmi2OK;
    if (!state_copy_ok((const FmuStateCopy *)*FMUstate))
        return fmu_fail(m, fn, "*FMUstate is not a state of this FMU");
    ((FmuStateCopy *)*FMUstate)->h.magic = 0;
    fmu_free(m, *FMUstate);
    *FMUstate = NULL;
    return fmi2OK;
}

fmi2Status fmu_serialized_state_size(ModelInstance *m, const char *fn, const void *FMUstate,
                                     size_t *size)
{
    if (!size) return fmu_fail(m, fn, "size pointer is NULL");
    if (!state_copy_ok((const FmuStateCopy *)FMUstate))
        return fmu_fail(m, fn, "FMUstate is NULL or not a state of this FMU");
    *size = SERIALIZED_SIZE;
    return fmi2OK;
}

fmi2Status fmu_serialize_state(ModelInstance *m, const char *fn, const void *FMUstate,
                               void *bytes, size_t size)
{
    const FmuStateCopy *s = (const FmuStateCopy *)FMUstate;
    unsigned char *out = (unsigned char *)bytes;
    uint64_t sum;
    if (!state_copy_ok(s)) return fmu_fail(m, fn, "FMUstate is NULL or not a state of this FMU");
    if (!bytes) return fmu_fail(m, fn, "serializedState is NULL");
    if (size != SERIALIZED_SIZE)
        return fmu_fail(m, fn, "size = %lu, expected %lu (the serialized state size)",
                        (unsigned long)size, (unsigned long)SERIALIZED_SIZE);
    memcpy(out, &s->h, sizeof s->h);
    memcpy(out + sizeof s->h, s->data, FMU_STATE_SIZE);
    sum = checksum(out, sizeof s->h + FMU_STATE_SIZE);
    memcpy(out + sizeof s->h + FMU_STATE_SIZE, &sum, sizeof sum);
    return fmi2OK;
}

/* Copy of at most 63 bytes of a foreign token, non-printable bytes as '?', for a message. */
static void printable_token(const char *in, char out[64])
{
    size_t i;
    for (i = 0; i < 63 && in[i]; i++) out[i] = (in[i] >= 0x20 && in[i] < 0x7f) ? in[i] : '?';
    out[i] = '\0';
}

fmi2Status fmu_deserialize_state(ModelInstance *m, const char *fn, const void *bytes,
                                 size_t size, void **FMUstate)
{
    const unsigned char *in = (const unsigned char *)bytes;
    StateHeader h;
    uint64_t sum;
    FmuStateCopy *s;
    ModelInstance *tmp;
    const char *problem;
    char why[256], tok[64];
    if (!bytes || !FMUstate) return fmu_fail(m, fn, "serializedState or FMUstate is NULL");
    if (size != SERIALIZED_SIZE)
        return fmu_fail(m, fn, "size = %lu bytes, expected %lu: not a serialized state of %s (%s)",
                        (unsigned long)size, (unsigned long)SERIALIZED_SIZE, MODEL_IDENTIFIER,
                        size < SERIALIZED_SIZE ? "truncated?" : "too long");
    memcpy(&h, in, sizeof h);
    if (h.magic != FMU_STATE_MAGIC)
        return fmu_fail(m, fn, "the byte vector does not start with the FMU-state magic number: not a "
                        "serialized state of %s", MODEL_IDENTIFIER);
    if (h.version != FMU_STATE_VERSION)
        return fmu_fail(m, fn, "serialized-state format version %u, this FMU reads version %u",
                        (unsigned)h.version, (unsigned)FMU_STATE_VERSION);
    if (h.size != (uint64_t)FMU_STATE_SIZE || strncmp(h.token, INSTANTIATION_TOKEN, sizeof h.token) != 0) {
        printable_token(h.token, tok);
        return fmu_fail(m, fn, "a state of another FMU or build (instantiation token '%s', state size %llu; "
                        "this is %s, token '%s', size %lu)", tok, (unsigned long long)h.size,
                        MODEL_IDENTIFIER, INSTANTIATION_TOKEN, (unsigned long)FMU_STATE_SIZE);
    }
    memcpy(&sum, in + sizeof h + FMU_STATE_SIZE, sizeof sum);
    if (sum != checksum(in, sizeof h + FMU_STATE_SIZE))
        return fmu_fail(m, fn, "checksum mismatch: the byte vector was corrupted after it was serialized");
    tmp = (ModelInstance *)fmu_calloc(m, 1, sizeof(ModelInstance));
    if (!tmp) return fmu_fail(m, fn, "out of memory");
    problem = state_data_problem(tmp, in + sizeof h, why, sizeof why);
    fmu_free(m, tmp);
    if (problem) return fmu_fail(m, fn, "not a valid state of %s: %s", MODEL_IDENTIFIER, problem);
    s = (FmuStateCopy *)fmu_calloc(m, 1, sizeof(FmuStateCopy));
    if (!s) return fmu_fail(m, fn, "out of memory");
    memcpy(&s->h, &h, sizeof h);
    memcpy(s->data, in + sizeof h, FMU_STATE_SIZE);
    *FMUstate = s;
    return fmi2OK;
}
