/*
 * cmaster.c -- the compiled macro-step loop of the orchestrator (orchestrator/cmaster.py).
 *
 * Python (orchestrator/master.py) loads, instantiates, parameterizes and initializes every FMU
 * through fmpy, then hands this loop the function pointers fmpy loaded and one flat "program"
 * describing one macro step, built from the Plan. The program is the exact call sequence of the
 * Python loop (master.py, docs/scenario-format.md "Master algorithm"), so both loops produce the
 * same doubles: same FMI calls with the same arguments in the same order.
 *
 * Program: n_ops rows of OP_WIDTH ints
 *   kind, inst, n, when, off_vr, off_buf, off_src
 *   kind OP_GET    fmi2GetReal(comp[inst], vrpool + off_vr, n, vals + off_buf)
 *        OP_SET    tmp[off_buf + j] = vals[srcpool[off_src + j]], j < n;
 *                  fmi2SetReal(comp[inst], vrpool + off_vr, n, tmp + off_buf)
 *        OP_DOSTEP fmi2DoStep(comp[inst], t_k, h, fmi2True)
 *        OP_RGET   recorded values, only on kept communication points:
 *                  fmi2GetReal(comp[inst], vrpool + off_vr, n, out + row * n_rec + off_buf)
 *   kind + OP_FMI3: the same op on an FMI 3.0 instance (orchestrator/fmiapi.py):
 *        fmi3GetFloat64 / fmi3SetFloat64 with nValues = n (every variable a scalar),
 *        fmi3DoStep(comp[inst], t_k, h, fmi3True, &eventHandlingNeeded, &terminateSimulation,
 *                   &earlyReturn, &lastSuccessfulTime); a step that sets terminateSimulation
 *        stops the loop with status STATUS_TERMINATE (16).
 *   when   0: the call belongs to t_k, 1: to t_{k+1} (the time reported on failure).
 * Communication points t_k = t0 + k h are computed, never accumulated (as in master.py).
 *
 * On a status >= fmi2Discard (= fmi3Discard) the loop stops and writes err[0] = macro step k, err[1] = op index,
 * err[2] = status; it returns the status (0 = every step done). Python then raises the
 * SimulationError with the instance, function and time, and terminates/frees every instance.
 *
 * abort: read before every macro step; non-zero stops the loop (err[0] = the step not done) and
 * returns CMASTER_ABORTED. Python sets it from another thread on Ctrl-C (orchestrator/interrupt.py),
 * so an interrupt ends a long run within one macro step; the signal handler itself cannot run
 * while this loop holds the main thread.
 */
#include <stdbool.h>
#include <stddef.h>

#define OP_WIDTH 7
#define OP_GET 0
#define OP_SET 1
#define OP_DOSTEP 2
#define OP_RGET 3
#define OP_FMI3 4 /* added to the kind for an FMI 3.0 instance (fmiapi.OP_FMI3) */

#define STATUS_STOP 2       /* fmi2Discard and worse stop the run, as in master.py */
#define STATUS_TERMINATE 16 /* fmiapi.TERMINATE_REQUESTED */
#define CMASTER_ABORTED (-1)

typedef int (*get_real_fn)(void *, const unsigned int *, size_t, double *);
typedef int (*set_real_fn)(void *, const unsigned int *, size_t, const double *);
typedef int (*do_step_fn)(void *, double, double, int);
/* FMI 3.0 (fmi3Boolean is C99 bool) */
typedef int (*get_float64_fn)(void *, const unsigned int *, size_t, double *, size_t);
typedef int (*set_float64_fn)(void *, const unsigned int *, size_t, const double *, size_t);
typedef int (*do_step3_fn)(void *, double, double, bool, bool *, bool *, bool *, double *);

int cmaster_abi_version(void) { return 3; }

int cmaster_run(int n_ops, const int *ops, const unsigned int *vrpool, const long long *srcpool,
                double *vals, double *tmp, void *const *comp, void *const *getr,
                void *const *setr, void *const *dostep, double t0, double h,
                long long n_steps, long long record_every, int n_rec, double *out,
                long long *err, const volatile int *abort)
{
    long long step;
    err[0] = -1;
    err[1] = -1;
    err[2] = 0;
    for (step = 0; step < n_steps; step++) {
        const double t = t0 + (double)step * h;
        const long long next = step + 1;
        const int keep = (next % record_every) == 0;
        double *row = out + (size_t)(next / record_every) * (size_t)n_rec;
        int i;
        if (*abort) {
            err[0] = step;
            return CMASTER_ABORTED;
        }
        for (i = 0; i < n_ops; i++) {
            const int *op = ops + (size_t)i * OP_WIDTH;
            const int inst = op[1];
            const size_t n = (size_t)op[2];
            int s = 0;
            switch (op[0]) {
            case OP_GET:
                s = ((get_real_fn)getr[inst])(comp[inst], vrpool + op[4], n, vals + op[5]);
                break;
            case OP_GET + OP_FMI3:
                s = ((get_float64_fn)getr[inst])(comp[inst], vrpool + op[4], n, vals + op[5], n);
                break;
            case OP_SET:
            case OP_SET + OP_FMI3: {
                double *b = tmp + op[5];
                const long long *src = srcpool + op[6];
                size_t j;
                for (j = 0; j < n; j++) b[j] = vals[src[j]];
                if (op[0] == OP_SET)
                    s = ((set_real_fn)setr[inst])(comp[inst], vrpool + op[4], n, b);
                else
                    s = ((set_float64_fn)setr[inst])(comp[inst], vrpool + op[4], n, b, n);
                break;
            }
            case OP_DOSTEP:
                s = ((do_step_fn)dostep[inst])(comp[inst], t, h, 1);
                break;
            case OP_DOSTEP + OP_FMI3: {
                bool event = false, terminate = false, early = false;
                double last = t;
                s = ((do_step3_fn)dostep[inst])(comp[inst], t, h, true, &event, &terminate, &early, &last);
                if (s < STATUS_STOP && terminate) s = STATUS_TERMINATE;
                break;
            }
            case OP_RGET:
                if (keep)
                    s = ((get_real_fn)getr[inst])(comp[inst], vrpool + op[4], n, row + op[5]);
                break;
            case OP_RGET + OP_FMI3:
                if (keep)
                    s = ((get_float64_fn)getr[inst])(comp[inst], vrpool + op[4], n, row + op[5], n);
                break;
            default:
                s = 4; /* malformed program: report as fatal rather than guess */
                break;
            }
            if (s >= STATUS_STOP) {
                err[0] = step;
                err[1] = i;
                err[2] = s;
                return s;
            }
        }
    }
    return 0;
}
