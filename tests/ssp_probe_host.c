/* Drives tests/ssp_probe_fmu.c (linked in, built with -fsanitize=address,undefined by
 * tests/test_ssp_engine_isolation.py) through every entry point an engine calls, with
 * good and bad arguments, short of the deliberate crashes. Prints "ok" and exits 0 when
 * every answer is the expected one. */
#include <stdio.h>
#include <string.h>

typedef void *fmi2Component;
typedef unsigned int fmi2ValueReference;
typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;

fmi2Component fmi2Instantiate(const char *, int, const char *, const char *, const void *, int, int);
void fmi2FreeInstance(fmi2Component);
fmi2Status fmi2SetupExperiment(fmi2Component, int, double, double, int, double);
fmi2Status fmi2EnterInitializationMode(fmi2Component);
fmi2Status fmi2ExitInitializationMode(fmi2Component);
fmi2Status fmi2Reset(fmi2Component);
fmi2Status fmi2GetReal(fmi2Component, const fmi2ValueReference *, size_t, double *);
fmi2Status fmi2GetInteger(fmi2Component, const fmi2ValueReference *, size_t, int *);
fmi2Status fmi2GetBoolean(fmi2Component, const fmi2ValueReference *, size_t, int *);
fmi2Status fmi2GetString(fmi2Component, const fmi2ValueReference *, size_t, const char **);
fmi2Status fmi2SetReal(fmi2Component, const fmi2ValueReference *, size_t, const double *);
fmi2Status fmi2SetString(fmi2Component, const fmi2ValueReference *, size_t, const char *const *);
fmi2Status fmi2DoStep(fmi2Component, double, double, int);

#define CHECK(condition)                                                      \
    do {                                                                      \
        if (!(condition)) {                                                   \
            fprintf(stderr, "line %d: %s\n", __LINE__, #condition);          \
            return 1;                                                         \
        }                                                                     \
    } while (0)

int main(void) {
    const fmi2ValueReference all_real[] = {0, 1, 2, 3, 4}, gain[] = {0}, u[] = {3}, y[] = {2}, bad[] = {99};
    const fmi2ValueReference ints[] = {0, 1}, label[] = {0}, strings[] = {0, 1};
    const double three = 3.0, half = 0.5;
    char long_label[200];
    const char *label_value = long_label, *read_strings[2];
    double real[5];
    int integer[2], boolean[1], k;
    fmi2Component c;

    CHECK(fmi2Instantiate(NULL, 1, "{ssp-probe-1}", "", NULL, 0, 0) == NULL);
    CHECK(fmi2Instantiate("p", 1, "{another}", "", NULL, 0, 0) == NULL);
    CHECK(fmi2Instantiate("p", 0, "{ssp-probe-1}", "", NULL, 0, 0) == NULL);    /* model exchange */
    c = fmi2Instantiate("p", 1, "{ssp-probe-1}", NULL, NULL, 0, 0);
    CHECK(c != NULL);
    CHECK(fmi2SetupExperiment(NULL, 0, 0, 0, 0, 0) == fmi2Error);
    CHECK(fmi2SetupExperiment(c, 0, 0, 0, 0, 0) == fmi2OK);
    CHECK(fmi2SetReal(c, gain, 1, &three) == fmi2OK);
    CHECK(fmi2SetReal(c, y, 1, &three) == fmi2Error);                /* an output */
    CHECK(fmi2SetReal(c, bad, 1, &three) == fmi2Error);
    CHECK(fmi2SetReal(c, gain, 1, NULL) == fmi2Error);
    memset(long_label, 'x', sizeof long_label - 1);
    long_label[sizeof long_label - 1] = '\0';
    CHECK(fmi2SetString(c, label, 1, &label_value) == fmi2OK);         /* truncated, not overrun */
    CHECK(fmi2SetString(c, label, 1, NULL) == fmi2Error);
    CHECK(fmi2EnterInitializationMode(c) == fmi2OK && fmi2ExitInitializationMode(c) == fmi2OK);
    for (k = 0; k < 5; k++) {
        CHECK(fmi2SetReal(c, u, 1, &half) == fmi2OK);
        CHECK(fmi2DoStep(c, 0.01 * k, 0.01, 1) == fmi2OK);
    }
    CHECK(fmi2DoStep(c, 0.05, 0.0, 1) == fmi2Error);
    CHECK(fmi2DoStep(NULL, 0.05, 0.01, 1) == fmi2Error);
    CHECK(fmi2GetReal(c, all_real, 5, real) == fmi2OK);
    CHECK(real[0] == 3.0 && real[1] == 1e300 && real[2] > 0.15 - 1e-15 && real[2] < 0.15 + 1e-15 && real[3] == 0.5 && real[4] == 0.5);
    CHECK(fmi2GetReal(c, bad, 1, real) == fmi2Error && fmi2GetReal(c, all_real, 1, NULL) == fmi2Error);
    CHECK(fmi2GetInteger(c, ints, 2, integer) == fmi2OK && integer[0] == 5 && integer[1] == 2);
    CHECK(fmi2GetInteger(c, bad, 1, integer) == fmi2Error);
    CHECK(fmi2GetBoolean(c, ints, 1, boolean) == fmi2OK && boolean[0] == 1);
    CHECK(fmi2GetBoolean(c, bad, 1, boolean) == fmi2Error);
    CHECK(fmi2GetString(c, strings, 2, read_strings) == fmi2OK && strlen(read_strings[1]) == 63);
    CHECK(fmi2GetString(c, bad, 1, read_strings) == fmi2Error);
    CHECK(fmi2Reset(c) == fmi2OK);
    CHECK(fmi2GetReal(c, all_real, 5, real) == fmi2OK && real[0] == 1.0 && real[2] == 0.0);
    CHECK(fmi2GetString(c, strings, 1, read_strings) == fmi2OK && strcmp(read_strings[0], "probe") == 0);
    fmi2FreeInstance(c);
    fmi2FreeInstance(NULL);
    puts("ok");
    return 0;
}
