/* Native communication step of the truck crane: model constants and entry points.
 *
 * Mirror of truck_crane.model.CraneModel.evaluate and CraneSimulator.step; the table
 * of which C function mirrors which Python function is in truck_crane/native.py.
 * The structs (crane_model, crane_diag, crane_advance_info), the dimensions, the
 * result codes and the ABI tag are generated from truck_crane/layout.py into
 * crane_layout.h; struct crane_model is filled once from Python (native.NativeStepper,
 * by layout.fill_model).
 */
#ifndef CRANE_STEP_H
#define CRANE_STEP_H

#include "crane_layout.h"

/* x86-64 function multiversioning for the right-hand side (GCC, ifunc: GNU/Linux): an
 * AVX2 clone where the CPU has it, the baseline elsewhere; no FMA ("avx2" does not
 * enable it; -ffp-contract=off), so both clones compute the same bits. The generated
 * kernels define the same macro (derivation/codegen.py). */
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && defined(__linux__)
#define CRANE_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define CRANE_CLONES
#endif

/* struct crane_model, crane_diag, crane_advance_info, the drive modes CRANE_KINEMATIC,
 * CRANE_FORCE, CRANE_ELASTIC and the result codes: crane_layout.h */

/* M = M_chassis + sum_ab W_ab J_a^T J_b and h = sum_ab W_ab J_a^T gamma_b from the
 * generators' positions r, Jacobians J and gamma (crane_mass.c). */
void crane_mass_matrix(const double *W, const double *M_chassis, const double *r,
                       const double *J, const double *gam, double *M, double *h);

int crane_step_abi(void);
int crane_model_size(void);
int crane_model_ngen(void);

/* x' = f(x, u): CraneModel.evaluate(x, u). Returns 0, or 1 for a singular mass matrix
 * (then xdot is NaN). */
int crane_rhs(const crane_model *m, const double *x, const double *u, double *xdot);

/* crane_rhs plus the diagnostics (d may be NULL). */
int crane_evaluate(const crane_model *m, const double *x, const double *u, double *xdot,
                   crane_diag *d);
int crane_diag_size(void);

/* One communication step of length h: CraneSimulator.step's RK4 loop on equal
 * sub-steps no longer than sub_step (<= 0: m->max_step). x_new may alias x. Returns
 * the number of sub-steps (> 0), or -1 if a mass matrix was singular (the result is
 * then NaN, like a non-finite solution). */
int crane_step(const crane_model *m, const double *x, const double *u, double h, double sub_step,
               double *x_new);

/* crane_step with its first RK4 stage k1 = f(x, u) given (k1 may be NULL). */
int crane_step_from(const crane_model *m, const double *x, const double *u, double h,
                    double sub_step, const double *k1, double *x_new);

/* ---- crane_outputs.c ---------------------------------------------------------------- */

/* CraneModel.carried_weight: the weight the supports carry */
double crane_carried_weight(const crane_model *m, int on_ground, double f_rope);

/* The output vector o[CRANE_NOUT] of CraneSimulator._compute_outputs at state x with
 * inputs u (tipped: the stability.tipped latch), indexed by crane_output_index.h.
 * Returns 1 if every output is finite, else 0. */
int crane_outputs(const crane_model *m, const double *x, const double *u, int tipped, double *o);

int crane_advance_info_size(void);

/* The whole of CraneSimulator.step on the native path: the step's checks
 * (crane_check_step: h, inputs finite), crane_step, the finiteness and max-lift
 * checks, then (only on success) the new state written to x, the tipping latch and
 * the outputs at the new state written to o. Returns a CRANE_ADVANCE_* code; info may
 * be NULL. */
int crane_advance(const crane_model *m, double *x, const double *u, double h, double sub_step,
                  int tipped, double *o, crane_advance_info *info);

/* ---- crane_checks.c ----------------------------------------------------------------- */

/* The checks before a communication step from t to t + h, one definition for every
 * caller (crane_advance, the FMU shim's fast path, a standalone FMU; the Python slaves
 * make the same checks with the same CRANE_STEP_TIME_TOLERANCE, and their messages):
 * h positive and finite; t where the last step ended, |t - t_last| <= tolerance *
 * max(1, |t_last|); each of the n_u inputs u finite and, where lower and upper are
 * given (not NULL), within [lower[i], upper[i]]. Returns CRANE_CHECK_OK or the first
 * check that fails; *bad (if bad is not NULL) is then the failing input's index, else
 * -1. */
int crane_check_step(double t, double t_last, double h, int n_u, const double *u,
                     const double *lower, const double *upper, int *bad);

#endif
