/* Structural damping per mode, in C: truck_crane/modal_damping.py.
 *
 *     crane_damping.c           Python
 *     stiffness_and_mass()      linearize.stiffness_and_mass (h = 1e-6, as the damping takes it)
 *     group_stiffness()         modal_damping.group_stiffness
 *     crane_modal_damping()     modal_damping.modal_damping_matrix (its C; the list of
 *                               (omega, zeta) is not needed by the start)
 *
 * K phi = omega^2 M phi by Cholesky M = L L^T and the symmetric eigenproblem of
 * L^-1 K L^-T (cyclic Jacobi, crane_linalg.c), Phi = L^-T Y mass-normalized. Each
 * mode's damping ratio is sum_e zeta_e (strain energy of group e) / omega^2, clipped
 * to [0, 1] per group, and C = M Phi diag(2 zeta omega) Phi^T M over the free
 * coordinates. The sign of an eigenvector does not matter (C is quadratic in it).
 */
#ifdef _WIN32
#define __USE_MINGW_ANSI_STDIO 1   /* printf as C99 says (msvcrt: 3-digit exponents) */
#endif
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "crane_build.h"
#include "crane_linalg.h"
#include "crane_params_table.h"

/* generated/crane_eom.c */
void crane_potential(const double *q, const double *p, double *V, double *dV);

#define NQ CRANE_NQ
#define NX CRANE_NX

/* modal_damping.GROUPS: the damping-ratio parameter of each element group and its
 * stiffnesses in the kinematic vector */
typedef struct element_group {
    int ratio;                     /* CRANE_PAR_* */
    int n, stiffness[4];           /* CRANE_P_* */
} element_group;

static const element_group GROUPS[3] = {
    {CRANE_PAR_chassis_damping_ratio, 4, {CRANE_P_EI_F, CRANE_P_EI_R, CRANE_P_EI_L, CRANE_P_k_tor}},
    {CRANE_PAR_bearing_damping_ratio, 1, {CRANE_P_c14, 0, 0, 0}},
    {CRANE_PAR_boom_damping_ratio, 2, {CRANE_P_EI_v, CRANE_P_EI_h, 0, 0}},
};

static void set_msg(char *msg, size_t n, const char *text)
{
    if (msg != NULL && n > 0)
        snprintf(msg, n, "%s", text);
}

/* Q - h at x with no inputs (the static forces) */
static void static_force(const crane_model *m, const double *x, double *f, crane_diag *d)
{
    double u[CRANE_NU], xdot[NX];
    int i;
    memset(u, 0, sizeof u);
    crane_evaluate(m, x, u, xdot, d);
    for (i = 0; i < NQ; i++)
        f[i] = d->Q[i] - d->h[i];
}

/* linearize.stiffness_and_mass: K = -d(Q - h)/dq by central differences (step h),
 * symmetrized, and M at x0, both over the free coordinates (nf x nf) */
static void stiffness_and_mass(const crane_model *m, const double *x0, double h, double *K, double *M)
{
    const int nf = m->n_free;
    double xp[NX], xm[NX], fp[NQ], fm[NQ], Kc[NQ * NQ];
    crane_diag d;
    int i, j;
    for (j = 0; j < nf; j++) {
        const int c = m->free_[j];
        memcpy(xp, x0, sizeof xp);
        memcpy(xm, x0, sizeof xm);
        xp[c] += h;
        xm[c] -= h;
        static_force(m, xp, fp, &d);
        static_force(m, xm, fm, &d);
        for (i = 0; i < nf; i++)
            Kc[i * nf + j] = -(fp[m->free_[i]] - fm[m->free_[i]]) / (2 * h);
    }
    for (i = 0; i < nf; i++)
        for (j = 0; j < nf; j++)
            K[i * nf + j] = 0.5 * (Kc[i * nf + j] + Kc[j * nf + i]);
    static_force(m, x0, fp, &d);
    for (i = 0; i < nf; i++)
        for (j = 0; j < nf; j++)
            M[i * nf + j] = d.M[m->free_[i] * NQ + m->free_[j]];
}

/* modal_damping.group_stiffness: the Hessian over the free coordinates of one group's
 * strain energy at q0 (the potential with gravity and the other stiffnesses zero) */
static void group_stiffness(const crane_model_store *s, const element_group *grp, const double *q0, double *Ke)
{
    const crane_model *m = &s->m;
    const int nf = m->n_free;
    const double h = 1e-7;
    double p[CRANE_NP], qp[NQ], qm[NQ], V, dVp[NQ], dVm[NQ], Kc[NQ * NQ];
    int g, k, i, j;
    memcpy(p, s->p, sizeof p);
    p[CRANE_P_g] = 0.0;
    for (g = 0; g < 3; g++)
        if (&GROUPS[g] != grp)
            for (k = 0; k < GROUPS[g].n; k++)
                p[GROUPS[g].stiffness[k]] = 0.0;
    for (j = 0; j < nf; j++) {
        const int c = m->free_[j];
        memcpy(qp, q0, sizeof qp);
        memcpy(qm, q0, sizeof qm);
        qp[c] += h;
        qm[c] -= h;
        crane_potential(qp, p, &V, dVp);
        crane_potential(qm, p, &V, dVm);
        for (i = 0; i < nf; i++)
            Kc[i * nf + j] = (dVp[m->free_[i]] - dVm[m->free_[i]]) / (2 * h);
    }
    for (i = 0; i < nf; i++)
        for (j = 0; j < nf; j++)
            Ke[i * nf + j] = 0.5 * (Kc[i * nf + j] + Kc[j * nf + i]);
}

int crane_modal_damping(crane_model_store *s, const double *x0, char *msg, size_t n)
{
    const crane_model *m;
    double x[NX], K[NQ * NQ], M[NQ * NQ], L[NQ * NQ], S[NQ * NQ], w2[NQ], Y[NQ * NQ];
    double Phi[NQ * NQ], Ke[NQ * NQ], MPhi[NQ * NQ], zeta[NQ], c2[NQ];
    int nf, i, j, k, g;
    if (s == NULL || s->par == NULL || x0 == NULL) {
        set_msg(msg, n, "crane_modal_damping: no model or no state");
        return 1;
    }
    m = &s->m;
    nf = m->n_free;
    if (nf < 1 || nf > NQ) {
        set_msg(msg, n, "crane_modal_damping: no free coordinates");
        return 1;
    }
    memcpy(x, x0, sizeof x);
    for (i = NQ; i < 2 * NQ; i++)  /* the configuration of x0, at rest */
        x[i] = 0.0;
    /* the model's own modal damping must be zero while K is taken */
    memset(s->C_modal, 0, sizeof s->C_modal);
    /* a step of 1e-6 (not 1e-7): the Python and native kernels give C alike to 1e-10 */
    stiffness_and_mass(m, x, 1e-6, K, M);
    memcpy(L, M, sizeof(double) * nf * nf);
    if (crane_cholesky(nf, L) != 0) {
        set_msg(msg, n, "Matrix is not positive definite");     /* numpy's LinAlgError */
        return 1;
    }
    /* S = L^-1 K L^-T: T = L^-1 K (in S), then S = L^-1 T^T (T^T = K L^-T) */
    for (j = 0; j < nf; j++)
        for (i = 0; i < nf; i++) {
            double t = K[i * nf + j];
            for (k = 0; k < i; k++)
                t -= L[i * nf + k] * S[k * nf + j];
            S[i * nf + j] = t / L[i * nf + i];
        }
    for (i = 0; i < nf; i++)       /* Y = S^T for the second solve */
        for (j = 0; j < nf; j++)
            Y[i * nf + j] = S[j * nf + i];
    for (j = 0; j < nf; j++)
        for (i = 0; i < nf; i++) {
            double t = Y[i * nf + j];
            for (k = 0; k < i; k++)
                t -= L[i * nf + k] * S[k * nf + j];
            S[i * nf + j] = t / L[i * nf + i];
        }
    for (i = 0; i < nf; i++)       /* numpy's eigh reads the lower triangle */
        for (j = i + 1; j < nf; j++)
            S[i * nf + j] = S[j * nf + i];
    if (crane_sym_eigen(nf, S, w2, Y) != 0) {
        set_msg(msg, n, "Eigenvalues did not converge");          /* numpy's LinAlgError */
        return 1;
    }
    /* Phi = L^-T Y: mass-normalized, Phi^T M Phi = I */
    for (j = 0; j < nf; j++)
        for (i = nf - 1; i >= 0; i--) {
            double t = Y[i * nf + j];
            for (k = i + 1; k < nf; k++)
                t -= L[k * nf + i] * Phi[k * nf + j];
            Phi[i * nf + j] = t / L[i * nf + i];
        }
    for (i = 0; i < nf; i++)
        zeta[i] = 0.0;
    for (g = 0; g < 3; g++) {
        const double z_e = s->par[GROUPS[g].ratio];
        if (z_e == 0.0)
            continue;
        group_stiffness(s, &GROUPS[g], x, Ke);
        for (j = 0; j < nf; j++) {  /* phi_j^T K_e phi_j as a share of omega_j^2 */
            double strain = 0.0, share;
            for (i = 0; i < nf; i++) {
                double t = 0.0;
                for (k = 0; k < nf; k++)
                    t += Ke[i * nf + k] * Phi[k * nf + j];
                strain += Phi[i * nf + j] * t;
            }
            share = w2[j] > 0.0 ? strain / w2[j] : 0.0;
            share = share < 0.0 ? 0.0 : (share > 1.0 ? 1.0 : share);   /* np.clip (NaN stays) */
            zeta[j] += z_e * share;
        }
    }
    for (j = 0; j < nf; j++)
        c2[j] = 2.0 * zeta[j] * sqrt(w2[j] > 0.0 ? w2[j] : 0.0);
    for (i = 0; i < nf; i++)       /* M Phi */
        for (j = 0; j < nf; j++) {
            double t = 0.0;
            for (k = 0; k < nf; k++)
                t += M[i * nf + k] * Phi[k * nf + j];
            MPhi[i * nf + j] = t;
        }
    for (i = 0; i < nf; i++)       /* C_free = (M Phi) diag(2 zeta omega) (M Phi)^T, symmetric */
        for (j = 0; j < nf; j++) {
            double a = 0.0, b = 0.0;
            for (k = 0; k < nf; k++) {
                a += MPhi[i * nf + k] * c2[k] * MPhi[j * nf + k];
                b += MPhi[j * nf + k] * c2[k] * MPhi[i * nf + k];
            }
            s->C_modal[m->free_[i] * NQ + m->free_[j]] = 0.5 * (a + b);
        }
    return 0;
}
