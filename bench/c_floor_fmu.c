/* CFloor: an FMI 2.0 co-simulation FMU in C with no Python and no physics.
 *
 * bench/bench_fmu.py compiles it and packs it with TruckCrane's modelDescription.xml
 * (model identifier renamed), so fmpy.simulate_fmu sees the same variables, input
 * table and recording as for TruckCrane; what is left per step is fmpy's own loop.
 * Values are stored and returned, a step only advances the time.
 */
#include <stdlib.h>
#include <string.h>

typedef void *fmi2Component;
typedef void *fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
typedef char fmi2Byte;
typedef const char *fmi2String;
typedef int fmi2Status;                 /* fmi2OK 0, fmi2Error 3 */
#define OK 0
#define ERR 3
#define NV 4096

#define EXPORT __attribute__((visibility("default")))

typedef struct { double r[NV]; int i[NV]; double t; } floor_t;

static int bad(const fmi2ValueReference vr[], size_t n)
{
    for (size_t k = 0; k < n; k++)
        if (vr[k] >= NV)
            return 1;
    return 0;
}

EXPORT const char *fmi2GetTypesPlatform(void) { return "default"; }
EXPORT const char *fmi2GetVersion(void) { return "2.0"; }
EXPORT fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[])
{ (void)c; (void)on; (void)n; (void)cat; return OK; }
EXPORT fmi2Component fmi2Instantiate(fmi2String name, int type, fmi2String guid, fmi2String res,
                                     const void *functions, fmi2Boolean visible, fmi2Boolean logging)
{ (void)name; (void)type; (void)guid; (void)res; (void)functions; (void)visible; (void)logging;
  return calloc(1, sizeof(floor_t)); }
EXPORT void fmi2FreeInstance(fmi2Component c) { free(c); }
EXPORT fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean td, fmi2Real tol, fmi2Real t0,
                                      fmi2Boolean sd, fmi2Real t1)
{ (void)td; (void)tol; (void)sd; (void)t1; ((floor_t *)c)->t = t0; return OK; }
EXPORT fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return OK; }
EXPORT fmi2Status fmi2ExitInitializationMode(fmi2Component c) { (void)c; return OK; }
EXPORT fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return OK; }
EXPORT fmi2Status fmi2Reset(fmi2Component c) { memset(c, 0, sizeof(floor_t)); return OK; }

EXPORT fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[])
{ if (bad(vr, n)) return ERR; for (size_t k = 0; k < n; k++) v[k] = ((floor_t *)c)->r[vr[k]]; return OK; }
EXPORT fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[])
{ if (bad(vr, n)) return ERR; for (size_t k = 0; k < n; k++) v[k] = ((floor_t *)c)->i[vr[k]]; return OK; }
EXPORT fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[])
{ if (bad(vr, n)) return ERR; for (size_t k = 0; k < n; k++) v[k] = ((floor_t *)c)->i[vr[k]]; return OK; }
EXPORT fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[])
{ (void)c; for (size_t k = 0; k < n; k++) v[k] = ""; return bad(vr, n) ? ERR : OK; }
EXPORT fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[])
{ if (bad(vr, n)) return ERR; for (size_t k = 0; k < n; k++) ((floor_t *)c)->r[vr[k]] = v[k]; return OK; }
EXPORT fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[])
{ if (bad(vr, n)) return ERR; for (size_t k = 0; k < n; k++) ((floor_t *)c)->i[vr[k]] = v[k]; return OK; }
EXPORT fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[])
{ if (bad(vr, n)) return ERR; for (size_t k = 0; k < n; k++) ((floor_t *)c)->i[vr[k]] = v[k]; return OK; }
EXPORT fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[])
{ (void)c; (void)v; return bad(vr, n) ? ERR : OK; }

/* no FMU states, no derivatives: fmpy's simulate_fmu does not ask for them */
EXPORT fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)c; (void)s; return ERR; }
EXPORT fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { (void)c; (void)s; return ERR; }
EXPORT fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)c; (void)s; return ERR; }
EXPORT fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n)
{ (void)c; (void)s; (void)n; return ERR; }
EXPORT fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n)
{ (void)c; (void)s; (void)b; (void)n; return ERR; }
EXPORT fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s)
{ (void)c; (void)s; (void)b; (void)n; return ERR; }
EXPORT fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                               const fmi2ValueReference z[], size_t nz,
                                               const fmi2Real du[], fmi2Real dz[])
{ (void)c; (void)u; (void)nu; (void)z; (void)nz; (void)du; (void)dz; return ERR; }
EXPORT fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                              const fmi2Integer o[], const fmi2Real v[])
{ (void)c; (void)vr; (void)n; (void)o; (void)v; return ERR; }
EXPORT fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                               const fmi2Integer o[], fmi2Real v[])
{ (void)c; (void)vr; (void)n; (void)o; (void)v; return ERR; }

EXPORT fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean discard)
{ (void)discard; ((floor_t *)c)->t = t + h; return OK; }
EXPORT fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return ERR; }
EXPORT fmi2Status fmi2GetStatus(fmi2Component c, int kind, fmi2Status *v) { (void)c; (void)kind; *v = OK; return OK; }
EXPORT fmi2Status fmi2GetRealStatus(fmi2Component c, int kind, fmi2Real *v)
{ (void)kind; *v = ((floor_t *)c)->t; return OK; }
EXPORT fmi2Status fmi2GetIntegerStatus(fmi2Component c, int kind, fmi2Integer *v) { (void)c; (void)kind; *v = 0; return OK; }
EXPORT fmi2Status fmi2GetBooleanStatus(fmi2Component c, int kind, fmi2Boolean *v) { (void)c; (void)kind; *v = 0; return OK; }
EXPORT fmi2Status fmi2GetStringStatus(fmi2Component c, int kind, fmi2String *v) { (void)c; (void)kind; *v = ""; return OK; }
