/*
 * wine_host.c -- a small FMI 2.0 / FMI 3.0 Co-Simulation host for Windows, cross-compiled with
 * MinGW-w64 and run under Wine by tests/test_interop_windows.py (helpers: tests/wine_host.py).
 *
 * It runs plans of the orchestrator through the FMUs' win64 / x86_64-windows DLLs with exactly
 * the call sequence of orchestrator/master.py: instantiate every instance; FMI 2.0:
 * fmi2SetupExperiment then the parameters, FMI 3.0: the parameters; enter initialization mode
 * (FMI 3.0 with the start and stop time); the initial propagation and row 0 of the record
 * (the "init program"); exit initialization mode; then the macro steps through the
 * orchestrator's own compiled loop (orchestrator/cmaster.c, included below, the same source
 * the Linux orchestrator compiles); terminate and free. Parameters are set with one call per
 * type, as master.py does.
 *
 * Usage: wine_host.exe JOB
 * JOB is a text file of whitespace-separated tokens, doubles written as the 16 hex digits of
 * their IEEE-754 bits (exact; no decimal conversion in either direction):
 *   n_runs
 *   per run:
 *     out_path n_inst start step n_steps stop record_every n_rec n_values
 *     per instance: fmi_version dll_path token instance_name
 *                   n_real (vr bits)*  n_int (vr value)*  n_bool (vr 0|1)*
 *     init program: n_ops (7 ints)*   step program: n_ops (7 ints)*
 *     vrpool: n (uint)*   srcpool: n (int)*   n_tmp
 * Output: out_path, (n_steps / record_every + 1) x n_rec doubles, raw little-endian.
 * Exit status 0; 1 with a message on stderr when a call fails (the FMU's log is printed).
 */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <windows.h>

#include "cmaster.c"

#define MAX_INST 16
#define MAX_TOKEN 4096

typedef struct {
    int version;
    HMODULE dll;
    void *comp;
    char name[256];
    void *get, *set, *dostep; /* for cmaster_run */
} Inst;

static FILE *job;
static const volatile int no_abort = 0; /* cmaster_run's abort flag: never set here */

static void die(const char *what)
{
    fprintf(stderr, "wine_host: %s\n", what);
    exit(1);
}

static const char *token(void)
{
    static char buf[MAX_TOKEN];
    if (fscanf(job, "%4095s", buf) != 1) die("job file ends early");
    return buf;
}

static long long read_int(void) { return strtoll(token(), NULL, 10); }

static double read_double(void)
{
    uint64_t bits = strtoull(token(), NULL, 16);
    double x;
    memcpy(&x, &bits, sizeof x);
    return x;
}

/* n, then n pairs "vr value" of integers: n, *vr and *x (calloc'ed, the caller frees them) */
static size_t read_ints(unsigned **vr, int **x)
{
    const long long n = read_int();
    long long j;
    *vr = (unsigned *)calloc((size_t)(n > 0 ? n : 1), sizeof(unsigned));
    *x = (int *)calloc((size_t)(n > 0 ? n : 1), sizeof(int));
    for (j = 0; j < n; j++) {
        (*vr)[j] = (unsigned)read_int();
        (*x)[j] = (int)read_int();
    }
    return n > 0 ? (size_t)n : 0;
}

static void *sym(Inst *in, const char *name)
{
    void *p = (void *)GetProcAddress(in->dll, name);
    if (!p) {
        fprintf(stderr, "wine_host: %s: %s not exported\n", in->name, name);
        exit(1);
    }
    return p;
}

/* ---------------------------------------------------------------- logging */

static void logger2(void *env, const char *instance, int status, const char *category, const char *message, ...)
{
    (void)env;
    if (status >= 3) fprintf(stderr, "[%s] status %d %s: %s\n", instance, status, category, message);
}

static void logger3(void *env, int status, const char *category, const char *message)
{
    (void)env;
    if (status >= 3) fprintf(stderr, "status %d %s: %s\n", status, category, message);
}

typedef struct {
    void (*logger)(void *, const char *, int, const char *, const char *, ...);
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void *stepFinished;
    void *componentEnvironment;
} Callbacks2;

static const Callbacks2 callbacks2 = {logger2, calloc, free, NULL, NULL};

static void check(int status, const Inst *in, const char *fn)
{
    if (status >= 2) {
        fprintf(stderr, "wine_host: %s: %s returned %d\n", in->name, fn, status);
        exit(1);
    }
}

/* ---------------------------------------------------------------- one run */

static int *read_ops(int *n)
{
    int *ops, i;
    *n = (int)read_int();
    ops = (int *)calloc((size_t)(*n > 0 ? *n : 1) * OP_WIDTH, sizeof(int));
    for (i = 0; i < *n * OP_WIDTH; i++) ops[i] = (int)read_int();
    return ops;
}

static void run(void)
{
    char out_path[MAX_TOKEN];
    Inst inst[MAX_INST];
    int n_inst, k, i, n_init, n_step, n_rec, n_values;
    double start, h, stop;
    long long n_steps, record_every, n_keep, n_vr, n_src, n_tmp;
    int *init_ops, *step_ops;
    unsigned *vrpool;
    long long *srcpool, err[3];
    double *vals, *tmp, *out;
    void *comp[MAX_INST], *getr[MAX_INST], *setr[MAX_INST], *dostep[MAX_INST];

    strcpy(out_path, token());
    n_inst = (int)read_int();
    if (n_inst < 1 || n_inst > MAX_INST) die("bad number of instances");
    start = read_double();
    h = read_double();
    n_steps = read_int();
    stop = read_double();
    record_every = read_int();
    n_rec = (int)read_int();
    n_values = (int)read_int();

    /* instantiate (each instance's parameters follow it in the job: set after setup) */
    for (k = 0; k < n_inst; k++) {
        Inst *in = &inst[k];
        char dll[MAX_TOKEN], tok[MAX_TOKEN];
        unsigned *vr;
        int *x;
        long long j;
        size_t n;
        in->version = (int)read_int();
        strcpy(dll, token());
        strcpy(tok, token());
        strcpy(in->name, token());
        in->dll = LoadLibraryA(dll);
        if (!in->dll) {
            fprintf(stderr, "wine_host: cannot load %s (error %lu)\n", dll, (unsigned long)GetLastError());
            exit(1);
        }
        if (in->version == 3) {
            in->comp = ((void *(*)(const char *, const char *, const char *, bool, bool, bool, bool,
                                   const unsigned *, size_t, void *, void *, void *))
                            sym(in, "fmi3InstantiateCoSimulation"))(in->name, tok, NULL, false, true, false,
                                                                   false, NULL, 0, NULL, (void *)logger3, NULL);
        } else {
            in->comp = ((void *(*)(const char *, int, const char *, const char *, const Callbacks2 *, int, int))
                            sym(in, "fmi2Instantiate"))(in->name, 1, tok, NULL, &callbacks2, 0, 1);
            if (in->comp)
                check(((int (*)(void *, int, double, double, int, double))sym(in, "fmi2SetupExperiment"))(
                          in->comp, 0, 0.0, start, 1, stop), in, "fmi2SetupExperiment");
        }
        if (!in->comp) die("instantiation failed");
        /* parameters: one call per type, Real, Integer, Boolean (as master.py) */
        n = (size_t)read_int();
        if (n > 0) {
            unsigned *rvr = (unsigned *)calloc(n, sizeof(unsigned));
            double *rx = (double *)calloc(n, sizeof(double));
            for (j = 0; j < (long long)n; j++) {
                rvr[j] = (unsigned)read_int();
                rx[j] = read_double();
            }
            check(in->version == 3
                      ? ((set_float64_fn)sym(in, "fmi3SetFloat64"))(in->comp, rvr, n, rx, n)
                      : ((set_real_fn)sym(in, "fmi2SetReal"))(in->comp, rvr, n, rx),
                  in, "set Real");
            free(rvr);
            free(rx);
        }
        n = read_ints(&vr, &x);
        if (n > 0)
            check(in->version == 3
                      ? ((int (*)(void *, const unsigned *, size_t, const int *, size_t))sym(in, "fmi3SetInt32"))(
                            in->comp, vr, n, x, n)
                      : ((int (*)(void *, const unsigned *, size_t, const int *))sym(in, "fmi2SetInteger"))(
                            in->comp, vr, n, x),
                  in, "set Integer");
        free(vr);
        free(x);
        n = read_ints(&vr, &x);
        if (n > 0 && in->version == 3) {
            bool *b3 = (bool *)calloc(n, sizeof(bool));
            for (j = 0; j < (long long)n; j++) b3[j] = x[j] != 0;
            check(((int (*)(void *, const unsigned *, size_t, const bool *, size_t))sym(in, "fmi3SetBoolean"))(
                      in->comp, vr, n, b3, n), in, "fmi3SetBoolean");
            free(b3);
        } else if (n > 0) {
            check(((int (*)(void *, const unsigned *, size_t, const int *))sym(in, "fmi2SetBoolean"))(
                      in->comp, vr, n, x), in, "fmi2SetBoolean");
        }
        free(vr);
        free(x);
        in->get = sym(in, in->version == 3 ? "fmi3GetFloat64" : "fmi2GetReal");
        in->set = sym(in, in->version == 3 ? "fmi3SetFloat64" : "fmi2SetReal");
        in->dostep = sym(in, in->version == 3 ? "fmi3DoStep" : "fmi2DoStep");
        comp[k] = in->comp;
        getr[k] = in->get;
        setr[k] = in->set;
        dostep[k] = in->dostep;
    }
    init_ops = read_ops(&n_init);
    step_ops = read_ops(&n_step);
    n_vr = read_int();
    vrpool = (unsigned *)calloc((size_t)(n_vr > 0 ? n_vr : 1), sizeof(unsigned));
    for (i = 0; i < n_vr; i++) vrpool[i] = (unsigned)read_int();
    n_src = read_int();
    srcpool = (long long *)calloc((size_t)(n_src > 0 ? n_src : 1), sizeof(long long));
    for (i = 0; i < n_src; i++) srcpool[i] = read_int();
    n_tmp = read_int();
    vals = (double *)calloc((size_t)(n_values > 0 ? n_values : 1), sizeof(double));
    tmp = (double *)calloc((size_t)(n_tmp > 0 ? n_tmp : 1), sizeof(double));
    n_keep = n_steps / record_every + 1;
    out = (double *)calloc((size_t)n_keep * (size_t)(n_rec > 0 ? n_rec : 1), sizeof(double));

    for (k = 0; k < n_inst; k++) {
        Inst *in = &inst[k];
        if (in->version == 3)
            check(((int (*)(void *, bool, double, double, bool, double))sym(in, "fmi3EnterInitializationMode"))(
                      in->comp, false, 0.0, start, true, stop), in, "fmi3EnterInitializationMode");
        else
            check(((int (*)(void *))sym(in, "fmi2EnterInitializationMode"))(in->comp), in,
                  "fmi2EnterInitializationMode");
    }
    /* initial propagation and row 0: the init program is GET/SET/RGET ops only; with
       n_steps = 1 and record_every = 1 cmaster_run would step, so run the ops here */
    for (i = 0; i < n_init; i++) {
        const int *op = init_ops + (size_t)i * OP_WIDTH;
        const int kind = op[0] & ~OP_FMI3, v3 = (op[0] & OP_FMI3) != 0, in = op[1];
        const size_t n = (size_t)op[2];
        int s = 0;
        double *dst = kind == OP_RGET ? out + op[5] : vals + op[5];
        if (kind == OP_GET || kind == OP_RGET) {
            s = v3 ? ((get_float64_fn)getr[in])(comp[in], vrpool + op[4], n, dst, n)
                   : ((get_real_fn)getr[in])(comp[in], vrpool + op[4], n, dst);
        } else if (kind == OP_SET) {
            double *b = tmp + op[5];
            size_t j;
            for (j = 0; j < n; j++) b[j] = vals[srcpool[op[6] + (long long)j]];
            s = v3 ? ((set_float64_fn)setr[in])(comp[in], vrpool + op[4], n, b, n)
                   : ((set_real_fn)setr[in])(comp[in], vrpool + op[4], n, b);
        } else {
            die("init program: unexpected op");
        }
        check(s, &inst[in], "initial propagation");
    }
    for (k = 0; k < n_inst; k++) {
        Inst *in = &inst[k];
        check(((int (*)(void *))sym(in, in->version == 3 ? "fmi3ExitInitializationMode"
                                                          : "fmi2ExitInitializationMode"))(in->comp),
              in, "ExitInitializationMode");
    }
    if (cmaster_run(n_step, step_ops, vrpool, srcpool, vals, tmp, comp, getr, setr, dostep, start, h,
                    n_steps, record_every, n_rec, out, err, &no_abort) != 0) {
        fprintf(stderr, "wine_host: step %lld, op %lld: status %lld\n", err[0], err[1], err[2]);
        exit(1);
    }
    for (k = 0; k < n_inst; k++) {
        Inst *in = &inst[k];
        check(((int (*)(void *))sym(in, in->version == 3 ? "fmi3Terminate" : "fmi2Terminate"))(in->comp), in,
              "Terminate");
        ((void (*)(void *))sym(in, in->version == 3 ? "fmi3FreeInstance" : "fmi2FreeInstance"))(in->comp);
    }
    {
        FILE *f = fopen(out_path, "wb");
        if (!f) die("cannot write the output file");
        if (fwrite(out, sizeof(double), (size_t)(n_keep * n_rec), f) != (size_t)(n_keep * n_rec))
            die("short write");
        fclose(f);
    }
    free(init_ops); free(step_ops); free(vrpool); free(srcpool); free(vals); free(tmp); free(out);
}

int main(int argc, char **argv)
{
    long long n, r;
    if (argc != 2) die("usage: wine_host.exe JOB");
    job = fopen(argv[1], "r");
    if (!job) die("cannot open the job file");
    n = read_int();
    for (r = 0; r < n; r++) run();
    fclose(job);
    return 0;
}
