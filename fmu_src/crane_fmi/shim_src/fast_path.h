/* The shim's fast path: communication steps of the TruckCrane FMU run in C, without
 * a call into Python (fast_path.c; its Python side is crane_fmi/fast_path.py).
 *
 * Linux only. On Windows the functions below are stubs that never serve a call, so the
 * win64 shim passes everything to pythonfmu as before and exports only the 34 FMI
 * functions. */
#ifndef FAST_PATH_H
#define FAST_PATH_H

#include <stddef.h>

#include "fmi2_shim.h"

#define FAST_PATH_ABI 1
#define FAST_MAX_NX 64          /* state size the shim can save and put back */
#define FAST_MAX_INFO 2048      /* bytes of crane_advance's info struct, likewise */
#define FAST_MAX_BOX 4
#define FAST_MAX_STOPS 4

/* crane_advance (truck_crane/native_src/crane_step.h), reached through a pointer: the
 * shim does not link the physics library. */
typedef int (*fast_advance_fn)(const void *model, double *x, const double *u, double h, double sub_step,
                               int tipped, double *o, void *info);
/* Python takes back the scalars the C steps moved: the slave's time, the simulator's
 * time, its tipping latch and the number of steps run in C. */
typedef void (*fast_sync_fn)(double time, double sim_time, int tipped, long n_steps);

/* What the Python slave hands over (ctypes twin: crane_fmi.fast_path._Spec). Pointers
 * are the slave's and its simulator's buffers; they stay valid while attached, because
 * every call the shim passes on to Python detaches first. */
typedef struct {
    int abi, size;                       /* FAST_PATH_ABI, sizeof(FastPathSpec) */
    double *values;                      /* the slave's values, by value reference */
    int n_values;
    const unsigned char *is_input;       /* per value reference: 1 for an input */
    const double *lower, *upper;         /* per value reference: finite bounds */
    int input_first, n_inputs;           /* values[input_first ..] -> u (set_inputs) */
    int output_first, n_outputs;         /* out -> values[output_first ..] */
    const void *model;                   /* struct crane_model */
    double *x, *u, *out;                 /* the native stepper's buffers */
    void *info;                          /* struct crane_advance_info */
    int nx, info_size;
    fast_advance_fn advance;
    double sub_step;
    int tipped;
    double time, sim_time;               /* the slave's and the simulator's */
    int n_box;                           /* the damping matrix holds while x[i] is in [lo, hi] */
    int box_index[FAST_MAX_BOX];
    double box_lo[FAST_MAX_BOX], box_hi[FAST_MAX_BOX];
    int n_stops;                         /* end stops: Python handles a step that reaches one */
    int stop_index[FAST_MAX_STOPS];
    double stop_lo[FAST_MAX_STOPS], stop_hi[FAST_MAX_STOPS];
    fast_sync_fn sync;
} FastPathSpec;

/* One per shim instance. */
typedef struct {
    int on;                              /* spec is attached */
    long steps;                          /* steps run in C since Python last had the scalars */
    int last_time_valid;                 /* fmi2LastSuccessfulTime is last_time, not pythonfmu's */
    double last_time;
    FastPathSpec spec;
    double snap_x[FAST_MAX_NX];          /* the state before the step, to put back */
    unsigned char snap_info[FAST_MAX_INFO];
} FastPath;

#ifndef _WIN32
/* 1 if the call was answered here (fmi2OK); 0: pass it on, after fast_release. */
int fast_get_real(FastPath *f, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]);
int fast_get_boolean(FastPath *f, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]);
int fast_set_real(FastPath *f, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]);
int fast_do_step(FastPath *f, fmi2Real t, fmi2Real h);
/* Before anything goes to Python: Python gets the scalars back, the spec is dropped. */
void fast_release(FastPath *f);
/* Dropped without telling Python (its slave is gone: after fmi2Fatal). */
void fast_drop(FastPath *f);
/* Around a call passed to Python in which the slave may attach (fmi2DoStep,
 * fmi2ExitInitializationMode): the instance the attach function belongs to. */
void fast_enter(FastPath *f);
void fast_leave(void);
#else
static inline int fast_get_real(FastPath *f, const fmi2ValueReference vr[], size_t n, fmi2Real v[])
{ (void)f, (void)vr, (void)n, (void)v; return 0; }
static inline int fast_get_boolean(FastPath *f, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[])
{ (void)f, (void)vr, (void)n, (void)v; return 0; }
static inline int fast_set_real(FastPath *f, const fmi2ValueReference vr[], size_t n, const fmi2Real v[])
{ (void)f, (void)vr, (void)n, (void)v; return 0; }
static inline int fast_do_step(FastPath *f, fmi2Real t, fmi2Real h) { (void)f, (void)t, (void)h; return 0; }
static inline void fast_release(FastPath *f) { (void)f; }
static inline void fast_drop(FastPath *f) { (void)f; }
static inline void fast_enter(FastPath *f) { (void)f; }
static inline void fast_leave(void) {}
#endif

#endif
