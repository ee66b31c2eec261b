/* A minimal FMI 2.0 co-simulation host in C (no Python): loads a standalone FMU's
 * binary, sets Real start values in initialization mode, steps, prints outputs.
 *
 *     standalone_c_host LIBRARY GUID STEPS H VR=VALUE... -- OUT_VR...
 *
 * Prints "libpython: no|yes" (from /proc/self/maps; "n/a" where there is none), the
 * log lines, then one line per step: the time and every OUT_VR, "%.17g". Built for
 * linux64 with gcc and for win64 with mingw-w64 (run under wine there).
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

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...)
{
    va_list ap;
    (void)env;
    printf("log %d %s %s: ", (int)status, category, name);
    va_start(ap, message);
    vprintf(message, ap);           /* as hosts do: the message is a printf format */
    va_end(ap);
    printf("\n");
}

static const char *libpython(void)
{
#ifdef _WIN32
    return "n/a";
#else
    char line[4096];
    FILE *maps = fopen("/proc/self/maps", "r");
    const char *found = "no";
    if (!maps)
        return "n/a";
    while (fgets(line, sizeof line, maps))
        if (strstr(line, "libpython"))
            found = "yes";
    fclose(maps);
    return found;
#endif
}

int main(int argc, char **argv)
{
    if (argc < 6) {
        fprintf(stderr, "usage: %s LIBRARY GUID STEPS H VR=VALUE... -- OUT_VR...\n", argv[0]);
        return 2;
    }
#ifdef _WIN32
    void *lib = (void *)LoadLibraryA(argv[1]);
#else
    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
#endif
    if (!lib) {
        fprintf(stderr, "cannot load %s\n", argv[1]);
        return 3;
    }
    fmi2InstantiateTYPE *instantiate = (fmi2InstantiateTYPE *)symbol(lib, "fmi2Instantiate");
    fmi2SetupExperimentTYPE *setup = (fmi2SetupExperimentTYPE *)symbol(lib, "fmi2SetupExperiment");
    fmi2EnterInitializationModeTYPE *enter = (fmi2EnterInitializationModeTYPE *)symbol(lib, "fmi2EnterInitializationMode");
    fmi2ExitInitializationModeTYPE *exit_init = (fmi2ExitInitializationModeTYPE *)symbol(lib, "fmi2ExitInitializationMode");
    fmi2SetRealTYPE *set_real = (fmi2SetRealTYPE *)symbol(lib, "fmi2SetReal");
    fmi2GetRealTYPE *get_real = (fmi2GetRealTYPE *)symbol(lib, "fmi2GetReal");
    fmi2DoStepTYPE *do_step = (fmi2DoStepTYPE *)symbol(lib, "fmi2DoStep");
    fmi2TerminateTYPE *terminate = (fmi2TerminateTYPE *)symbol(lib, "fmi2Terminate");
    fmi2FreeInstanceTYPE *free_instance = (fmi2FreeInstanceTYPE *)symbol(lib, "fmi2FreeInstance");

    int steps = atoi(argv[3]);
    double h = atof(argv[4]);
    fmi2ValueReference out[64];
    size_t n_out = 0;
    int i = 5;
    fmi2CallbackFunctions cb = {logger, NULL, NULL, NULL, NULL};
    printf("libpython: %s\n", libpython());
    fmi2Component c = instantiate("c_host", fmi2CoSimulation, argv[2], "file:///nowhere", &cb, fmi2False, fmi2True);
    if (!c)
        return 4;
    int bad = setup(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) != fmi2OK || enter(c) != fmi2OK;
    for (; i < argc && strcmp(argv[i], "--") != 0; i++) {
        fmi2ValueReference vr = (fmi2ValueReference)strtoul(argv[i], NULL, 10);
        const char *eq = strchr(argv[i], '=');
        fmi2Real value = eq ? atof(eq + 1) : 0.0;
        bad |= set_real(c, &vr, 1, &value) > fmi2Warning;
    }
    for (i++; i < argc && n_out < 64; i++)
        out[n_out++] = (fmi2ValueReference)strtoul(argv[i], NULL, 10);
    bad |= exit_init(c) != fmi2OK;
    double t = 0.0, values[64];
    for (int k = 0; k < steps && !bad; k++) {
        bad |= do_step(c, t, h, fmi2True) != fmi2OK;
        t += h;
        bad |= get_real(c, out, n_out, values) != fmi2OK;
        printf("%.17g", t);
        for (size_t j = 0; j < n_out; j++)
            printf(" %.17g", values[j]);
        printf("\n");
    }
    terminate(c);
    free_instance(c);
    return bad ? 5 : 0;
}
