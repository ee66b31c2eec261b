/* Native communication step of the truck crane.
 *
 * A line-by-line mirror of truck_crane/forces.py, CraneModel.evaluate/rope/_command
 * (model.py) and the RK4 loop of CraneSimulator.step (simulator.py); the table of
 * correspondences is in truck_crane/native.py. Keep the section order and the
 * arithmetic order of the Python code so that both agree to rounding. No
 * -ffast-math: IEEE semantics are part of the contract.
 */
#include <math.h>
#include <string.h>

#include "crane_step.h"

#define NQ CRANE_NQ
#define NX CRANE_NX
#define NG CRANE_NGEN
#define NJ (3 * CRANE_NQ)          /* columns of J reshaped (NGEN, 3 NQ) */

/* generated/crane_eom.c */
void crane_generators(const double *q, const double *qd, const double *p, double *r, double *J, double *gam);
void crane_potential(const double *q, const double *p, double *V, double *dV);
void crane_dissipation(const double *q, const double *qd, const double *p, double *Phi, double *dPhi);
void crane_cylinder(const double *q, const double *p, double *lc, double *dlc, double *ddlc);

int crane_step_abi(void) { return CRANE_STEP_ABI; }
int crane_model_size(void) { return (int)sizeof(crane_model); }
int crane_model_ngen(void) { return CRANE_NGEN; }
int crane_diag_size(void) { return (int)sizeof(crane_diag); }

/* Python's max(a, b) for floats: a unless b > a. */
static double max_py(double a, double b) { return b > a ? b : a; }

/* Python's min(a, b) for floats: a unless b < a. */
static double min_py(double a, double b) { return b < a ? b : a; }

/* ---- forces.py ------------------------------------------------------------------ */

/* forces.unilateral_spring: F = max(0, k x + c min(1, x / ramp) xdot) for x > 0; the
 * damper ramps in over the first DAMPING_RAMP of compression (ramp 0: full at once). */
static void unilateral_spring(double x, double xdot, double k, double c, double ramp,
                              double *f_out, double *stored, double *p_diss)
{
    double f, ce;
    if (x <= 0.0) {
        *f_out = 0.0; *stored = 0.0; *p_diss = 0.0;
        return;
    }
    ce = x >= ramp ? c : c * x / ramp;
    f = k * x + ce * xdot;
    if (f < 0.0)
        f = 0.0;
    *f_out = f;
    *stored = 0.5 * k * x * x;
    *p_diss = (f - k * x) * xdot;
}

/* forces.coulomb: regularized Coulomb friction opposing v. */
static double coulomb(double v, double f_c, double eps)
{
    return f_c != 0.0 ? f_c * tanh(v / eps) : 0.0;
}

/* forces.rope_stiffness: k = n^2 EA / (n l_u + l_dead), dk/dl_u. */
static void rope_stiffness(double l_u, int falls, double ea, double dead, double *k, double *dk)
{
    double den = falls * max_py(l_u, 1e-3) + dead;
    *k = (double)(falls * falls) * ea / den;
    *dk = -(*k) * falls / den;
}

/* forces.follower: rate-limited speed follower with end stops (braking curve less the
 * follower's lag); *stop = at_end_stop. */
static double follower(double v_cmd, double q, double v, double lo, double hi,
                       double a_max, double tau, int *stop)
{
    double target = v_cmd;
    /* distance left after the follower's lag (v tau) has been travelled */
    double up = sqrt(2.0 * a_max * max_py(hi - q - max_py(v, 0.0) * tau, 0.0));
    double dn = sqrt(2.0 * a_max * max_py(q - lo + min_py(v, 0.0) * tau, 0.0));
    double a;
    if (target > up)
        target = up;
    else if (target < -dn)
        target = -dn;
    a = (target - v) / tau;
    if (a > a_max)
        a = a_max;
    else if (a < -a_max)
        a = -a_max;
    *stop = (v_cmd > 0.0 && hi - q < 1e-3) || (v_cmd < 0.0 && q - lo < 1e-3);
    return a;
}

/* ---- model.py ------------------------------------------------------------------- */

/* CraneModel.lead: lead line tip -> winch drum, its length d and gradient dd/dq. */
static double model_lead(const crane_model *m, const double *r, const double *J, double *dd)
{
    const double *r0 = r + 3 * m->g_origin, *rt = r + 3 * m->g_tip;
    const double *J0 = J + m->g_origin * NJ, *Jt = J + m->g_tip * NJ;
    const double *dr = m->drum;
    double dv[3], n[3], d;
    int i, j;
    for (i = 0; i < 3; i++)
        dv[i] = r0[i] + (r[3 * 1 + i] * dr[0] + r[3 * 2 + i] * dr[1] + r[3 * 3 + i] * dr[2]) - rt[i];
    d = sqrt(dv[0] * dv[0] + dv[1] * dv[1] + dv[2] * dv[2]);
    for (i = 0; i < 3; i++)
        n[i] = dv[i] / d;
    for (j = 0; j < NQ; j++) {
        double s = 0.0;
        for (i = 0; i < 3; i++) {
            const int c = i * NQ + j;
            const double Jd = J0[c] + (dr[0] * J[1 * NJ + c] + dr[1] * J[2 * NJ + c] + dr[2] * J[3 * NJ + c]);
            s += n[i] * (Jd - Jt[c]);
        }
        dd[j] = s;
    }
    return d;
}

/* CraneModel.rope: rope force on the hook and its energy split. The stretch includes
 * the lead-line change per fall, (d - d_ref) / n. */
static void model_rope(const crane_model *m, double q13, double qd13, double l_u, double v_w,
                       double d, double dd_dt, const double *u,
                       double *f, double *stored, double *p_d, double *p_in)
{
    if (m->hoist_mode == CRANE_ELASTIC) {
        double k, dk, c, s, sdot, sp;
        rope_stiffness(l_u, m->falls, m->rope_EA, m->rope_dead, &k, &dk);
        c = 2.0 * m->rope_zeta * sqrt(k * m->m_hook_load);
        s = q13 + (d - m->lead_ref) / m->falls - l_u;
        sdot = qd13 + dd_dt / m->falls + v_w;
        unilateral_spring(s, sdot, k, c, m->damping_ramp, f, stored, p_d);
        sp = max_py(s, 0.0);
        *p_in = *f * v_w - 0.5 * dk * pow(sp, 2.0) * v_w;
        return;
    }
    if (m->hoist_mode == CRANE_FORCE) {
        double fr = max_py(u[6], 0.0);
        *f = fr; *stored = 0.0; *p_d = 0.0; *p_in = -fr * (qd13 + dd_dt / m->falls);
        return;
    }
    *f = 0.0; *stored = 0.0; *p_d = 0.0; *p_in = 0.0;   /* kinematic: constraint reaction */
}

/* CraneModel._command: speed command of kinematic drive coordinate i. */
static double drive_command(const crane_model *m, int i, const double *u)
{
    switch (i) {
    case 11: return u[0];
    case 12: return u[2];
    case 13: return -u[5];          /* positive hoist command shortens q13 */
    case 15: return u[7];
    default: break;
    }
    if (!m->tyres)
        return 0.0;
    return i == 16 ? u[9] : u[10];
}

/* numpy.linalg.solve for the small dense system A y = b (A n x n, row major, both
 * overwritten; y returned in b): LU with partial pivoting. Returns 0, 1 if singular. */
/* Solve A x = b in place for symmetric positive definite A (the mass matrix of the
 * free coordinates) by Cholesky, A = L L^T, using the lower triangle. Returns 1 if A is
 * not positive definite (singular), else 0. */
CRANE_CLONES
static int solve_cholesky(int n, double *A, double *b)
{
    int i, j, k;
    for (j = 0; j < n; j++) {
        const double *aj = A + j * n;
        double d = aj[j];
        for (k = 0; k < j; k++)
            d -= aj[k] * aj[k];
        if (!(d > 0.0))
            return 1;
        d = sqrt(d);
        A[j * n + j] = d;
        /* four rows at a time: four independent sums, each in the order of the one-row
         * loop below (same bits), so that they overlap instead of waiting on each other */
        for (i = j + 1; i + 3 < n; i += 4) {
            double *a0 = A + i * n, *a1 = a0 + n, *a2 = a1 + n, *a3 = a2 + n;
            double s0 = a0[j], s1 = a1[j], s2 = a2[j], s3 = a3[j];
            for (k = 0; k < j; k++) {
                const double c = aj[k];
                s0 -= a0[k] * c;
                s1 -= a1[k] * c;
                s2 -= a2[k] * c;
                s3 -= a3[k] * c;
            }
            a0[j] = s0 / d;
            a1[j] = s1 / d;
            a2[j] = s2 / d;
            a3[j] = s3 / d;
        }
        for (; i < n; i++) {
            double s = A[i * n + j];
            for (k = 0; k < j; k++)
                s -= A[i * n + k] * aj[k];
            A[i * n + j] = s / d;
        }
    }
    for (i = 0; i < n; i++) {                 /* L y = b */
        double s = b[i];
        for (k = 0; k < i; k++)
            s -= A[i * n + k] * b[k];
        b[i] = s / A[i * n + i];
    }
    for (i = n - 1; i >= 0; i--) {            /* L^T x = y */
        double s = b[i];
        for (k = i + 1; k < n; k++)
            s -= A[k * n + i] * b[k];
        b[i] = s / A[i * n + i];
    }
    return 0;
}

static double dot(int n, const double *a, const double *b)
{
    double s = 0.0;
    int i;
    for (i = 0; i < n; i++)
        s += a[i] * b[i];
    return s;
}

/* CraneModel._evaluate: x' and, if d is not NULL, the diagnostics dict; slack: the
 * rigid rope's q13 free (CraneModel.drives_slack); *pull: the rigid rope's
 * -reaction[13] (0 if not taut). */
CRANE_CLONES
static int evaluate_rope(const crane_model *m, const double *x, const double *u, double *xdot,
                         crane_diag *d, int slack, double *pull)
{
    const double *q = x, *qd = x + NQ;
    const double l_u = x[CRANE_I_LU], v_w = x[CRANE_I_VW];
    double r[NG * 3], J[NG * NJ], gam[NG * 3];
    double M[NQ * NQ], h[NQ], V, dV[NQ], Phi, dPhi[NQ], lc, dlc, ddlc, vel[NG * 3];
    double Q[NQ], fr[NQ], drive_in[NQ], qdd[NQ], a_kin[NQ], f[NQ];
    double Mff[NQ * NQ], rhs[NQ], lam[NQ];
    int singular = 0;
    double p_diss, p_in = 0.0, stored = 0.0, a_w;
    double f_rope, e, pd, pi, s_force[4];
    int i, j, k, on_ground = 0, at_stop = 0, stop;
    int nk = m->n_kin, nf = m->n_free;
    const int *kin = m->kin, *fre = m->free_;
    int kin_s[NQ], free_s[NQ];

    if (slack) {                /* q13 moves from the kinematic to the free coordinates */
        int a = 0, b = 0;
        for (i = 0; i < NQ; i++) {
            int is_kin = 0;
            for (j = 0; j < m->n_kin; j++)
                is_kin |= m->kin[j] == i;
            if (is_kin && i != 13)
                kin_s[a++] = i;
            else if (!is_kin || i == 13)
                free_s[b++] = i;
        }
        nk = a;
        nf = b;
        kin = kin_s;
        fre = free_s;
    }

    /* generators, mass matrix M = M_chassis + J^T W J, h = J^T W gamma */
    crane_generators(q, qd, m->p, r, J, gam);
    crane_mass_matrix(m->W, m->M_chassis, r, J, gam, M, h);
    crane_potential(q, m->p, &V, dV);
    crane_dissipation(q, qd, m->p, &Phi, dPhi);
    crane_cylinder(q, m->p, &lc, &dlc, &ddlc);
    /* generator velocities: the load's always (contact), all only for diagnostics */
    for (k = (d != NULL ? 0 : 3 * m->g_load); k < (d != NULL ? 3 * NG : 3 * m->g_load + 3); k++)
        vel[k] = dot(NQ, J + k * NQ, qd);
    for (i = 0; i < NQ; i++)
        Q[i] = -dV[i] - dPhi[i];
    p_diss = dot(NQ, qd, dPhi);
    /* structural damping per mode (truck_crane.modal_damping): Q -= C qd; the load off
     * its rope (slack) carries none (q9, q10, q13: LOAD_COORDS) */
    {
        double qd_s[NQ];
        const double *qc = qd;
        if (slack) {
            memcpy(qd_s, qd, sizeof qd_s);
            qd_s[9] = qd_s[10] = qd_s[13] = 0.0;
            qc = qd_s;
        }
        for (i = 0; i < NQ; i++) {
            double cq;
            if (slack && (i == 9 || i == 10 || i == 13))
                continue;
            cq = dot(NQ, m->C_modal + i * NQ, qc);
            Q[i] -= cq;
            p_diss += qd[i] * cq;
        }
    }

    /* supports S0..S3 (unilateral, q0..q3) */
    for (i = 0; i < 4; i++) {
        double fs;
        unilateral_spring(q[i], qd[i], m->k_sup, m->c_sup, m->damping_ramp, &fs, &e, &pd);
        s_force[i] = fs;
        Q[i] -= fs;
        stored += e;
        p_diss += pd;
    }

    /* rope: falls between tip and load (q13) and the lead line tip -> drum */
    if (m->hoist_mode != CRANE_KINEMATIC) {
        double dd[NQ], d, t_line;
        d = model_lead(m, r, J, dd);
        model_rope(m, q[13], qd[13], l_u, v_w, d, dot(NQ, dd, qd), u, &f_rope, &e, &pd, &pi);
        Q[13] -= f_rope;
        t_line = f_rope / m->falls;
        for (j = 0; j < NQ; j++)
            Q[j] -= t_line * dd[j];
    } else {
        f_rope = 0.0; e = 0.0; pd = 0.0; pi = 0.0;
    }
    stored += e;
    p_diss += pd;
    p_in += pi;

    /* load on the ground: unilateral normal spring-damper, regularized friction */
    {
        const double zq = r[3 * m->g_load + 2];
        on_ground = zq < m->ground_contact_z;
        if (on_ground) {
            const double vz = vel[3 * m->g_load + 2];
            const double vx = vel[3 * m->g_load + 0], vy = vel[3 * m->g_load + 1];
            const double *Jl = J + m->g_load * NJ;
            double fn, vh, mu, fvec[3], k_el;
            unilateral_spring(m->ground_contact_z - zq, -vz, m->ground_k, m->ground_c, m->damping_ramp,
                              &fn, &e, &pd);
            vh = sqrt(vx * vx + vy * vy + pow(m->eps_slide, 2.0));
            mu = m->ground_mu * fn / vh;
            fvec[0] = -mu * vx;
            fvec[1] = -mu * vy;
            fvec[2] = fn;
            for (j = 0; j < NQ; j++)
                Q[j] += fvec[0] * Jl[j] + fvec[1] * Jl[NQ + j] + fvec[2] * Jl[2 * NQ + j];
            stored += e;
            k_el = m->ground_k * (m->ground_contact_z - zq);
            p_diss += -(fn - k_el) * vz + mu * (vx * vx + vy * vy);
        }
    }

    /* wind on load and boom (optional extension) */
    if (u[13] != 0.0) {
        const double wind = u[13];
        const double pw = 0.5 * m->air_density * wind * fabs(wind);
        const double *Jl = J + m->g_load * NJ, *Jb = J + m->g_boom_mid * NJ;
        for (j = 0; j < NQ; j++) {
            const double dl = m->wind_cos * Jl[j] + m->wind_sin * Jl[NQ + j] + 0.0 * Jl[2 * NQ + j];
            const double db = m->wind_cos * Jb[j] + m->wind_sin * Jb[NQ + j] + 0.0 * Jb[2 * NQ + j];
            const double qw = pw * (m->wind_load_area * dl + m->wind_boom_area * db);
            Q[j] += qw;
            p_in += qw * qd[j];
        }
    }

    /* drive friction (both modes) and drive inputs (force modes) */
    memset(fr, 0, sizeof fr);
    fr[11] = coulomb(qd[11], m->slew_friction, m->eps_rot) + m->slew_viscous * qd[11];
    fr[12] = coulomb(qd[12], m->luff_friction, m->eps_rot);
    fr[15] = coulomb(qd[15], m->tele_friction, m->eps_lin);
    if (m->hoist_mode == CRANE_FORCE)
        fr[13] = coulomb(qd[13], m->hoist_friction, m->eps_lin);
    if (m->tyres) {
        /* the weight the tyres carry: a load on the ground only through the rope */
        const double f_carried = m->hoist_mode != CRANE_KINEMATIC ? f_rope : m->weight_hook_load;
        const double f_roll = m->rolling_resistance * crane_carried_weight(m, on_ground, f_carried);
        fr[16] = coulomb(qd[16], f_roll, m->eps_lin);
        fr[17] = coulomb(qd[17], f_roll, m->eps_lin);
    }
    for (j = 0; j < NQ; j++)
        Q[j] -= fr[j];
    p_diss += dot(NQ, fr, qd);
    memset(drive_in, 0, sizeof drive_in);
    if (m->slew_mode == CRANE_FORCE)
        drive_in[11] = u[1];
    if (m->luff_mode == CRANE_FORCE)
        drive_in[12] = u[3] * dlc + u[4];
    if (m->tele_mode == CRANE_FORCE)
        drive_in[15] = u[8];
    if (m->tyres && m->travel_mode == CRANE_FORCE) {
        drive_in[16] = u[11];
        drive_in[17] = u[12];
    }
    for (j = 0; j < NQ; j++)
        Q[j] += drive_in[j];
    p_in += dot(NQ, drive_in, qd);

    /* prescribed accelerations of kinematic drives; winch speed follower */
    for (j = 0; j < nk; j++) {
        const int ii = kin[j];
        a_kin[j] = follower(drive_command(m, ii, u), q[ii], qd[ii], m->lo[ii], m->hi[ii],
                            m->accel[ii], m->tau, &stop);
        at_stop |= stop;
    }
    if (m->hoist_mode != CRANE_FORCE) {
        /* rigid rope: the paid-out length, which q13 follows while the rope is taut */
        a_w = -follower(-u[5], l_u, -v_w, m->rope_min, m->rope_max, m->hoist_max_accel, m->tau, &stop);
        at_stop |= stop;
    } else {
        a_w = 0.0;
    }

    /* partition solve: qdd[kin] prescribed, M_ff qdd[free] = f[free] - M_fk a_kin */
    for (i = 0; i < NQ; i++)
        f[i] = Q[i] - h[i];
    for (j = 0; j < nk; j++)
        qdd[kin[j]] = a_kin[j];
    for (i = 0; i < nf; i++) {
        double s = 0.0;
        for (j = 0; j < nf; j++)
            Mff[i * nf + j] = M[fre[i] * NQ + fre[j]];
        for (j = 0; j < nk; j++)
            s += M[fre[i] * NQ + kin[j]] * a_kin[j];
        rhs[i] = f[fre[i]] - s;
    }
    if (solve_cholesky(nf, Mff, rhs) != 0) {
        for (i = 0; i < nf; i++)
            rhs[i] = NAN;
        singular = 1;
    }
    for (i = 0; i < nf; i++)
        qdd[fre[i]] = rhs[i];
    /* generalized forces the kinematic drives supply, and their power */
    *pull = 0.0;
    for (j = 0; j < nk; j++) {
        const int ii = kin[j];
        lam[j] = dot(NQ, M + ii * NQ, qdd) - f[ii];
        p_in += lam[j] * qd[ii];
        if (ii == 13 && m->hoist_mode == CRANE_KINEMATIC)
            *pull = -lam[j];
    }

    memcpy(xdot, qd, NQ * sizeof(double));
    memcpy(xdot + NQ, qdd, NQ * sizeof(double));
    xdot[CRANE_I_LU] = -v_w;
    xdot[CRANE_I_VW] = a_w;
    xdot[CRANE_I_ED] = p_diss;
    xdot[CRANE_I_EI] = p_in;
    if (singular)
        for (i = 0; i < NX; i++)
            xdot[i] = NAN;
    if (d != NULL) {
        double Mqd[NQ];
        memcpy(d->M, M, sizeof M);
        for (i = 0; i < NQ; i++)
            Mqd[i] = dot(NQ, M + i * NQ, qd);
        d->T = 0.5 * dot(NQ, qd, Mqd);
        d->V = V + stored;
        memcpy(d->support, s_force, sizeof s_force);
        memset(d->drive, 0, sizeof d->drive);
        for (j = 0; j < nk; j++)
            d->drive[kin[j]] = lam[j];
        if (m->hoist_mode == CRANE_KINEMATIC)   /* 0 when slack; taut, the stage never pushes */
            f_rope = *pull > 0.0 ? *pull : 0.0;
        for (i = 0; i < NQ; i++)
            d->drive[i] += drive_in[i];
        d->rope = f_rope;
        memcpy(d->r, r, sizeof r);
        memcpy(d->vel, vel, sizeof vel);
        d->lc = lc;
        d->dlc = dlc;
        d->on_ground = on_ground;
        d->at_stop = at_stop;
        memcpy(d->Q, Q, sizeof Q);
        memcpy(d->h, h, sizeof h);
    }
    return singular;
}

/* CraneModel.rope_stage: the rigid rope slack while the tip-load distance is short of
 * the rope length or opening on it, or where the taut rope's reaction would push;
 * *slack set, x' (and d) of that state. Returns 1 for a singular mass matrix. */
static int rope_stage(const crane_model *m, const double *x, const double *u, double *xdot,
                      crane_diag *d, int *slack)
{
    double pull;
    int r;
    if (x[CRANE_I_LU] - x[13] > 0.0 || -x[CRANE_I_VW] - x[NQ + 13] > 0.0) {
        *slack = 1;
        return evaluate_rope(m, x, u, xdot, d, 1, &pull);
    }
    r = evaluate_rope(m, x, u, xdot, d, 0, &pull);
    if (pull >= 0.0) {
        *slack = 0;
        return r;
    }
    *slack = 1;
    return evaluate_rope(m, x, u, xdot, d, 1, &pull);
}

/* CraneModel.evaluate: x' and, if d is not NULL, the diagnostics dict. */
int crane_evaluate(const crane_model *m, const double *x, const double *u, double *xdot,
                   crane_diag *d)
{
    double pull;
    int slack;
    if (m->hoist_mode == CRANE_KINEMATIC)
        return rope_stage(m, x, u, xdot, d, &slack);
    return evaluate_rope(m, x, u, xdot, d, 0, &pull);
}

/* CraneModel.evaluate(x, u) without diagnostics. */
int crane_rhs(const crane_model *m, const double *x, const double *u, double *xdot)
{
    return crane_evaluate(m, x, u, xdot, NULL);
}

/* CraneSimulator._rigid_rope_after: the rigid rope after a sub-step, x in place. Taut:
 * the winch's length and speed are q13's. Slack, once the tip-load distance reaches the
 * rope length: a plastic impact along q13 (the other kinematic drives held) leaves the
 * load moving with the winch; dissipated: 0.5 rel^2 / (M_ff^-1)_13,13 (Carnot), the
 * rest of the change of T is work of the winch and the drives held (input). */
static int rigid_rope_after(const crane_model *m, double *x, int slack)
{
    double r[NG * 3], J[NG * NJ], gam[NG * 3], M[NQ * NQ], h[NQ];
    double A[NQ * NQ], y[NQ], Mqd[NQ], target, rel, t0, t1, scale, loss;
    double *qd = x + NQ;
    int free_s[NQ], nf = 0, i, j, jj = -1;
    if (!slack) {
        x[CRANE_I_LU] = x[13];
        x[CRANE_I_VW] = -x[NQ + 13];
        return 0;
    }
    if (x[CRANE_I_LU] - x[13] > 0.0)
        return 0;
    x[CRANE_I_LU] = x[13];
    target = -x[CRANE_I_VW];
    rel = x[NQ + 13] - target;          /* > 0: the load moves away from the tip */
    if (!(rel > 0.0))
        return 0;
    crane_generators(x, qd, m->p, r, J, gam);
    crane_mass_matrix(m->W, m->M_chassis, r, J, gam, M, h);
    for (i = 0; i < NQ; i++) {          /* CraneModel.drives_slack.free, in order */
        int is_kin = 0;
        for (j = 0; j < m->n_kin; j++)
            is_kin |= m->kin[j] == i;
        if (!is_kin || i == 13) {
            if (i == 13)
                jj = nf;
            free_s[nf++] = i;
        }
    }
    for (i = 0; i < nf; i++) {
        for (j = 0; j < nf; j++)
            A[i * nf + j] = M[free_s[i] * NQ + free_s[j]];
        y[i] = i == jj ? 1.0 : 0.0;
    }
    if (solve_cholesky(nf, A, y) != 0)
        return 1;
    for (i = 0; i < NQ; i++)
        Mqd[i] = dot(NQ, M + i * NQ, qd);
    t0 = 0.5 * dot(NQ, qd, Mqd);
    scale = rel / y[jj];
    for (i = 0; i < nf; i++)
        qd[free_s[i]] -= scale * y[i];
    qd[13] = target;
    for (i = 0; i < NQ; i++)
        Mqd[i] = dot(NQ, M + i * NQ, qd);
    t1 = 0.5 * dot(NQ, qd, Mqd);
    loss = 0.5 * rel * rel / y[jj];
    x[CRANE_I_ED] += loss;
    x[CRANE_I_EI] += t1 - t0 + loss;
    return 0;
}

/* ---- simulator.py --------------------------------------------------------------- */

/* CraneSimulator.step: classical RK4 on equal sub-steps no longer than sub_step (the
 * simulator's stability-bounded sub-step; <= 0: solver.max_step). */
int crane_step(const crane_model *m, const double *x, const double *u, double h, double sub_step,
               double *x_new)
{
    return crane_step_from(m, x, u, h, sub_step, NULL, x_new);
}

/* crane_step with the first stage k1 = f(x, u) given (NULL: evaluated here). */
int crane_step_from(const crane_model *m, const double *x, const double *u, double h,
                    double sub_step, const double *k1_given, double *x_new)
{
    double xs[NX], xt[NX], k1[NX], k2[NX], k3[NX], k4[NX];
    double nd = ceil(h / (sub_step > 0.0 ? sub_step : m->max_step) - 1e-9);
    int n = nd > 1.0 ? (int)nd : 1, s, i, bad = 0;
    const double dt = h / n;
    const int rigid = m->hoist_mode == CRANE_KINEMATIC;
    int slack = 0;
    double pull;
    memcpy(xs, x, sizeof xs);
    for (s = 0; s < n; s++) {
        /* rigid rope: taut or slack for the whole sub-step, as at its start (no reuse) */
        if (rigid)
            bad |= rope_stage(m, xs, u, k1, NULL, &slack);
        else if (s == 0 && k1_given != NULL)
            memcpy(k1, k1_given, sizeof k1);
        else
            bad |= crane_rhs(m, xs, u, k1);
        for (i = 0; i < NX; i++) xt[i] = xs[i] + 0.5 * dt * k1[i];
        bad |= evaluate_rope(m, xt, u, k2, NULL, slack, &pull);
        for (i = 0; i < NX; i++) xt[i] = xs[i] + 0.5 * dt * k2[i];
        bad |= evaluate_rope(m, xt, u, k3, NULL, slack, &pull);
        for (i = 0; i < NX; i++) xt[i] = xs[i] + dt * k3[i];
        bad |= evaluate_rope(m, xt, u, k4, NULL, slack, &pull);
        for (i = 0; i < NX; i++)
            xs[i] = xs[i] + (dt / 6.0) * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        if (rigid)
            bad |= rigid_rope_after(m, xs, slack);
    }
    memcpy(x_new, xs, sizeof xs);
    return bad ? -1 : n;
}
