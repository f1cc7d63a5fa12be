/*
 * framework.h -- the contract between the shared FMI Co-Simulation framework and one block
 * (model.c + generated config.h/variables.c). One framework for FMI 2.0 and FMI 3.0: the API
 * layers differ, the core and the equations do not.
 *
 * Division of labour
 *   fmi2_framework.c : every fmi2 API function (FMI 2.0 state masks, host callbacks and memory).
 *   fmi3_framework.c : every fmi3 API function (FMI 3.0 state masks, logMessage callback).
 *                      A build compiles exactly one of the two (config.h: FMI_VERSION).
 *   framework.c      : what both layers share: the instance state machine helpers, logging
 *                      with declared categories, worst-status-wins, lazy evaluation, the step,
 *                      FMU state get/set/serialize (one memcpy of the plain-data parts), reset.
 *   variables.c      : GENERATED from model.yaml: defaults, typed get/set by value reference with
 *                      causality/variability/state checks, finiteness and range checks.
 *   model.c          : the block's equations: the four model_* hooks below.
 *   pwl.c (pwl.h)    : exact zero-order-hold stepping of linear and piecewise-linear
 *                      (contact-mode) blocks: caching, event location, mode switching; the
 *                      block passes its matrices, guards and mode of a state.
 *
 * Internal types are FMI 2.0's (fmi2Status, fmi2Real, fmi2Boolean, fmi2ValueReference) in both
 * builds; an FMI 3.0 build takes them from fmi2FunctionTypes.h (types only: no fmi2 function is
 * declared or exported) and fmi3_framework.c converts at the API boundary (the status codes
 * OK..Fatal are 0..4 in both standards).
 *
 * No global mutable state anywhere: everything lives in ModelInstance.
 */
#ifndef FRAMEWORK_H
#define FRAMEWORK_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include "config.h" /* generated: FMI_VERSION, MODEL_IDENTIFIER, INSTANTIATION_TOKEN, ValueReference, ModelData */
#ifndef FMI_VERSION
#define FMI_VERSION 2
#endif
#if FMI_VERSION == 3
#include "fmi3Functions.h"
#include "fmi2FunctionTypes.h"
/* what the host gave fmi3InstantiateCoSimulation for logging (FMI 3.0 has no memory callbacks) */
typedef struct {
    fmi3InstanceEnvironment instanceEnvironment;
    fmi3LogMessageCallback logMessage;
} HostCallbacks;
#else
#include "fmi2Functions.h"
typedef fmi2CallbackFunctions HostCallbacks;
#endif

/* Instance states (bit mask, as in the FMI 2.0 CS state machine; FMI 3.0 names
 * STEP_COMPLETE "StepMode" and STEP_FAILED "StepDiscarded"). */
typedef enum {
    STATE_INSTANTIATED = 1 << 0,
    STATE_INITIALIZATION_MODE = 1 << 1,
    STATE_STEP_COMPLETE = 1 << 2,
    STATE_STEP_FAILED = 1 << 3,
    STATE_TERMINATED = 1 << 4,
    STATE_ERROR = 1 << 5,
    STATE_FATAL = 1 << 6
} InstanceState;

/* Log categories declared in modelDescription.xml (generator writes them in this order). */
typedef enum {
    LOG_EVENTS = 0,        /* "logEvents": initialization, reset, parameter changes */
    LOG_STATUS_WARNING,    /* "logStatusWarning" */
    LOG_STATUS_ERROR,      /* "logStatusError": every fmi2Error carries one such message */
    LOG_CALLS,             /* "logCalls": every API call (off by default: hot path) */
    LOG_N_CATEGORIES
} LogCategory;

typedef struct ModelInstance {
    /* --- not part of the FMU state (pointers / host-owned) --- */
    char *instanceName;
    HostCallbacks cb;                 /* copy of the host's callbacks */
    unsigned logMask;                 /* bit i set = category i enabled */
    bool loggingOn;

    /* --- the FMU state: everything below is plain data, copied by fmi2GetFMUstate --- */
    InstanceState state;
    double startTime, stopTime;
    bool stopTimeDefined;
    double time;                      /* current communication point: set from the master's
                                         currentCommunicationPoint + h, never accumulated */
    bool paramsDirty;                 /* a parameter changed since the last model_init */
    bool outputsDirty;                /* inputs/states changed since the last model_outputs */
    fmi2Status lastStepStatus;        /* status of the last fmi2DoStep (for fmi2GetStatus) */
    ModelData d;                      /* all variables and the block's internal fields */
} ModelInstance;

/* ---------------- hooks implemented by each block's model.c ---------------- */

/* Cross-parameter consistency checks that a per-variable range cannot express
 * (e.g. rotor radius > stator radius). Log each problem with fmu_log_error; return fmi2Error
 * if any. Called before model_init. */
fmi2Status model_check(ModelInstance *m);

/* Compute the initial state at m->startTime from parameters (and precompute what the step
 * needs). Called in initialization mode whenever parameters changed before outputs are needed,
 * and at the latest in fmi2ExitInitializationMode. May be called more than once. */
fmi2Status model_init(ModelInstance *m);

/* Advance the internal state from t to t + h with the inputs held constant over the step.
 * Must not modify inputs or parameters. Return fmi2Error (after logging) on failure. */
fmi2Status model_step(ModelInstance *m, double t, double h);

/* Compute all outputs at time t from state, inputs and parameters. Called lazily by the
 * framework before a getter reads an output, when inputs or state changed. */
void model_outputs(ModelInstance *m, double t);

/* ---------------- services the framework provides to model.c ---------------- */

/* printf-style logging through the host's logger; category decides the filter. */
void fmu_log(ModelInstance *m, fmi2Status status, LogCategory cat, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;
#define fmu_log_error(m, ...) fmu_log((m), fmi2Error, LOG_STATUS_ERROR, __VA_ARGS__)
#define fmu_log_warning(m, ...) fmu_log((m), fmi2Warning, LOG_STATUS_WARNING, __VA_ARGS__)
#define fmu_log_event(m, ...) fmu_log((m), fmi2OK, LOG_EVENTS, __VA_ARGS__)

/* Name of a state for log messages ("Instantiated", "StepComplete", ...). */
const char *fmu_state_name(InstanceState s);

/* Worst status wins: return the more severe of two statuses. */
static inline fmi2Status fmu_worst(fmi2Status a, fmi2Status b) { return a > b ? a : b; }

/* ---------------- the core both API layers share (framework.c) ---------------- */

/* The FMU state: the plain-data tail of ModelInstance, from `state` to the end. */
#define FMU_STATE_OFFSET offsetof(ModelInstance, state)
#define FMU_STATE_SIZE (sizeof(ModelInstance) - FMU_STATE_OFFSET)

/* After the layer allocated m and m->instanceName: logging mask from loggingOn, declared start
 * values, state Instantiated. */
void fmu_start(ModelInstance *m, bool loggingOn);
/* Back to the declared start values and state Instantiated (fmiXReset). */
void fmu_reset(ModelInstance *m);
/* fmiXReset and fmiXTerminate after the state check: `fn` names the call in the log. */
fmi2Status fmu_reset_logged(ModelInstance *m, const char *fn);
fmi2Status fmu_terminate(ModelInstance *m);
/* Error (or worse) moves the instance to STATE_ERROR (STATE_FATAL); returns s. */
fmi2Status fmu_finish(ModelInstance *m, fmi2Status s);
/* Log "fn: <message>" as an error and move to STATE_ERROR; returns fmi2Error. */
fmi2Status fmu_fail(ModelInstance *m, const char *fn, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;
/* m is not NULL and `fn` may be called in its state (else logged, STATE_ERROR). */
bool fmu_allowed(ModelInstance *m, const char *fn, unsigned mask);
/* vr and value are not NULL when nvr > 0 (else fmu_fail). */
bool fmu_args_ok(ModelInstance *m, const char *fn, const void *vr, size_t nvr, const void *value);
/* Lazy evaluation before a getter reads: model_check + model_init in initialization mode if
 * parameters changed, model_outputs if inputs or the state changed. */
fmi2Status fmu_refresh_outputs(ModelInstance *m, const char *fn);
/* Enable/disable categories by name ("logAll" = all; n = 0: all); unknown names: warning. */
fmi2Status fmu_set_debug_logging(ModelInstance *m, const char *fn, bool loggingOn, size_t n,
                                 const char *const categories[]);
/* Start and stop time (FMI 2.0 fmi2SetupExperiment, FMI 3.0 fmi3EnterInitializationMode). */
fmi2Status fmu_setup_experiment(ModelInstance *m, const char *fn, double startTime,
                                bool stopTimeDefined, double stopTime);
void fmu_enter_initialization(ModelInstance *m);
/* model_check + model_init if not run since the last parameter change; state StepComplete. */
fmi2Status fmu_exit_initialization(ModelInstance *m, const char *fn);
/* The checked step from the communication point t over h (time set, never accumulated). */
fmi2Status fmu_do_step(ModelInstance *m, const char *fn, double t, double h);
/* Getter/setter of a type this FMU has no variable of: OK for nvr = 0, else an error naming
 * the value reference (and its real type when it exists). */
fmi2Status fmu_no_variables_of_type(ModelInstance *m, const char *fn, const char *type,
                                    const fmi2ValueReference vr[], size_t nvr);
/* FMU state: a copy of the plain-data part with a header (magic number, format version, size,
 * instantiation token); anything else is rejected. Serialized with a 64-bit FNV-1a checksum;
 * deserialized bytes are checked (size, magic, version, token, checksum, then the content:
 * instance state, times, flags, declared variables) before any of them is used. */
fmi2Status fmu_get_state(ModelInstance *m, const char *fn, void **FMUstate);
fmi2Status fmu_set_state(ModelInstance *m, const char *fn, const void *FMUstate);
fmi2Status fmu_free_state(ModelInstance *m, const char *fn, void **FMUstate);
fmi2Status fmu_serialized_state_size(ModelInstance *m, const char *fn, const void *FMUstate,
                                     size_t *size);
fmi2Status fmu_serialize_state(ModelInstance *m, const char *fn, const void *FMUstate,
                               void *bytes, size_t size);
fmi2Status fmu_deserialize_state(ModelInstance *m, const char *fn, const void *bytes,
                                 size_t size, void **FMUstate);

/* The loops of the typed getters and setters of both API layers, status in `status`.
 * Getter: lazy evaluation (fmu_refresh_outputs), then ONE(m, vr[i], &value[i]) for each value
 * reference; setter: ONE(m, vr[i], value[i]). Worst status wins; an error ends the loop and
 * puts the instance into STATE_ERROR. The caller has checked the state and the arguments. */
#define FMU_GET_LOOP(m, fn, vr, nvr, value, ONE, status)                                   \
    do {                                                                                   \
        size_t i_;                                                                         \
        (status) = fmi2OK;                                                                 \
        if ((nvr) == 0) break;                                                             \
        (status) = fmu_refresh_outputs((m), (fn));                                         \
        for (i_ = 0; i_ < (nvr) && (status) < fmi2Error; i_++) {                           \
            (status) = fmu_worst((status), ONE((m), (vr)[i_], &(value)[i_]));              \
            if ((status) >= fmi2Error) fmu_finish((m), (status));                          \
        }                                                                                  \
    } while (0)

#define FMU_SET_LOOP(m, vr, nvr, value, ONE, status)                                       \
    do {                                                                                   \
        size_t i_;                                                                         \
        (status) = fmi2OK;                                                                 \
        for (i_ = 0; i_ < (nvr) && (status) < fmi2Error; i_++) {                           \
            (status) = fmu_worst((status), ONE((m), (vr)[i_], (value)[i_]));               \
            if ((status) >= fmi2Error) fmu_finish((m), (status));                          \
        }                                                                                  \
    } while (0)

/* ---------------- provided by the API layer (fmi2_framework.c / fmi3_framework.c) ---------------- */

/* Hand one formatted message to the host's logger. */
void fmu_host_log(ModelInstance *m, fmi2Status status, const char *category, const char *message);
/* Zeroed memory for FMU states (FMI 2.0: the host's allocateMemory when given; else calloc). */
void *fmu_calloc(ModelInstance *m, size_t n, size_t size);
void fmu_free(ModelInstance *m, void *p);

/* ---------------- generated (variables.c) ---------------- */
void cfg_set_defaults(ModelData *d);
fmi2Status cfg_get_real(ModelInstance *m, fmi2ValueReference vr, fmi2Real *value);
fmi2Status cfg_get_integer(ModelInstance *m, fmi2ValueReference vr, fmi2Integer *value);
fmi2Status cfg_get_boolean(ModelInstance *m, fmi2ValueReference vr, fmi2Boolean *value);
/* Setters check: the vr exists and has this type; its causality/variability may be set in
 * m->state (fixed parameters only before fmi2ExitInitializationMode; outputs never); the value
 * is finite and inside [min, max] (exclusive where declared). On success they mark
 * m->paramsDirty (parameters) or m->outputsDirty (inputs). On failure: fmu_log_error naming the
 * variable and the value, return fmi2Error. */
fmi2Status cfg_set_real(ModelInstance *m, fmi2ValueReference vr, fmi2Real value);
fmi2Status cfg_set_integer(ModelInstance *m, fmi2ValueReference vr, fmi2Integer value);
fmi2Status cfg_set_boolean(ModelInstance *m, fmi2ValueReference vr, fmi2Boolean value);
/* Check a ModelData as the setters would: every declared Real finite and within its bounds,
 * Integers within their bounds, Booleans 0 or 1 (internal fields are not checked). Used on a
 * deserialized FMU state (whose checksum protects the internal fields). Returns 0 if it passes, else 1 with
 * the first problem ("m_s = nan: not finite") written to why[0..n-1]. */
int cfg_check_data(const ModelData *d, char *why, size_t n);
/* The same for the variables model_outputs computes (outputs): run after each model_outputs,
 * where parameters and inputs cannot have changed. */
int cfg_check_outputs(const ModelData *d, char *why, size_t n);
/* FMI name ("K[1,2]") of a value reference and its type ("Real"/"Integer"/"Boolean") through
 * *type (may be NULL); NULL if the value reference does not exist. */
const char *cfg_variable_name(fmi2ValueReference vr, const char **type);

/* ---------------- small numerics shared by blocks (linalg.c) ---------------- */

/* Zero-order-hold discretization of dx/dt = A x + B u over step h (u held):
 * Phi = expm(A h), Gam = int_0^h expm(A s) ds B. A is n x n, B is n x p, row-major,
 * n + p <= 32. Scaling and squaring with a Pade(13) or Taylor approximant of the augmented
 * matrix [[A, B], [0, 0]]. Returns 0 on success, -1 on bad sizes or non-finite results. */
int fmu_c2d(int n, int p, const double *A, const double *B, double h, double *Phi, double *Gam);

/* ---------------- ZOH stepping of linear / piecewise-linear blocks (pwl.c) ---------------- */
#include "pwl.h"

#endif /* FRAMEWORK_H */
