/* The RK4 sub-step, in C: truck_crane/substep.py (and linearize.py's parts of it).
 *
 *     crane_substep.c            Python
 *     first_order_matrix()       linearize.first_order_matrix
 *     crane_rk4_step_limit()     linearize.rk4_step_limits, per eigenvalue
 *     modes()                    substep._modes (np.linalg.eig: crane_eigen)
 *     cause_name()               substep._name / _COORD_PARAMETERS
 *     impact_modes()             substep.impact_modes (np.roots: crane_quadratic_roots)
 *     hanging_state()            substep.hanging_state
 *     crane_choose_sub_step()    substep.choose_sub_step
 *     crane_sub_step_warning()   substep.warn_if_tiny's text
 *
 * A mode's cause is the parameter behind the coordinate with the largest kinetic share
 * |conj(v_k) (M v)_k| of its eigenvector: the same for an eigenvector scaled by any
 * complex number (so the sign and phase of the vectors do not matter) and for both
 * members of a complex pair.
 */
#ifdef _WIN32
#define __USE_MINGW_ANSI_STDIO 1   /* printf as C99 says (msvcrt: 3-digit exponents) */
#endif
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "crane_build.h"
#include "crane_linalg.h"
#include "crane_params_table.h"

#define NQ CRANE_NQ
#define NX CRANE_NX
#define N2 (2 * CRANE_NQ)
#define V(name) (s->par[CRANE_PAR_##name])

/* substep.STABILITY_MARGIN, RESOLUTION, TINY (crane_params_table.h, generated) */
#define STABILITY_MARGIN CRANE_STABILITY_MARGIN
#define RESOLVE_ROPE CRANE_RESOLVE_ROPE
#define RESOLVE_CONTACT CRANE_RESOLVE_CONTACT
#define RESOLVE_HANGING CRANE_RESOLVE_HANGING
#define RESOLVE_IMPACT CRANE_RESOLVE_IMPACT
#define TINY CRANE_TINY_SUB_STEP

/* every limit the sub-step takes: the modes at the start and hanging, the drive lag,
 * the hook-load oscillators (at most 2 x 2 NQ + 1 + 6) */
#define MAX_LIMITS (2 * N2 + 8)

typedef struct limit_list {
    int n;
    double re[MAX_LIMITS], im[MAX_LIMITS], resolve[MAX_LIMITS];
    const char *cause[MAX_LIMITS];
    int coord[MAX_LIMITS];         /* for "the mode of qN"; -1 otherwise */
} limit_list;

static void set_msg(char *msg, size_t n, const char *text)
{
    if (msg != NULL && n > 0)
        snprintf(msg, n, "%s", text);
}

static void add_limit(limit_list *l, double re, double im, const char *cause, int coord, double resolve)
{
    if (l->n >= MAX_LIMITS)
        return;
    l->re[l->n] = re;
    l->im[l->n] = im;
    l->cause[l->n] = cause;
    l->coord[l->n] = coord;
    l->resolve[l->n] = resolve;
    l->n++;
}

/* ---- linearize.rk4_step_limits ----------------------------------------------------- */

/* |R(z)| > max(1, |exp z|) + 1e-12 with R RK4's amplification factor, in numpy's
 * arithmetic: z**2 = z z, z**3 = z (z z), z**4 = (z z)(z z), and complex / 6 as
 * multiplication by 1/6 (numpy divides by a real through its reciprocal) */
static int outside(double t, double rr, double ri)
{
    const double zr = t * rr, zi = t * ri;
    const double z2r = zr * zr - zi * zi, z2i = zr * zi + zi * zr;
    const double z3r = zr * z2r - zi * z2i, z3i = zr * z2i + zi * z2r;
    const double z4r = z2r * z2r - z2i * z2i, z4i = z2r * z2i + z2i * z2r;
    const double c2 = 1.0 / 2.0, c6 = 1.0 / 6.0, c24 = 1.0 / 24.0;
    const double Rr = (((1.0 + zr) + z2r * c2) + z3r * c6) + z4r * c24;
    const double Ri = (((0.0 + zi) + z2i * c2) + z3i * c6) + z4i * c24;
    const double ex = exp(zr), e = hypot(ex * cos(zi), ex * sin(zi));
    const double bound = (isnan(e) ? e : (e > 1.0 ? e : 1.0)) + 1e-12;   /* np.maximum keeps NaN */
    return hypot(Rr, Ri) > bound;
}

/* The largest step for which RK4 amplifies the mode re + i im no more than the exact
 * solution does (infinite where it never limits): the first crossing of the boundary
 * along the eigenvalue's ray, bracketed on linspace(0.01, 4, 400) of h |lambda| and
 * refined by 40 bisections. */
double crane_rk4_step_limit(double re, double im)
{
    const double mag = hypot(re, im), step = (4.0 - 0.01) / 399;
    double scl, rr, ri, lo, hi;
    int k, first = -1;
    if (!(mag > 0.0))
        return mag == 0.0 ? HUGE_VAL : mag;
    scl = 1.0 / mag;               /* numpy's complex / real */
    rr = re * scl;
    ri = fabs(im * scl);           /* conjugates share the search */
    for (k = 0; k < 400 && first < 0; k++) {
        const double t = k == 399 ? 4.0 : k * step + 0.01;
        if (outside(t, rr, ri))
            first = k;
    }
    if (first < 0)
        return HUGE_VAL;
    hi = first == 399 ? 4.0 : first * step + 0.01;
    lo = first > 0 ? (first - 1) * step + 0.01 : 0.0;
    for (k = 0; k < 40; k++) {
        const double mid = 0.5 * (lo + hi);
        if (outside(mid, rr, ri))
            hi = mid;
        else
            lo = mid;
    }
    return lo / mag;
}

/* ---- the modes of the linearization ------------------------------------------------ */

/* linearize.first_order_matrix: A over [q_free, qd_free] by central differences of
 * qdd (step 1e-7), row major (2 nf x 2 nf) */
static void first_order_matrix(const crane_model *m, const double *x0, double *A)
{
    const int nf = m->n_free, n2 = 2 * nf;
    const double h = 1e-7;
    double u[CRANE_NU], xp[NX], xm[NX], fp[NX], fm[NX];
    int i, j, side;
    memset(u, 0, sizeof u);
    memset(A, 0, sizeof(double) * n2 * n2);
    for (i = 0; i < nf; i++)
        A[i * n2 + nf + i] = 1.0;
    for (j = 0; j < nf; j++)
        for (side = 0; side < 2; side++) {
            const int off = side == 0 ? 0 : NQ, col = side == 0 ? j : nf + j;
            memcpy(xp, x0, sizeof xp);
            memcpy(xm, x0, sizeof xm);
            xp[off + m->free_[j]] += h;
            xm[off + m->free_[j]] -= h;
            crane_rhs(m, xp, u, fp);
            crane_rhs(m, xm, u, fm);
            for (i = 0; i < nf; i++)
                A[(nf + i) * n2 + col] = (fp[NQ + m->free_[i]] - fm[NQ + m->free_[i]]) / (2 * h);
        }
}

/* substep._name: the stiffest parameter behind coordinate c's mode, or NULL ("the mode
 * of qN") */
static const char *cause_name(const crane_model_store *s, int c)
{
    const crane_param_info *t = crane_param_table();
    int a = -1, b = -1;
    switch (c) {
    case 0: case 1: case 2: case 3:
        if (s->m.tyres)
            a = CRANE_PAR_tyre_stiffness;
        else
            a = CRANE_PAR_ground_stiffness, b = CRANE_PAR_outrigger_stiffness;
        break;
    case 4: a = CRANE_PAR_chassis_front_beam_EI; break;
    case 5: a = CRANE_PAR_chassis_rear_beam_EI; break;
    case 6: a = CRANE_PAR_chassis_long_beam_EI, b = CRANE_PAR_chassis_torsion_stiffness; break;
    case 7: a = CRANE_PAR_boom_EI_horizontal; break;
    case 8: a = CRANE_PAR_boom_EI_vertical; break;
    case 13: a = CRANE_PAR_hoist_rope_EA; break;
    case 14: a = CRANE_PAR_bearing_stiffness; break;
    default: return NULL;
    }
    if (b >= 0 && s->par[b] > s->par[a])   /* Python's max: the first of equals */
        a = b;
    return t[a].name;
}

/* substep._modes: the eigenvalues of the linearization at x and, per eigenvalue, the
 * free coordinate with the largest kinetic share in its mode; appended to l, with
 * resolution bounds for the impact-load modes if impact. */
static int modes(const crane_model_store *ms, const crane_model_store *names, const double *x, int impact,
                 limit_list *l, char *msg, size_t n)
{
    const crane_model *m = &ms->m;
    const int nf = m->n_free, n2 = 2 * nf;
    double *A, *vr, *vi, *wr, *wi, Mf[NQ * NQ], u[CRANE_NU], xdot[NX];
    crane_diag d;
    int i, j, k, rc;
    A = malloc(sizeof(double) * (size_t)(3 * n2 * n2 + 2 * n2));
    if (A == NULL) {
        set_msg(msg, n, "out of memory for the sub-step's modes");
        return 1;
    }
    vr = A + n2 * n2;
    vi = vr + n2 * n2;
    wr = vi + n2 * n2;
    wi = wr + n2;
    first_order_matrix(m, x, A);
    rc = crane_eigen(n2, A, wr, wi, vr, vi);
    if (rc != 0) {
        free(A);
        set_msg(msg, n, rc == CRANE_LINALG_BAD_ARGUMENT ? "Array must not contain infs or NaNs"
                                                         : "Eigenvalues did not converge");
        return 1;
    }
    memset(u, 0, sizeof u);
    crane_evaluate(m, x, u, xdot, &d);
    for (i = 0; i < nf; i++)
        for (j = 0; j < nf; j++)
            Mf[i * nf + j] = d.M[m->free_[i] * NQ + m->free_[j]];
    for (j = 0; j < n2; j++) {
        double best = -1.0;
        int arg = 0, c;
        for (k = 0; k < nf; k++) {   /* |conj(v_k) (M v)_k| over the position part */
            double ar = 0.0, ai = 0.0, sr, si, share;
            for (i = 0; i < nf; i++) {
                ar += Mf[k * nf + i] * vr[i * n2 + j];
                ai += Mf[k * nf + i] * vi[i * n2 + j];
            }
            sr = vr[k * n2 + j] * ar + vi[k * n2 + j] * ai;
            si = vr[k * n2 + j] * ai - vi[k * n2 + j] * ar;
            share = hypot(sr, si);
            if (share > best) {    /* np.argmax: the first largest */
                best = share;
                arg = k;
            }
        }
        c = m->free_[arg];
        add_limit(l, wr[j], wi[j], cause_name(names, c), c,
                  impact && (c == 7 || c == 8 || c == 14) ? RESOLVE_IMPACT : HUGE_VAL);
    }
    free(A);
    return 0;
}

/* forces.rope_stiffness's k */
static double rope_k(double l_u, int falls, double ea, double dead)
{
    const double den = falls * (1e-3 > l_u ? 1e-3 : l_u) + dead;   /* Python's max(l_u, 1e-3) */
    return (double)(falls * falls) * ea / den;
}

/* substep._oscillator_roots, appended with their cause and resolution bound */
static void oscillator(limit_list *l, double m, double c, double k, const char *cause, double resolve)
{
    if (k > 0) {
        double re[2], im[2];
        crane_quadratic_roots(m, c, k, re, im);
        add_limit(l, re[0], im[0], cause, -1, resolve);
        add_limit(l, re[1], im[1], cause, -1, resolve);
    } else {
        add_limit(l, -c / m, 0.0, cause, -1, resolve);
    }
}

/* substep.impact_modes: the hook load bouncing on the rope and on the ground contact;
 * resolved (not only kept stable) where a run excites them hard */
static void impact_modes(const crane_model_store *s, const double *x0, limit_list *l)
{
    const crane_model *mo = &s->m;
    const double m = mo->m_hook_load, k_g = V(load_ground_stiffness), c_g = V(load_ground_damping);
    const int case_ = (int)V(load_lift_case), on_ground = case_ == 2 || case_ == 3;
    const int elastic = mo->hoist_mode == CRANE_ELASTIC;
    double k_start = 0.0, c_start = 0.0;
    const char *key;
    if (elastic) {
        const double ea = V(hoist_rope_EA), dead = V(hoist_dead_length), zeta = V(hoist_damping_ratio);
        /* k = n^2 EA / (n l_u + l_dead) is largest at the shortest rope the winch allows */
        const double k_min = rope_k(CRANE_ROPE_MIN, mo->falls, ea, dead);
        k_start = rope_k(x0[CRANE_I_LU], mo->falls, ea, dead);
        c_start = 2.0 * zeta * sqrt(k_start * m);
        oscillator(l, m, 2.0 * zeta * sqrt(k_min * m), k_min, "hoist.rope_EA",
                   on_ground ? RESOLVE_ROPE : HUGE_VAL);
        if (!on_ground)            /* the hanging load's rope mode, which the hoist rings */
            oscillator(l, m, c_start, k_start, "hoist.rope_EA", RESOLVE_HANGING);
    }
    if (c_g * c_g > 4 * m * k_g)
        key = "load.ground_damping";   /* overdamped: the damper's root -c/m limits */
    else
        key = k_g >= k_start ? "load.ground_stiffness" : "hoist.rope_EA";
    /* at lift-off the rope is near its start length */
    oscillator(l, m, c_g + c_start, k_g + k_start, key, on_ground ? RESOLVE_CONTACT : HUGE_VAL);
}

/* substep.hanging_state + _modes: the modes with the load hanging on the taut rope
 * (none if there is no such state: its EquilibriumError / ParameterError is caught) */
static int hanging_modes(const crane_model_store *s, limit_list *l, char *msg, size_t n)
{
    double par[CRANE_NPAR], x[NX], u[CRANE_NU];
    char ignored[256];
    crane_model_store *hang;
    int rc = 0;
    memcpy(par, s->par, sizeof par);
    par[CRANE_PAR_load_lift_case] = 1.0;
    par[CRANE_PAR_load_ground_level] = crane_param_table()[CRANE_PAR_load_ground_level].min;   /* NO_GROUND */
    hang = crane_model_new(par, ignored, sizeof ignored);
    if (hang == NULL)
        return 0;
    if (crane_initial_state(hang, x, u, ignored, sizeof ignored) == 0)
        rc = modes(hang, s, x, 0, l, msg, n);
    crane_model_free(hang);
    return rc;
}

int crane_choose_sub_step(crane_model_store *s, const double *x0, double *h, char *cause, size_t cause_n,
                          char *msg, size_t n)
{
    limit_list *l;
    double best = HUGE_VAL;
    int i, arg = -1, case_;
    if (s == NULL || s->par == NULL || x0 == NULL || h == NULL || cause == NULL || cause_n == 0) {
        set_msg(msg, n, "crane_choose_sub_step: no model, state or result");
        return 1;
    }
    if (s->m.n_free < 1 || s->m.n_free > NQ) {
        set_msg(msg, n, "crane_choose_sub_step: no free coordinates");
        return 1;
    }
    l = malloc(sizeof *l);
    if (l == NULL) {
        set_msg(msg, n, "out of memory for the sub-step");
        return 1;
    }
    l->n = 0;
    case_ = (int)V(load_lift_case);
    /* an impact load (lift case 4) rings the boom and bearing modes hard: resolved */
    if (modes(s, s, x0, case_ == 4, l, msg, n) != 0) {
        free(l);
        return 1;
    }
    if ((case_ == 2 || case_ == 3) && s->m.hoist_mode == CRANE_ELASTIC && hanging_modes(s, l, msg, n) != 0) {
        free(l);
        return 1;
    }
    if (s->m.n_kin > 0)            /* a speed follower: first-order lag */
        add_limit(l, -1.0 / s->m.tau, 0.0, "drive.time_constant", -1, HUGE_VAL);
    impact_modes(s, x0, l);
    for (i = 0; i < l->n; i++) {
        const double mag = hypot(l->re[i], l->im[i]);
        const double stab = STABILITY_MARGIN * crane_rk4_step_limit(l->re[i], l->im[i]);
        const double res = l->resolve[i] / (mag > 1e-300 ? mag : 1e-300);
        const double b = isnan(stab) || isnan(res) ? NAN : (res < stab ? res : stab);
        if (isnan(b)) {            /* np.argmin: the first NaN */
            arg = i;
            best = b;
            break;
        }
        if (arg < 0 || b < best) {
            best = b;
            arg = i;
        }
    }
    if (arg < 0 || best >= V(solver_max_step)) {
        *h = V(solver_max_step);
        snprintf(cause, cause_n, "solver.max_step");
    } else {
        *h = best;
        if (l->cause[arg] != NULL)
            snprintf(cause, cause_n, "%s", l->cause[arg]);
        else
            snprintf(cause, cause_n, "the mode of q%d", l->coord[arg]);
    }
    free(l);
    return 0;
}

int crane_sub_step_warning(const crane_model_store *s, double h, const char *cause, char *msg, size_t n)
{
    char what[160];
    int k;
    set_msg(msg, n, "");
    if (s == NULL || s->par == NULL || cause == NULL || !(h < TINY))
        return 0;
    k = crane_param_index(cause);
    if (k >= 0)
        snprintf(what, sizeof what, "%s = %g", cause, s->par[k]);
    else
        snprintf(what, sizeof what, "%s", cause);
    if (msg != NULL && n > 0)
        snprintf(msg, n, "%s forces an RK4 sub-step of %.3g ms (%.0f sub-steps per second of simulated "
                         "time); the run will be slow", what, h * 1e3, ceil(1.0 / h));
    return 1;
}
