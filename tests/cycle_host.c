/* A host without Python that creates and frees one FMU's instances again and again
 * (an optimiser's or a batch tool's loop), for bench/bench_memory.py and
 * tests/test_shim_memory.py.
 *
 * usage: cycle_host BINARY RESOURCE_URI GUID WARMUP CYCLES
 * Each cycle: fmi2Instantiate, fmi2SetupExperiment, fmi2EnterInitializationMode,
 * fmi2ExitInitializationMode, one fmi2DoStep of 1 ms, fmi2Terminate, fmi2FreeInstance.
 * Prints "rss_kb_after_warmup=<kB> rss_kb_after=<kB> malloc_kb_after_warmup=<kB>
 * malloc_kb_after=<kB> cycles=<n>" (malloc: glibc's bytes in use, -1 elsewhere); exit
 * status 1 on a failed call.
 */
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#ifdef __GLIBC__
#include <malloc.h>
#endif
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef void (*logger_t)(void *, const char *, int, const char *, const char *, ...);
typedef struct {
    logger_t logger;
    void *(*allocate)(size_t, size_t);
    void (*free)(void *);
    void *step_finished;
    void *env;
} callbacks_t;

static void logger(void *env, const char *name, int status, const char *category, const char *message, ...)
{
    (void)env, (void)category;
    if (status >= 3)        /* errors only: the message is printed as text, not as a format */
        fprintf(stderr, "[%s %d] %s\n", name, status, message);
}

static long rss_kb(void)
{
    char line[256];
    long kb = -1;
    FILE *f = fopen("/proc/self/status", "r");
    if (!f)
        return -1;
    while (fgets(line, sizeof line, f))
        if (strncmp(line, "VmRSS:", 6) == 0)
            kb = strtol(line + 6, NULL, 10);
    fclose(f);
    return kb;
}

/* bytes malloc hands out now (glibc), -1 elsewhere: with PYTHONMALLOC=malloc, what
 * Python and pythonfmu's C++ hold, without the fragmentation RSS also counts */
static long malloc_kb(void)
{
#if defined(__GLIBC__) && (__GLIBC__ > 2 || __GLIBC_MINOR__ >= 33)
    return (long)(mallinfo2().uordblks / 1024);
#else
    return -1;
#endif
}

static void *lib;

static void *sym(const char *name)
{
    void *f = dlsym(lib, name);
    if (!f) {
        fprintf(stderr, "cycle_host: %s missing\n", name);
        exit(1);
    }
    return f;
}

int main(int argc, char **argv)
{
    if (argc != 6) {
        fprintf(stderr, "usage: %s BINARY RESOURCE_URI GUID WARMUP CYCLES\n", argv[0]);
        return 2;
    }
    lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "cycle_host: dlopen: %s\n", dlerror());
        return 1;
    }
    void *(*instantiate)(const char *, int, const char *, const char *, const callbacks_t *, int, int) =
        sym("fmi2Instantiate");
    int (*setup)(void *, int, double, double, int, double) = sym("fmi2SetupExperiment");
    int (*enter)(void *) = sym("fmi2EnterInitializationMode");
    int (*exit_init)(void *) = sym("fmi2ExitInitializationMode");
    int (*do_step)(void *, double, double, int) = sym("fmi2DoStep");
    int (*terminate)(void *) = sym("fmi2Terminate");
    void (*free_instance)(void *) = sym("fmi2FreeInstance");
    callbacks_t cb = {logger, calloc, free, NULL, NULL};
    long warmup = strtol(argv[4], NULL, 10), cycles = strtol(argv[5], NULL, 10), before = 0, in_use = 0;
    for (long k = 0; k < warmup + cycles; k++) {
        if (k == warmup)
            before = rss_kb(), in_use = malloc_kb();
        void *c = instantiate("cycle", 1, argv[3], argv[2], &cb, 0, 0);
        if (!c) {
            fprintf(stderr, "cycle_host: fmi2Instantiate returned NULL in cycle %ld\n", k);
            return 1;
        }
        if (setup(c, 0, 0.0, 0.0, 0, 0.0) || enter(c) || exit_init(c) || do_step(c, 0.0, 1e-3, 1) ||
            terminate(c)) {
            fprintf(stderr, "cycle_host: a call failed in cycle %ld\n", k);
            return 1;
        }
        free_instance(c);
    }
    printf("rss_kb_after_warmup=%ld rss_kb_after=%ld malloc_kb_after_warmup=%ld malloc_kb_after=%ld cycles=%ld\n",
           before, rss_kb(), in_use, malloc_kb(), cycles);
    return 0;
}
