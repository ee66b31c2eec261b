/* A hostile FMI 2.0 host in C for the standalone FMUs (run under ASan/UBSan by
 * tests/test_standalone_hostile.py):
 *
 *     standalone_hostile_host LIB_A GUID_A LIB_B GUID_B
 *
 * - NULL pointers and bad arguments to every entry point of FMU A ("null <case> <status>");
 * - a logger that uses the message as its printf format, with an instance name full of
 *   conversions and bytes that are not UTF-8 ("log ..." lines);
 * - serialized states mutated at random: parsed, never trusted ("fuzz accepted K of N");
 * - threads: instances of both FMUs at once on several threads, each run compared with
 *   the same run done alone first ("threads <n> identical <k>").
 * Exit status 0 unless a check of its own failed.
 */
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

typedef struct {
    const char *guid;
#define FIELD(f) f##TYPE *f;
    FIELD(fmi2Instantiate) FIELD(fmi2FreeInstance) FIELD(fmi2SetupExperiment) FIELD(fmi2EnterInitializationMode)
    FIELD(fmi2ExitInitializationMode) FIELD(fmi2Terminate) FIELD(fmi2Reset) FIELD(fmi2GetReal) FIELD(fmi2GetInteger)
    FIELD(fmi2GetBoolean) FIELD(fmi2GetString) FIELD(fmi2SetReal) FIELD(fmi2SetInteger) FIELD(fmi2SetBoolean)
    FIELD(fmi2SetString) FIELD(fmi2DoStep) FIELD(fmi2GetFMUstate) FIELD(fmi2SetFMUstate) FIELD(fmi2FreeFMUstate)
    FIELD(fmi2SerializedFMUstateSize) FIELD(fmi2SerializeFMUstate) FIELD(fmi2DeSerializeFMUstate)
    FIELD(fmi2SetDebugLogging) FIELD(fmi2GetStatus) FIELD(fmi2GetRealStatus) FIELD(fmi2GetIntegerStatus)
    FIELD(fmi2GetBooleanStatus) FIELD(fmi2GetStringStatus) FIELD(fmi2CancelStep)
    FIELD(fmi2GetDirectionalDerivative) FIELD(fmi2SetRealInputDerivatives) FIELD(fmi2GetRealOutputDerivatives)
#undef FIELD
} Fmu;

static int failures;

static void load(Fmu *f, const char *path, const char *guid)
{
    void *lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "cannot load %s: %s\n", path, dlerror());
        exit(3);
    }
    f->guid = guid;
#define RESOLVE(name)                                                      \
    if (!(f->name = (name##TYPE *)dlsym(lib, #name))) {                    \
        fprintf(stderr, "missing %s\n", #name);                           \
        exit(3);                                                           \
    }
    RESOLVE(fmi2Instantiate) RESOLVE(fmi2FreeInstance) RESOLVE(fmi2SetupExperiment)
    RESOLVE(fmi2EnterInitializationMode) RESOLVE(fmi2ExitInitializationMode) RESOLVE(fmi2Terminate)
    RESOLVE(fmi2Reset) RESOLVE(fmi2GetReal) RESOLVE(fmi2GetInteger) RESOLVE(fmi2GetBoolean) RESOLVE(fmi2GetString)
    RESOLVE(fmi2SetReal) RESOLVE(fmi2SetInteger) RESOLVE(fmi2SetBoolean) RESOLVE(fmi2SetString) RESOLVE(fmi2DoStep)
    RESOLVE(fmi2GetFMUstate) RESOLVE(fmi2SetFMUstate) RESOLVE(fmi2FreeFMUstate) RESOLVE(fmi2SerializedFMUstateSize)
    RESOLVE(fmi2SerializeFMUstate) RESOLVE(fmi2DeSerializeFMUstate) RESOLVE(fmi2SetDebugLogging)
    RESOLVE(fmi2GetStatus) RESOLVE(fmi2GetRealStatus) RESOLVE(fmi2GetIntegerStatus) RESOLVE(fmi2GetBooleanStatus)
    RESOLVE(fmi2GetStringStatus) RESOLVE(fmi2CancelStep) RESOLVE(fmi2GetDirectionalDerivative)
    RESOLVE(fmi2SetRealInputDerivatives) RESOLVE(fmi2GetRealOutputDerivatives)
#undef RESOLVE
}

/* The logger of many hosts: the message is the printf format, the rest its arguments. */
static void printf_logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                          fmi2String message, ...)
{
    va_list ap;
    (void)env, (void)name;
    if (env)                        /* the threads: quiet */
        return;
    printf("log %d %s: ", (int)status, category);
    va_start(ap, message);
    vprintf(message, ap);
    va_end(ap);
    printf("\n");
}

static const fmi2CallbackFunctions CALLBACKS = {printf_logger, NULL, NULL, NULL, NULL};
static const fmi2CallbackFunctions QUIET = {printf_logger, NULL, NULL, NULL, (void *)1};

static void expect(const char *what, fmi2Status got, fmi2Status wanted)
{
    printf("null %s %d\n", what, (int)got);
    if (got != wanted)
        failures++;
}

static fmi2Component started(const Fmu *f, const char *name, const fmi2CallbackFunctions *cb)
{
    fmi2Component c = f->fmi2Instantiate(name, fmi2CoSimulation, f->guid, "file:///nowhere", cb, fmi2False, fmi2True);
    if (!c || f->fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) != fmi2OK ||
        f->fmi2EnterInitializationMode(c) != fmi2OK || f->fmi2ExitInitializationMode(c) != fmi2OK) {
        fprintf(stderr, "cannot start %s\n", name);
        exit(4);
    }
    return c;
}

static void null_cases(const Fmu *f)
{
    fmi2ValueReference vr = 0;
    fmi2Real x = 0.0;
    fmi2Integer i = 0;
    fmi2Boolean b = 0;
    fmi2String s = NULL;
    fmi2Status st;
    fmi2FMUstate state = NULL;
    size_t size = 0;
    const char *cats[] = {"logAll", NULL};
    const char *unknown_cat[] = {"noSuchCategory%s%n"};

    printf("null instantiate_no_callbacks %s\n",
           f->fmi2Instantiate("x", fmi2CoSimulation, f->guid, "file:///", NULL, 0, 1) ? "instance" : "NULL");
    printf("null instantiate_no_name %s\n",
           f->fmi2Instantiate(NULL, fmi2CoSimulation, f->guid, "file:///", &CALLBACKS, 0, 1) ? "instance" : "NULL");
    printf("null instantiate_no_guid %s\n",
           f->fmi2Instantiate("x", fmi2CoSimulation, NULL, "file:///", &CALLBACKS, 0, 1) ? "instance" : "NULL");
    printf("null instantiate_wrong_guid %s\n",
           f->fmi2Instantiate("x", fmi2CoSimulation, "{%s%n}", "file:///", &CALLBACKS, 0, 1) ? "instance" : "NULL");
    printf("null instantiate_model_exchange %s\n",
           f->fmi2Instantiate("x", fmi2ModelExchange, f->guid, "file:///", &CALLBACKS, 0, 1) ? "instance" : "NULL");
    fmi2CallbackFunctions no_logger = {NULL, NULL, NULL, NULL, NULL};
    fmi2Component quiet = f->fmi2Instantiate("quiet", fmi2CoSimulation, f->guid, "file:///", &no_logger, 0, 1);
    printf("null instantiate_no_logger %s\n", quiet ? "instance" : "NULL");
    if (quiet) {                    /* errors with nobody to tell: answered, not crashed */
        expect("no_logger_step", f->fmi2DoStep(quiet, 0.0, 0.1, 1), fmi2Error);
        f->fmi2FreeInstance(quiet);
    }

    /* no instance */
    expect("setup", f->fmi2SetupExperiment(NULL, 0, 0, 0, 0, 0), fmi2Error);
    expect("enter", f->fmi2EnterInitializationMode(NULL), fmi2Error);
    expect("exit", f->fmi2ExitInitializationMode(NULL), fmi2Error);
    expect("terminate", f->fmi2Terminate(NULL), fmi2Error);
    expect("reset", f->fmi2Reset(NULL), fmi2Error);
    expect("get_real", f->fmi2GetReal(NULL, &vr, 1, &x), fmi2Error);
    expect("set_real", f->fmi2SetReal(NULL, &vr, 1, &x), fmi2Error);
    expect("do_step", f->fmi2DoStep(NULL, 0.0, 0.1, 1), fmi2Error);
    expect("get_state", f->fmi2GetFMUstate(NULL, &state), fmi2Error);
    expect("real_status", f->fmi2GetRealStatus(NULL, fmi2LastSuccessfulTime, &x), fmi2Error);
    f->fmi2FreeInstance(NULL);

    fmi2Component c = started(f, "null%s%n", &CALLBACKS);
    /* NULL arrays with nvr > 0; nvr == 0 with NULL arrays is fine */
    expect("get_real_vr", f->fmi2GetReal(c, NULL, 1, &x), fmi2Error);
    expect("get_real_value", f->fmi2GetReal(c, &vr, 1, NULL), fmi2Error);
    expect("get_real_empty", f->fmi2GetReal(c, NULL, 0, NULL), fmi2OK);
    expect("get_integer_vr", f->fmi2GetInteger(c, NULL, 1, &i), fmi2Error);
    expect("get_boolean_value", f->fmi2GetBoolean(c, &vr, 1, NULL), fmi2Error);
    expect("get_string_vr", f->fmi2GetString(c, NULL, 1, &s), fmi2Error);
    expect("set_real_value", f->fmi2SetReal(c, &vr, 1, NULL), fmi2Error);
    expect("set_integer_vr", f->fmi2SetInteger(c, NULL, 2, &i), fmi2Error);
    expect("set_boolean_value", f->fmi2SetBoolean(c, &vr, 1, NULL), fmi2Error);
    expect("set_string_vr", f->fmi2SetString(c, NULL, 1, &s), fmi2Error);
    vr = 0xffffffffu;
    expect("get_real_unknown_vr", f->fmi2GetReal(c, &vr, 1, &x), fmi2Error);
    expect("set_boolean_unknown_vr", f->fmi2SetBoolean(c, &vr, 1, &b), fmi2Error);
    vr = 0;
    expect("debug_logging_null", f->fmi2SetDebugLogging(c, 1, 1, NULL), fmi2Error);
    expect("debug_logging_null_category", f->fmi2SetDebugLogging(c, 1, 2, cats), fmi2Error);
    expect("debug_logging_unknown", f->fmi2SetDebugLogging(c, 1, 1, unknown_cat), fmi2Error);
    expect("status_null", f->fmi2GetStatus(c, fmi2DoStepStatus, NULL), fmi2Error);
    expect("real_status_null", f->fmi2GetRealStatus(c, fmi2LastSuccessfulTime, NULL), fmi2Error);
    expect("integer_status_null", f->fmi2GetIntegerStatus(c, fmi2LastSuccessfulTime, NULL), fmi2Error);
    expect("boolean_status_null", f->fmi2GetBooleanStatus(c, fmi2Terminated, NULL), fmi2Error);
    expect("string_status_null", f->fmi2GetStringStatus(c, fmi2PendingStatus, NULL), fmi2Error);
    expect("get_state_null", f->fmi2GetFMUstate(c, NULL), fmi2Error);
    expect("set_state_null", f->fmi2SetFMUstate(c, NULL), fmi2Error);
    expect("free_state_null", f->fmi2FreeFMUstate(c, NULL), fmi2Error);
    expect("free_state_of_null", f->fmi2FreeFMUstate(c, &state), fmi2OK);
    expect("state_size_null", f->fmi2SerializedFMUstateSize(c, NULL, &size), fmi2Error);
    expect("deserialize_null_bytes", f->fmi2DeSerializeFMUstate(c, NULL, 10, &state), fmi2Error);
    expect("deserialize_null_state", f->fmi2DeSerializeFMUstate(c, "x", 1, NULL), fmi2Error);
    fmi2FMUstate foreign = (fmi2FMUstate)&x;  /* not a state of this instance */
    expect("set_state_foreign", f->fmi2SetFMUstate(c, foreign), fmi2Error);
    expect("free_state_foreign", f->fmi2FreeFMUstate(c, &foreign), fmi2Error);
    expect("state_size_foreign", f->fmi2SerializedFMUstateSize(c, foreign, &size), fmi2Error);
    st = f->fmi2GetFMUstate(c, &state);
    expect("get_state", st, fmi2OK);
    expect("state_size_out_null", f->fmi2SerializedFMUstateSize(c, state, NULL), fmi2Error);
    expect("serialize_null_bytes", f->fmi2SerializeFMUstate(c, state, NULL, 100), fmi2Error);
    expect("cancel_step", f->fmi2CancelStep(c), fmi2Error);
    expect("directional_derivative", f->fmi2GetDirectionalDerivative(c, NULL, 0, NULL, 0, NULL, NULL), fmi2Error);
    expect("input_derivatives", f->fmi2SetRealInputDerivatives(c, NULL, 0, NULL, NULL), fmi2Error);
    expect("output_derivatives", f->fmi2GetRealOutputDerivatives(c, NULL, 0, NULL, NULL), fmi2Error);
    /* the instance still works */
    expect("step_after_all", f->fmi2DoStep(c, 0.0, 0.01, 1), fmi2OK);
    expect("free_state", f->fmi2FreeFMUstate(c, &state), fmi2OK);
    f->fmi2FreeInstance(c);
}

/* An instance name and a message that are printf formats to a naive logger. */
static void printf_logger_cases(const Fmu *f)
{
    fmi2Component c = f->fmi2Instantiate("evil %s%n%x%%\xff\x01\xc3\xa9", fmi2CoSimulation, f->guid, "file:///%s%n",
                                          &CALLBACKS, fmi2False, fmi2True);
    if (!c) {
        failures++;
        return;
    }
    f->fmi2DoStep(c, 0.0, 0.01, 1);  /* before initialization: an error naming the instance */
    f->fmi2FreeInstance(c);
}

static unsigned next_random(unsigned *s)
{
    *s = *s * 1103515245u + 12345u;
    return *s >> 8;
}

static void fuzz_states(const Fmu *f, size_t rounds)
{
    fmi2Component c = started(f, "fuzz", &QUIET);
    fmi2FMUstate state = NULL, parsed;
    size_t size = 0;
    f->fmi2DoStep(c, 0.0, 0.01, 1);
    f->fmi2GetFMUstate(c, &state);
    f->fmi2SerializedFMUstateSize(c, state, &size);
    char *good = malloc(size), *bad = malloc(size + 64);
    f->fmi2SerializeFMUstate(c, state, good, size);
    unsigned seed = 12345u;
    size_t accepted = 0;
    for (size_t r = 0; r < rounds; r++) {
        size_t n = size;
        memcpy(bad, good, size);
        switch (next_random(&seed) % 4) {
        case 0: bad[next_random(&seed) % size] ^= (char)(1u << (next_random(&seed) % 8)); break;
        case 1: n = next_random(&seed) % size; break;
        case 2: n = size + 1 + next_random(&seed) % 63; memset(bad + size, (int)(next_random(&seed) & 0xff), n - size); break;
        default:
            for (int k = 0; k < 8; k++)
                bad[next_random(&seed) % size] = (char)next_random(&seed);
        }
        parsed = NULL;
        if (f->fmi2DeSerializeFMUstate(c, bad, n, &parsed) <= fmi2Warning) {
            if (f->fmi2SetFMUstate(c, parsed) <= fmi2Warning)
                accepted++;
            f->fmi2FreeFMUstate(c, &parsed);
        }
    }
    printf("fuzz accepted %lu of %lu\n", (unsigned long)accepted, (unsigned long)rounds);
    /* the good one still restores */
    parsed = NULL;
    if (f->fmi2DeSerializeFMUstate(c, good, size, &parsed) != fmi2OK || f->fmi2SetFMUstate(c, parsed) != fmi2OK)
        failures++;
    f->fmi2FreeFMUstate(c, &parsed);
    f->fmi2FreeFMUstate(c, &state);
    free(good);
    free(bad);
    f->fmi2FreeInstance(c);
}

/* One run: 400 steps with a state round trip in the middle; a checksum of all outputs. */
typedef struct {
    const Fmu *f;
    int index;
    double checksum;
} Run;

static void *run(void *arg)
{
    Run *r = arg;
    const Fmu *f = r->f;
    char name[32];
    snprintf(name, sizeof name, "thread%d", r->index);
    fmi2Component c = started(f, name, &QUIET);
    fmi2ValueReference vrs[8] = {0, 1, 2, 3, 4, 5, 6, 7};
    fmi2Real in[3], out[8];
    fmi2FMUstate state = NULL;
    double t = 0.0, sum = 0.0;
    for (int k = 0; k < 400; k++) {
        in[0] = 2.9 + 0.001 * (k % 50), in[1] = 0.01 * ((k % 40) - 20), in[2] = 0.002 * (k % 500) - 0.3;
        f->fmi2SetReal(c, vrs, 2, in);      /* the first two inputs of either FMU */
        if (k == 200) {
            size_t size = 0;
            f->fmi2GetFMUstate(c, &state);
            f->fmi2SerializedFMUstateSize(c, state, &size);
            char *bytes = malloc(size);
            f->fmi2SerializeFMUstate(c, state, bytes, size);
            f->fmi2FreeFMUstate(c, &state);
            f->fmi2DeSerializeFMUstate(c, bytes, size, &state);
            f->fmi2SetFMUstate(c, state);
            f->fmi2FreeFMUstate(c, &state);
            free(bytes);
        }
        if (f->fmi2DoStep(c, t, 0.005, 1) != fmi2OK)
            sum += 1e300;
        t += 0.005;
        f->fmi2GetReal(c, vrs, 8, out);
        for (int j = 0; j < 8; j++)
            sum += out[j] * (j + 1);
    }
    f->fmi2Terminate(c);
    f->fmi2FreeInstance(c);
    r->checksum = sum;
    return NULL;
}

static void thread_cases(const Fmu *a, const Fmu *b, int n_threads)
{
    Run alone[2] = {{a, 0, 0}, {b, 1, 0}};
    run(&alone[0]);
    run(&alone[1]);
    pthread_t threads[16];
    Run runs[16];
    int identical = 0;
    for (int rep = 0; rep < 3; rep++) {
        for (int i = 0; i < n_threads; i++) {
            runs[i] = (Run){i % 2 ? b : a, i, 0};
            pthread_create(&threads[i], NULL, run, &runs[i]);
        }
        for (int i = 0; i < n_threads; i++) {
            pthread_join(threads[i], NULL);
            identical += runs[i].checksum == alone[i % 2].checksum;
        }
    }
    printf("threads %d identical %d\n", 3 * n_threads, identical);
}

int main(int argc, char **argv)
{
    Fmu a, b;
    if (argc != 5) {
        fprintf(stderr, "usage: %s LIB_A GUID_A LIB_B GUID_B\n", argv[0]);
        return 2;
    }
    load(&a, argv[1], argv[2]);
    load(&b, argv[3], argv[4]);
    setvbuf(stdout, NULL, _IOLBF, 0);
    null_cases(&a);
    printf_logger_cases(&a);
    fuzz_states(&a, 3000);
    fuzz_states(&b, 3000);
    thread_cases(&a, &b, 8);
    printf("failures %d\n", failures);
    return failures ? 1 : 0;
}
