/* A host without Python, as Simulink, Dymola or OMSimulator load an FMU: dlopen the
 * FMU's binary, instantiate, initialize, step, print one output. Compiled and run by
 * tests/test_hostile_fmu.py, without LD_PRELOAD.
 *
 * usage: fmu_c_host BINARY.so RESOURCE_URI GUID VR STOP STEP
 * prints "t=<time> value=<value of VR>"; exit status 1 on any failed call.
 */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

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
    va_list ap;
    (void)env;
    va_start(ap, message);
    fprintf(stderr, "[%s %d %s] ", name, status, category ? category : "");
    vfprintf(stderr, message, ap);
    fputc('\n', stderr);
    va_end(ap);
}

static void *lib;

static void *sym(const char *name)
{
    void *f = dlsym(lib, name);
    if (!f) {
        fprintf(stderr, "fmu_c_host: %s missing\n", name);
        exit(1);
    }
    return f;
}

#define CHECK(call)                                             \
    if ((call) != 0) {                                          \
        fprintf(stderr, "fmu_c_host: %s failed\n", #call);      \
        return 1;                                               \
    }

int main(int argc, char **argv)
{
    if (argc != 7) {
        fprintf(stderr, "usage: %s BINARY RESOURCE_URI GUID VR STOP STEP\n", argv[0]);
        return 2;
    }
    lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "fmu_c_host: dlopen: %s\n", dlerror());
        return 1;
    }
    void *(*instantiate)(const char *, int, const char *, const char *, const callbacks_t *, int, int) =
        sym("fmi2Instantiate");
    int (*setup)(void *, int, double, double, int, double) = sym("fmi2SetupExperiment");
    int (*enter)(void *) = sym("fmi2EnterInitializationMode");
    int (*exit_init)(void *) = sym("fmi2ExitInitializationMode");
    int (*do_step)(void *, double, double, int) = sym("fmi2DoStep");
    int (*get_real)(void *, const unsigned *, size_t, double *) = sym("fmi2GetReal");
    int (*terminate)(void *) = sym("fmi2Terminate");
    void (*free_instance)(void *) = sym("fmi2FreeInstance");

    callbacks_t cb = {logger, calloc, free, NULL, NULL};
    void *c = instantiate("c_host", 1, argv[3], argv[2], &cb, 0, 1);
    if (!c) {
        fprintf(stderr, "fmu_c_host: fmi2Instantiate returned NULL\n");
        return 1;
    }
    unsigned vr = (unsigned)strtoul(argv[4], NULL, 10);
    double stop = atof(argv[5]), h = atof(argv[6]), t = 0.0, value = 0.0;
    CHECK(setup(c, 0, 0.0, 0.0, 1, stop))
    CHECK(enter(c))
    CHECK(exit_init(c))
    for (int k = 0; t < stop - 0.5 * h; k++) {
        CHECK(do_step(c, t, h, 1))
        t = (k + 1) * h;
    }
    CHECK(get_real(c, &vr, 1, &value))
    printf("t=%.6f value=%.17g\n", t, value);
    CHECK(terminate(c))
    free_instance(c);
    return 0;
}
