/* Probe: a tiny FMI 2.0 co-simulation FMU for the SSP engine tests (tests/ssp_probe_fmu.py).
 *
 * It has what FMUs nobody here wrote have and ours do not (Integer, Boolean, String and
 * Enumeration variables), one parameter that changes an output (y = gain * t), and a way
 * to crash the engine that runs it: fmi2DoStep from t >= crash_time, and fmi2Instantiate
 * for the guid {ssp-probe-crash-on-load} (the same library with another model description),
 * raise SIGSEGV, as a faulty FMU would, so the tests can check what the engine's host makes
 * of it.
 *
 * Value references (the model description is written by tests/ssp_probe_fmu.py):
 *   Real     0 gain (parameter), 1 crash_time (parameter), 2 y (output), 3 u (input),
 *            4 u_seen (output, = u)
 *   Integer  0 steps (output), 1 mode (Enumeration output: 1, 2 alternating)
 *   Boolean  0 odd (output: steps is odd)
 *   String   0 label (parameter), 1 label_out (output, = label)
 */
#include <signal.h>
#include <stdlib.h>
#include <string.h>

typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef void *fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
typedef char fmi2Char;
typedef const fmi2Char *fmi2String;
typedef char fmi2Byte;
typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;
typedef enum { fmi2DoStepStatus, fmi2PendingStatus, fmi2LastSuccessfulTime, fmi2Terminated } fmi2StatusKind;
typedef struct {
    void (*logger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...);
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(fmi2ComponentEnvironment, fmi2Status);
    fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

#define EXPORT __attribute__((visibility("default")))
#define LABEL_SIZE 64
#define N_REAL 5

typedef struct {
    fmi2Real real[N_REAL];
    fmi2Real time;
    fmi2Integer steps;
    char label[LABEL_SIZE];
} Probe;

static void update(Probe *p) {
    p->real[2] = p->real[0] * p->time;
    p->real[4] = p->real[3];
}

EXPORT const char *fmi2GetTypesPlatform(void) { return "default"; }
EXPORT const char *fmi2GetVersion(void) { return "2.0"; }

EXPORT fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cats[]) {
    (void)on; (void)cats;
    return c == NULL || (n > 0 && cats == NULL) ? fmi2Error : fmi2OK;
}

EXPORT fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                                     const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                                     fmi2Boolean logging) {
    Probe *p;
    (void)resources; (void)functions; (void)visible; (void)logging;
    if (name == NULL || guid == NULL || type != fmi2CoSimulation)
        return NULL;
    if (strcmp(guid, "{ssp-probe-crash-on-load}") == 0)
        raise(SIGSEGV);              /* the deliberate crash while the engine loads the package */
    if (strcmp(guid, "{ssp-probe-1}") != 0)
        return NULL;
    p = calloc(1, sizeof *p);
    if (p == NULL)
        return NULL;
    p->real[0] = 1.0;
    p->real[1] = 1e300;
    strcpy(p->label, "probe");
    update(p);
    return p;
}

EXPORT void fmi2FreeInstance(fmi2Component c) { free(c); }

EXPORT fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tol_defined, fmi2Real tol, fmi2Real start,
                                      fmi2Boolean stop_defined, fmi2Real stop) {
    (void)tol_defined; (void)tol; (void)stop_defined; (void)stop;
    if (c == NULL)
        return fmi2Error;
    ((Probe *)c)->time = start;
    update(c);
    return fmi2OK;
}

EXPORT fmi2Status fmi2EnterInitializationMode(fmi2Component c) { return c == NULL ? fmi2Error : fmi2OK; }

EXPORT fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    if (c == NULL)
        return fmi2Error;
    update(c);
    return fmi2OK;
}

EXPORT fmi2Status fmi2Terminate(fmi2Component c) { return c == NULL ? fmi2Error : fmi2OK; }

EXPORT fmi2Status fmi2Reset(fmi2Component c) {
    Probe *p = c;
    if (p == NULL)
        return fmi2Error;
    memset(p, 0, sizeof *p);
    p->real[0] = 1.0;
    p->real[1] = 1e300;
    strcpy(p->label, "probe");
    update(p);
    return fmi2OK;
}

EXPORT fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real value[]) {
    size_t i;
    if (c == NULL || (n > 0 && (vr == NULL || value == NULL)))
        return fmi2Error;
    for (i = 0; i < n; i++) {
        if (vr[i] >= N_REAL)
            return fmi2Error;
        value[i] = ((Probe *)c)->real[vr[i]];
    }
    return fmi2OK;
}

EXPORT fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer value[]) {
    size_t i;
    if (c == NULL || (n > 0 && (vr == NULL || value == NULL)))
        return fmi2Error;
    for (i = 0; i < n; i++) {
        if (vr[i] > 1)
            return fmi2Error;
        value[i] = vr[i] == 0 ? ((Probe *)c)->steps : 1 + ((Probe *)c)->steps % 2;
    }
    return fmi2OK;
}

EXPORT fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean value[]) {
    size_t i;
    if (c == NULL || (n > 0 && (vr == NULL || value == NULL)))
        return fmi2Error;
    for (i = 0; i < n; i++) {
        if (vr[i] != 0)
            return fmi2Error;
        value[i] = ((Probe *)c)->steps % 2 == 1;
    }
    return fmi2OK;
}

EXPORT fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String value[]) {
    size_t i;
    if (c == NULL || (n > 0 && (vr == NULL || value == NULL)))
        return fmi2Error;
    for (i = 0; i < n; i++) {
        if (vr[i] > 1)
            return fmi2Error;
        value[i] = ((Probe *)c)->label;
    }
    return fmi2OK;
}

EXPORT fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real value[]) {
    size_t i;
    if (c == NULL || (n > 0 && (vr == NULL || value == NULL)))
        return fmi2Error;
    for (i = 0; i < n; i++) {
        if (vr[i] != 0 && vr[i] != 1 && vr[i] != 3)       /* outputs are not set */
            return fmi2Error;
        ((Probe *)c)->real[vr[i]] = value[i];
    }
    update(c);
    return fmi2OK;
}

EXPORT fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                 const fmi2Integer value[]) {
    (void)vr; (void)value;
    return c == NULL || n > 0 ? fmi2Error : fmi2OK;          /* no Integer input */
}

EXPORT fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                 const fmi2Boolean value[]) {
    (void)vr; (void)value;
    return c == NULL || n > 0 ? fmi2Error : fmi2OK;          /* no Boolean input */
}

EXPORT fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String value[]) {
    size_t i;
    Probe *p = c;
    if (p == NULL || (n > 0 && (vr == NULL || value == NULL)))
        return fmi2Error;
    for (i = 0; i < n; i++) {
        if (vr[i] != 0 || value[i] == NULL)
            return fmi2Error;
        strncpy(p->label, value[i], LABEL_SIZE - 1);
        p->label[LABEL_SIZE - 1] = '\0';
    }
    return fmi2OK;
}

EXPORT fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_prior) {
    Probe *p = c;
    (void)no_prior;
    if (p == NULL || !(h > 0))
        return fmi2Error;
    if (t >= p->real[1] - 1e-9)
        raise(SIGSEGV);              /* the deliberate crash */
    p->time = t + h;
    p->steps++;
    update(p);
    return fmi2OK;
}

EXPORT fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }

EXPORT fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)c; (void)s; (void)value;
    return fmi2Discard;
}

EXPORT fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    if (c == NULL || value == NULL || s != fmi2LastSuccessfulTime)
        return fmi2Discard;
    *value = ((Probe *)c)->time;
    return fmi2OK;
}

EXPORT fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)c; (void)s; (void)value;
    return fmi2Discard;
}

EXPORT fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    (void)c; (void)s; (void)value;
    return fmi2Discard;
}

EXPORT fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)c; (void)s; (void)value;
    return fmi2Discard;
}

/* not supported (the model description says so); present because some hosts load every symbol */
EXPORT fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)c; (void)s; return fmi2Error; }
EXPORT fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { (void)c; (void)s; return fmi2Error; }
EXPORT fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)c; (void)s; return fmi2Error; }

EXPORT fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *size) {
    (void)c; (void)s; (void)size;
    return fmi2Error;
}

EXPORT fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t size) {
    (void)c; (void)s; (void)b; (void)size;
    return fmi2Error;
}

EXPORT fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t size, fmi2FMUstate *s) {
    (void)c; (void)b; (void)size; (void)s;
    return fmi2Error;
}

EXPORT fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                               const fmi2ValueReference z[], size_t nz, const fmi2Real du[],
                                               fmi2Real dz[]) {
    (void)c; (void)u; (void)nu; (void)z; (void)nz; (void)du; (void)dz;
    return fmi2Error;
}

EXPORT fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                              const fmi2Integer order[], const fmi2Real value[]) {
    (void)c; (void)vr; (void)n; (void)order; (void)value;
    return fmi2Error;
}

EXPORT fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                               const fmi2Integer order[], fmi2Real value[]) {
    (void)c; (void)vr; (void)n; (void)order; (void)value;
    return fmi2Error;
}
