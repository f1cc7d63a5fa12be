/*
 * fused_loop.c -- the seed 000 half-car closed loop as one C program (bench/fused.py, bench
 * item (f), "the limit row" of docs/performance.md).
 *
 * The blocks' own equations (models/<Block>/model.c, with the framework's exact ZOH stepping
 * pwl.c/linalg.c and the generated parameter setters) are compiled into this library, each in
 * its own translation unit with its symbols prefixed fused_<Block>_ (bench/fused.py writes
 * those units). This loop calls their model_step / model_outputs hooks directly and moves the
 * values between their ModelData fields by pointer: no FMI boundary (no fmi2DoStep argument
 * and state checks, no get/set by value reference, no lazy re-evaluation of outputs), the
 * same discrete closed loop as the orchestrator's Gauss-Seidel macro step
 * (docs/scenario-format.md, "Master algorithm"):
 *
 *   t_k = t0 + k h; every block's time after its step is t_k + h (as fmi2DoStep sets it)
 *   road, motors: outputs at t_k + h (no state)
 *   ctrl: step (its lag state, if any, with y = x_k held), u at t_k + h
 *   body: inputs q, dq, F_v at t_k + h and F_act = u; exact ZOH step from t_k to t_k + h
 *   ctrl: y = x_{k+1}, outputs -> body F_act; body outputs at t_k + h; record
 *
 * The same operations in the same order on the same doubles as the co-simulation, so the
 * recorded values are expected to be identical (bench/fused.py checks the peaks to 1e-12).
 */
#define _POSIX_C_SOURCE 199309L /* clock_gettime */
#include <stddef.h>
#include <time.h>

#define BLOCK_API(B)                                                                      \
    int fused_##B##_step(void *m, double t, double h);                                    \
    void fused_##B##_outputs(void *m, double t);
BLOCK_API(Road)
BLOCK_API(HubMotor)
BLOCK_API(HalfCar)
BLOCK_API(Controller)

/* Pointers into the blocks' ModelData, resolved by name in bench/fused.py. */
typedef struct {
    void *road, *mf, *mr, *body, *ctrl;
    double *road_out[4];  /* road q_front, q_rear, dq_front, dq_rear */
    double *body_road[4]; /* body q_front, q_rear, dq_front, dq_rear (inputs) */
    double *motor_F[2];   /* motor_front.F_v, motor_rear.F_v */
    double *body_Fm[2];   /* body F_motor_front, F_motor_rear */
    double *xs;           /* body state (8), copied to its outputs x[1..8] */
    double *ctrl_y[8];    /* ctrl y[1..8] */
    double *ctrl_u[2];    /* ctrl u[1..2] */
    double *body_Fa[2];   /* body F_act_front, F_act_rear */
    int n_rec;
    double **rec;         /* recorded variables, in the Plan's record order */
    double *trace_body;   /* optional n x 8: the body's inputs of every step */
    double *trace_ctrl;   /* optional n x 8: the controller's inputs of every step */
} Loop;

int fused_abi_version(void) { return 1; }

static void wire_inputs(const Loop *L)
{
    int i;
    for (i = 0; i < 4; i++) *L->body_road[i] = *L->road_out[i];
    *L->body_Fm[0] = *L->motor_F[0];
    *L->body_Fm[1] = *L->motor_F[1];
    *L->body_Fa[0] = *L->ctrl_u[0];
    *L->body_Fa[1] = *L->ctrl_u[1];
}

static void feedback(const Loop *L, double t)
{
    int i;
    for (i = 0; i < 8; i++) *L->ctrl_y[i] = L->xs[i];
    fused_Controller_outputs(L->ctrl, t);
    *L->body_Fa[0] = *L->ctrl_u[0];
    *L->body_Fa[1] = *L->ctrl_u[1];
    fused_HalfCar_outputs(L->body, t);
}

static void record(const Loop *L, double *row)
{
    int j;
    for (j = 0; j < L->n_rec; j++) row[j] = *L->rec[j];
}

/* the inputs of step k (optional traces for the per-block timings) */
static void trace_body(const Loop *L, long long k)
{
    int i;
    double *b;
    if (!L->trace_body) return;
    b = L->trace_body + (size_t)k * 8;
    for (i = 0; i < 4; i++) b[i] = *L->body_road[i];
    b[4] = *L->body_Fm[0];
    b[5] = *L->body_Fm[1];
    b[6] = *L->body_Fa[0];
    b[7] = *L->body_Fa[1];
}

static void trace_ctrl(const Loop *L, long long k)
{
    int i;
    double *c;
    if (!L->trace_ctrl) return;
    c = L->trace_ctrl + (size_t)k * 8;
    for (i = 0; i < 8; i++) c[i] = *L->ctrl_y[i];
}

/* One run of n macro steps from t0; out: (n + 1) x n_rec, row 0 at t0. Returns 0, or the
 * step + 1 at which a block's step failed (negated). */
long long fused_halfcar_run(const Loop *L, double t0, double h, long long n, double *out)
{
    long long k;
    /* initialization: outputs at t0 propagated in dependency order, recorded */
    fused_Road_outputs(L->road, t0);
    fused_HubMotor_outputs(L->mf, t0);
    fused_HubMotor_outputs(L->mr, t0);
    wire_inputs(L);
    feedback(L, t0);
    record(L, out);
    for (k = 0; k < n; k++) {
        const double t = t0 + (double)k * h;
        const double t1 = t + h;
        trace_ctrl(L, k);
        if (fused_Road_step(L->road, t, h) || fused_HubMotor_step(L->mf, t, h) ||
            fused_HubMotor_step(L->mr, t, h) || fused_Controller_step(L->ctrl, t, h))
            return -(k + 1);
        fused_Controller_outputs(L->ctrl, t1);
        fused_Road_outputs(L->road, t1);
        fused_HubMotor_outputs(L->mf, t1);
        fused_HubMotor_outputs(L->mr, t1);
        wire_inputs(L);
        trace_body(L, k);
        if (fused_HalfCar_step(L->body, t, h)) return -(k + 1);
        feedback(L, t1);
        record(L, out + (size_t)(k + 1) * (size_t)L->n_rec);
    }
    return 0;
}

/* ------------------------------------------------------------ per-block costs */

typedef int (*get_real_fn)(void *, const unsigned int *, size_t, double *);
typedef int (*set_real_fn)(void *, const unsigned int *, size_t, const double *);
typedef int (*do_step_fn)(void *, double, double, int);

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* One block through its FMI functions over n macro steps from t0: its calls of the
 * orchestrator's macro step (master._program), in order. ops: n_ops rows (kind, n, off_vr,
 * off_in), kind 0 fmi2GetReal, 1 fmi2SetReal (values: row k of `in` from off_in), 2 fmi2DoStep,
 * 3 fmi2GetReal of recorded values. mode 0: the fmi2DoStep calls only; 1: and the gets; 2: every
 * call. Returns the thread CPU time [s], or -1 if any call did not return fmi2OK. */
double fused_time_fmi(void *comp, void *dostep, void *getr, void *setr, int mode, double t0,
                      double h, long long n, int n_ops, const int *ops,
                      const unsigned int *vrpool, int n_in, const double *in, double *buf)
{
    long long k;
    int s = 0;
    const double a = now();
    for (k = 0; k < n; k++) {
        const double t = t0 + (double)k * h;
        int i;
        for (i = 0; i < n_ops; i++) {
            const int *op = ops + 4 * i;
            const size_t m = (size_t)op[1];
            switch (op[0]) {
            case 0:
            case 3:
                if (mode >= 1) s |= ((get_real_fn)getr)(comp, vrpool + op[2], m, buf);
                break;
            case 1:
                if (mode >= 2)
                    s |= ((set_real_fn)setr)(comp, vrpool + op[2], m,
                                             in + (size_t)k * (size_t)n_in + op[3]);
                break;
            default:
                s |= ((do_step_fn)dostep)(comp, t, h, 1);
                break;
            }
        }
    }
    return s ? -1.0 : now() - a;
}

/* The same block through its hooks: model_step, then (with_outputs) model_outputs at t + h;
 * inputs (row k of `in`) written to its fields before each step. Returns the CPU time [s]. */
double fused_time_hooks(int block, void *m, int with_outputs, double t0, double h, long long n,
                        int n_in, double *const *in_ptr, const double *in)
{
    int (*step)(void *, double, double) = 0;
    void (*outputs)(void *, double) = 0;
    long long k;
    double a;
    switch (block) {
    case 0: step = fused_Road_step; outputs = fused_Road_outputs; break;
    case 1: step = fused_HubMotor_step; outputs = fused_HubMotor_outputs; break;
    case 2: step = fused_HalfCar_step; outputs = fused_HalfCar_outputs; break;
    default: step = fused_Controller_step; outputs = fused_Controller_outputs; break;
    }
    a = now();
    for (k = 0; k < n; k++) {
        const double t = t0 + (double)k * h;
        int i;
        for (i = 0; i < n_in; i++) *in_ptr[i] = in[(size_t)k * (size_t)n_in + (size_t)i];
        step(m, t, h);
        if (with_outputs) outputs(m, t + h);
    }
    return now() - a;
}

/* Thread CPU time [s] (for timing the whole run from Python). */
double fused_cpu(void) { return now(); }
