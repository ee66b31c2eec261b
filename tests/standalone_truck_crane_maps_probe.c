/* A probe preloaded (LD_PRELOAD) into a host we did not write, the Ecos CLI, to see what
 * its process maps while it runs an FMU (tests/test_standalone_truck_crane_hosts.py).
 *
 * Before each dlclose (the host unloading the FMU's binary, still mapped then) and at
 * exit it appends one line to the file $MAPS_PROBE_OUT:
 *     <when> libpython <yes|no> fmu <yes|no>
 * "fmu": a mapping of a file whose path holds $MAPS_PROBE_FMU (the binary's name).
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static void scan(const char *when)
{
    const char *out = getenv("MAPS_PROBE_OUT"), *binary = getenv("MAPS_PROBE_FMU");
    char line[4096];
    int python = 0, fmu = 0;
    FILE *maps, *f;
    if (!out || !binary || !(maps = fopen("/proc/self/maps", "r")))
        return;
    while (fgets(line, sizeof line, maps)) {
        python |= strstr(line, "libpython") != NULL;
        fmu |= strstr(line, binary) != NULL;
    }
    fclose(maps);
    if ((f = fopen(out, "a")) != NULL) {
        fprintf(f, "%s libpython %s fmu %s\n", when, python ? "yes" : "no", fmu ? "yes" : "no");
        fclose(f);
    }
}

int dlclose(void *handle)
{
    int (*real)(void *) = (int (*)(void *))dlsym(RTLD_NEXT, "dlclose");
    scan("dlclose");
    return real ? real(handle) : -1;
}

__attribute__((destructor)) static void at_exit(void)
{
    scan("exit");
}
