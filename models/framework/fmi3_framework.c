/*
 * fmi3_framework.c -- the FMI 3.0 Co-Simulation API, implemented once for every block, on the
 * same core (framework.c) and the same equations (model.c) as the FMI 2.0 layer.
 *
 * It names no model: the block comes in through config.h (FMI_VERSION 3, MODEL_IDENTIFIER,
 * INSTANTIATION_TOKEN, VR_TIME, ModelData), the generated variables.c (cfg_*) and model.c.
 *
 * What is adopted from FMI 3.0 (docs/using-elsewhere.md, "FMI 3.0"): Co-Simulation without
 * event mode (hasEventMode = false), without intermediate update or early return, without
 * clocks, structural parameters, directional/adjoint derivatives or output derivatives; every
 * variable is a scalar (nValues must equal nValueReferences); the types are Float64, Int32 and
 * Boolean, plus the independent variable `time` (value reference VR_TIME, read-only). Every
 * function of fmi3Functions.h is exported (FMI 3.0: an FMU implements the whole API); the ones
 * outside this subset (Model Exchange, Scheduled Execution, clocks, other types with a
 * value reference) return fmi3Error with a logged message, and never touch the host's data.
 *
 * State machine (FMI 3.0 sec. 4.2, Co-Simulation without event mode): Instantiated ->
 * fmi3EnterInitializationMode (which also takes the start/stop time) -> InitializationMode ->
 * fmi3ExitInitializationMode -> StepMode (STATE_STEP_COMPLETE) -> fmi3DoStep ... ->
 * fmi3Terminate -> Terminated; fmi3Reset from every state. A call outside its mask, or any call
 * that ends with fmi3Error, logs a message and puts the instance into STATE_ERROR, where only
 * getters, fmi3SetFMUState, fmi3FreeFMUState, fmi3SetDebugLogging, fmi3Reset and
 * fmi3FreeInstance are accepted (the FMI 2.0 layer's rule; FMI 3.0 sec. 2.2.3 allows restoring
 * a state saved earlier after an error).
 */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "framework.h"

#if FMI_VERSION != 3
#error "fmi3_framework.c is the FMI 3.0 layer: config.h must define FMI_VERSION 3"
#endif

/* ------------------------------------------------------------------ state masks */

#define ALL_STATES (STATE_INSTANTIATED | STATE_INITIALIZATION_MODE | STATE_STEP_COMPLETE | \
                    STATE_STEP_FAILED | STATE_TERMINATED | STATE_ERROR)
#define NOT_ERROR (STATE_INSTANTIATED | STATE_INITIALIZATION_MODE | STATE_STEP_COMPLETE | \
                   STATE_STEP_FAILED | STATE_TERMINATED)

#define MASK_SetDebugLogging ALL_STATES
#define MASK_EnterInitializationMode STATE_INSTANTIATED
#define MASK_ExitInitializationMode STATE_INITIALIZATION_MODE
#define MASK_Terminate (STATE_STEP_COMPLETE | STATE_STEP_FAILED)
#define MASK_Reset ALL_STATES
#define MASK_Get (STATE_INITIALIZATION_MODE | STATE_STEP_COMPLETE | STATE_STEP_FAILED | \
                  STATE_TERMINATED | STATE_ERROR)
#define MASK_Set (STATE_INSTANTIATED | STATE_INITIALIZATION_MODE | STATE_STEP_COMPLETE)
#define MASK_GetFMUState NOT_ERROR
#define MASK_SetFMUState ALL_STATES
#define MASK_FreeFMUState ALL_STATES
#define MASK_SerializedFMUStateSize NOT_ERROR
#define MASK_SerializeFMUState NOT_ERROR
#define MASK_DeserializeFMUState NOT_ERROR
#define MASK_DoStep STATE_STEP_COMPLETE

/* ------------------------------------------------------------------ host callbacks */

void fmu_host_log(ModelInstance *m, fmi2Status status, const char *category, const char *message)
{
    if (m->cb.logMessage) m->cb.logMessage(m->cb.instanceEnvironment, (fmi3Status)status, category, message);
}

void *fmu_calloc(ModelInstance *m, size_t n, size_t size)
{
    (void)m;
    return calloc(n, size); /* FMI 3.0 has no memory callbacks */
}

void fmu_free(ModelInstance *m, void *p)
{
    (void)m;
    free(p);
}

/* Logging before an instance exists (fmi3Instantiate* failures). */
static void log_no_instance(fmi3InstanceEnvironment env, fmi3LogMessageCallback logMessage,
                            fmi3String name, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;
static void log_no_instance(fmi3InstanceEnvironment env, fmi3LogMessageCallback logMessage,
                            fmi3String name, const char *fmt, ...)
{
    char buf[1024];
    va_list ap;
    int n;
    if (!logMessage) return;
    n = snprintf(buf, sizeof buf, "[%s] ", name ? name : "(null)");
    if (n < 0 || (size_t)n >= sizeof buf) n = 0;
    va_start(ap, fmt);
    vsnprintf(buf + n, sizeof buf - (size_t)n, fmt, ap);
    va_end(ap);
    logMessage(env, fmi3Error, "logStatusError", buf);
}

/* A function of the FMI 3.0 API this FMU does not provide: fmi3Error with a message. */
static fmi3Status not_provided(fmi3Instance instance, const char *fn, const char *why)
{
    ModelInstance *m = (ModelInstance *)instance;
    if (!m) return fmi3Error;
    return (fmi3Status)fmu_fail(m, fn, "not provided: %s", why);
}

/* ------------------------------------------------------------------ inquiry, logging */

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[])
{
    ModelInstance *m = (ModelInstance *)instance;
    if (!fmu_allowed(m, "fmi3SetDebugLogging", MASK_SetDebugLogging)) return fmi3Error;
    return (fmi3Status)fmu_set_debug_logging(m, "fmi3SetDebugLogging", loggingOn, nCategories, categories);
}

/* ------------------------------------------------------------------ creation */

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible,
                                         fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
                                         fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate)
{
    const char *fn = "fmi3InstantiateCoSimulation";
    ModelInstance *m;
    size_t len;
    (void)resourcePath;
    (void)visible;
    (void)earlyReturnAllowed;          /* never returns early: nothing to allow */
    (void)requiredIntermediateVariables;
    (void)intermediateUpdate;          /* providesIntermediateUpdate = false: never called */
    if (!instanceName || !*instanceName) {
        log_no_instance(instanceEnvironment, logMessage, instanceName,
                        "%s: instanceName must be a non-empty string", fn);
        return NULL;
    }
    if (!instantiationToken || strcmp(instantiationToken, INSTANTIATION_TOKEN) != 0) {
        log_no_instance(instanceEnvironment, logMessage, instanceName,
                        "%s: instantiationToken '%s' does not match %s's '%s' (modelDescription.xml "
                        "and binary from different builds?)", fn,
                        instantiationToken ? instantiationToken : "(null)", MODEL_IDENTIFIER,
                        INSTANTIATION_TOKEN);
        return NULL;
    }
    if (eventModeUsed) {
        log_no_instance(instanceEnvironment, logMessage, instanceName,
                        "%s: eventModeUsed = true, but %s has no event mode (hasEventMode = false)",
                        fn, MODEL_IDENTIFIER);
        return NULL;
    }
    if (nRequiredIntermediateVariables > 0) {
        log_no_instance(instanceEnvironment, logMessage, instanceName,
                        "%s: %lu required intermediate variables, but %s provides no intermediate "
                        "update (providesIntermediateUpdate = false)", fn,
                        (unsigned long)nRequiredIntermediateVariables, MODEL_IDENTIFIER);
        return NULL;
    }
    m = (ModelInstance *)calloc(1, sizeof(ModelInstance));
    len = strlen(instanceName);
    if (m) m->instanceName = (char *)calloc(len + 1, 1);
    if (!m || !m->instanceName) {
        free(m);
        log_no_instance(instanceEnvironment, logMessage, instanceName, "%s: out of memory", fn);
        return NULL;
    }
    memcpy(m->instanceName, instanceName, len + 1);
    m->cb.instanceEnvironment = instanceEnvironment;
    m->cb.logMessage = logMessage;
    fmu_start(m, loggingOn);
    fmu_log_event(m, "%s: %s instantiated (instantiationToken %s)", fn, MODEL_IDENTIFIER, INSTANTIATION_TOKEN);
    return m;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible,
                                          fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage)
{
    (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
    log_no_instance(instanceEnvironment, logMessage, instanceName,
                    "fmi3InstantiateModelExchange: %s supports Co-Simulation only", MODEL_IDENTIFIER);
    return NULL;
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
                                               fmi3String resourcePath, fmi3Boolean visible,
                                               fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage,
                                               fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption)
{
    (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
    (void)clockUpdate; (void)lockPreemption; (void)unlockPreemption;
    log_no_instance(instanceEnvironment, logMessage, instanceName,
                    "fmi3InstantiateScheduledExecution: %s supports Co-Simulation only", MODEL_IDENTIFIER);
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance)
{
    ModelInstance *m = (ModelInstance *)instance;
    if (!m) return;
    fmu_log(m, fmi2OK, LOG_CALLS, "fmi3FreeInstance");
    free(m->instanceName);
    free(m);
}

/* ------------------------------------------------------------------ initialization */

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined,
                                       fmi3Float64 tolerance, fmi3Float64 startTime,
                                       fmi3Boolean stopTimeDefined, fmi3Float64 stopTime)
{
    ModelInstance *m = (ModelInstance *)instance;
    const char *fn = "fmi3EnterInitializationMode";
    fmi2Status s;
    (void)toleranceDefined;
    (void)tolerance;
    if (!fmu_allowed(m, fn, MASK_EnterInitializationMode)) return fmi3Error;
    s = fmu_setup_experiment(m, fn, startTime, stopTimeDefined, stopTime);
    if (s >= fmi2Error) return (fmi3Status)s;
    fmu_enter_initialization(m);
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance)
{
    ModelInstance *m = (ModelInstance *)instance;
    if (!fmu_allowed(m, "fmi3ExitInitializationMode", MASK_ExitInitializationMode)) return fmi3Error;
    return (fmi3Status)fmu_exit_initialization(m, "fmi3ExitInitializationMode"); /* -> StepMode */
}

fmi3Status fmi3Terminate(fmi3Instance instance)
{
    ModelInstance *m = (ModelInstance *)instance;
    if (!fmu_allowed(m, "fmi3Terminate", MASK_Terminate)) return fmi3Error;
    return (fmi3Status)fmu_terminate(m);
}

fmi3Status fmi3Reset(fmi3Instance instance)
{
    ModelInstance *m = (ModelInstance *)instance;
    if (!fmu_allowed(m, "fmi3Reset", MASK_Reset)) return fmi3Error;
    return (fmi3Status)fmu_reset_logged(m, "fmi3Reset");
}

/* ------------------------------------------------------------------ get / set */

/* Every variable is a scalar: one value per value reference. */
static bool scalars_ok(ModelInstance *m, const char *fn, size_t nvr, size_t nValues)
{
    if (nValues == nvr) return true;
    fmu_fail(m, fn, "nValues = %lu, expected %lu (every variable of %s is a scalar: one value per "
             "value reference)", (unsigned long)nValues, (unsigned long)nvr, MODEL_IDENTIFIER);
    return false;
}

static fmi2Status get_float64(ModelInstance *m, fmi3ValueReference vr, fmi3Float64 *value)
{
    if (vr == VR_TIME) {
        *value = m->time;
        return fmi2OK;
    }
    return cfg_get_real(m, vr, value);
}

static fmi2Status set_float64(ModelInstance *m, fmi3ValueReference vr, fmi3Float64 value)
{
    if (vr == VR_TIME) {
        fmu_log_error(m, "fmi3SetFloat64: time (value reference %u) is the independent variable and "
                      "cannot be set (fmi3EnterInitializationMode sets the start time, fmi3DoStep advances it)",
                      (unsigned)vr);
        return fmi2Error;
    }
    return cfg_set_real(m, vr, value);
}

static fmi2Status get_boolean(ModelInstance *m, fmi3ValueReference vr, fmi3Boolean *value)
{
    fmi2Boolean b = fmi2False;
    const fmi2Status s = cfg_get_boolean(m, vr, &b);
    *value = b != fmi2False;
    return s;
}

static fmi2Status set_boolean(ModelInstance *m, fmi3ValueReference vr, fmi3Boolean value)
{
    return cfg_set_boolean(m, vr, value ? fmi2True : fmi2False);
}

#define DEFINE_GET(FN, CTYPE, ONE)                                                              \
    fmi3Status FN(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,             \
                  CTYPE values[], size_t nValues)                                               \
    {                                                                                           \
        ModelInstance *m = (ModelInstance *)instance;                                           \
        fmi2Status s;                                                                           \
        if (!fmu_allowed(m, #FN, MASK_Get)) return fmi3Error;                                   \
        if (!fmu_args_ok(m, #FN, vr, nvr, values)) return fmi3Error;                            \
        if (!scalars_ok(m, #FN, nvr, nValues)) return fmi3Error;                                \
        FMU_GET_LOOP(m, #FN, vr, nvr, values, ONE, s);                                          \
        return (fmi3Status)s;                                                                   \
    }

#define DEFINE_SET(FN, CTYPE, ONE)                                                              \
    fmi3Status FN(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,             \
                  const CTYPE values[], size_t nValues)                                         \
    {                                                                                           \
        ModelInstance *m = (ModelInstance *)instance;                                           \
        fmi2Status s;                                                                           \
        if (!fmu_allowed(m, #FN, MASK_Set)) return fmi3Error;                                   \
        if (!fmu_args_ok(m, #FN, vr, nvr, values)) return fmi3Error;                            \
        if (!scalars_ok(m, #FN, nvr, nValues)) return fmi3Error;                                \
        FMU_SET_LOOP(m, vr, nvr, values, ONE, s);                                               \
        return (fmi3Status)s;                                                                   \
    }

DEFINE_GET(fmi3GetFloat64, fmi3Float64, get_float64)
DEFINE_GET(fmi3GetInt32, fmi3Int32, cfg_get_integer)
DEFINE_GET(fmi3GetBoolean, fmi3Boolean, get_boolean)
DEFINE_SET(fmi3SetFloat64, fmi3Float64, set_float64)
DEFINE_SET(fmi3SetInt32, fmi3Int32, cfg_set_integer)
DEFINE_SET(fmi3SetBoolean, fmi3Boolean, set_boolean)

/* Types this FMU has no variable of: nValueReferences = 0 is fine, any value reference an error. */
#define DEFINE_NO_GET(FN, CTYPE, TYPE)                                                          \
    fmi3Status FN(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,             \
                  CTYPE values[], size_t nValues)                                               \
    {                                                                                           \
        ModelInstance *m = (ModelInstance *)instance;                                           \
        (void)values; (void)nValues;                                                            \
        if (!fmu_allowed(m, #FN, MASK_Get)) return fmi3Error;                                   \
        return (fmi3Status)fmu_no_variables_of_type(m, #FN, TYPE, vr, nvr);                     \
    }

#define DEFINE_NO_SET(FN, CTYPE, TYPE)                                                          \
    fmi3Status FN(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,             \
                  const CTYPE values[], size_t nValues)                                         \
    {                                                                                           \
        ModelInstance *m = (ModelInstance *)instance;                                           \
        (void)values; (void)nValues;                                                            \
        if (!fmu_allowed(m, #FN, MASK_Set)) return fmi3Error;                                   \
        return (fmi3Status)fmu_no_variables_of_type(m, #FN, TYPE, vr, nvr);                     \
    }

DEFINE_NO_GET(fmi3GetFloat32, fmi3Float32, "Float32")
DEFINE_NO_GET(fmi3GetInt8, fmi3Int8, "Int8")
DEFINE_NO_GET(fmi3GetUInt8, fmi3UInt8, "UInt8")
DEFINE_NO_GET(fmi3GetInt16, fmi3Int16, "Int16")
DEFINE_NO_GET(fmi3GetUInt16, fmi3UInt16, "UInt16")
DEFINE_NO_GET(fmi3GetUInt32, fmi3UInt32, "UInt32")
DEFINE_NO_GET(fmi3GetInt64, fmi3Int64, "Int64")
DEFINE_NO_GET(fmi3GetUInt64, fmi3UInt64, "UInt64")
DEFINE_NO_GET(fmi3GetString, fmi3String, "String")
DEFINE_NO_SET(fmi3SetFloat32, fmi3Float32, "Float32")
DEFINE_NO_SET(fmi3SetInt8, fmi3Int8, "Int8")
DEFINE_NO_SET(fmi3SetUInt8, fmi3UInt8, "UInt8")
DEFINE_NO_SET(fmi3SetInt16, fmi3Int16, "Int16")
DEFINE_NO_SET(fmi3SetUInt16, fmi3UInt16, "UInt16")
DEFINE_NO_SET(fmi3SetUInt32, fmi3UInt32, "UInt32")
DEFINE_NO_SET(fmi3SetInt64, fmi3Int64, "Int64")
DEFINE_NO_SET(fmi3SetUInt64, fmi3UInt64, "UInt64")
DEFINE_NO_SET(fmi3SetString, fmi3String, "String")

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                         size_t valueSizes[], fmi3Binary values[], size_t nValues)
{
    ModelInstance *m = (ModelInstance *)instance;
    (void)valueSizes; (void)values; (void)nValues;
    if (!fmu_allowed(m, "fmi3GetBinary", MASK_Get)) return fmi3Error;
    return (fmi3Status)fmu_no_variables_of_type(m, "fmi3GetBinary", "Binary", vr, nvr);
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                         const size_t valueSizes[], const fmi3Binary values[], size_t nValues)
{
    ModelInstance *m = (ModelInstance *)instance;
    (void)valueSizes; (void)values; (void)nValues;
    if (!fmu_allowed(m, "fmi3SetBinary", MASK_Set)) return fmi3Error;
    return (fmi3Status)fmu_no_variables_of_type(m, "fmi3SetBinary", "Binary", vr, nvr);
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3Clock values[])
{
    ModelInstance *m = (ModelInstance *)instance;
    (void)values;
    if (!fmu_allowed(m, "fmi3GetClock", MASK_Get)) return fmi3Error;
    return (fmi3Status)fmu_no_variables_of_type(m, "fmi3GetClock", "Clock", vr, nvr);
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const fmi3Clock values[])
{
    ModelInstance *m = (ModelInstance *)instance;
    (void)values;
    if (!fmu_allowed(m, "fmi3SetClock", MASK_Set)) return fmi3Error;
    return (fmi3Status)fmu_no_variables_of_type(m, "fmi3SetClock", "Clock", vr, nvr);
}

/* ------------------------------------------------------------------ FMU state */

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState)
{
    ModelInstance *m = (ModelInstance *)instance;
    if (!fmu_allowed(m, "fmi3GetFMUState", MASK_GetFMUState)) return fmi3Error;
    return (fmi3Status)fmu_get_state(m, "fmi3GetFMUState", FMUState);
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState)
{
    ModelInstance *m = (ModelInstance *)instance;
    if (!fmu_allowed(m, "fmi3SetFMUState", MASK_SetFMUState)) return fmi3Error;
    return (fmi3Status)fmu_set_state(m, "fmi3SetFMUState", FMUState);
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState)
{
    ModelInstance *m = (ModelInstance *)instance;
    if (!fmu_allowed(m, "fmi3FreeFMUState", MASK_FreeFMUState)) return fmi3Error;
    return (fmi3Status)fmu_free_state(m, "fmi3FreeFMUState", FMUState);
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size)
{
    ModelInstance *m = (ModelInstance *)instance;
    if (!fmu_allowed(m, "fmi3SerializedFMUStateSize", MASK_SerializedFMUStateSize)) return fmi3Error;
    return (fmi3Status)fmu_serialized_state_size(m, "fmi3SerializedFMUStateSize", FMUState, size);
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState, fmi3Byte serializedState[],
                                 size_t size)
{
    ModelInstance *m = (ModelInstance *)instance;
    if (!fmu_allowed(m, "fmi3SerializeFMUState", MASK_SerializeFMUState)) return fmi3Error;
    return (fmi3Status)fmu_serialize_state(m, "fmi3SerializeFMUState", FMUState, serializedState, size);
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size,
                                   fmi3FMUState *FMUState)
{
    ModelInstance *m = (ModelInstance *)instance;
    if (!fmu_allowed(m, "fmi3DeserializeFMUState", MASK_DeserializeFMUState)) return fmi3Error;
    return (fmi3Status)fmu_deserialize_state(m, "fmi3DeserializeFMUState", serializedState, size, FMUState);
}

/* ------------------------------------------------------------------ stepping */

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime)
{
    ModelInstance *m = (ModelInstance *)instance;
    const char *fn = "fmi3DoStep";
    fmi2Status s;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!fmu_allowed(m, fn, MASK_DoStep)) return fmi3Error;
    if (!eventHandlingNeeded || !terminateSimulation || !earlyReturn || !lastSuccessfulTime)
        return (fmi3Status)fmu_fail(m, fn, "NULL output argument (eventHandlingNeeded, terminateSimulation, "
                                    "earlyReturn and lastSuccessfulTime must point to variables)");
    s = fmu_do_step(m, fn, currentCommunicationPoint, communicationStepSize);
    *eventHandlingNeeded = fmi3False;  /* no event mode */
    *terminateSimulation = fmi3False;  /* the FMU never asks the importer to stop */
    *earlyReturn = fmi3False;          /* the whole step or none of it */
    *lastSuccessfulTime = m->time;     /* t + h, or t when the step was discarded */
    return (fmi3Status)s;
}

/* ------------------------------------------------------------------ not provided */
/* The rest of fmi3Functions.h. Arguments are not looked at: these functions only report, by
 * fmi3Error and a logged message, which capability of the model description they belong to. */

#if defined(__GNUC__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wunused-parameter"
#endif

fmi3Status fmi3EnterEventMode(fmi3Instance instance)
{ return not_provided(instance, "fmi3EnterEventMode", "no event mode (hasEventMode = false)"); }

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference valueReference,
                                               size_t *nDependencies)
{ return not_provided(instance, "fmi3GetNumberOfVariableDependencies",
                      "providesPerElementDependencies = false (the dependencies are in <ModelStructure>)"); }

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[], fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[], fmi3DependencyKind dependencyKinds[],
                                       size_t nDependencies)
{ return not_provided(instance, "fmi3GetVariableDependencies",
                      "providesPerElementDependencies = false (the dependencies are in <ModelStructure>)"); }

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                        size_t nUnknowns, const fmi3ValueReference knowns[], size_t nKnowns,
                                        const fmi3Float64 seed[], size_t nSeed, fmi3Float64 sensitivity[],
                                        size_t nSensitivity)
{ return not_provided(instance, "fmi3GetDirectionalDerivative", "providesDirectionalDerivatives = false"); }

fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                    size_t nUnknowns, const fmi3ValueReference knowns[], size_t nKnowns,
                                    const fmi3Float64 seed[], size_t nSeed, fmi3Float64 sensitivity[],
                                    size_t nSensitivity)
{ return not_provided(instance, "fmi3GetAdjointDerivative", "providesAdjointDerivatives = false"); }

fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance)
{ return not_provided(instance, "fmi3EnterConfigurationMode", "no structural parameters"); }

fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance)
{ return not_provided(instance, "fmi3ExitConfigurationMode", "no structural parameters"); }

fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, fmi3Float64 intervals[],
                                  fmi3IntervalQualifier qualifiers[])
{ return not_provided(instance, "fmi3GetIntervalDecimal", "no clocks"); }

fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[],
                                   fmi3IntervalQualifier qualifiers[])
{ return not_provided(instance, "fmi3GetIntervalFraction", "no clocks"); }

fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, fmi3Float64 shifts[])
{ return not_provided(instance, "fmi3GetShiftDecimal", "no clocks"); }

fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[])
{ return not_provided(instance, "fmi3GetShiftFraction", "no clocks"); }

fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, const fmi3Float64 intervals[])
{ return not_provided(instance, "fmi3SetIntervalDecimal", "no clocks"); }

fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, const fmi3UInt64 counters[],
                                   const fmi3UInt64 resolutions[])
{ return not_provided(instance, "fmi3SetIntervalFraction", "no clocks"); }

fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, const fmi3Float64 shifts[])
{ return not_provided(instance, "fmi3SetShiftDecimal", "no clocks"); }

fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, const fmi3UInt64 counters[],
                                const fmi3UInt64 resolutions[])
{ return not_provided(instance, "fmi3SetShiftFraction", "no clocks"); }

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance)
{ return not_provided(instance, "fmi3EvaluateDiscreteStates", "providesEvaluateDiscreteStates = false"); }

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation,
                                    fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged,
                                    fmi3Boolean *nextEventTimeDefined, fmi3Float64 *nextEventTime)
{ return not_provided(instance, "fmi3UpdateDiscreteStates", "no event mode (hasEventMode = false)"); }

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance)
{ return not_provided(instance, "fmi3EnterContinuousTimeMode", "Model Exchange (this FMU is Co-Simulation only)"); }

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation)
{ return not_provided(instance, "fmi3CompletedIntegratorStep", "Model Exchange (this FMU is Co-Simulation only)"); }

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time)
{ return not_provided(instance, "fmi3SetTime", "Model Exchange (this FMU is Co-Simulation only)"); }

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[],
                                   size_t nContinuousStates)
{ return not_provided(instance, "fmi3SetContinuousStates", "Model Exchange (this FMU is Co-Simulation only)"); }

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[],
                                             size_t nContinuousStates)
{ return not_provided(instance, "fmi3GetContinuousStateDerivatives", "Model Exchange (this FMU is Co-Simulation only)"); }

fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[], size_t nEventIndicators)
{ return not_provided(instance, "fmi3GetEventIndicators", "Model Exchange (this FMU is Co-Simulation only)"); }

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[], size_t nContinuousStates)
{ return not_provided(instance, "fmi3GetContinuousStates", "Model Exchange (this FMU is Co-Simulation only)"); }

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[], size_t nContinuousStates)
{ return not_provided(instance, "fmi3GetNominalsOfContinuousStates", "Model Exchange (this FMU is Co-Simulation only)"); }

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators)
{ return not_provided(instance, "fmi3GetNumberOfEventIndicators", "Model Exchange (this FMU is Co-Simulation only)"); }

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates)
{ return not_provided(instance, "fmi3GetNumberOfContinuousStates", "Model Exchange (this FMU is Co-Simulation only)"); }

fmi3Status fmi3EnterStepMode(fmi3Instance instance)
{ return not_provided(instance, "fmi3EnterStepMode", "no event mode (hasEventMode = false): "
                      "fmi3ExitInitializationMode enters Step Mode"); }

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                    size_t nValueReferences, const fmi3Int32 orders[], fmi3Float64 values[],
                                    size_t nValues)
{ return not_provided(instance, "fmi3GetOutputDerivatives", "maxOutputDerivativeOrder = 0"); }

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime)
{ return not_provided(instance, "fmi3ActivateModelPartition", "Scheduled Execution (this FMU is Co-Simulation only)"); }

#if defined(__GNUC__)
#pragma GCC diagnostic pop
#endif
