/* Native communication step of the truck crane: model constants and entry points.
 *
 * Mirror of truck_crane.model.CraneModel.evaluate and CraneSimulator.step; the table
 * of which C function mirrors which Python function is in truck_crane/native.py.
 * struct crane_model is filled once from Python (native.NativeStepper); its ctypes
 * twin there must list the same fields in the same order (checked through
 * crane_model_size()).
 */
#ifndef CRANE_STEP_H
#define CRANE_STEP_H

#define CRANE_STEP_ABI 11

#define CRANE_NQ 18            /* generalized coordinates */
#define CRANE_NX 40            /* state: q, qd, l_u, v_w, E_diss, E_in */
#define CRANE_NGEN 15          /* generators of the generated kinematics */
#define CRANE_NU 14            /* inputs (signals.INPUTS order) */
#define CRANE_I_LU 36
#define CRANE_I_VW 37
#define CRANE_I_ED 38
#define CRANE_I_EI 39
#define CRANE_NOUT 79           /* outputs (signals.OUTPUTS order) */

/* x86-64 function multiversioning for the right-hand side (GCC, ifunc: GNU/Linux): an
 * AVX2 clone where the CPU has it, the baseline elsewhere; no FMA ("avx2" does not
 * enable it; -ffp-contract=off), so both clones compute the same bits. The generated
 * kernels define the same macro (derivation/codegen.py). */
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && defined(__linux__)
#define CRANE_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define CRANE_CLONES
#endif

enum { CRANE_KINEMATIC = 0, CRANE_FORCE = 1, CRANE_ELASTIC = 2 };

typedef struct crane_model {
    /* arrays owned by the Python object that filled the struct */
    const double *p;           /* kinematic vector, P_NAMES order (model.kinematic_vector) */
    const double *W;           /* CRANE_NGEN x CRANE_NGEN moment matrix (CraneModel.W) */
    const double *M_chassis;   /* CRANE_NQ x CRANE_NQ constant chassis mass matrix */
    const double *C_modal;     /* CRANE_NQ x CRANE_NQ structural damping per mode (CraneModel.C_modal) */
    /* drives */
    double lo[CRANE_NQ], hi[CRANE_NQ], accel[CRANE_NQ];   /* CraneModel.limits / .accel */
    double tau;                /* drive.time_constant */
    double hoist_max_accel;    /* hoist.max_accel (winch follower) */
    double rope_min, rope_max; /* model.ROPE_MIN, ROPE_MAX */
    /* supports */
    double k_sup, c_sup;
    /* rope and lead line */
    double m_hook_load, rope_EA, rope_dead, rope_zeta;
    double drum[3];
    double lead_ref;           /* CraneModel.lead_ref: lead-line length at the start */
    /* load-ground contact */
    double ground_contact_z, ground_k, ground_c, ground_mu;
    /* wind */
    double air_density, wind_cos, wind_sin, wind_load_area, wind_boom_area;
    /* friction */
    double slew_friction, slew_viscous, luff_friction, tele_friction, hoist_friction;
    double rolling_resistance, weight;
    double eps_rot, eps_lin;   /* forces.EPS_ROT, EPS_LIN */
    double eps_slide;          /* forces.EPS_SLIDE: load sliding on the ground */
    double damping_ramp;       /* forces.DAMPING_RAMP: contact dampers ramp in over it */
    /* numerics */
    double max_step;           /* solver.max_step */
    /* outputs and the support-lift checks of CraneSimulator.step (crane_outputs.c) */
    double bearing_stiffness, bearing_beta;   /* bearing.stiffness, bearing.damping_beta */
    double max_lift, tip_lift;                /* stability.max_lift, stability.tip_lift */
    double q8_unloaded;        /* CraneModel.q8_unloaded: the paper's zero of q8 */
    double pad_area, allowable_pressure;      /* support.pad_area_* of the mode, ground.allowable_pressure */
    double weight_self, weight_hook_load;     /* CraneModel.weight_self, weight_hook_load */
    /* modes and indices */
    int hoist_mode, falls, tyres, slew_mode, luff_mode, tele_mode, travel_mode;
    int g_origin, g_tip, g_load, g_boom_mid;
    int n_kin, n_free;
    int kin[CRANE_NQ], free_[CRANE_NQ];
} crane_model;

/* The diagnostics dict of CraneModel.evaluate(x, u, diagnostics=True). */
typedef struct crane_diag {
    double M[CRANE_NQ * CRANE_NQ];
    double Q[CRANE_NQ], h[CRANE_NQ], drive[CRANE_NQ];
    double r[CRANE_NGEN * 3], vel[CRANE_NGEN * 3];
    double support[4];
    double V, T, rope, lc, dlc;
    int on_ground, at_stop;
} crane_diag;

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

/* The output vector o[CRANE_NOUT] of CraneSimulator._compute_outputs at state x with
 * inputs u (tipped: the stability.tipped latch). Returns 1 if every output is finite,
 * else 0. */
/* CraneModel.carried_weight: the weight the supports carry */
double crane_carried_weight(const crane_model *m, int on_ground, double f_rope);

int crane_outputs(const crane_model *m, const double *x, const double *u, int tipped, double *o);

/* crane_advance results: < 0 a failed step (the state is kept), >= 0 success with flags */
enum {
    CRANE_ADVANCE_BAD_INPUT = -1,     /* info->index: the first non-finite input */
    CRANE_ADVANCE_NON_FINITE = -2,    /* the solution became non-finite */
    CRANE_ADVANCE_LIFT = -3,          /* info->index, info->lift: a support lifted beyond max_lift */
    CRANE_ADVANCE_TIPPED = 1,         /* success flag: the stability.tipped latch is set */
    CRANE_ADVANCE_OUTPUTS_NAN = 2     /* success flag: an output is not finite */
};

typedef struct crane_advance_info {
    double lift;               /* largest support lift -min(q0..q3) of the new state */
    int index;                 /* see the result codes */
    int n_sub;                 /* RK4 sub-steps taken */
    /* First stage same as last: the outputs evaluate x' = f(x, u) at the new state;
     * the next advance() takes it as its first RK4 stage if its x and u are the same
     * bits (then the result is identical, one evaluation cheaper). Zero = empty. */
    int reuse_valid;           /* reuse_* hold a non-singular evaluation */
    int reused;                /* this advance() took its first stage from the cache */
    double reuse_x[CRANE_NX], reuse_u[CRANE_NU], reuse_xdot[CRANE_NX];
} crane_advance_info;
int crane_advance_info_size(void);

/* The whole of CraneSimulator.step on the native path: input check, crane_step, the
 * finiteness and max-lift checks, then (only on success) the new state written to x,
 * the tipping latch and the outputs at the new state written to o. Returns a result
 * code above; info may be NULL. */
int crane_advance(const crane_model *m, double *x, const double *u, double h, double sub_step,
                  int tipped, double *o, crane_advance_info *info);

#endif
