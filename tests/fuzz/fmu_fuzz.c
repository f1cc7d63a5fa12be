/*
 * fmu_fuzz.c -- libFuzzer harness of one FMU's FMI 2.0 API (clang -fsanitize=fuzzer,address,undefined).
 *
 * Built by tests/fuzz/fuzz.py with the FMU's own sources/ (framework, generated variables.c,
 * model.c), one executable per FMU. Each fuzz input is a program: a sequence of FMI calls on one
 * instance (and sometimes a second one), every argument read from the input bytes:
 *   - setters and getters of every type, known or arbitrary value references, nvr 0..3, NULL
 *     arrays, values among NaN, +-inf, +-0, denormals, +-DBL_MAX, 1e+-300 or raw bit patterns;
 *   - fmi2SetupExperiment / Enter- / ExitInitializationMode / Terminate / Reset in any order;
 *   - fmi2DoStep with the current, a nearby or an arbitrary communication point and step size;
 *   - FMU states: get, set, free, serialize (any buffer size), deserialize of the serialized
 *     bytes as they are, truncated or extended, with bytes overwritten, re-checksummed after
 *     forging the framework's fields and the declared variables, or plain random bytes;
 *   - status queries of any kind, fmi2SetDebugLogging with odd category lists, the functions
 *     this FMU does not provide.
 * Besides the sanitizers (crash, out-of-bounds, use after free, leak, undefined behaviour) the
 * harness aborts when the FMU breaks its contract (models/framework/README.md):
 *   - a status other than fmi2OK/Warning/Discard/Error;
 *   - fmi2Error without a logStatusError message "[instance] fmi2Function: ..." logged during
 *     the call, or fmi2OK with an error logged;
 *   - fmi2GetReal answering fmi2OK with a value that is not finite;
 *   - after fmi2DoStep(tc, h) = fmi2OK, a time other than exactly tc + h;
 *   - a deserialized state that does not serialize back to the same bytes.
 */
#include <float.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "framework.h" /* white box: the instance layout, for forging serialized states */

#define MAX_OPS 64
#define N_SLOTS 3
#define MAX_VR_SCAN 4096

/* ------------------------------------------------------------------ input reader */

typedef struct {
    const uint8_t *p;
    size_t n;
} Reader;

static unsigned rd8(Reader *r)
{
    if (!r->n) return 0;
    r->n--;
    return *r->p++;
}

static uint32_t rd32(Reader *r)
{
    uint32_t v = 0;
    int i;
    for (i = 0; i < 4; i++) v = (v << 8) | rd8(r);
    return v;
}

static uint64_t rd64(Reader *r) { return ((uint64_t)rd32(r) << 32) | rd32(r); }

static double rd_double(Reader *r)
{
    static const double special[] = {0.0, -0.0, 1.0, -1.0, 0.1, 1e-3, 1e-9, 1e-300, 4.9406564584124654e-324,
                                     DBL_MIN, DBL_MAX, -DBL_MAX, 1e300, -1e300, 1e6, 0.5, 2.0, 1e-12,
                                     1e15, -1e15};
    const unsigned nsp = sizeof special / sizeof special[0];
    unsigned k = rd8(r) % (nsp + 4);
    uint64_t bits;
    double x;
    if (k < nsp) return special[k];
    if (k == nsp) return INFINITY;
    if (k == nsp + 1) return -INFINITY;
    if (k == nsp + 2) return NAN;
    bits = rd64(r);
    memcpy(&x, &bits, sizeof x);
    return x;
}

/* ------------------------------------------------------------------ value references */

static fmi2ValueReference known[3][MAX_VR_SCAN]; /* Real, Integer, Boolean */
static size_t n_known[3];

static void scan_value_references(void)
{
    static int done;
    fmi2ValueReference vr;
    if (done) return;
    done = 1;
    for (vr = 0; vr < MAX_VR_SCAN; vr++) {
        const char *type = NULL;
        if (!cfg_variable_name(vr, &type)) continue;
        if (!strcmp(type, "Real")) known[0][n_known[0]++] = vr;
        else if (!strcmp(type, "Integer")) known[1][n_known[1]++] = vr;
        else if (!strcmp(type, "Boolean")) known[2][n_known[2]++] = vr;
    }
}

static fmi2ValueReference rd_vr(Reader *r, int type)
{
    unsigned k = rd8(r);
    if (k % 8 == 0 || !n_known[type]) return (k % 16 == 0) ? rd32(r) : (fmi2ValueReference)(k * 7);
    return known[type][k % n_known[type]];
}

/* ------------------------------------------------------------------ contract checks */

static struct {
    int silent;    /* instantiated without callbacks: nothing can be logged */
    int n_error;
    char last[1200];
    char category[64];
} g_log;

static void on_log(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...)
{
    size_t n;
    (void)env;
    n = strlen(name) + strlen(category) + strlen(message); /* every byte must be readable */
    (void)n;
    if (status == fmi2Error) {
        g_log.n_error++;
        snprintf(g_log.last, sizeof g_log.last, "%s", message);
        snprintf(g_log.category, sizeof g_log.category, "%s", category);
    }
}

#define CONTRACT(cond, ...)                                                                    \
    do {                                                                                       \
        if (!(cond)) {                                                                         \
            fprintf(stderr, "CONTRACT BROKEN (%s:%d): ", __FILE__, __LINE__);                  \
            fprintf(stderr, __VA_ARGS__);                                                      \
            fprintf(stderr, "\n");                                                             \
            abort();                                                                           \
        }                                                                                      \
    } while (0)

/* The status of `fn` obeys the contract, given the number of errors logged before the call. */
static fmi2Status check(const char *fn, fmi2Status s, int errors_before, const char *instance)
{
    char prefix[128];
    CONTRACT(s == fmi2OK || s == fmi2Warning || s == fmi2Discard || s == fmi2Error, "%s returned status %d", fn,
             (int)s);
    if (g_log.silent) return s;
    if (s == fmi2Error) {
        CONTRACT(g_log.n_error > errors_before, "%s returned fmi2Error without logging an error", fn);
        snprintf(prefix, sizeof prefix, "[%s] %s:", instance, fn);
        CONTRACT(strncmp(g_log.last, prefix, strlen(prefix)) == 0, "%s: error message '%s' does not start with '%s'",
                 fn, g_log.last, prefix);
        CONTRACT(strcmp(g_log.category, "logStatusError") == 0, "%s: error logged in category '%s'", fn,
                 g_log.category);
    } else if (s == fmi2OK) {
        CONTRACT(g_log.n_error == errors_before, "%s returned fmi2OK but logged the error '%s'", fn, g_log.last);
    }
    return s;
}

/* Call an FMI function on the instance named `who` and check its answer (GNU statement expression). */
#define CALL_ON(who, fn, ...)                                                                  \
    __extension__({                                                                            \
        int errors_before_ = g_log.n_error;                                                    \
        fmi2Status s_ = fn(__VA_ARGS__);                                                       \
        check(#fn, s_, errors_before_, who);                                                   \
    })
#define CALL(fn, ...) CALL_ON("fuzz", fn, __VA_ARGS__)
#define CALL2(fn, ...) CALL_ON("other", fn, __VA_ARGS__)

/* ------------------------------------------------------------------ serialized-state forging */

/* The serialized layout of models/framework/fmi2_framework.c: header, instance tail, checksum. */
#define HEADER_BYTES (4 + 4 + 8 + 64)
#define STATE_OFFSET offsetof(ModelInstance, state)
#define STATE_BYTES (sizeof(ModelInstance) - STATE_OFFSET)
#define SERIALIZED_BYTES (HEADER_BYTES + STATE_BYTES + 8)
/* the framework's fields and the block's declared variables (not its internal fields) */
#define FORGEABLE_BYTES (offsetof(ModelInstance, d) - STATE_OFFSET + MODEL_DATA_DECLARED_BYTES)

static uint64_t fnv1a(const uint8_t *p, size_t n)
{
    uint64_t h = 0xcbf29ce484222325ull;
    size_t i;
    for (i = 0; i < n; i++) {
        h ^= p[i];
        h *= 0x100000001b3ull;
    }
    return h;
}

/* ------------------------------------------------------------------ the program */

typedef struct {
    fmi2Component c;
    fmi2FMUstate slot[N_SLOTS];
    uint8_t *blob; /* last serialized state */
    size_t blob_n;
} Run;

/* The instance's current time (white box: a status query could be refused and change state). */
static double now_of(fmi2Component c) { return ((const ModelInstance *)c)->time; }

static const char *const category_pool[] = {"logAll", "logEvents", "logStatusWarning", "logStatusError",
                                            "logCalls", "noSuchCategory", ""};

static void *host_alloc(size_t n, size_t size) { return calloc(n, size); }
static void host_free(void *p) { free(p); }

static void free_slot(Run *run, int k)
{
    if (run->slot[k]) CALL(fmi2FreeFMUstate, run->c, &run->slot[k]);
    CONTRACT(run->slot[k] == NULL, "fmi2FreeFMUstate left the pointer set");
}

static void op_set(Run *run, Reader *r, unsigned type)
{
    fmi2ValueReference vr[3];
    fmi2Real rv[3];
    fmi2Integer iv[3];
    fmi2String sv[3];
    static const char *const strings[] = {"", "abc", "0123456789012345678901234567890123456789"};
    size_t nvr = rd8(r) % 4, i;
    int null_arrays = rd8(r) % 16 == 0;
    for (i = 0; i < nvr; i++) {
        vr[i] = rd_vr(r, type < 3 ? (int)type : 0);
        rv[i] = rd_double(r);
        switch (rd8(r) % 6) {
        case 0: case 1: case 2: iv[i] = (fmi2Integer)(rd8(r) % 8); break; /* small: enum-like parameters */
        case 3: iv[i] = (rd8(r) & 1) ? 2147483647 : (fmi2Integer)(-2147483647 - 1); break;
        case 4: iv[i] = -1 - (fmi2Integer)(rd8(r) % 4); break;
        default: iv[i] = (fmi2Integer)rd32(r); break;
        }
        sv[i] = rd8(r) % 4 == 0 ? NULL : strings[rd8(r) % 3];
    }
    switch (type) {
    case 0: CALL(fmi2SetReal, run->c, null_arrays ? NULL : vr, nvr, null_arrays ? NULL : rv); break;
    case 1: CALL(fmi2SetInteger, run->c, null_arrays ? NULL : vr, nvr, null_arrays ? NULL : iv); break;
    case 2: CALL(fmi2SetBoolean, run->c, null_arrays ? NULL : vr, nvr, null_arrays ? NULL : iv); break;
    default: CALL(fmi2SetString, run->c, null_arrays ? NULL : vr, nvr, null_arrays ? NULL : sv); break;
    }
}

static void op_get(Run *run, Reader *r, unsigned type)
{
    fmi2ValueReference vr[3];
    fmi2Real rv[3];
    fmi2Integer iv[3];
    fmi2String sv[3];
    size_t nvr = rd8(r) % 4, i;
    int null_arrays = rd8(r) % 16 == 0;
    fmi2Status s;
    for (i = 0; i < nvr; i++) vr[i] = rd_vr(r, type < 3 ? (int)type : 0);
    switch (type) {
    case 0:
        s = CALL(fmi2GetReal, run->c, null_arrays ? NULL : vr, nvr, null_arrays ? NULL : rv);
        if (s == fmi2OK && !null_arrays)
            for (i = 0; i < nvr; i++)
                CONTRACT(isfinite(rv[i]), "fmi2GetReal: value reference %u = %g is not finite", (unsigned)vr[i], rv[i]);
        break;
    case 1: CALL(fmi2GetInteger, run->c, null_arrays ? NULL : vr, nvr, null_arrays ? NULL : iv); break;
    case 2: CALL(fmi2GetBoolean, run->c, null_arrays ? NULL : vr, nvr, null_arrays ? NULL : iv); break;
    default: CALL(fmi2GetString, run->c, null_arrays ? NULL : vr, nvr, null_arrays ? NULL : sv); break;
    }
}

/* Every Real of the instance is finite, or fmi2GetReal refuses with its message (an overflow). */
static void all_reals_finite(Run *run, const char *after)
{
    fmi2Real v[MAX_VR_SCAN];
    size_t i;
    if (!n_known[0]) return;
    if (CALL(fmi2GetReal, run->c, known[0], n_known[0], v) != fmi2OK) return;
    for (i = 0; i < n_known[0]; i++)
        CONTRACT(isfinite(v[i]), "%s: %s = %g is not finite", after, cfg_variable_name(known[0][i], NULL), v[i]);
}

static void op_do_step(Run *run, Reader *r)
{
    static const double steps[] = {1e-3, 0.1, 1e-9, 1e-300, DBL_MAX, 1e300, 10.0, 5e-5};
    double tc, h, now = 0.0;
    fmi2Status s, st;
    switch (rd8(r) % 4) {
    case 0: case 1: tc = now_of(run->c); break;
    case 2: tc = now_of(run->c) + rd_double(r) * 1e-9; break;
    default: tc = rd_double(r); break;
    }
    h = rd8(r) % 3 ? steps[rd8(r) % 8] : rd_double(r);
    s = CALL(fmi2DoStep, run->c, tc, h, (fmi2Boolean)(rd8(r) & 1));
    if (s == fmi2OK) {
        st = CALL(fmi2GetRealStatus, run->c, fmi2LastSuccessfulTime, &now);
        CONTRACT(st == fmi2OK && now == tc + h && now_of(run->c) == tc + h,
                 "after fmi2DoStep(%.17g, %.17g): time %.17g", tc, h, now);
        all_reals_finite(run, "after fmi2DoStep");
    }
}

static void op_serialize(Run *run, Reader *r)
{
    int k = (int)(rd8(r) % N_SLOTS);
    size_t n = 0, want;
    uint8_t *buf;
    fmi2Status s = CALL(fmi2SerializedFMUstateSize, run->c, run->slot[k], &n);
    if (s != fmi2OK) return;
    CONTRACT(n == SERIALIZED_BYTES, "fmi2SerializedFMUstateSize = %lu, harness expects %lu", (unsigned long)n,
             (unsigned long)SERIALIZED_BYTES);
    want = rd8(r) % 8 ? n : n + (size_t)(rd8(r) % 3) - 1; /* sometimes one byte short or long */
    buf = (uint8_t *)malloc(want ? want : 1);
    s = CALL(fmi2SerializeFMUstate, run->c, run->slot[k], (fmi2Byte *)buf, want);
    if (s == fmi2OK) {
        free(run->blob);
        run->blob = buf;
        run->blob_n = want;
    } else {
        free(buf);
    }
}

static void op_deserialize(Run *run, Reader *r)
{
    int k = (int)(rd8(r) % N_SLOTS);
    unsigned how = rd8(r) % 5, i, nmut;
    size_t n;
    uint8_t *buf;
    fmi2Status s;
    if (how <= 3 && !run->blob) how = 4;
    if (how == 0) { /* as it is */
        n = run->blob_n;
        buf = (uint8_t *)malloc(n);
        memcpy(buf, run->blob, n);
    } else if (how == 1) { /* truncated or extended */
        n = (size_t)rd32(r) % (2 * SERIALIZED_BYTES + 1);
        buf = (uint8_t *)calloc(n ? n : 1, 1);
        memcpy(buf, run->blob, n < run->blob_n ? n : run->blob_n);
    } else if (how == 2 || how == 3) { /* bytes overwritten; how 3: forged, with a valid checksum */
        n = run->blob_n;
        buf = (uint8_t *)malloc(n);
        memcpy(buf, run->blob, n);
        nmut = 1 + rd8(r) % 8;
        for (i = 0; i < nmut; i++) {
            size_t at = how == 2 ? rd32(r) % n : HEADER_BYTES + rd32(r) % FORGEABLE_BYTES;
            buf[at] = (uint8_t)rd8(r);
        }
        if (how == 3 && n == SERIALIZED_BYTES) {
            uint64_t sum = fnv1a(buf, n - 8);
            memcpy(buf + n - 8, &sum, 8);
        }
    } else { /* random bytes */
        n = rd8(r) % 2 ? SERIALIZED_BYTES : (size_t)rd32(r) % (2 * SERIALIZED_BYTES + 1);
        buf = (uint8_t *)malloc(n ? n : 1);
        for (i = 0; i < n; i++) buf[i] = (uint8_t)rd8(r);
    }
    free_slot(run, k);
    s = CALL(fmi2DeSerializeFMUstate, run->c, (const fmi2Byte *)buf, n, &run->slot[k]);
    if (s == fmi2OK) {
        /* what was accepted serializes back to the same bytes */
        size_t m = 0;
        uint8_t *again;
        CONTRACT(run->slot[k] != NULL, "fmi2DeSerializeFMUstate: OK without a state");
        if (CALL(fmi2SerializedFMUstateSize, run->c, run->slot[k], &m) == fmi2OK) {
            again = (uint8_t *)malloc(m);
            if (CALL(fmi2SerializeFMUstate, run->c, run->slot[k], (fmi2Byte *)again, m) == fmi2OK)
                CONTRACT(m == n && memcmp(again, buf, n) == 0, "deserialized state does not serialize back");
            free(again);
        }
        if (rd8(r) % 2) CALL(fmi2SetFMUstate, run->c, run->slot[k]);
    } else {
        CONTRACT(run->slot[k] == NULL, "fmi2DeSerializeFMUstate failed but set the state pointer");
    }
    free(buf);
}

static void op_status(Run *run, Reader *r)
{
    fmi2StatusKind kind = (fmi2StatusKind)((int)(rd8(r) % 6) - 1);
    int null_value = rd8(r) % 8 == 0;
    fmi2Status sv;
    fmi2Real rv;
    fmi2Integer iv;
    fmi2Boolean bv;
    fmi2String str;
    switch (rd8(r) % 5) {
    case 0: CALL(fmi2GetStatus, run->c, kind, null_value ? NULL : &sv); break;
    case 1: CALL(fmi2GetRealStatus, run->c, kind, null_value ? NULL : &rv); break;
    case 2: CALL(fmi2GetIntegerStatus, run->c, kind, null_value ? NULL : &iv); break;
    case 3: CALL(fmi2GetBooleanStatus, run->c, kind, null_value ? NULL : &bv); break;
    default: CALL(fmi2GetStringStatus, run->c, kind, null_value ? NULL : &str); break;
    }
}

static void op_debug_logging(Run *run, Reader *r)
{
    fmi2String cats[3];
    size_t n = rd8(r) % 4, i;
    const unsigned npool = sizeof category_pool / sizeof category_pool[0];
    for (i = 0; i < n; i++) {
        unsigned k = rd8(r) % (npool + 1);
        cats[i] = k < npool ? category_pool[k] : NULL;
    }
    CALL(fmi2SetDebugLogging, run->c, (fmi2Boolean)(rd8(r) & 1), n, rd8(r) % 8 == 0 ? NULL : cats);
}

static void op_not_provided(Run *run, Reader *r)
{
    fmi2ValueReference a[2] = {rd_vr(r, 0), rd_vr(r, 0)}, b[2] = {rd_vr(r, 0), rd_vr(r, 0)};
    fmi2Real dv[2] = {rd_double(r), rd_double(r)}, out[2];
    fmi2Integer order[2] = {(fmi2Integer)(rd8(r) % 3), 1};
    size_t n = rd8(r) % 3;
    switch (rd8(r) % 4) {
    case 0: CALL(fmi2GetDirectionalDerivative, run->c, a, n, b, n, dv, out); break;
    case 1: CALL(fmi2SetRealInputDerivatives, run->c, a, n, order, dv); break;
    case 2: CALL(fmi2GetRealOutputDerivatives, run->c, a, n, order, out); break;
    default: CALL(fmi2CancelStep, run->c); break;
    }
}

/* A second instance of the FMU takes a state of the first (states move between instances). */
static void op_other_instance(Run *run, Reader *r, const fmi2CallbackFunctions *cb)
{
    int k = (int)(rd8(r) % N_SLOTS);
    fmi2Component o = fmi2Instantiate("other", fmi2CoSimulation, INSTANTIATION_TOKEN, "", cb, fmi2False, fmi2False);
    CONTRACT(o != NULL, "second fmi2Instantiate failed");
    if (run->slot[k]) CALL2(fmi2SetFMUstate, o, run->slot[k]);
    if (rd8(r) & 1) {
        double v[2];
        fmi2ValueReference vr[2] = {rd_vr(r, 0), rd_vr(r, 0)};
        fmi2Status s = CALL2(fmi2GetReal, o, vr, 2, v);
        if (s == fmi2OK) CONTRACT(isfinite(v[0]) && isfinite(v[1]), "second instance: non-finite value");
    }
    fmi2FreeInstance(o);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    Reader r = {data, size};
    Run run;
    fmi2CallbackFunctions cb = {on_log, host_alloc, host_free, NULL, NULL};
    unsigned ops = 0, variant, i;
    scan_value_references();
    memset(&g_log, 0, sizeof g_log);
    memset(&run, 0, sizeof run);
    variant = rd8(&r);
    if (variant % 32 == 31) { /* instantiation failures: wrong GUID, wrong type, empty name */
        fmi2Component bad = NULL;
        switch (rd8(&r) % 3) {
        case 0: bad = fmi2Instantiate("fuzz", fmi2CoSimulation, "{not-the-guid}", "", &cb, fmi2False, fmi2False); break;
        case 1: bad = fmi2Instantiate("fuzz", fmi2ModelExchange, INSTANTIATION_TOKEN, "", &cb, fmi2False, fmi2False); break;
        default: bad = fmi2Instantiate("", fmi2CoSimulation, INSTANTIATION_TOKEN, "", &cb, fmi2False, fmi2False); break;
        }
        CONTRACT(bad == NULL && g_log.n_error == 1, "a bad fmi2Instantiate returned an instance or logged %d errors",
                 g_log.n_error);
        return 0;
    }
    g_log.silent = variant % 32 == 30;
    run.c = fmi2Instantiate("fuzz", fmi2CoSimulation, INSTANTIATION_TOKEN, "", g_log.silent ? NULL : &cb,
                            fmi2False, (fmi2Boolean)(variant & 1));
    CONTRACT(run.c != NULL, "fmi2Instantiate failed");
    while (r.n && ops++ < MAX_OPS) {
        unsigned op = rd8(&r) % 26;
        switch (op) {
        case 0: {
            double start = rd_double(&r), stop = rd_double(&r);
            fmi2Boolean defined = (fmi2Boolean)(rd8(&r) & 1);
            CALL(fmi2SetupExperiment, run.c, fmi2False, 0.0, start, defined, stop);
            break;
        }
        case 1: CALL(fmi2EnterInitializationMode, run.c); break;
        case 2: CALL(fmi2ExitInitializationMode, run.c); break;
        case 3: /* the usual start */
            CALL(fmi2SetupExperiment, run.c, fmi2False, 0.0, 0.0, fmi2False, 0.0);
            CALL(fmi2EnterInitializationMode, run.c);
            CALL(fmi2ExitInitializationMode, run.c);
            break;
        case 4: CALL(fmi2Terminate, run.c); break;
        case 5: CALL(fmi2Reset, run.c); break;
        case 6: case 7: case 8: case 9: op_set(&run, &r, op - 6); break;
        case 10: case 11: case 12: case 13: op_get(&run, &r, op - 10); break;
        case 14: case 15: case 16: op_do_step(&run, &r); break;
        case 17: {
            int k = (int)(rd8(&r) % N_SLOTS);
            CALL(fmi2GetFMUstate, run.c, &run.slot[k]);
            break;
        }
        case 18: CALL(fmi2SetFMUstate, run.c, run.slot[rd8(&r) % N_SLOTS]); break;
        case 19: free_slot(&run, (int)(rd8(&r) % N_SLOTS)); break;
        case 20: op_serialize(&run, &r); break;
        case 21: op_deserialize(&run, &r); break;
        case 22: op_status(&run, &r); break;
        case 23: op_debug_logging(&run, &r); break;
        case 24: op_not_provided(&run, &r); break;
        default: op_other_instance(&run, &r, &cb); break;
        }
    }
    for (i = 0; i < N_SLOTS; i++) free_slot(&run, (int)i);
    free(run.blob);
    fmi2FreeInstance(run.c);
    return 0;
}
