/* Mass matrix and velocity-product terms of the truck crane through the upper frame.
 *
 * Mirror of the first block of CraneModel.evaluate (model.py: M = M_chassis +
 * J^T W J, h = J^T W gamma over the generators), in rigid-body form; see below.
 */
#include <string.h>

#include "crane_step.h"

#define NQ CRANE_NQ
#define NG CRANE_NGEN
#define NJ (3 * CRANE_NQ)          /* columns of J reshaped (NGEN, 3 NQ) */

/* M = M_chassis + sum_ab W_ab J_a^T J_b and h = sum_ab W_ab J_a^T gamma_b through the
 * upper-structure frame (rigid-body form), for the
 * generator layout of derivation.kinematics.generators: 0 the frame origin o, 1..3 its
 * axis vectors (the columns of R), 4..13 the boom points and the tip, o + R b_k with b_k
 * depending on the boom coordinates only, 14 the load; W is the rigid upper block
 * (0..3) and point masses. With Omega_c = (dR/dq_c) R^T = [w_c]x, a boom point moves
 * with J_k[:, c] = Jo_c + w_c x d_k (d_k = r_k - o) in the frame coordinates c and with
 * its own J_k[:, b] in the boom coordinates b, so that, with the totals m, first moment
 * s and inertia I (about o, ground axes) of upper structure and boom points,
 *   M_ce = m Jo_c.Jo_e + Jo_c.(w_e x s) + Jo_e.(w_c x s) + w_c.(I w_e)
 *   M_cb = Jo_c.P_b + w_c.L_b,  P_b = sum m_k J_k[:, b],  L_b = sum m_k d_k x J_k[:, b]
 *   M_bb' = sum m_k J_k[:, b].J_k[:, b'],  plus m_load J_load^T J_load and M_chassis.
 * About 3,000 multiply-adds instead of one row update per nonzero of J (about 40 %
 * fewer instructions); tests compare it with the generic sum of CraneModel.evaluate.
 * NativeStepper checks the generator layout before it uses the library. */
enum { G_ORIGIN = 0, G_AXIS = 1, G_POINT0 = 4, G_POINT_END = 14, G_LOAD = 14 };
static const int FRAME_COLS[] = {0, 1, 2, 3, 4, 5, 6, 11, 14, 16, 17};   /* o and R move */
static const int BOOM_COLS[] = {7, 8, 12, 15};                            /* b_k moves */
#define N_FC 11
#define N_BC 4

static void cross(const double *a, const double *b, double *c)
{
    c[0] = a[1] * b[2] - a[2] * b[1];
    c[1] = a[2] * b[0] - a[0] * b[2];
    c[2] = a[0] * b[1] - a[1] * b[0];
}

CRANE_CLONES
void crane_mass_matrix(const double *W, const double *M_chassis, const double *r,
                       const double *J, const double *gam, double *M, double *h)
{
    double jo[N_FC][3], w[N_FC][3], ws[N_FC][3], Iw[N_FC][3];
    double P[N_BC][3], L[N_BC][3], Z[G_POINT_END - G_POINT0][N_BC][3];
    double R[3][3], Sg[3][3], I[3][3], s[3], m, tr, Wg[3 * NG];
    const double *o = r + 3 * G_ORIGIN;
    int a, b, c, e, i, j, k;

    for (i = 0; i < 3; i++)                    /* R[i][j] = axis j, component i */
        for (j = 0; j < 3; j++)
            R[i][j] = r[3 * (G_AXIS + j) + i];
    /* upper structure: m_u, first moment R s_u, second moments R S_u R^T */
    m = W[0];
    for (i = 0; i < 3; i++) {
        s[i] = 0.0;
        for (j = 0; j < 3; j++)
            s[i] += R[i][j] * W[1 + j];
    }
    for (i = 0; i < 3; i++)
        for (j = 0; j < 3; j++) {
            double v = 0.0;
            for (a = 0; a < 3; a++)
                for (b = 0; b < 3; b++)
                    v += R[i][a] * W[(1 + a) * NG + 1 + b] * R[j][b];
            Sg[i][j] = v;
        }
    tr = Sg[0][0] + Sg[1][1] + Sg[2][2];
    for (i = 0; i < 3; i++)
        for (j = 0; j < 3; j++)
            I[i][j] = (i == j ? tr : 0.0) - Sg[i][j];
    /* boom points: add to m, s, I; their boom-coordinate columns */
    memset(P, 0, sizeof P);
    memset(L, 0, sizeof L);
    for (k = G_POINT0; k < G_POINT_END; k++) {
        const double mk = W[k * NG + k];
        double dk[3], d2;
        for (i = 0; i < 3; i++)
            dk[i] = r[3 * k + i] - o[i];
        d2 = dk[0] * dk[0] + dk[1] * dk[1] + dk[2] * dk[2];
        m += mk;
        for (i = 0; i < 3; i++) {
            s[i] += mk * dk[i];
            for (j = 0; j < 3; j++)
                I[i][j] += mk * ((i == j ? d2 : 0.0) - dk[i] * dk[j]);
        }
        for (b = 0; b < N_BC; b++) {
            double *zk = Z[k - G_POINT0][b], dz[3];
            for (i = 0; i < 3; i++)
                zk[i] = J[k * NJ + i * NQ + BOOM_COLS[b]];
            cross(dk, zk, dz);
            for (i = 0; i < 3; i++) {
                P[b][i] += mk * zk[i];
                L[b][i] += mk * dz[i];
            }
        }
    }
    /* frame columns: Jo_c and w_c = axial(dR_c R^T), dR_c[:, j] = J_axis_j[:, c] */
    for (c = 0; c < N_FC; c++) {
        const int col = FRAME_COLS[c];
        double dR[3][3];
        for (i = 0; i < 3; i++) {
            jo[c][i] = J[G_ORIGIN * NJ + i * NQ + col];
            for (j = 0; j < 3; j++)
                dR[i][j] = J[(G_AXIS + j) * NJ + i * NQ + col];
        }
        w[c][0] = dR[2][0] * R[1][0] + dR[2][1] * R[1][1] + dR[2][2] * R[1][2];
        w[c][1] = dR[0][0] * R[2][0] + dR[0][1] * R[2][1] + dR[0][2] * R[2][2];
        w[c][2] = dR[1][0] * R[0][0] + dR[1][1] * R[0][1] + dR[1][2] * R[0][2];
        cross(w[c], s, ws[c]);
        for (i = 0; i < 3; i++)
            Iw[c][i] = I[i][0] * w[c][0] + I[i][1] * w[c][1] + I[i][2] * w[c][2];
    }
    /* M = M_chassis + load + frame blocks (each entry written once, then mirrored) */
    {
        const double mL = W[G_LOAD * NG + G_LOAD];
        const double *JL = J + G_LOAD * NJ;
        for (i = 0; i < NQ; i++)
            for (j = i; j < NQ; j++)
                M[i * NQ + j] = M_chassis[i * NQ + j]
                    + mL * (JL[i] * JL[j] + JL[NQ + i] * JL[NQ + j] + JL[2 * NQ + i] * JL[2 * NQ + j]);
    }
    for (c = 0; c < N_FC; c++)
        for (e = c; e < N_FC; e++) {
            const int ic = FRAME_COLS[c], ie = FRAME_COLS[e];
            double v = 0.0;
            for (i = 0; i < 3; i++)
                v += m * jo[c][i] * jo[e][i] + jo[c][i] * ws[e][i] + jo[e][i] * ws[c][i] + w[c][i] * Iw[e][i];
            M[ic * NQ + ie] += v;               /* ic < ie: FRAME_COLS ascending */
        }
    for (c = 0; c < N_FC; c++)
        for (b = 0; b < N_BC; b++) {
            const int ic = FRAME_COLS[c], ib = BOOM_COLS[b];
            double v = 0.0;
            for (i = 0; i < 3; i++)
                v += jo[c][i] * P[b][i] + w[c][i] * L[b][i];
            M[(ic < ib ? ic : ib) * NQ + (ic < ib ? ib : ic)] += v;
        }
    for (b = 0; b < N_BC; b++)
        for (e = b; e < N_BC; e++) {
            double v = 0.0;
            for (k = 0; k < G_POINT_END - G_POINT0; k++) {
                const double mk = W[(G_POINT0 + k) * NG + G_POINT0 + k];
                v += mk * (Z[k][b][0] * Z[k][e][0] + Z[k][b][1] * Z[k][e][1] + Z[k][b][2] * Z[k][e][2]);
            }
            M[BOOM_COLS[b] * NQ + BOOM_COLS[e]] += v;
        }
    for (i = 1; i < NQ; i++)
        for (j = 0; j < i; j++)
            M[i * NQ + j] = M[j * NQ + i];
    /* h = sum_a J_a^T (W gamma)_a, whole rows (vectorizable) */
    for (a = 0; a < NG; a++)
        for (i = 0; i < 3; i++) {
            double v = 0.0;
            if (a < G_POINT0)
                for (b = 0; b < G_POINT0; b++)
                    v += W[a * NG + b] * gam[3 * b + i];
            else
                v = W[a * NG + a] * gam[3 * a + i];
            Wg[3 * a + i] = v;
        }
    memset(h, 0, NQ * sizeof(double));
    for (k = 0; k < 3 * NG; k++) {
        const double g = Wg[k], *Jk = J + k * NQ;
        for (j = 0; j < NQ; j++)
            h[j] += Jk[j] * g;
    }
}
