/*
 * fmi2_framework.c -- the FMI 2.0 Co-Simulation API, implemented once for every block.
 *
 * It names no model: the block comes in through config.h (MODEL_IDENTIFIER, INSTANTIATION_TOKEN,
 * ModelData), the generated variables.c (cfg_*) and the block's model.c (model_*). What it shares
 * with the FMI 3.0 layer (fmi3_framework.c) -- logging, lazy evaluation, the step, the FMU state
 * copy -- is in framework.c (declared in framework.h); this file holds the FMI 2.0 state masks,
 * the host's callbacks and memory functions, and the signature of every fmi2 API function.
 *
 * State machine: every API function has a mask of the instance states it may be called in
 * (the call table of FMI 2.0.4 sec. 4.2.4). A call outside its mask, or any call
 * that ends with fmi2Error, logs a message naming the function and the state and puts the
 * instance into STATE_ERROR, where the table accepts the getters, the six FMU-state functions
 * (restore a state saved earlier, FMI 2.0 sec. 2.1.3), fmi2GetDirectionalDerivative,
 * fmi2GetRealOutputDerivatives, fmi2SetDebugLogging, fmi2Reset and fmi2FreeInstance (not the
 * status queries fmi2GetStatus, fmi2GetRealStatus and the other three).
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

/* The FMI 2.0 call table of the Co-Simulation slave (FMI 2.0.4 sec. 4.2.4), column by column:
 * Instantiated, InitializationMode, StepComplete, StepFailed, Terminated, Error. (stepInProgress
 * and stepCanceled never occur: steps are synchronous; fatal is never entered: no call returns
 * fmi2Fatal.) Table cells with a footnote ("1"/"3"/"6": only some variables; "7"/"8": values for
 * debugging only) are allowed here; the variable conditions are in the generated setters.
 * tests/test_fmi_call_table.py checks every reachable cell against the printed table. */
#define MASK_SetDebugLogging ALL_STATES
#define MASK_FreeInstance (ALL_STATES | STATE_FATAL) /* void: freed even where the table is silent */
#define MASK_SetupExperiment STATE_INSTANTIATED
#define MASK_EnterInitializationMode STATE_INSTANTIATED
#define MASK_ExitInitializationMode STATE_INITIALIZATION_MODE
#define MASK_Terminate (STATE_STEP_COMPLETE | STATE_STEP_FAILED)
#define MASK_Reset ALL_STATES
#define MASK_Get (STATE_INITIALIZATION_MODE | STATE_STEP_COMPLETE | STATE_STEP_FAILED | \
                  STATE_TERMINATED | STATE_ERROR)
#define MASK_Set (STATE_INSTANTIATED | STATE_INITIALIZATION_MODE | STATE_STEP_COMPLETE)
#define MASK_GetFMUstate ALL_STATES
#define MASK_SetFMUstate ALL_STATES
#define MASK_FreeFMUstate ALL_STATES
#define MASK_SerializedFMUstateSize ALL_STATES
#define MASK_SerializeFMUstate ALL_STATES
#define MASK_DeSerializeFMUstate ALL_STATES
#define MASK_GetDirectionalDerivative (STATE_INITIALIZATION_MODE | STATE_STEP_COMPLETE | \
                                       STATE_STEP_FAILED | STATE_TERMINATED | STATE_ERROR)
#define MASK_SetRealInputDerivatives (STATE_INSTANTIATED | STATE_INITIALIZATION_MODE | STATE_STEP_COMPLETE)
#define MASK_GetRealOutputDerivatives (STATE_STEP_COMPLETE | STATE_STEP_FAILED | STATE_TERMINATED | \
                                       STATE_ERROR)
#define MASK_DoStep STATE_STEP_COMPLETE
#define MASK_CancelStep 0u /* only while an asynchronous step is pending: never here */
#define MASK_GetStatus (STATE_STEP_COMPLETE | STATE_STEP_FAILED | STATE_TERMINATED) /* not Error */

/* ------------------------------------------------------------------ host callbacks */

void fmu_host_log(ModelInstance *m, fmi2Status status, const char *category, const char *message)
{
    if (m->cb.logger) m->cb.logger(m->cb.componentEnvironment, m->instanceName, status, category, message);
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

void *fmu_calloc(ModelInstance *m, size_t n, size_t size) { return mem_alloc(&m->cb, n, size); }
void fmu_free(ModelInstance *m, void *p) { mem_free(&m->cb, p); }

/* ------------------------------------------------------------------ inquiry */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    ModelInstance *m = (ModelInstance *)c;
    if (!fmu_allowed(m, "fmi2SetDebugLogging", MASK_SetDebugLogging)) return fmi2Error;
    return fmu_set_debug_logging(m, "fmi2SetDebugLogging", loggingOn ? true : false, nCategories, categories);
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
    fmu_start(m, loggingOn ? true : false);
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
    (void)toleranceDefined;
    (void)tolerance_;
    if (!fmu_allowed(m, "fmi2SetupExperiment", MASK_SetupExperiment)) return fmi2Error;
    return fmu_setup_experiment(m, "fmi2SetupExperiment", startTime, stopTimeDefined ? true : false, stopTime);
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    ModelInstance *m = (ModelInstance *)c;
    if (!fmu_allowed(m, "fmi2EnterInitializationMode", MASK_EnterInitializationMode)) return fmi2Error;
    fmu_enter_initialization(m);
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    ModelInstance *m = (ModelInstance *)c;
    if (!fmu_allowed(m, "fmi2ExitInitializationMode", MASK_ExitInitializationMode)) return fmi2Error;
    return fmu_exit_initialization(m, "fmi2ExitInitializationMode");
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    ModelInstance *m = (ModelInstance *)c;
    if (!fmu_allowed(m, "fmi2Terminate", MASK_Terminate)) return fmi2Error;
    return fmu_terminate(m);
}

fmi2Status fmi2Reset(fmi2Component c)
{
    ModelInstance *m = (ModelInstance *)c;
    if (!fmu_allowed(m, "fmi2Reset", MASK_Reset)) return fmi2Error;
    return fmu_reset_logged(m, "fmi2Reset");
}

/* ------------------------------------------------------------------ get / set */

#define DEFINE_GET(FN, CTYPE, CFG)                                                              \
    fmi2Status FN(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, CTYPE value[])   \
    {                                                                                           \
        ModelInstance *m = (ModelInstance *)c;                                                  \
        fmi2Status s;                                                                           \
        if (!fmu_allowed(m, #FN, MASK_Get)) return fmi2Error;                                   \
        if (!fmu_args_ok(m, #FN, vr, nvr, value)) return fmi2Error;                             \
        FMU_GET_LOOP(m, #FN, vr, nvr, value, CFG, s);                                           \
        return s;                                                                               \
    }

#define DEFINE_SET(FN, CTYPE, CFG)                                                              \
    fmi2Status FN(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const CTYPE value[]) \
    {                                                                                           \
        ModelInstance *m = (ModelInstance *)c;                                                  \
        fmi2Status s;                                                                           \
        if (!fmu_allowed(m, #FN, MASK_Set)) return fmi2Error;                                   \
        if (!fmu_args_ok(m, #FN, vr, nvr, value)) return fmi2Error;                             \
        FMU_SET_LOOP(m, vr, nvr, value, CFG, s);                                                \
        return s;                                                                               \
    }

DEFINE_GET(fmi2GetReal, fmi2Real, cfg_get_real)
DEFINE_GET(fmi2GetInteger, fmi2Integer, cfg_get_integer)
DEFINE_GET(fmi2GetBoolean, fmi2Boolean, cfg_get_boolean)
DEFINE_SET(fmi2SetReal, fmi2Real, cfg_set_real)
DEFINE_SET(fmi2SetInteger, fmi2Integer, cfg_set_integer)
DEFINE_SET(fmi2SetBoolean, fmi2Boolean, cfg_set_boolean)

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[])
{
    ModelInstance *m = (ModelInstance *)c;
    (void)value;
    if (!fmu_allowed(m, "fmi2GetString", MASK_Get)) return fmi2Error;
    return fmu_no_variables_of_type(m, "fmi2GetString", "String", vr, nvr);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[])
{
    ModelInstance *m = (ModelInstance *)c;
    (void)value;
    if (!fmu_allowed(m, "fmi2SetString", MASK_Set)) return fmi2Error;
    return fmu_no_variables_of_type(m, "fmi2SetString", "String", vr, nvr);
}

/* ------------------------------------------------------------------ FMU state */

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    ModelInstance *m = (ModelInstance *)c;
    if (!fmu_allowed(m, "fmi2GetFMUstate", MASK_GetFMUstate)) return fmi2Error;
    return fmu_get_state(m, "fmi2GetFMUstate", FMUstate);
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate)
{
    ModelInstance *m = (ModelInstance *)c;
    if (!fmu_allowed(m, "fmi2SetFMUstate", MASK_SetFMUstate)) return fmi2Error;
    return fmu_set_state(m, "fmi2SetFMUstate", FMUstate);
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    ModelInstance *m = (ModelInstance *)c;
    if (!fmu_allowed(m, "fmi2FreeFMUstate", MASK_FreeFMUstate)) return fmi2Error;
    return fmu_free_state(m, "fmi2FreeFMUstate", FMUstate);
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size)
{
    ModelInstance *m = (ModelInstance *)c;
    if (!fmu_allowed(m, "fmi2SerializedFMUstateSize", MASK_SerializedFMUstateSize)) return fmi2Error;
    return fmu_serialized_state_size(m, "fmi2SerializedFMUstateSize", FMUstate, size);
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size)
{
    ModelInstance *m = (ModelInstance *)c;
    if (!fmu_allowed(m, "fmi2SerializeFMUstate", MASK_SerializeFMUstate)) return fmi2Error;
    return fmu_serialize_state(m, "fmi2SerializeFMUstate", FMUstate, serializedState, size);
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate)
{
    ModelInstance *m = (ModelInstance *)c;
    if (!fmu_allowed(m, "fmi2DeSerializeFMUstate", MASK_DeSerializeFMUstate)) return fmi2Error;
    return fmu_deserialize_state(m, "fmi2DeSerializeFMUstate", serializedState, size, FMUstate);
}

/* ------------------------------------------------------------------ not provided */

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[])
{
    ModelInstance *m = (ModelInstance *)c;
    (void)vUnknown_ref; (void)nUnknown; (void)vKnown_ref; (void)nKnown; (void)dvKnown; (void)dvUnknown;
    if (!fmu_allowed(m, "fmi2GetDirectionalDerivative", MASK_GetDirectionalDerivative)) return fmi2Error;
    return fmu_fail(m, "fmi2GetDirectionalDerivative", "not provided (providesDirectionalDerivative = false)");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[])
{
    ModelInstance *m = (ModelInstance *)c;
    (void)vr; (void)nvr; (void)order; (void)value;
    if (!fmu_allowed(m, "fmi2SetRealInputDerivatives", MASK_SetRealInputDerivatives)) return fmi2Error;
    return fmu_fail(m, "fmi2SetRealInputDerivatives", "not supported (canInterpolateInputs = false)");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[])
{
    ModelInstance *m = (ModelInstance *)c;
    (void)vr; (void)nvr; (void)order; (void)value;
    if (!fmu_allowed(m, "fmi2GetRealOutputDerivatives", MASK_GetRealOutputDerivatives)) return fmi2Error;
    return fmu_fail(m, "fmi2GetRealOutputDerivatives", "not supported (maxOutputDerivativeOrder = 0)");
}

/* ------------------------------------------------------------------ stepping */

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    ModelInstance *m = (ModelInstance *)c;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!fmu_allowed(m, "fmi2DoStep", MASK_DoStep)) return fmi2Error;
    return fmu_do_step(m, "fmi2DoStep", currentCommunicationPoint, communicationStepSize);
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
    ModelInstance *m = (ModelInstance *)c;
    if (!m) return fmi2Error;
    return fmu_fail(m, "fmi2CancelStep", "not allowed in state %s (no asynchronous step is pending: this "
                    "FMU never returns fmi2Pending)", fmu_state_name(m->state));
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    ModelInstance *m = (ModelInstance *)c;
    const char *fn = "fmi2GetStatus";
    if (!fmu_allowed(m, fn, MASK_GetStatus)) return fmi2Error;
    if (!value) return fmu_fail(m, fn, "value is NULL");
    if (s != fmi2DoStepStatus) return fmu_fail(m, fn, "status kind %d is not a fmi2Status kind (use fmi2DoStepStatus)", (int)s);
    *value = m->lastStepStatus; /* steps are synchronous: never pending */
    return fmi2OK;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    ModelInstance *m = (ModelInstance *)c;
    const char *fn = "fmi2GetRealStatus";
    if (!fmu_allowed(m, fn, MASK_GetStatus)) return fmi2Error;
    if (!value) return fmu_fail(m, fn, "value is NULL");
    if (s != fmi2LastSuccessfulTime) return fmu_fail(m, fn, "status kind %d is not a Real kind (use fmi2LastSuccessfulTime)", (int)s);
    *value = m->time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    ModelInstance *m = (ModelInstance *)c;
    const char *fn = "fmi2GetIntegerStatus";
    (void)value;
    if (!fmu_allowed(m, fn, MASK_GetStatus)) return fmi2Error;
    return fmu_fail(m, fn, "status kind %d: FMI 2.0 defines no Integer status", (int)s);
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    ModelInstance *m = (ModelInstance *)c;
    const char *fn = "fmi2GetBooleanStatus";
    if (!fmu_allowed(m, fn, MASK_GetStatus)) return fmi2Error;
    if (!value) return fmu_fail(m, fn, "value is NULL");
    if (s != fmi2Terminated) return fmu_fail(m, fn, "status kind %d is not a Boolean kind (use fmi2Terminated)", (int)s);
    *value = fmi2False; /* the FMU never asks the master to terminate */
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    ModelInstance *m = (ModelInstance *)c;
    const char *fn = "fmi2GetStringStatus";
    (void)value;
    if (!fmu_allowed(m, fn, MASK_GetStatus)) return fmi2Error;
    return fmu_fail(m, fn, "status kind %d: fmi2PendingStatus is only defined while a step is pending, "
                    "and this FMU never returns fmi2Pending", (int)s);
}
