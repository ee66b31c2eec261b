/* What the C shim's instance registry costs per FMI call: a host without Python
 * dlopens an FMU's shim, creates K instances, and times calls on the last one.
 *  - fmi2GetString with nvr = 0: answered by the shim after looking the instance up
 *    (the registry's whole cost plus a function call), on the last instance created
 *    and on the first (the look-up scans from the newest);
 *  - fmi2GetReal of one value: the same look-up, then pythonfmu and the slave (scale).
 * Run by bench/bench_shim.py.
 *
 * usage: shim_call_cost BINARY.so RESOURCE_URI GUID K CALLS
 * prints "instances=K get_string_ns=... first_instance_ns=... get_real_ns=..."
 */
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include <unistd.h>

typedef struct {
    void (*logger)(void *, const char *, int, const char *, const char *, ...);
    void *(*allocate)(size_t, size_t);
    void (*free)(void *);
    void *step_finished;
    void *env;
} callbacks_t;

static void quiet(void *env, const char *name, int status, const char *category, const char *message, ...)
{
    (void)env, (void)name, (void)status, (void)category, (void)message;
}

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

int main(int argc, char **argv)
{
    if (argc != 6) {
        fprintf(stderr, "usage: %s BINARY RESOURCE_URI GUID K CALLS\n", argv[0]);
        return 2;
    }
    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "dlopen: %s\n", dlerror());
        return 1;
    }
    void *(*instantiate)(const char *, int, const char *, const char *, const callbacks_t *, int, int) =
        (void *(*)(const char *, int, const char *, const char *, const callbacks_t *, int, int))dlsym(lib, "fmi2Instantiate");
    int (*get_string)(void *, const unsigned *, size_t, const char **) =
        (int (*)(void *, const unsigned *, size_t, const char **))dlsym(lib, "fmi2GetString");
    int (*get_real)(void *, const unsigned *, size_t, double *) =
        (int (*)(void *, const unsigned *, size_t, double *))dlsym(lib, "fmi2GetReal");
    if (!instantiate || !get_string || !get_real)
        return 1;
    callbacks_t cb = {quiet, calloc, free, NULL, NULL};
    int k = atoi(argv[4]);
    long calls = atol(argv[5]);
    void *c = NULL, *first = NULL;
    for (int i = 0; i < k; i++) {
        if (!(c = instantiate("bench", 1, argv[3], argv[2], &cb, 0, 0)))
            return 1;
        if (!first)
            first = c;
    }
    unsigned vr = 0;
    double value;
    double t0 = now();
    for (long i = 0; i < calls; i++)
        if (get_string(c, &vr, 0, NULL) != 0)
            return 1;
    double t1 = now();
    for (long i = 0; i < calls; i++)
        if (get_string(first, &vr, 0, NULL) != 0)
            return 1;
    double t1b = now();
    long real_calls = calls / 100 + 1;
    for (long i = 0; i < real_calls; i++)
        if (get_real(c, &vr, 1, &value) != 0)
            return 1;
    double t2 = now();
    printf("instances=%d get_string_ns=%.1f first_instance_ns=%.1f get_real_ns=%.0f\n", k,
           1e9 * (t1 - t0) / calls, 1e9 * (t1b - t1) / calls, 1e9 * (t2 - t1b) / real_calls);
    fflush(stdout);
    _exit(0);   /* skip pythonfmu's exit-time teardown: the figures are printed */
}
