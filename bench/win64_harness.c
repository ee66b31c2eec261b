/* Drives the win64 build of the native crane kernel (libcrane_eom-win_amd64-*.dll) the
 * way truck_crane.native does, for bench/check_win64.py, which runs it under wine and
 * compares every number with the Linux library's.
 *
 * usage: win64_harness.exe LIBRARY.dll INPUT.bin OUTPUT.bin
 *
 * INPUT (little-endian): int32 sizeof(crane_model), the struct's bytes (its four
 * pointers are replaced here), int32 n_p, double p[n_p], W[NGEN*NGEN],
 * M_chassis[NQ*NQ], C_modal[NQ*NQ], x0[NX], h, sub_step, int32 n_steps, int32 free_run,
 * u[n_steps][NU], then the start of each step: x[n_steps][NX], int32 tipped[n_steps].
 * OUTPUT: doubles: crane_rhs(x0, u0); crane_evaluate's diagnostics (M, Q, h, drive,
 * r, vel, support, V, T, rope, lc, dlc); crane_generators (r, J, gam) and
 * crane_potential (V, dV) at x0; then per step: crane_rhs at its start, and
 * crane_advance's result code, x[NX], out[NOUT]. Each step starts from the given state and latch (the Linux
 * library's), or with free_run != 0 from the harness's own previous step.
 */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <windows.h>
#include "crane_step.h"

typedef int (*rhs_fn)(const crane_model *, const double *, const double *, double *);
typedef int (*eval_fn)(const crane_model *, const double *, const double *, double *, crane_diag *);
typedef int (*advance_fn)(const crane_model *, double *, const double *, double, double, int,
                          double *, crane_advance_info *);
typedef int (*size_fn)(void);
typedef void (*gen_fn)(const double *, const double *, const double *, double *, double *, double *);
typedef void (*pot_fn)(const double *, const double *, double *, double *);

static FILE *in, *out;

static void need(int ok, const char *what)
{
    if (!ok) {
        fprintf(stderr, "win64_harness: %s\n", what);
        exit(2);
    }
}

static void get(void *p, size_t size, size_t n) { need(fread(p, size, n, in) == n, "short input"); }
static void put(const double *p, size_t n) { need(fwrite(p, sizeof(double), n, out) == n, "write failed"); }

static FARPROC sym(HMODULE lib, const char *name)
{
    FARPROC f = GetProcAddress(lib, name);
    if (!f) {
        fprintf(stderr, "win64_harness: the library does not export %s\n", name);
        exit(3);
    }
    return f;
}

int main(int argc, char **argv)
{
    need(argc == 4, "usage: win64_harness.exe LIBRARY.dll INPUT.bin OUTPUT.bin");
    HMODULE lib = LoadLibraryA(argv[1]);
    need(lib != NULL, "LoadLibrary failed");
    in = fopen(argv[2], "rb");
    out = fopen(argv[3], "wb");
    need(in && out, "cannot open the input or output file");
    need(((size_fn)sym(lib, "crane_step_abi"))() == CRANE_STEP_ABI, "library ABI differs from crane_step.h");
    need(((size_fn)sym(lib, "crane_model_size"))() == (int)sizeof(crane_model), "struct crane_model size");

    int32_t size, n_p, n_steps, free_run, tipped = 0;
    crane_model m;
    get(&size, 4, 1);
    need(size == (int32_t)sizeof(crane_model), "input struct size differs from crane_step.h");
    get(&m, 1, sizeof m);
    get(&n_p, 4, 1);
    double *p = malloc(sizeof(double) * n_p), W[CRANE_NGEN * CRANE_NGEN], Mch[CRANE_NQ * CRANE_NQ];
    double Cm[CRANE_NQ * CRANE_NQ];
    get(p, sizeof(double), n_p);
    get(W, sizeof(double), CRANE_NGEN * CRANE_NGEN);
    get(Mch, sizeof(double), CRANE_NQ * CRANE_NQ);
    get(Cm, sizeof(double), CRANE_NQ * CRANE_NQ);
    m.p = p;
    m.W = W;
    m.M_chassis = Mch;
    m.C_modal = Cm;
    double x[CRANE_NX], h, sub_step;
    get(x, sizeof(double), CRANE_NX);
    get(&h, sizeof(double), 1);
    get(&sub_step, sizeof(double), 1);
    get(&n_steps, 4, 1);
    get(&free_run, 4, 1);
    double *u = malloc(sizeof(double) * CRANE_NU * (size_t)n_steps);
    double *xs = malloc(sizeof(double) * CRANE_NX * (size_t)n_steps);
    int32_t *latch = malloc(sizeof(int32_t) * (size_t)n_steps);
    need(u && xs && latch, "out of memory");
    get(u, sizeof(double), CRANE_NU * (size_t)n_steps);
    get(xs, sizeof(double), CRANE_NX * (size_t)n_steps);
    get(latch, 4, (size_t)n_steps);

    double xdot[CRANE_NX];
    ((rhs_fn)sym(lib, "crane_rhs"))(&m, x, u, xdot);
    put(xdot, CRANE_NX);
    crane_diag d;
    ((eval_fn)sym(lib, "crane_evaluate"))(&m, x, u, xdot, &d);
    put(d.M, CRANE_NQ * CRANE_NQ);
    put(d.Q, CRANE_NQ);
    put(d.h, CRANE_NQ);
    put(d.drive, CRANE_NQ);
    put(d.r, CRANE_NGEN * 3);
    put(d.vel, CRANE_NGEN * 3);
    put(d.support, 4);
    double scalars[5] = {d.V, d.T, d.rope, d.lc, d.dlc};
    put(scalars, 5);
    static double r[CRANE_NGEN * 3], J[CRANE_NGEN * 3 * CRANE_NQ], gam[CRANE_NGEN * 3], V, dV[CRANE_NQ];
    ((gen_fn)sym(lib, "crane_generators"))(x, x + CRANE_NQ, p, r, J, gam);
    put(r, CRANE_NGEN * 3);
    put(J, CRANE_NGEN * 3 * CRANE_NQ);
    put(gam, CRANE_NGEN * 3);
    ((pot_fn)sym(lib, "crane_potential"))(x, p, &V, dV);
    put(&V, 1);
    put(dV, CRANE_NQ);

    advance_fn advance = (advance_fn)sym(lib, "crane_advance");
    crane_advance_info info;
    memset(&info, 0, sizeof info);
    double o[CRANE_NOUT];
    memset(o, 0, sizeof o);
    for (int32_t k = 0; k < n_steps; k++) {
        if (!free_run) {
            memcpy(x, xs + (size_t)k * CRANE_NX, sizeof x);
            tipped = latch[k];
        }
        ((rhs_fn)sym(lib, "crane_rhs"))(&m, x, u + (size_t)k * CRANE_NU, xdot);   /* at the step's start */
        put(xdot, CRANE_NX);
        int rc = advance(&m, x, u + (size_t)k * CRANE_NU, h, sub_step, tipped, o, &info);
        if (rc >= 0)
            tipped = (rc & CRANE_ADVANCE_TIPPED) != 0;
        double code = rc;
        put(&code, 1);
        put(x, CRANE_NX);
        put(o, CRANE_NOUT);
    }
    fclose(out);
    return 0;
}
