/* A C host for bench/bench_standalone.py: loads a standalone FMU's binary, and for each
 * of R repetitions instantiates, initializes, runs N steps of h with all outputs read
 * (OUT_VRS, comma-separated) after every step (the default lift's hoist command as its one input), and frees.
 * Prints per repetition: instantiate+initialize [s], stepping [s]. Any status other
 * than fmi2OK ends it with exit status 1 and the call that failed. */
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "fmi2Functions.h"

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...)
{
    (void)env; (void)category;
    if (status != fmi2OK)
        fprintf(stderr, "[%s] %d %s\n", name, (int)status, message);
}

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

#define LOAD(name) fmi2##name##TYPE *name = (fmi2##name##TYPE *)dlsym(lib, "fmi2" #name); \
    if (!name) { fprintf(stderr, "missing fmi2" #name "\n"); return 1; }
#define CHECK(call) if ((call) != fmi2OK) { fprintf(stderr, "failed: %s\n", #call); return 1; }

int main(int argc, char **argv)
{
    if (argc != 9) {
        fprintf(stderr, "usage: %s LIB GUID RESOURCE_URI N H REPEAT HOIST_VR OUT_VRS\n", argv[0]);
        return 2;
    }
    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) { fprintf(stderr, "%s\n", dlerror()); return 1; }
    const int n = atoi(argv[4]), repeat = atoi(argv[6]);
    int n_out = 1;
    for (const char *p = argv[8]; *p; p++)
        n_out += *p == ',';
    const double h = atof(argv[5]);
    const fmi2ValueReference hoist = (fmi2ValueReference)atoi(argv[7]);
    LOAD(Instantiate) LOAD(SetupExperiment) LOAD(EnterInitializationMode) LOAD(ExitInitializationMode)
    LOAD(DoStep) LOAD(GetReal) LOAD(SetReal) LOAD(FreeInstance) LOAD(Terminate)
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2ValueReference *out = malloc(sizeof *out * (size_t)n_out);
    double *values = malloc(sizeof *values * (size_t)n_out);
    {                                              /* the Real outputs' value references */
        char *p = argv[8];
        for (int i = 0; i < n_out; i++)
            out[i] = (fmi2ValueReference)strtoul(p, &p, 10), p += *p == ',';
    }
    for (int r = 0; r < repeat; r++) {
        double t0 = now();
        fmi2Component c = Instantiate("crane", fmi2CoSimulation, argv[2], argv[3], &cb, fmi2False, fmi2False);
        if (!c) { fprintf(stderr, "instantiate failed\n"); return 1; }
        CHECK(SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2True, n * h))
        CHECK(EnterInitializationMode(c))
        CHECK(ExitInitializationMode(c))
        double t1 = now();
        for (int k = 0; k < n; k++) {
            const double t = k * h, cmd = t >= 0.5 && t < 4.0 ? 0.25 : 0.0;
            CHECK(SetReal(c, &hoist, 1, &cmd))
            CHECK(DoStep(c, t, h, fmi2True))
            CHECK(GetReal(c, out, (size_t)n_out, values))
        }
        double t2 = now();
        CHECK(Terminate(c))
        FreeInstance(c);
        printf("%.6f %.6f\n", t1 - t0, t2 - t1);
    }
    free(out);
    free(values);
    return 0;
}
