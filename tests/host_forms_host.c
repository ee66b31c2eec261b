/* A small C host, as fmusim, libcosim or a user's program are: dlopen the FMU's
 * binary, instantiate it with the resource location and instance name given, step
 * it, and log with vfprintf (FMI 2.0, 2.1.5: the message is a printf format).
 * Compiled and run by tests/test_host_forms.py.
 *
 * usage: host_forms_host BINARY RESOURCE_LOCATION GUID NAME_HEX [VR=VALUE ...]
 *   NAME_HEX: the instance name's bytes in hex (any bytes, not only UTF-8);
 *   VR=VALUE: Real values set in initialization mode.
 * prints "instantiate: ok" or "instantiate: NULL", then "step: STATUS" (the worst of
 * ten steps of 0.01 s) and every message as "log: [NAME_HEX STATUS] MESSAGE".
 * Exit status 0 unless a call crashed (2: bad usage). */
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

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
    (void)env, (void)category;
    printf("log: [");
    for (const unsigned char *p = (const unsigned char *)(name ? name : ""); *p; p++)
        printf("%02x", *p);
    printf(" %d] ", status);
    va_start(ap, message);
    vfprintf(stdout, message, ap);     /* as the standard allows: a crash if '%' is not escaped */
    va_end(ap);
    printf("\n");
    fflush(stdout);
}

static void *sym(void *lib, const char *name)
{
    void *f = dlsym(lib, name);
    if (!f) {
        printf("missing: %s\n", name);
        fflush(stdout);
        _exit(2);
    }
    return f;
}

int main(int argc, char **argv)
{
    if (argc < 5 || strlen(argv[4]) % 2) {
        fprintf(stderr, "usage: %s BINARY RESOURCE_LOCATION GUID NAME_HEX [VR=VALUE ...]\n", argv[0]);
        return 2;
    }
    size_t n = strlen(argv[4]) / 2;
    char *name = calloc(n + 1, 1);
    for (size_t i = 0; name && i < n; i++) {
        unsigned byte;
        if (sscanf(argv[4] + 2 * i, "%2x", &byte) != 1)
            return 2;
        name[i] = (char)byte;
    }
    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib || !name) {
        printf("dlopen: %s\n", lib ? "out of memory" : dlerror());
        return 2;
    }
    void *(*instantiate)(const char *, int, const char *, const char *, const callbacks_t *, int, int) =
        sym(lib, "fmi2Instantiate");
    int (*setup)(void *, int, double, double, int, double) = sym(lib, "fmi2SetupExperiment");
    int (*enter)(void *) = sym(lib, "fmi2EnterInitializationMode");
    int (*exit_init)(void *) = sym(lib, "fmi2ExitInitializationMode");
    int (*set_real)(void *, const unsigned *, size_t, const double *) = sym(lib, "fmi2SetReal");
    int (*do_step)(void *, double, double, int) = sym(lib, "fmi2DoStep");
    int (*terminate)(void *) = sym(lib, "fmi2Terminate");
    void (*free_instance)(void *) = sym(lib, "fmi2FreeInstance");

    callbacks_t cb = {logger, calloc, free, NULL, NULL};
    void *c = instantiate(name, 1, argv[3], argv[2], &cb, 0, 1);
    printf("instantiate: %s\n", c ? "ok" : "NULL");
    fflush(stdout);
    if (c) {
        int worst = setup(c, 0, 0.0, 0.0, 0, 0.0);
        int status = enter(c);
        worst = status > worst ? status : worst;
        for (int i = 5; i < argc; i++) {
            unsigned vr;
            double value;
            if (sscanf(argv[i], "%u=%lf", &vr, &value) != 2)
                return 2;
            status = set_real(c, &vr, 1, &value);
            worst = status > worst ? status : worst;
        }
        status = exit_init(c);
        worst = status > worst ? status : worst;
        int step = 0;
        for (int k = 0; k < 10; k++) {
            status = do_step(c, 0.01 * k, 0.01, 1);
            step = status > step ? status : step;
        }
        printf("init: %d\nstep: %d\n", worst, step);
        terminate(c);
        free_instance(c);
    }
    free(name);
    fflush(stdout);
    /* not exit(): pythonfmu 0.7.0's library destructor can abort a process at exit
     * (crane_fmi/pythonfmu_compat.py, exit_process), which is not what is tested here */
    _exit(0);
}
