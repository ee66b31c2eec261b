/* The static equilibrium at the start, in C: truck_crane/statics.py.
 *
 *     crane_statics.c           statics.py
 *     static_rope_length()      static_rope_length
 *     place_load(), set_rope()  initial_state's place_load, set_rope
 *     residual(), jacobian()    initial_state's residual, jacobian
 *     newton()                  newton
 *     root_fallback()           _scipy_root (scipy.optimize.root "hybr": crane_hybrj,
 *                               crane_powell.c, MINPACK's hybrj as scipy runs it)
 *     side_lifted(), small()    _side_lifted, _small
 *     found_at()                found_at (what a failed solve's closest point shows)
 *     crane_initial_state()     initial_state
 *     crane_unloaded_q8()       unloaded_static_state(model)[0][8]
 *
 * The residual is the same C evaluation (crane_evaluate) as the Python statics'
 * native one; tests/test_native_start.py compares the results.
 */
#ifdef _WIN32
#define __USE_MINGW_ANSI_STDIO 1   /* printf as C99 says (msvcrt: 3-digit exponents) */
#endif
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "crane_build.h"
#include "crane_format.h"
#include "crane_linalg.h"
#include "crane_params_table.h"

/* generated/crane_eom.c */
void crane_generators(const double *q, const double *qd, const double *p, double *r, double *J, double *gam);

#define NQ CRANE_NQ
#define NX CRANE_NX
#define NG CRANE_NGEN
#define MAX_UNKNOWN 12             /* ELASTIC_COORDS and the sway angles */
#define V(name) (s->par[CRANE_PAR_##name])

/* statics.RESIDUAL_TOL: every force residual below this share of the weight */
#define RESIDUAL_TOL CRANE_RESIDUAL_TOL
static const int ELASTIC_COORDS[10] = {0, 1, 2, 3, 4, 5, 6, 7, 8, 14};

typedef struct statics {
    const crane_model_store *s;
    int lift_case, n;              /* n unknowns, their coordinates in unknown */
    int unknown[MAX_UNKNOWN];
    double x[NX], u[CRANE_NU];     /* the start; inputs (hoist force in force mode) */
    double rope_force;
    crane_diag d;                  /* diagnostics of the last evaluation */
} statics;

static void set_msg(char *msg, size_t n, const char *text)
{
    if (msg != NULL && n > 0)
        snprintf(msg, n, "%s", text);
}

/* Python's format(v, ".3g") (nan without a sign) */
static void format_3g(double v, char *buf, size_t n)
{
    if (isnan(v))
        snprintf(buf, n, "nan");
    else
        snprintf(buf, n, "%.3g", v);
}

static void evaluate(statics *st, const double *x)
{
    double xdot[NX];
    crane_evaluate(&st->s->m, x, st->u, xdot, &st->d);
}

/* static_rope_length: unstretched length giving rope force `force` at length q13 */
static double static_rope_length(const crane_model_store *s, double q13, double force)
{
    const int n = s->m.falls;
    const double ea = V(hoist_rope_EA), dead = V(hoist_dead_length);
    return ((double)(n * n) * ea * q13 - force * dead) / ((double)(n * n) * ea + force * n);
}

/* a grounded load's unknown is its contact force share: q13 follows the boom tip */
static void place_load(statics *st, double *xv)
{
    const crane_model_store *s = st->s;
    if (st->lift_case == 2 || st->lift_case == 3) {
        evaluate(st, xv);              /* the tip does not depend on q13 */
        xv[13] = st->d.r[3 * CRANE_G_TIP + 2] - s->m.ground_contact_z + xv[13] * s->m.weight / V(load_ground_stiffness);
    }
}

static void set_rope(statics *st, double *xv)
{
    const crane_model_store *s = st->s;
    place_load(st, xv);
    if (s->m.hoist_mode == CRANE_ELASTIC) {
        /* rope length the falls see: q13 plus the lead-line change per fall */
        const double span = xv[13] + (crane_lead_length(&s->m, xv) - s->m.lead_ref) / s->m.falls;
        if (st->lift_case == 3)
            xv[CRANE_I_LU] = span + V(hoist_initial_slack);
        else
            xv[CRANE_I_LU] = static_rope_length(s, span, st->rope_force);
    }
}

static void residual(void *ctx, const double *y, double *r)
{
    statics *st = ctx;
    double xv[NX];
    int i;
    memcpy(xv, st->x, sizeof xv);
    for (i = 0; i < st->n; i++)
        xv[st->unknown[i]] = y[i];
    set_rope(st, xv);
    evaluate(st, xv);
    for (i = 0; i < st->n; i++) {
        const int c = st->unknown[i];
        r[i] = (st->d.Q[c] - st->d.h[c]) / st->s->m.weight;
    }
}

/* initial_state's jacobian: central differences, absolute step 1e-7; row major */
static void jacobian(void *ctx, const double *y, double *J)
{
    const statics *st = ctx;
    const double h = 1e-7;
    double yp[MAX_UNKNOWN], ym[MAX_UNKNOWN], rp[MAX_UNKNOWN], rm[MAX_UNKNOWN];
    int i, k;
    for (i = 0; i < st->n; i++) {
        memcpy(yp, y, sizeof(double) * st->n);
        memcpy(ym, y, sizeof(double) * st->n);
        yp[i] = y[i] + h;
        ym[i] = y[i] - h;
        residual(ctx, yp, rp);
        residual(ctx, ym, rm);
        for (k = 0; k < st->n; k++)
            J[k * st->n + i] = (rp[k] - rm[k]) / (2 * h);
    }
}

static int small(int n, const double *r)
{
    int i;
    for (i = 0; i < n; i++)
        if (!(fabs(r[i]) <= RESIDUAL_TOL))
            return 0;
    return 1;
}

/* two supports of one side (front, rear, left, right) off the ground */
static int side_lifted(const double *support)
{
    static const int pairs[4][2] = {{0, 1}, {2, 3}, {0, 2}, {1, 3}};
    int k;
    for (k = 0; k < 4; k++)
        if (support[pairs[k][0]] <= 0.0 && support[pairs[k][1]] <= 0.0)
            return 1;
    return 0;
}

/* statics.SOFT_LIMIT: a deflection beyond which the closest point is called soft */
#define SOFT_LIMIT 0.1

/* statics.found_at: what the closest point y (elastic coordinates first) of a failed
 * solve shows: a side of supports lifted (the crane tips), else the largest deflection
 * beyond SOFT_LIMIT (too soft), else neither; the same words */
static void found_at(const double *y, char *buf, size_t n)
{
    static const int pairs[4][2] = {{0, 1}, {2, 3}, {0, 2}, {1, 3}};
    static const char *const sides[4] = {"S0 and S1 (front)", "S2 and S3 (rear)", "S0 and S2 (left)",
                                         "S1 and S3 (right)"};
    static const char *const what[10][2] = {
        {"support S0 is compressed ", " m"}, {"support S1 is compressed ", " m"},
        {"support S2 is compressed ", " m"}, {"support S3 is compressed ", " m"},
        {"the front chassis beam deflects ", " m"}, {"the rear chassis beam deflects ", " m"},
        {"the longitudinal chassis beam deflects ", " m"},
        {"the boom tip dips ", " rad in the slewing plane"}, {"the boom tip dips ", " rad in the luffing plane"},
        {"the slewing bearing tilts ", " rad"}};
    double most = 1.0;
    int k, worst = -1;
    for (k = 0; k < 4; k++)
        if (y[pairs[k][0]] <= 0.0 && y[pairs[k][1]] <= 0.0) {
            snprintf(buf, n, "at the solver's closest point supports %s have lifted off: the crane tips",
                     sides[k]);
            return;
        }
    for (k = 0; k < 10; k++) {           /* the first largest; a NaN never counts */
        const double ratio = fabs(y[k]) / SOFT_LIMIT;
        if (ratio > most) {
            worst = k;
            most = ratio;
        }
    }
    if (worst >= 0)
        snprintf(buf, n, "at the solver's closest point no side of supports has lifted (it does "
                         "not tip) and %s%.2g%s: the structure is too soft for this load",
                 what[worst][0], fabs(y[worst]), what[worst][1]);
    else
        snprintf(buf, n, "at the solver's closest point no side of supports has lifted and every "
                         "deflection is small");
}

static double dot(int n, const double *a, const double *b)
{
    double s = 0.0;
    int i;
    for (i = 0; i < n; i++)
        s += a[i] * b[i];
    return s;
}

/* statics.newton: Newton steps with backtracking (Armijo) on |r|^2, the Jacobian by
 * forward differences (step 1e-7). 0 with the root in y, or 1 with the reason in why. */
static int newton(statics *st, double *y, char *why, size_t wn)
{
    const int n = st->n, max_iter = 40, max_halvings = 20;
    const double h = 1e-7;
    double r[MAX_UNKNOWN], J[MAX_UNKNOWN * MAX_UNKNOWN], dy[MAX_UNKNOWN], e[MAX_UNKNOWN];
    double re[MAX_UNKNOWN], y_new[MAX_UNKNOWN], r_new[MAX_UNKNOWN], f, f_new = 0.0, f_old;
    char num[32];
    int it, i, k, stalled = 0;
    residual(st, y, r);
    f = dot(n, r, r);
    for (it = 0; it < max_iter; it++) {
        double t = 1.0;
        int tries, descended = 0;
        if (f == 0.0)
            return 0;
        for (i = 0; i < n; i++) {
            memcpy(e, y, sizeof(double) * n);
            e[i] += h;
            residual(st, e, re);
            for (k = 0; k < n; k++)
                J[k * n + i] = (re[k] - r[k]) / h;
        }
        for (k = 0; k < n; k++)
            dy[k] = -r[k];
        if (crane_lu_solve(n, J, dy) != 0) {
            if (small(n, r))
                return 0;
            snprintf(why, wn, "singular Jacobian");
            return 1;
        }
        tries = small(n, r) ? 2 : max_halvings;
        for (k = 0; k < tries; k++) {
            for (i = 0; i < n; i++)
                y_new[i] = y[i] + t * dy[i];
            residual(st, y_new, r_new);
            f_new = dot(n, r_new, r_new);
            if (f_new <= (1.0 - 1e-4 * t) * f) {   /* sufficient decrease (grad f . dy = -2f) */
                descended = 1;
                break;
            }
            t *= 0.5;
        }
        if (!descended) {                          /* no descent: the floor, or no root */
            if (small(n, r))
                return 0;
            format_3g(sqrt(f), num, sizeof num);
            snprintf(why, wn, "no descent at |r| = %s", num);
            return 1;
        }
        memcpy(y, y_new, sizeof(double) * n);
        memcpy(r, r_new, sizeof(double) * n);
        f_old = f;
        f = f_new;
        if (small(n, r)) {
            if (f > 1e-6 * f_old)                  /* no longer quadratic: round-off floor */
                return 0;
        } else {
            stalled = f > 0.96 * f_old ? stalled + 1 : 0;   /* |r| down by < 2 % */
            if (stalled == 2) {
                format_3g(sqrt(f), num, sizeof num);
                snprintf(why, wn, "stalled at |r| = %s", num);
                return 1;
            }
        }
    }
    if (small(n, r))
        return 0;
    format_3g(sqrt(f), num, sizeof num);
    snprintf(why, wn, "%d iterations, |r| = %s", max_iter, num);
    return 1;
}

/* scipy.optimize.root's message for hybr's info code (scipy/optimize/_minpack_py.py) */
static void hybr_message(int info, int maxfev, double xtol, char *buf, size_t n)
{
    switch (info) {
    case 0: snprintf(buf, n, "Improper input parameters were entered."); break;
    case 1: snprintf(buf, n, "The solution converged."); break;
    case 2: snprintf(buf, n, "The number of calls to function has reached maxfev = %d.", maxfev); break;
    case 3:
        snprintf(buf, n, "xtol=%f is too small, no further improvement in the approximate\n"
                         " solution is possible.", xtol);
        break;
    case 4:
        snprintf(buf, n, "The iteration is not making good progress, as measured by the \n"
                         " improvement from the last five Jacobian evaluations.");
        break;
    case 5:
        snprintf(buf, n, "The iteration is not making good progress, as measured by the \n"
                         " improvement from the last ten iterations.");
        break;
    default: snprintf(buf, n, "An error occurred."); break;
    }
}

/* statics._scipy_root: hybr from y (overwritten with its result); 1 if that is a root
 * (every residual small), else 0 with scipy's message in message */
static int root_fallback(statics *st, double *y, char *message, size_t mn)
{
    const double xtol = 1e-14;
    const int maxfev = 100 * (st->n + 1);      /* scipy's default for hybrj */
    double r[MAX_UNKNOWN];
    const int info = crane_hybrj(st->n, residual, jacobian, st, y, xtol, maxfev, 100.0, NULL);
    hybr_message(info, maxfev, xtol, message, mn);
    residual(st, y, r);
    return small(st->n, r);
}

/* unloaded_static_state: the static state of s's crane without its load (hook block
 * hanging, no ground under it) */
static int unloaded_state(const crane_model_store *s, double *x0, double *u0, char *msg, size_t n)
{
    double par[CRANE_NPAR];
    crane_model_store *helper;
    int rc;
    memcpy(par, s->par, sizeof par);
    par[CRANE_PAR_load_mass] = 0.0;
    par[CRANE_PAR_load_lift_case] = 1.0;
    par[CRANE_PAR_load_ground_level] = crane_param_table()[CRANE_PAR_load_ground_level].min;   /* NO_GROUND */
    helper = crane_model_new(par, msg, n);
    if (helper == NULL)
        return 1;
    rc = crane_initial_state(helper, x0, u0, msg, n);
    crane_model_free(helper);
    return rc;
}

int crane_unloaded_q8(const crane_model_store *s, double *q8, char *msg, size_t n)
{
    double x[NX], u[CRANE_NU];
    if (s == NULL || s->par == NULL || q8 == NULL) {
        set_msg(msg, n, "crane_unloaded_q8: no model or no result");
        return 1;
    }
    if (unloaded_state(s, x, u, msg, n) != 0)
        return 1;
    *q8 = x[8];
    return 0;
}

int crane_initial_state(crane_model_store *s, double *x0, double *u0, char *msg, size_t n)
{
    statics st;
    const crane_model *m;
    double y0[MAX_UNKNOWN], y[MAX_UNKNOWN], g;
    char why[96], message[192];
    int i;
    if (s == NULL || s->par == NULL || x0 == NULL || u0 == NULL) {
        set_msg(msg, n, "crane_initial_state: no model or no result");
        return 1;
    }
    m = &s->m;
    st.s = s;
    st.lift_case = (int)V(load_lift_case);
    if (st.lift_case == 4)         /* released at t = 0 from the unloaded static state */
        return unloaded_state(s, x0, u0, msg, n);
    g = V(environment_gravity);
    memset(st.x, 0, sizeof st.x);
    memset(st.u, 0, sizeof st.u);
    st.x[11] = V(slew_angle_start);
    st.x[12] = V(luff_angle_start);
    st.x[15] = V(boom_length_start);
    for (i = 0; i < 4; i++)
        st.x[i] = m->weight / (4 * m->k_sup);
    for (i = 0; i < 10; i++)
        st.unknown[i] = ELASTIC_COORDS[i];
    st.x[13] = V(hoist_rope_length_start);  /* cases 2, 3: any positive length, only the tip is used */
    if (st.lift_case == 1) {
        st.rope_force = m->m_hook_load * g;
        st.unknown[10] = 9;
        st.unknown[11] = 10;
        st.n = 12;
    } else {
        st.rope_force = st.lift_case == 2 ? V(load_initial_rope_force) : 0.0;
        st.unknown[10] = 13;
        st.n = 11;
    }
    if (m->hoist_mode == CRANE_FORCE)
        st.u[6] = st.rope_force;
    if (st.lift_case == 2 || st.lift_case == 3)
        /* start inside the contact (static compression), away from the kink of the law */
        st.x[13] = 1.5 * (m->m_hook_load * g - st.rope_force) / m->weight;
    for (i = 0; i < st.n; i++)
        y0[i] = y[i] = st.x[st.unknown[i]];
    /* judged by the force residual (relative to the weight), not by a solver's status */
    if (newton(&st, y, why, sizeof why) != 0) {
        memcpy(y, y0, sizeof y);
        if (!root_fallback(&st, y, message, sizeof message)) {
            char found[320];
            found_at(y, found, sizeof found);
            if (msg != NULL && n > 0)
                snprintf(msg, n, "no static equilibrium found (%s; %s); %s", why, message, found);
            return 1;
        }
    } else if (side_lifted(y)) {
        /* near the tipping load: Newton may rest on two supports of one side; the
         * standing equilibrium, if hybr finds one, is the crane's */
        double other[MAX_UNKNOWN];
        memcpy(other, y0, sizeof other);
        if (root_fallback(&st, other, message, sizeof message) && !side_lifted(other))
            memcpy(y, other, sizeof y);
    }
    for (i = 0; i < st.n; i++)
        st.x[st.unknown[i]] = y[i];
    set_rope(&st, st.x);
    if (st.lift_case == 1) {
        evaluate(&st, st.x);
        if (st.d.r[3 * CRANE_G_LOAD + 2] < m->ground_contact_z) {
            /* ParameterError(name, value, 0.5, the longest rope that keeps it hanging) */
            char value[CRANE_REPR_MAX];
            const double hi = V(hoist_rope_length_start) + st.d.r[3 * CRANE_G_LOAD + 2] - m->ground_contact_z;
            crane_repr(V(hoist_rope_length_start), value, sizeof value);
            if (msg != NULL && n > 0)
                snprintf(msg, n, "parameter hoist.rope_length_start = %s is outside the allowed range "
                                 "[%g, %g]", value, 0.5, hi);
            return 1;
        }
    }
    memcpy(x0, st.x, sizeof st.x);
    memcpy(u0, st.u, sizeof st.u);
    return 0;
}
