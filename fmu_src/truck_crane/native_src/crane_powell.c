/* MINPACK's hybrj (Powell's hybrid method: dogleg steps in a trust region, Broyden
 * rank-one updates of the QR factors of the Jacobian), the solver scipy.optimize.root
 * runs for method="hybr" with a Jacobian. The statics' fallback (crane_statics.c)
 * follows scipy's path with it: the same root from the same start, the same reasons
 * to stop (scipy's messages are keyed by its info code).
 *
 * A literal port of the Fortran (Moré, Garbow, Hillstrom, Argonne 1980): hybrj,
 * dogleg, qrfac (no pivoting), qform, r1updt, r1mpyq, enorm. Indices are kept 1-based
 * through the macros below so that each line can be read against the original.
 * mode 1 (scaling from the Jacobian's column norms), nprint 0.
 */
#include <float.h>
#include <math.h>
#include <stddef.h>

#include "crane_linalg.h"

#define NMAX CRANE_POWELL_NMAX

/* MINPACK enorm: the Euclidean norm without destructive underflow or overflow */
static double enorm(int n, const double *x)
{
    const double rdwarf = 3.834e-20, rgiant = 1.304e19, agiant = rgiant / n;
    double s1 = 0.0, s2 = 0.0, s3 = 0.0, x1max = 0.0, x3max = 0.0;
    int i;
    for (i = 0; i < n; i++) {
        const double xabs = fabs(x[i]);
        if (xabs > rdwarf && xabs < agiant) {
            s2 += xabs * xabs;
        } else if (xabs <= rdwarf) {
            if (xabs > x3max) {
                s3 = 1.0 + s3 * (x3max / xabs) * (x3max / xabs);
                x3max = xabs;
            } else if (xabs != 0.0) {
                s3 += (xabs / x3max) * (xabs / x3max);
            }
        } else {
            if (xabs > x1max) {
                s1 = 1.0 + s1 * (x1max / xabs) * (x1max / xabs);
                x1max = xabs;
            } else {
                s1 += (xabs / x1max) * (xabs / x1max);
            }
        }
    }
    if (s1 != 0.0)
        return x1max * sqrt(s1 + (s2 / x1max) / x1max);
    if (s2 != 0.0) {
        if (s2 >= x3max)
            return sqrt(s2 * (1.0 + (x3max / s2) * (x3max * s3)));
        return sqrt(x3max * ((s2 / x3max) + (x3max * s3)));
    }
    return x3max * sqrt(s3);
}

/* column-major n x n (lda n) and 1-based vectors */
#define A_(i, j) a[((i) - 1) + ((j) - 1) * lda]
#define V1(p, i) (p)[(i) - 1]

/* qrfac without pivoting (m = n): Householder QR of a; rdiag = diagonal of R, acnorm =
 * the column norms of the input */
static void qrfac(int n, double *a, int lda, double *rdiag, double *acnorm)
{
    int i, j, k;
    for (j = 1; j <= n; j++) {
        V1(acnorm, j) = enorm(n, &A_(1, j));
        V1(rdiag, j) = V1(acnorm, j);
    }
    for (j = 1; j <= n; j++) {
        double ajnorm = enorm(n - j + 1, &A_(j, j));
        if (ajnorm != 0.0) {
            if (A_(j, j) < 0.0)
                ajnorm = -ajnorm;
            for (i = j; i <= n; i++)
                A_(i, j) /= ajnorm;
            A_(j, j) += 1.0;
            for (k = j + 1; k <= n; k++) {
                double sum = 0.0, temp;
                for (i = j; i <= n; i++)
                    sum += A_(i, j) * A_(i, k);
                temp = sum / A_(j, j);
                for (i = j; i <= n; i++)
                    A_(i, k) -= temp * A_(i, j);
            }
        }
        V1(rdiag, j) = -ajnorm;
    }
}

/* qform (m = n): the orthogonal Q from qrfac's factored form, in a */
static void qform(int n, double *a, int lda, double *wa)
{
    int i, j, k, l;
    for (j = 2; j <= n; j++)
        for (i = 1; i <= j - 1; i++)
            A_(i, j) = 0.0;
    for (l = 1; l <= n; l++) {
        k = n - l + 1;
        for (i = k; i <= n; i++) {
            V1(wa, i) = A_(i, k);
            A_(i, k) = 0.0;
        }
        A_(k, k) = 1.0;
        if (V1(wa, k) == 0.0)
            continue;
        for (j = k; j <= n; j++) {
            double sum = 0.0, temp;
            for (i = k; i <= n; i++)
                sum += A_(i, j) * V1(wa, i);
            temp = sum / V1(wa, k);
            for (i = k; i <= n; i++)
                A_(i, j) -= temp * V1(wa, i);
        }
    }
}

/* dogleg: the convex combination of the Gauss-Newton and scaled gradient directions
 * that minimizes the model within the trust region delta; r upper triangular packed
 * by rows */
static void dogleg(int n, const double *r, const double *diag, const double *qtb, double delta,
                   double *x, double *wa1, double *wa2)
{
    const double epsmch = DBL_EPSILON;
    double qnorm, gnorm, sgnorm, alpha, temp, sum, bnorm;
    int i, j, k, l, jj = (n * (n + 1)) / 2 + 1;
    for (k = 1; k <= n; k++) {             /* the Gauss-Newton direction */
        j = n - k + 1;
        jj -= k;
        l = jj + 1;
        sum = 0.0;
        for (i = j + 1; i <= n; i++) {
            sum += V1(r, l) * V1(x, i);
            l++;
        }
        temp = V1(r, jj);
        if (temp == 0.0) {
            l = j;
            for (i = 1; i <= j; i++) {
                temp = fmax(temp, fabs(V1(r, l)));
                l += n - i;
            }
            temp = epsmch * temp;
            if (temp == 0.0)
                temp = epsmch;
        }
        V1(x, j) = (V1(qtb, j) - sum) / temp;
    }
    for (j = 1; j <= n; j++) {
        V1(wa1, j) = 0.0;
        V1(wa2, j) = V1(diag, j) * V1(x, j);
    }
    qnorm = enorm(n, wa2);
    if (qnorm <= delta)
        return;
    l = 1;                                 /* the scaled gradient direction */
    for (j = 1; j <= n; j++) {
        temp = V1(qtb, j);
        for (i = j; i <= n; i++) {
            V1(wa1, i) += V1(r, l) * temp;
            l++;
        }
        V1(wa1, j) /= V1(diag, j);
    }
    gnorm = enorm(n, wa1);
    sgnorm = 0.0;
    alpha = delta / qnorm;
    if (gnorm != 0.0) {
        for (j = 1; j <= n; j++)
            V1(wa1, j) = (V1(wa1, j) / gnorm) / V1(diag, j);
        l = 1;
        for (j = 1; j <= n; j++) {
            sum = 0.0;
            for (i = j; i <= n; i++) {
                sum += V1(r, l) * V1(wa1, i);
                l++;
            }
            V1(wa2, j) = sum;
        }
        temp = enorm(n, wa2);
        sgnorm = (gnorm / temp) / temp;
        alpha = 0.0;
        if (sgnorm < delta) {              /* the point along the dogleg */
            const double dq = delta / qnorm, sd = sgnorm / delta;
            bnorm = enorm(n, qtb);
            temp = (bnorm / gnorm) * (bnorm / qnorm) * sd;
            temp = temp - dq * (sd * sd) + sqrt((temp - dq) * (temp - dq) + (1.0 - dq * dq) * (1.0 - sd * sd));
            alpha = (dq * (1.0 - sd * sd)) / temp;
        }
    }
    temp = (1.0 - alpha) * fmin(sgnorm, delta);
    for (j = 1; j <= n; j++)
        V1(x, j) = temp * V1(wa1, j) + alpha * V1(x, j);
}

/* r1updt (m = n): the QR factors after the rank-one update s + u v^T (s lower
 * triangular packed by columns, i.e. hybrj's R by rows); v, w return the rotations */
static int r1updt(int n, double *s, const double *u, double *v, double *w)
{
    const double giant = DBL_MAX;
    const int m = n;
    double cs, sn, tn, ct, tau, temp;
    int i, j, l, nmj, sing = 0, jj = (n * (2 * m - n + 1)) / 2 - (m - n);
    l = jj;
    for (i = n; i <= m; i++) {
        V1(w, i) = V1(s, l);
        l++;
    }
    for (nmj = 1; nmj <= n - 1; nmj++) {   /* rotate v into a multiple of e_n */
        j = n - nmj;
        jj -= m - j + 1;
        V1(w, j) = 0.0;
        if (V1(v, j) == 0.0)
            continue;
        if (fabs(V1(v, n)) < fabs(V1(v, j))) {
            ct = V1(v, n) / V1(v, j);
            sn = 0.5 / sqrt(0.25 + 0.25 * ct * ct);
            cs = sn * ct;
            tau = 1.0;
            if (fabs(cs) * giant > 1.0)
                tau = 1.0 / cs;
        } else {
            tn = V1(v, j) / V1(v, n);
            cs = 0.5 / sqrt(0.25 + 0.25 * tn * tn);
            sn = cs * tn;
            tau = sn;
        }
        V1(v, n) = sn * V1(v, j) + cs * V1(v, n);
        V1(v, j) = tau;
        l = jj;
        for (i = j; i <= m; i++) {
            temp = cs * V1(s, l) - sn * V1(w, i);
            V1(w, i) = sn * V1(s, l) + cs * V1(w, i);
            V1(s, l) = temp;
            l++;
        }
    }
    for (i = 1; i <= m; i++)               /* the spike of the update */
        V1(w, i) += V1(v, n) * V1(u, i);
    for (j = 1; j <= n - 1; j++) {         /* eliminate the spike */
        if (V1(w, j) != 0.0) {
            if (fabs(V1(s, jj)) < fabs(V1(w, j))) {
                ct = V1(s, jj) / V1(w, j);
                sn = 0.5 / sqrt(0.25 + 0.25 * ct * ct);
                cs = sn * ct;
                tau = 1.0;
                if (fabs(cs) * giant > 1.0)
                    tau = 1.0 / cs;
            } else {
                tn = V1(w, j) / V1(s, jj);
                cs = 0.5 / sqrt(0.25 + 0.25 * tn * tn);
                sn = cs * tn;
                tau = sn;
            }
            l = jj;
            for (i = j; i <= m; i++) {
                temp = cs * V1(s, l) + sn * V1(w, i);
                V1(w, i) = -sn * V1(s, l) + cs * V1(w, i);
                V1(s, l) = temp;
                l++;
            }
            V1(w, j) = tau;
        }
        if (V1(s, jj) == 0.0)
            sing = 1;
        jj += m - j + 1;
    }
    l = jj;
    for (i = n; i <= m; i++) {
        V1(s, l) = V1(w, i);
        l++;
    }
    if (V1(s, jj) == 0.0)
        sing = 1;
    return sing;
}

/* r1mpyq: a (m x n) times the rotations r1updt stored in v and w */
static void r1mpyq(int m, int n, double *a, int lda, const double *v, const double *w)
{
    double cs, sn, temp;
    int i, j, nmj;
    for (nmj = 1; nmj <= n - 1; nmj++) {
        j = n - nmj;
        if (fabs(V1(v, j)) > 1.0) {
            cs = 1.0 / V1(v, j);
            sn = sqrt(1.0 - cs * cs);
        } else {
            sn = V1(v, j);
            cs = sqrt(1.0 - sn * sn);
        }
        for (i = 1; i <= m; i++) {
            temp = cs * A_(i, j) - sn * A_(i, n);
            A_(i, n) = sn * A_(i, j) + cs * A_(i, n);
            A_(i, j) = temp;
        }
    }
    for (j = 1; j <= n - 1; j++) {
        if (fabs(V1(w, j)) > 1.0) {
            cs = 1.0 / V1(w, j);
            sn = sqrt(1.0 - cs * cs);
        } else {
            sn = V1(w, j);
            cs = sqrt(1.0 - sn * sn);
        }
        for (i = 1; i <= m; i++) {
            temp = cs * A_(i, j) + sn * A_(i, n);
            A_(i, n) = -sn * A_(i, j) + cs * A_(i, n);
            A_(i, j) = temp;
        }
    }
}

int crane_hybrj(int n, crane_powell_fn fcn, crane_powell_fn jac, void *ctx, double *x, double xtol,
                int maxfev, double factor, int *nfev_out)
{
    const double epsmch = DBL_EPSILON;
    double fvec[NMAX], fjac[NMAX * NMAX], diag[NMAX], r[NMAX * (NMAX + 1) / 2], qtf[NMAX];
    double wa1[NMAX], wa2[NMAX], wa3[NMAX], wa4[NMAX];
    double fnorm, fnorm1, xnorm = 0.0, delta = 0.0, pnorm, actred, prered, ratio, sum, temp;
    int i, j, l, iter, ncsuc, ncfail, nslow1, nslow2, jeval, info = 0, nfev = 0;
    const int lda = n;
    double *a = fjac;
    if (nfev_out != NULL)
        *nfev_out = 0;
    if (fcn == NULL || jac == NULL || x == NULL || n <= 0 || n > NMAX || xtol < 0.0 || maxfev <= 0 ||
        factor <= 0.0)
        return 0;
    fcn(ctx, x, fvec);
    nfev = 1;
    fnorm = enorm(n, fvec);
    iter = 1;
    ncsuc = ncfail = nslow1 = nslow2 = 0;
    for (;;) {                             /* outer loop: a fresh Jacobian */
        double Jrow[NMAX * NMAX];
        jeval = 1;
        jac(ctx, x, Jrow);                 /* row major: Jrow[i n + j] = d f_i / d x_j */
        for (i = 1; i <= n; i++)
            for (j = 1; j <= n; j++)
                A_(i, j) = Jrow[(i - 1) * n + (j - 1)];
        qrfac(n, fjac, lda, wa1, wa2);
        if (iter == 1) {                   /* scale by the initial column norms */
            for (j = 1; j <= n; j++)
                V1(diag, j) = V1(wa2, j) == 0.0 ? 1.0 : V1(wa2, j);
            for (j = 1; j <= n; j++)
                V1(wa3, j) = V1(diag, j) * V1(x, j);
            xnorm = enorm(n, wa3);
            delta = factor * xnorm;
            if (delta == 0.0)
                delta = factor;
        }
        for (i = 1; i <= n; i++)           /* qtf = Q^T fvec */
            V1(qtf, i) = V1(fvec, i);
        for (j = 1; j <= n; j++) {
            if (A_(j, j) == 0.0)
                continue;
            sum = 0.0;
            for (i = j; i <= n; i++)
                sum += A_(i, j) * V1(qtf, i);
            temp = -sum / A_(j, j);
            for (i = j; i <= n; i++)
                V1(qtf, i) += A_(i, j) * temp;
        }
        for (j = 1; j <= n; j++) {         /* R into r, packed by rows */
            l = j;
            for (i = 1; i <= j - 1; i++) {
                V1(r, l) = A_(i, j);
                l += n - i;
            }
            V1(r, l) = V1(wa1, j);
        }
        qform(n, fjac, lda, wa1);
        for (j = 1; j <= n; j++)
            V1(diag, j) = fmax(V1(diag, j), V1(wa2, j));
        for (;;) {                         /* inner loop: steps with Broyden updates */
            dogleg(n, r, diag, qtf, delta, wa1, wa2, wa3);
            for (j = 1; j <= n; j++) {
                V1(wa1, j) = -V1(wa1, j);
                V1(wa2, j) = V1(x, j) + V1(wa1, j);
                V1(wa3, j) = V1(diag, j) * V1(wa1, j);
            }
            pnorm = enorm(n, wa3);
            if (iter == 1)
                delta = fmin(delta, pnorm);
            fcn(ctx, wa2, wa4);
            nfev++;
            fnorm1 = enorm(n, wa4);
            actred = -1.0;
            if (fnorm1 < fnorm)
                actred = 1.0 - (fnorm1 / fnorm) * (fnorm1 / fnorm);
            l = 1;                         /* the scaled predicted reduction */
            for (i = 1; i <= n; i++) {
                sum = 0.0;
                for (j = i; j <= n; j++) {
                    sum += V1(r, l) * V1(wa1, j);
                    l++;
                }
                V1(wa3, i) = V1(qtf, i) + sum;
            }
            temp = enorm(n, wa3);
            prered = 0.0;
            if (temp < fnorm)
                prered = 1.0 - (temp / fnorm) * (temp / fnorm);
            ratio = 0.0;
            if (prered > 0.0)
                ratio = actred / prered;
            if (ratio < 0.1) {             /* the step bound */
                ncsuc = 0;
                ncfail++;
                delta *= 0.5;
            } else {
                ncfail = 0;
                ncsuc++;
                if (ratio >= 0.5 || ncsuc > 1)
                    delta = fmax(delta, pnorm / 0.5);
                if (fabs(ratio - 1.0) <= 0.1)
                    delta = pnorm / 0.5;
            }
            if (ratio >= 1e-4) {           /* a successful step */
                for (j = 1; j <= n; j++) {
                    V1(x, j) = V1(wa2, j);
                    V1(wa2, j) = V1(diag, j) * V1(x, j);
                    V1(fvec, j) = V1(wa4, j);
                }
                xnorm = enorm(n, wa2);
                fnorm = fnorm1;
                iter++;
            }
            nslow1++;
            if (actred >= 0.001)
                nslow1 = 0;
            if (jeval)
                nslow2++;
            if (actred >= 0.1)
                nslow2 = 0;
            if (delta <= xtol * xnorm || fnorm == 0.0)
                info = 1;
            if (info != 0)
                goto done;
            if (nfev >= maxfev)
                info = 2;
            if (0.1 * fmax(0.1 * delta, pnorm) <= epsmch * xnorm)
                info = 3;
            if (nslow2 == 5)
                info = 4;
            if (nslow1 == 10)
                info = 5;
            if (info != 0)
                goto done;
            if (ncfail == 2)
                break;                     /* recalculate the Jacobian */
            for (j = 1; j <= n; j++) {     /* the rank-one update and Q^T fvec */
                sum = 0.0;
                for (i = 1; i <= n; i++)
                    sum += A_(i, j) * V1(wa4, i);
                V1(wa2, j) = (sum - V1(wa3, j)) / pnorm;   /* wa3 = qtf + R p */
                V1(wa1, j) = V1(diag, j) * ((V1(diag, j) * V1(wa1, j)) / pnorm);
                if (ratio >= 1e-4)
                    V1(qtf, j) = sum;
            }
            r1updt(n, r, wa1, wa2, wa3);
            r1mpyq(n, n, fjac, lda, wa2, wa3);
            r1mpyq(1, n, qtf, 1, wa2, wa3);
            jeval = 0;
        }
    }
done:
    if (nfev_out != NULL)
        *nfev_out = nfev;
    return info;
}
