/*
 * framework.h -- the contract between the shared FMI 2.0 Co-Simulation framework
 * (fmi2_framework.c, names no model) and one block (model.c + generated config.h/variables.c).
 *
 * Division of labour
 *   fmi2_framework.c : every fmi2XXX function, the instance state machine, logging through the
 *                      host's logger with declared categories, worst-status-wins, FMU state
 *                      get/set/serialize (one memcpy of the plain-data parts), fmi2Reset.
 *   variables.c      : GENERATED from model.yaml: defaults, typed get/set by value reference with
 *                      causality/variability/state checks, finiteness and range checks.
 *   model.c          : the block's equations: the four model_* hooks below.
 *   pwl.c (pwl.h)    : exact zero-order-hold stepping of linear and piecewise-linear
 *                      (contact-mode) blocks: caching, event location, mode switching; the
 *                      block passes its matrices, guards and mode of a state.
 *
 * No global mutable state anywhere: everything lives in ModelInstance.
 */
#ifndef FRAMEWORK_H
#define FRAMEWORK_H

#include <stdbool.h>
#include <stddef.h>
#include "fmi2Functions.h"
#include "config.h" /* generated: MODEL_IDENTIFIER, INSTANTIATION_TOKEN, ValueReference, ModelData */

/* Instance states (bit mask, as in the FMI 2.0 CS state machine). */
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
    fmi2CallbackFunctions cb;         /* copy of the host's callbacks */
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
/* Check a ModelData read back by fmi2DeSerializeFMUstate as the setters would: every declared Real
 * finite and within its bounds, Integers within their bounds, Booleans 0 or 1 (internal fields
 * are not checked: the serialized state's checksum protects them). Returns 0 if it passes, else
 * 1 with the first problem ("m_s = nan: not finite") written to why[0..n-1]. */
int cfg_check_data(const ModelData *d, char *why, size_t n);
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
