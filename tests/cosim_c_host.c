/* libcosim as a host without Python: libcosimc (the C library inside the libcosimpy
 * wheel) loads one FMU and runs it 1 s in 10 ms steps; prints one output. Compiled and
 * run by tests/test_hostile_fmu.py, without LD_PRELOAD.
 *
 * usage: cosim_c_host LIBCOSIMC.so FMU VR
 * prints "value=<value of VR at 1 s>"; exit status 1 on any failed call.
 */
#include <dlfcn.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

static void *lib;

static void *sym(const char *name)
{
    void *f = dlsym(lib, name);
    if (!f) {
        fprintf(stderr, "cosim_c_host: %s missing\n", name);
        exit(1);
    }
    return f;
}

int main(int argc, char **argv)
{
    if (argc != 4)
        return 2;
    lib = dlopen(argv[1], RTLD_NOW);
    if (!lib) {
        fprintf(stderr, "cosim_c_host: %s\n", dlerror());
        return 1;
    }
    void *(*execution_create)(int64_t, int64_t) = sym("cosim_execution_create");
    void *(*slave_create)(const char *, const char *) = sym("cosim_local_slave_create");
    int (*add_slave)(void *, void *) = sym("cosim_execution_add_slave");
    void *(*observer_create)(void) = sym("cosim_last_value_observer_create");
    int (*add_observer)(void *, void *) = sym("cosim_execution_add_observer");
    int (*simulate_until)(void *, int64_t) = sym("cosim_execution_simulate_until");
    int (*get_real)(void *, int, const uint32_t *, size_t, double *) = sym("cosim_observer_slave_get_real");
    const char *(*last_error)(void) = sym("cosim_last_error_message");

    void *execution = execution_create(0, 10000000);       /* start 0, step 10 ms (ns) */
    void *slave = slave_create(argv[2], "crane");
    void *observer = observer_create();
    int index = execution && slave ? add_slave(execution, slave) : -1;
    uint32_t vr = (uint32_t)strtoul(argv[3], NULL, 10);
    double value = 0.0;
    if (index < 0 || !observer || add_observer(execution, observer) < 0 ||
        simulate_until(execution, 1000000000) < 0 || get_real(observer, index, &vr, 1, &value) < 0) {
        fprintf(stderr, "cosim_c_host: %s\n", last_error());
        return 1;
    }
    printf("value=%.17g\n", value);
    return 0;
}
