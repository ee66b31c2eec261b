/* libcosim as a host without Python: libcosimc (the C library in the libcosimpy wheel)
 * runs one FMU in this process (tests/test_standalone_truck_crane_hosts.py).
 *
 *     standalone_truck_crane_cosim_host LIBCOSIMC FMU BINARY_NAME STEPS VR=VALUE... -- OUT_VR...
 *
 * Real start values set as libcosim's initial values, STEPS steps of 10 ms, then while
 * the execution (and the FMU's binary) is still loaded: what /proc/self/maps holds
 * ("libpython: no|yes", "fmu mapped: yes|no" for a file named BINARY_NAME), and
 * "value <vr> <value>" ("%.17g") of every OUT_VR. Exit status 1 on a failed call.
 */
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define MAX_VR 64

static void *sym(void *lib, const char *name)
{
    void *f = dlsym(lib, name);
    if (!f) {
        fprintf(stderr, "cosim host: %s missing\n", name);
        exit(1);
    }
    return f;
}

static void print_maps(const char *binary)
{
    char line[4096];
    int python = 0, fmu = 0;
    FILE *maps = fopen("/proc/self/maps", "r");
    if (!maps) {
        printf("libpython: n/a\nfmu mapped: n/a\n");
        return;
    }
    while (fgets(line, sizeof line, maps)) {
        python |= strstr(line, "libpython") != NULL;
        fmu |= strstr(line, binary) != NULL;
    }
    fclose(maps);
    printf("libpython: %s\nfmu mapped: %s\n", python ? "yes" : "no", fmu ? "yes" : "no");
}

int main(int argc, char **argv)
{
    uint32_t set_vr[MAX_VR], out_vr[MAX_VR];
    double set_value[MAX_VR];
    size_t n_set = 0, n_out = 0;
    int i = 5;
    if (argc < 7) {
        fprintf(stderr, "usage: %s LIBCOSIMC FMU BINARY_NAME STEPS VR=VALUE... -- OUT_VR...\n", argv[0]);
        return 2;
    }
    for (; i < argc && strcmp(argv[i], "--") != 0 && n_set < MAX_VR; i++) {
        const char *eq = strchr(argv[i], '=');
        if (!eq)
            return 2;
        set_vr[n_set] = (uint32_t)strtoul(argv[i], NULL, 10);
        set_value[n_set++] = strtod(eq + 1, NULL);
    }
    for (i++; i < argc && n_out < MAX_VR; i++)
        out_vr[n_out++] = (uint32_t)strtoul(argv[i], NULL, 10);
    void *lib = dlopen(argv[1], RTLD_NOW);
    if (!lib) {
        fprintf(stderr, "cosim host: %s\n", dlerror());
        return 1;
    }
    void *(*execution_create)(int64_t, int64_t) = (void *(*)(int64_t, int64_t))sym(lib, "cosim_execution_create");
    void *(*slave_create)(const char *, const char *) =
        (void *(*)(const char *, const char *))sym(lib, "cosim_local_slave_create");
    int (*add_slave)(void *, void *) = (int (*)(void *, void *))sym(lib, "cosim_execution_add_slave");
    int (*set_initial)(void *, int, uint32_t, double) =
        (int (*)(void *, int, uint32_t, double))sym(lib, "cosim_execution_set_real_initial_value");
    void *(*observer_create)(void) = (void *(*)(void))sym(lib, "cosim_last_value_observer_create");
    int (*add_observer)(void *, void *) = (int (*)(void *, void *))sym(lib, "cosim_execution_add_observer");
    int (*simulate_until)(void *, int64_t) = (int (*)(void *, int64_t))sym(lib, "cosim_execution_simulate_until");
    int (*get_real)(void *, int, const uint32_t *, size_t, double *) =
        (int (*)(void *, int, const uint32_t *, size_t, double *))sym(lib, "cosim_observer_slave_get_real");
    const char *(*last_error)(void) = (const char *(*)(void))sym(lib, "cosim_last_error_message");

    void *execution = execution_create(0, 10000000);       /* start 0, step 10 ms (ns) */
    void *slave = slave_create(argv[2], "crane");
    void *observer = observer_create();
    int index = execution && slave ? add_slave(execution, slave) : -1;
    int bad = index < 0 || !observer || add_observer(execution, observer) < 0;
    for (size_t k = 0; k < n_set && !bad; k++)
        bad |= set_initial(execution, index, set_vr[k], set_value[k]) < 0;
    double values[MAX_VR];
    bad = bad || simulate_until(execution, (int64_t)atoi(argv[4]) * 10000000) < 0 ||
          get_real(observer, index, out_vr, n_out, values) < 0;
    if (bad) {
        fprintf(stderr, "cosim host: %s\n", last_error());
        return 1;
    }
    print_maps(argv[3]);
    for (size_t k = 0; k < n_out; k++)
        printf("value %u %.17g\n", (unsigned)out_vr[k], values[k]);
    return 0;
}
