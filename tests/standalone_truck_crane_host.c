/* A C host without Python for the standalone TruckCrane FMU (tests/test_standalone_truck_crane_hosts.py).
 *
 *     standalone_truck_crane_host run LIB GUID STEPS H VR=VALUE... -- OUT_VR...
 *     standalone_truck_crane_host states LIB GUID VR=VALUE... -- OUT_VR...
 *
 * Both print first what /proc/self/maps holds while the FMU is loaded ("libpython: no",
 * "fmu mapped: yes"; "n/a" on Windows), then the log lines ("log <status> <message>").
 * run: Real values set in initialization mode, STEPS steps of H, one line per step:
 *   the time and every OUT_VR ("%.17g").
 * states: initialized with the values, 30 steps of 10 ms, an FMU state taken and
 *   serialized, 30 steps recorded; then that continuation again from the state, from its
 *   serialized bytes, and from them in an instance reset and initialized with start
 *   values; each must be bit for bit the recorded one ("states identical K of 3"). Every
 *   state freed, the instance terminated and freed (run under valgrind).
 * Exit status 0 unless a call failed or a continuation differed.
 */
#ifdef _WIN32
#define __USE_MINGW_ANSI_STDIO 1
#include <windows.h>
#else
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#endif
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#define MAX_OUT 128
#define MAX_SET 32
#define STEPS 30

typedef struct {
    fmi2InstantiateTYPE *instantiate;
    fmi2FreeInstanceTYPE *free_instance;
    fmi2SetupExperimentTYPE *setup;
    fmi2EnterInitializationModeTYPE *enter;
    fmi2ExitInitializationModeTYPE *exit_init;
    fmi2ResetTYPE *reset;
    fmi2TerminateTYPE *terminate;
    fmi2SetRealTYPE *set_real;
    fmi2GetRealTYPE *get_real;
    fmi2DoStepTYPE *do_step;
    fmi2GetFMUstateTYPE *get_state;
    fmi2SetFMUstateTYPE *set_state;
    fmi2FreeFMUstateTYPE *free_state;
    fmi2SerializedFMUstateSizeTYPE *state_size;
    fmi2SerializeFMUstateTYPE *serialize;
    fmi2DeSerializeFMUstateTYPE *deserialize;
} Api;

typedef struct {
    fmi2ValueReference set_vr[MAX_SET], out[MAX_OUT];
    fmi2Real set_value[MAX_SET];
    size_t n_set, n_out;
} Args;

static void *symbol(void *lib, const char *name)
{
#ifdef _WIN32
    void *f = (void *)GetProcAddress((HMODULE)lib, name);
#else
    void *f = dlsym(lib, name);
#endif
    if (!f) {
        fprintf(stderr, "missing %s\n", name);
        exit(3);
    }
    return f;
}

static void *load(const char *path, Api *api)
{
#ifdef _WIN32
    void *lib = (void *)LoadLibraryA(path);
#else
    void *lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
#endif
    if (!lib) {
        fprintf(stderr, "cannot load %s\n", path);
        exit(3);
    }
    api->instantiate = (fmi2InstantiateTYPE *)symbol(lib, "fmi2Instantiate");
    api->free_instance = (fmi2FreeInstanceTYPE *)symbol(lib, "fmi2FreeInstance");
    api->setup = (fmi2SetupExperimentTYPE *)symbol(lib, "fmi2SetupExperiment");
    api->enter = (fmi2EnterInitializationModeTYPE *)symbol(lib, "fmi2EnterInitializationMode");
    api->exit_init = (fmi2ExitInitializationModeTYPE *)symbol(lib, "fmi2ExitInitializationMode");
    api->reset = (fmi2ResetTYPE *)symbol(lib, "fmi2Reset");
    api->terminate = (fmi2TerminateTYPE *)symbol(lib, "fmi2Terminate");
    api->set_real = (fmi2SetRealTYPE *)symbol(lib, "fmi2SetReal");
    api->get_real = (fmi2GetRealTYPE *)symbol(lib, "fmi2GetReal");
    api->do_step = (fmi2DoStepTYPE *)symbol(lib, "fmi2DoStep");
    api->get_state = (fmi2GetFMUstateTYPE *)symbol(lib, "fmi2GetFMUstate");
    api->set_state = (fmi2SetFMUstateTYPE *)symbol(lib, "fmi2SetFMUstate");
    api->free_state = (fmi2FreeFMUstateTYPE *)symbol(lib, "fmi2FreeFMUstate");
    api->state_size = (fmi2SerializedFMUstateSizeTYPE *)symbol(lib, "fmi2SerializedFMUstateSize");
    api->serialize = (fmi2SerializeFMUstateTYPE *)symbol(lib, "fmi2SerializeFMUstate");
    api->deserialize = (fmi2DeSerializeFMUstateTYPE *)symbol(lib, "fmi2DeSerializeFMUstate");
    return lib;
}

/* A logger that never uses the message as a format (the standalone layer escapes '%'
 * anyway; see tests/standalone_hostile_host.c for the one that does). */
static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...)
{
    (void)env, (void)name, (void)category;
    printf("log %d %s\n", (int)status, message);
}

/* What the process has mapped: libpython, and the FMU's binary (by its file name). */
static void print_maps(const char *lib_path)
{
#ifdef _WIN32
    (void)lib_path;
    printf("libpython: n/a\nfmu mapped: n/a\n");
#else
    char line[4096];
    const char *base = strrchr(lib_path, '/') ? strrchr(lib_path, '/') + 1 : lib_path;
    int python = 0, fmu = 0;
    FILE *maps = fopen("/proc/self/maps", "r");
    if (!maps) {
        printf("libpython: n/a\nfmu mapped: n/a\n");
        return;
    }
    while (fgets(line, sizeof line, maps)) {
        python |= strstr(line, "libpython") != NULL;
        fmu |= strstr(line, base) != NULL;
    }
    fclose(maps);
    printf("libpython: %s\nfmu mapped: %s\n", python ? "yes" : "no", fmu ? "yes" : "no");
#endif
}

/* VR=VALUE... -- OUT_VR... from argv[i]. */
static int parse(int argc, char **argv, int i, Args *a)
{
    memset(a, 0, sizeof *a);
    for (; i < argc && strcmp(argv[i], "--") != 0; i++) {
        const char *eq = strchr(argv[i], '=');
        if (!eq || a->n_set == MAX_SET)
            return 0;
        a->set_vr[a->n_set] = (fmi2ValueReference)strtoul(argv[i], NULL, 10);
        a->set_value[a->n_set++] = strtod(eq + 1, NULL);
    }
    for (i++; i < argc && a->n_out < MAX_OUT; i++)
        a->out[a->n_out++] = (fmi2ValueReference)strtoul(argv[i], NULL, 10);
    return a->n_out > 0;
}

static int start(const Api *api, fmi2Component c, const Args *a)
{
    int bad = api->setup(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) != fmi2OK || api->enter(c) != fmi2OK;
    if (a)
        for (size_t k = 0; k < a->n_set; k++)
            bad |= api->set_real(c, &a->set_vr[k], 1, &a->set_value[k]) != fmi2OK;
    return bad | (api->exit_init(c) != fmi2OK);
}

static int run(const Api *api, fmi2Component c, const Args *a, int steps, double h)
{
    double t = 0.0, values[MAX_OUT];
    int bad = start(api, c, a);
    for (int k = 0; k < steps && !bad; k++) {
        bad |= api->do_step(c, t, h, fmi2True) != fmi2OK;
        t += h;
        bad |= api->get_real(c, a->out, a->n_out, values) != fmi2OK;
        printf("%.17g", t);
        for (size_t j = 0; j < a->n_out; j++)
            printf(" %.17g", values[j]);
        printf("\n");
    }
    return bad;
}

/* STEPS steps of 10 ms from t0, every output of each into rows. */
static int record(const Api *api, fmi2Component c, const Args *a, double t0, double *rows)
{
    int bad = 0;
    for (int k = 0; k < STEPS; k++) {
        bad |= api->do_step(c, t0 + 0.01 * k, 0.01, fmi2False) != fmi2OK;
        bad |= api->get_real(c, a->out, a->n_out, rows + (size_t)k * a->n_out) != fmi2OK;
    }
    return bad;
}

static int states(const Api *api, fmi2Component c, const Args *a)
{
    size_t n = (size_t)STEPS * a->n_out, size = 0;
    double *reference = calloc(n, sizeof *reference), *again = calloc(n, sizeof *again);
    fmi2FMUstate taken = NULL, parsed = NULL;
    char *bytes = NULL;
    int bad = !reference || !again || start(api, c, a), identical = 0;
    if (!bad) {
        bad |= record(api, c, a, 0.0, again);
        bad |= api->get_state(c, &taken) != fmi2OK || api->state_size(c, taken, &size) != fmi2OK;
        bytes = malloc(size ? size : 1);
        bad |= !bytes || api->serialize(c, taken, bytes, size) != fmi2OK;
        bad |= bad || record(api, c, a, 0.3, reference);
    }
    if (!bad) {     /* from the state itself */
        bad |= api->set_state(c, taken) != fmi2OK || record(api, c, a, 0.3, again);
        identical += !bad && memcmp(reference, again, n * sizeof *again) == 0;
    }
    if (!bad) {     /* from its bytes */
        bad |= api->deserialize(c, bytes, size, &parsed) != fmi2OK || api->set_state(c, parsed) != fmi2OK;
        bad |= bad || record(api, c, a, 0.3, again);
        identical += !bad && memcmp(reference, again, n * sizeof *again) == 0;
    }
    if (!bad) {     /* from its bytes, in an instance started with the defaults */
        bad |= api->reset(c) != fmi2OK || start(api, c, NULL) || record(api, c, a, 0.0, again);
        bad |= bad || api->set_state(c, parsed) != fmi2OK || record(api, c, a, 0.3, again);
        identical += !bad && memcmp(reference, again, n * sizeof *again) == 0;
        bad |= api->get_state(c, &taken) != fmi2OK;     /* overwrite in place */
    }
    printf("states identical %d of 3\n", identical);
    api->free_state(c, &taken);
    api->free_state(c, &parsed);
    bad |= api->terminate(c) != fmi2OK;
    free(bytes);
    free(reference);
    free(again);
    return bad || identical != 3;
}

int main(int argc, char **argv)
{
    Api api;
    Args args;
    int is_run = argc > 1 && strcmp(argv[1], "run") == 0, first = is_run ? 6 : 4;
    if (argc < first + 2 || !(is_run || strcmp(argv[1], "states") == 0) || !parse(argc, argv, first, &args)) {
        fprintf(stderr, "usage: %s run LIB GUID STEPS H VR=VALUE... -- OUT_VR...\n"
                        "       %s states LIB GUID VR=VALUE... -- OUT_VR...\n", argv[0], argv[0]);
        return 2;
    }
    void *lib = load(argv[2], &api);
    (void)lib;
    fmi2CallbackFunctions cb = {logger, NULL, NULL, NULL, NULL};
    setvbuf(stdout, NULL, _IOLBF, 0);
    print_maps(argv[2]);
    fmi2Component c = api.instantiate("c_host", fmi2CoSimulation, argv[3], "file:///nowhere", &cb, fmi2False,
                                      fmi2False);
    if (!c)
        return 4;
    int bad = is_run ? run(&api, c, &args, atoi(argv[4]), strtod(argv[5], NULL)) : states(&api, c, &args);
    if (is_run)
        api.terminate(c);
    api.free_instance(c);
    return bad ? 5 : 0;
}
