/* The FMU's win64 shim under wine (tests/test_hostile_fmu.py): loaded as a Windows host
 * loads an FMU binary. Without a Windows Python, pythonfmu's DLL cannot load; what
 * runs is the shim's own part: exports, the GUID check, the refusal to load and the
 * NULL-instance guard.
 *
 * usage: win64_shim_host.exe SHIM.dll RESOURCE_URI GUID
 * prints one line per check; exit status 1 if a check fails.
 */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <windows.h>

#include "fmi2_shim.h"

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...)
{
    (void)env, (void)name, (void)category;
    printf("log %d: %s\n", (int)status, message);
}

int main(int argc, char **argv)
{
    int failed = 0, missing = 0;
    if (argc != 4)
        return 2;
    HMODULE lib = LoadLibraryA(argv[1]);
    if (!lib) {
        printf("LoadLibrary failed: %lu\n", GetLastError());
        return 1;
    }
#define FIND(f)                                      \
    if (!GetProcAddress(lib, #f)) {                  \
        printf("missing export %s\n", #f);           \
        missing++;                                   \
    }
    FMI2_FUNCTIONS(FIND)
    printf("exports missing: %d\n", missing);
    const char *(*version)(void) = (const char *(*)(void))(void *)GetProcAddress(lib, "fmi2GetVersion");
    __typeof__(fmi2Instantiate) *instantiate = (__typeof__(fmi2Instantiate) *)(void *)GetProcAddress(lib, "fmi2Instantiate");
    __typeof__(fmi2DoStep) *do_step = (__typeof__(fmi2DoStep) *)(void *)GetProcAddress(lib, "fmi2DoStep");
    if (missing || !version || !instantiate || !do_step)
        return 1;
    printf("version: %s\n", version());
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2Component c = instantiate("wine", fmi2CoSimulation, "not-this-fmu", argv[2], &cb, 0, 0);
    printf("wrong guid: %s\n", c ? "instantiated" : "NULL");
    failed |= c != NULL;
    c = instantiate("wine", fmi2CoSimulation, argv[3], argv[2], &cb, 0, 0);
    printf("own guid: %s\n", c ? "instantiated" : "NULL");
    printf("step without instance: %d\n", (int)do_step(NULL, 0.0, 0.01, 1));
    return failed;
}
