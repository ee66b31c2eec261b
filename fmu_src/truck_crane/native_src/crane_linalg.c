/* Small dense linear algebra (see crane_linalg.h): Cholesky, LU solve, the symmetric
 * eigenproblem (cyclic Jacobi) and the nonsymmetric one (EISPACK's balanc, orthes and
 * hqr2: balancing, Hessenberg reduction, Francis double-shift QR, back-substitution).
 */
#include <float.h>
#include <math.h>
#include <stddef.h>
#include <string.h>

#include "crane_linalg.h"

#define NMAX CRANE_LINALG_NMAX

static int bad_size(int n) { return n < 1 || n > NMAX; }

static int all_finite(int n, const double *A)
{
    int i;
    for (i = 0; i < n * n; i++)
        if (!isfinite(A[i]))
            return 0;
    return 1;
}

/* ---- Cholesky, LU ------------------------------------------------------------------ */

int crane_cholesky(int n, double *A)
{
    int i, j, k;
    if (A == NULL || bad_size(n))
        return CRANE_LINALG_BAD_ARGUMENT;
    for (j = 0; j < n; j++) {
        double d = A[j * n + j];
        for (k = 0; k < j; k++)
            d -= A[j * n + k] * A[j * n + k];
        if (!(d > 0.0))
            return CRANE_LINALG_SINGULAR;
        d = sqrt(d);
        A[j * n + j] = d;
        for (i = j + 1; i < n; i++) {
            double s = A[i * n + j];
            for (k = 0; k < j; k++)
                s -= A[i * n + k] * A[j * n + k];
            A[i * n + j] = s / d;
            A[j * n + i] = 0.0;
        }
    }
    return 0;
}

int crane_lu_solve(int n, double *A, double *b)
{
    int i, j, k;
    if (A == NULL || b == NULL || bad_size(n))
        return CRANE_LINALG_BAD_ARGUMENT;
    for (k = 0; k < n; k++) {
        int p = k;
        double big = fabs(A[k * n + k]);
        for (i = k + 1; i < n; i++)
            if (fabs(A[i * n + k]) > big) {
                big = fabs(A[i * n + k]);
                p = i;
            }
        if (big == 0.0)
            return CRANE_LINALG_SINGULAR;
        if (p != k) {
            double t;
            for (j = 0; j < n; j++) {
                t = A[k * n + j];
                A[k * n + j] = A[p * n + j];
                A[p * n + j] = t;
            }
            t = b[k];
            b[k] = b[p];
            b[p] = t;
        }
        for (i = k + 1; i < n; i++) {
            const double l = A[i * n + k] / A[k * n + k];
            A[i * n + k] = l;
            for (j = k + 1; j < n; j++)
                A[i * n + j] -= l * A[k * n + j];
            b[i] -= l * b[k];
        }
    }
    for (i = n - 1; i >= 0; i--) {
        double s = b[i];
        for (j = i + 1; j < n; j++)
            s -= A[i * n + j] * b[j];
        b[i] = s / A[i * n + i];
    }
    return 0;
}

/* ---- symmetric eigenproblem: cyclic Jacobi ------------------------------------------ */

int crane_sym_eigen(int n, double *A, double *w, double *V)
{
    int i, j, p, q, sweep;
    if (A == NULL || w == NULL || V == NULL || bad_size(n))
        return CRANE_LINALG_BAD_ARGUMENT;
    if (!all_finite(n, A))
        return CRANE_LINALG_BAD_ARGUMENT;
    for (i = 0; i < n; i++)
        for (j = 0; j < n; j++)
            V[i * n + j] = i == j ? 1.0 : 0.0;
    for (sweep = 0;; sweep++) {
        double off = 0.0;
        for (p = 0; p < n; p++)
            for (q = p + 1; q < n; q++)
                off += fabs(A[p * n + q]);
        if (off == 0.0)
            break;
        if (sweep == 60)
            return CRANE_LINALG_NO_CONVERGENCE;
        for (p = 0; p < n; p++)
            for (q = p + 1; q < n; q++) {
                const double apq = A[p * n + q], app = A[p * n + p], aqq = A[q * n + q];
                const double g = 100.0 * fabs(apq);
                double theta, t, c, s;
                int k;
                if (apq == 0.0)
                    continue;
                /* after a few sweeps an element below the diagonal's rounding is dropped
                 * (Numerical Recipes' jacobi): the rotation would not change them */
                if (sweep > 3 && fabs(app) + g == fabs(app) && fabs(aqq) + g == fabs(aqq)) {
                    A[p * n + q] = A[q * n + p] = 0.0;
                    continue;
                }
                theta = 0.5 * (aqq - app) / apq;
                if (fabs(theta) > 1e150)
                    t = 0.5 / theta;
                else
                    t = (theta >= 0.0 ? 1.0 : -1.0) / (fabs(theta) + sqrt(theta * theta + 1.0));
                c = 1.0 / sqrt(t * t + 1.0);
                s = t * c;
                A[p * n + p] = app - t * apq;
                A[q * n + q] = aqq + t * apq;
                A[p * n + q] = A[q * n + p] = 0.0;
                for (k = 0; k < n; k++) {
                    double akp, akq;
                    if (k != p && k != q) {
                        akp = A[k * n + p];
                        akq = A[k * n + q];
                        A[k * n + p] = A[p * n + k] = c * akp - s * akq;
                        A[k * n + q] = A[q * n + k] = s * akp + c * akq;
                    }
                    akp = V[k * n + p];
                    akq = V[k * n + q];
                    V[k * n + p] = c * akp - s * akq;
                    V[k * n + q] = s * akp + c * akq;
                }
            }
    }
    for (i = 0; i < n; i++)
        w[i] = A[i * n + i];
    /* ascending, with their vectors (insertion sort: n is small) */
    for (i = 1; i < n; i++) {
        for (j = i; j > 0 && w[j] < w[j - 1]; j--) {
            int k;
            double t = w[j];
            w[j] = w[j - 1];
            w[j - 1] = t;
            for (k = 0; k < n; k++) {
                t = V[k * n + j];
                V[k * n + j] = V[k * n + j - 1];
                V[k * n + j - 1] = t;
            }
        }
    }
    return 0;
}

/* ---- nonsymmetric eigenproblem ----------------------------------------------------- */

/* (xr + i xi) / (yr + i yi), Smith's method */
static void cdiv(double xr, double xi, double yr, double yi, double *zr, double *zi)
{
    double r, d;
    if (fabs(yr) > fabs(yi)) {
        r = yi / yr;
        d = yr + r * yi;
        *zr = (xr + r * xi) / d;
        *zi = (xi - r * xr) / d;
    } else {
        r = yr / yi;
        d = yi + r * yr;
        *zr = (r * xr + xi) / d;
        *zi = (r * xi - xr) / d;
    }
}

/* EISPACK balanc without permutations: D^-1 A D with D a diagonal of powers of 2 that
 * makes row and column norms alike (LAPACK's dgebal in numpy's eig does the same and
 * permutes); scale = diag(D). Small eigenvalues of badly scaled matrices (stiffnesses
 * of 1e13 beside unit entries) then keep their accuracy. */
static void balance(int n, double *A, double *scale)
{
    const double radix = 2.0, sqrdx = radix * radix;
    int i, j, noconv = 1, passes = 0;
    for (i = 0; i < n; i++)
        scale[i] = 1.0;
    while (noconv && passes++ < 200) {
        noconv = 0;
        for (i = 0; i < n; i++) {
            double c = 0.0, r = 0.0, f = 1.0, g, s;
            for (j = 0; j < n; j++)
                if (j != i) {
                    c += fabs(A[j * n + i]);
                    r += fabs(A[i * n + j]);
                }
            if (c == 0.0 || r == 0.0)
                continue;
            g = r / radix;
            s = c + r;
            while (c < g) {
                f *= radix;
                c *= sqrdx;
            }
            g = r * radix;
            while (c > g) {
                f /= radix;
                c /= sqrdx;
            }
            if ((c + r) / f < 0.95 * s) {
                noconv = 1;
                scale[i] *= f;
                for (j = 0; j < n; j++)
                    A[i * n + j] /= f;
                for (j = 0; j < n; j++)
                    A[j * n + i] *= f;
            }
        }
    }
}

/* EISPACK orthes + ortran: H = Q^T A Q upper Hessenberg (in A), Q in V. */
static void hessenberg(int n, double *H, double *V)
{
    double ort[NMAX];
    int m, i, j;
    memset(ort, 0, sizeof ort);
    for (m = 1; m < n - 1; m++) {
        double scale = 0.0, h, g;
        for (i = m; i < n; i++)
            scale += fabs(H[i * n + m - 1]);
        if (scale == 0.0)
            continue;
        h = 0.0;
        for (i = n - 1; i >= m; i--) {
            ort[i] = H[i * n + m - 1] / scale;
            h += ort[i] * ort[i];
        }
        g = ort[m] > 0.0 ? -sqrt(h) : sqrt(h);
        h -= ort[m] * g;
        ort[m] -= g;
        for (j = m; j < n; j++) {          /* H = (I - u u^T / h) H (I - u u^T / h) */
            double f = 0.0;
            for (i = n - 1; i >= m; i--)
                f += ort[i] * H[i * n + j];
            f /= h;
            for (i = m; i < n; i++)
                H[i * n + j] -= f * ort[i];
        }
        for (i = 0; i < n; i++) {
            double f = 0.0;
            for (j = n - 1; j >= m; j--)
                f += ort[j] * H[i * n + j];
            f /= h;
            for (j = m; j < n; j++)
                H[i * n + j] -= f * ort[j];
        }
        ort[m] *= scale;
        H[m * n + m - 1] = scale * g;
    }
    for (i = 0; i < n; i++)
        for (j = 0; j < n; j++)
            V[i * n + j] = i == j ? 1.0 : 0.0;
    for (m = n - 2; m >= 1; m--) {
        if (H[m * n + m - 1] == 0.0)
            continue;
        for (i = m + 1; i < n; i++)
            ort[i] = H[i * n + m - 1];
        for (j = m; j < n; j++) {
            double g = 0.0;
            for (i = m; i < n; i++)
                g += ort[i] * V[i * n + j];
            g = (g / ort[m]) / H[m * n + m - 1];     /* two divisions: no underflow */
            for (i = m; i < n; i++)
                V[i * n + j] += g * ort[i];
        }
    }
}

/* EISPACK hqr2 (as in JAMA's EigenvalueDecomposition): the eigenvalues d + i e of the
 * Hessenberg H by Francis double-shift QR, the Schur vectors accumulated in V, then
 * the eigenvectors of the quasi-triangular form by back-substitution, transformed
 * back into V (a complex pair's vector in two columns: real part, imaginary part). */
static int schur_vectors(int nn, double *H, double *V, double *d, double *e)
{
#define h(i, j) H[(i) * nn + (j)]
#define v(i, j) V[(i) * nn + (j)]
    const double eps = DBL_EPSILON;
    double exshift = 0.0, norm = 0.0, p = 0, q = 0, r = 0, s = 0, z = 0, t, w, x, y;
    int n = nn - 1, iter = 0, total = 0, i, j, k;
    for (i = 0; i < nn; i++)
        for (j = i > 0 ? i - 1 : 0; j < nn; j++)
            norm += fabs(h(i, j));
    while (n >= 0) {
        int l = n, m;
        while (l > 0) {                    /* a single small sub-diagonal element */
            s = fabs(h(l - 1, l - 1)) + fabs(h(l, l));
            if (s == 0.0)
                s = norm;
            if (fabs(h(l, l - 1)) < eps * s)
                break;
            l--;
        }
        if (l == n) {                      /* one root */
            h(n, n) += exshift;
            d[n] = h(n, n);
            e[n] = 0.0;
            n--;
            iter = 0;
            continue;
        }
        if (l == n - 1) {                  /* two roots */
            w = h(n, n - 1) * h(n - 1, n);
            p = (h(n - 1, n - 1) - h(n, n)) / 2.0;
            q = p * p + w;
            z = sqrt(fabs(q));
            h(n, n) += exshift;
            h(n - 1, n - 1) += exshift;
            x = h(n, n);
            if (q >= 0) {                  /* a real pair */
                z = p >= 0 ? p + z : p - z;
                d[n - 1] = x + z;
                d[n] = d[n - 1];
                if (z != 0.0)
                    d[n] = x - w / z;
                e[n - 1] = 0.0;
                e[n] = 0.0;
                x = h(n, n - 1);
                s = fabs(x) + fabs(z);
                p = x / s;
                q = z / s;
                r = sqrt(p * p + q * q);
                p /= r;
                q /= r;
                for (j = n - 1; j < nn; j++) {
                    z = h(n - 1, j);
                    h(n - 1, j) = q * z + p * h(n, j);
                    h(n, j) = q * h(n, j) - p * z;
                }
                for (i = 0; i <= n; i++) {
                    z = h(i, n - 1);
                    h(i, n - 1) = q * z + p * h(i, n);
                    h(i, n) = q * h(i, n) - p * z;
                }
                for (i = 0; i < nn; i++) {
                    z = v(i, n - 1);
                    v(i, n - 1) = q * z + p * v(i, n);
                    v(i, n) = q * v(i, n) - p * z;
                }
            } else {                       /* a complex pair */
                d[n - 1] = x + p;
                d[n] = x + p;
                e[n - 1] = z;
                e[n] = -z;
            }
            n -= 2;
            iter = 0;
            continue;
        }
        if (++total > 30 * (nn > 10 ? nn : 10))   /* LAPACK's cap */
            return CRANE_LINALG_NO_CONVERGENCE;
        x = h(n, n);                       /* the shift */
        y = 0.0;
        w = 0.0;
        if (l < n) {
            y = h(n - 1, n - 1);
            w = h(n, n - 1) * h(n - 1, n);
        }
        if (iter == 10) {                  /* Wilkinson's exceptional shift */
            exshift += x;
            for (i = 0; i <= n; i++)
                h(i, i) -= x;
            s = fabs(h(n, n - 1)) + fabs(h(n - 1, n - 2));
            x = y = 0.75 * s;
            w = -0.4375 * s * s;
        }
        if (iter == 30) {                  /* MATLAB's exceptional shift */
            s = (y - x) / 2.0;
            s = s * s + w;
            if (s > 0) {
                s = sqrt(s);
                if (y < x)
                    s = -s;
                s = x - w / ((y - x) / 2.0 + s);
                for (i = 0; i <= n; i++)
                    h(i, i) -= s;
                exshift += s;
                x = y = w = 0.964;
            }
        }
        iter++;
        for (m = n - 2; m >= l; m--) {     /* two consecutive small sub-diagonal elements */
            z = h(m, m);
            r = x - z;
            s = y - z;
            p = (r * s - w) / h(m + 1, m) + h(m, m + 1);
            q = h(m + 1, m + 1) - z - r - s;
            r = h(m + 2, m + 1);
            s = fabs(p) + fabs(q) + fabs(r);
            p /= s;
            q /= s;
            r /= s;
            if (m == l)
                break;
            if (fabs(h(m, m - 1)) * (fabs(q) + fabs(r)) <
                eps * (fabs(p) * (fabs(h(m - 1, m - 1)) + fabs(z) + fabs(h(m + 1, m + 1)))))
                break;
        }
        for (i = m + 2; i <= n; i++) {
            h(i, i - 2) = 0.0;
            if (i > m + 2)
                h(i, i - 3) = 0.0;
        }
        for (k = m; k <= n - 1; k++) {     /* double QR step on rows l..n, columns m..n */
            const int notlast = k != n - 1;
            if (k != m) {
                p = h(k, k - 1);
                q = h(k + 1, k - 1);
                r = notlast ? h(k + 2, k - 1) : 0.0;
                x = fabs(p) + fabs(q) + fabs(r);
                if (x == 0.0)
                    continue;
                p /= x;
                q /= x;
                r /= x;
            }
            s = sqrt(p * p + q * q + r * r);
            if (p < 0)
                s = -s;
            if (s == 0)
                continue;
            if (k != m)
                h(k, k - 1) = -s * x;
            else if (l != m)
                h(k, k - 1) = -h(k, k - 1);
            p += s;
            x = p / s;
            y = q / s;
            z = r / s;
            q /= p;
            r /= p;
            for (j = k; j < nn; j++) {
                p = h(k, j) + q * h(k + 1, j);
                if (notlast) {
                    p += r * h(k + 2, j);
                    h(k + 2, j) -= p * z;
                }
                h(k, j) -= p * x;
                h(k + 1, j) -= p * y;
            }
            for (i = 0; i <= (n < k + 3 ? n : k + 3); i++) {
                p = x * h(i, k) + y * h(i, k + 1);
                if (notlast) {
                    p += z * h(i, k + 2);
                    h(i, k + 2) -= p * r;
                }
                h(i, k) -= p;
                h(i, k + 1) -= p * q;
            }
            for (i = 0; i < nn; i++) {
                p = x * v(i, k) + y * v(i, k + 1);
                if (notlast) {
                    p += z * v(i, k + 2);
                    v(i, k + 2) -= p * r;
                }
                v(i, k) -= p;
                v(i, k + 1) -= p * q;
            }
        }
    }
    if (norm == 0.0)
        return 0;
    /* back-substitution: the eigenvectors of the upper quasi-triangular form */
    for (n = nn - 1; n >= 0; n--) {
        p = d[n];
        q = e[n];
        if (q == 0) {                      /* a real vector */
            int l = n;
            h(n, n) = 1.0;
            for (i = n - 1; i >= 0; i--) {
                w = h(i, i) - p;
                r = 0.0;
                for (j = l; j <= n; j++)
                    r += h(i, j) * h(j, n);
                if (e[i] < 0.0) {
                    z = w;
                    s = r;
                    continue;
                }
                l = i;
                if (e[i] == 0.0) {
                    h(i, n) = w != 0.0 ? -r / w : -r / (eps * norm);
                } else {                   /* a real 2 x 2 system */
                    x = h(i, i + 1);
                    y = h(i + 1, i);
                    q = (d[i] - p) * (d[i] - p) + e[i] * e[i];
                    t = (x * s - z * r) / q;
                    h(i, n) = t;
                    h(i + 1, n) = fabs(x) > fabs(z) ? (-r - w * t) / x : (-s - y * t) / z;
                }
                t = fabs(h(i, n));         /* overflow control */
                if ((eps * t) * t > 1)
                    for (j = i; j <= n; j++)
                        h(j, n) /= t;
            }
        } else if (q < 0) {                /* a complex vector, in columns n-1 and n */
            int l = n - 1;
            if (fabs(h(n, n - 1)) > fabs(h(n - 1, n))) {
                h(n - 1, n - 1) = q / h(n, n - 1);
                h(n - 1, n) = -(h(n, n) - p) / h(n, n - 1);
            } else {
                cdiv(0.0, -h(n - 1, n), h(n - 1, n - 1) - p, q, &h(n - 1, n - 1), &h(n - 1, n));
            }
            h(n, n - 1) = 0.0;
            h(n, n) = 1.0;
            for (i = n - 2; i >= 0; i--) {
                double ra = 0.0, sa = 0.0, vr, vi;
                for (j = l; j <= n; j++) {
                    ra += h(i, j) * h(j, n - 1);
                    sa += h(i, j) * h(j, n);
                }
                w = h(i, i) - p;
                if (e[i] < 0.0) {
                    z = w;
                    r = ra;
                    s = sa;
                    continue;
                }
                l = i;
                if (e[i] == 0) {
                    cdiv(-ra, -sa, w, q, &h(i, n - 1), &h(i, n));
                } else {                   /* a complex 2 x 2 system */
                    x = h(i, i + 1);
                    y = h(i + 1, i);
                    vr = (d[i] - p) * (d[i] - p) + e[i] * e[i] - q * q;
                    vi = (d[i] - p) * 2.0 * q;
                    if (vr == 0.0 && vi == 0.0)
                        vr = eps * norm * (fabs(w) + fabs(q) + fabs(x) + fabs(y) + fabs(z));
                    cdiv(x * r - z * ra + q * sa, x * s - z * sa - q * ra, vr, vi,
                         &h(i, n - 1), &h(i, n));
                    if (fabs(x) > fabs(z) + fabs(q)) {
                        h(i + 1, n - 1) = (-ra - w * h(i, n - 1) + q * h(i, n)) / x;
                        h(i + 1, n) = (-sa - w * h(i, n) - q * h(i, n - 1)) / x;
                    } else {
                        cdiv(-r - y * h(i, n - 1), -s - y * h(i, n), z, q, &h(i + 1, n - 1), &h(i + 1, n));
                    }
                }
                t = fmax(fabs(h(i, n - 1)), fabs(h(i, n)));
                if ((eps * t) * t > 1)
                    for (j = i; j <= n; j++) {
                        h(j, n - 1) /= t;
                        h(j, n) /= t;
                    }
            }
        }
    }
    for (j = nn - 1; j >= 0; j--)          /* back to the vectors of the Hessenberg matrix's A */
        for (i = 0; i < nn; i++) {
            z = 0.0;
            for (k = 0; k <= j; k++)
                z += v(i, k) * h(k, j);
            v(i, j) = z;
        }
    return 0;
#undef h
#undef v
}

/* Column j of (vr + i vi) scaled to unit 2-norm with its largest component real. */
static void normalize_vector(int n, int j, double *vr, double *vi)
{
    double nrm = 0.0, big = -1.0, cr = 1.0, ci = 0.0, a;
    int i, ib = 0;
    for (i = 0; i < n; i++) {
        const double re = vr[i * n + j], im = vi[i * n + j];
        const double m2 = re * re + im * im;
        nrm += m2;
        if (m2 > big) {
            big = m2;
            cr = re;
            ci = im;
            ib = i;
        }
    }
    nrm = sqrt(nrm);
    if (!(nrm > 0.0))
        return;
    /* multiply by conj(c) / (|c| nrm): the largest component becomes real, positive
     * for complex vectors (its phase removed); a real vector keeps its sign */
    a = hypot(cr, ci);
    if (ci == 0.0) {
        cr = 1.0;
        ci = 0.0;
    } else {
        cr /= a;
        ci = -ci / a;
    }
    for (i = 0; i < n; i++) {
        const double re = vr[i * n + j], im = vi[i * n + j];
        vr[i * n + j] = (re * cr - im * ci) / nrm;
        vi[i * n + j] = (re * ci + im * cr) / nrm;
    }
    vi[ib * n + j] = 0.0;          /* real, not real to rounding (as dgeev) */
}

int crane_eigen(int n, double *A, double *wr, double *wi, double *vr, double *vi)
{
    double V[NMAX * NMAX], scale[NMAX];
    int i, j, rc;
    if (A == NULL || wr == NULL || wi == NULL || bad_size(n) || (vr == NULL) != (vi == NULL))
        return CRANE_LINALG_BAD_ARGUMENT;
    if (!all_finite(n, A))
        return CRANE_LINALG_BAD_ARGUMENT;
    balance(n, A, scale);
    hessenberg(n, A, V);
    rc = schur_vectors(n, A, V, wr, wi);
    if (rc != 0 || vr == NULL)
        return rc;
    for (j = 0; j < n; j++) {
        if (wi[j] == 0.0) {
            for (i = 0; i < n; i++) {
                vr[i * n + j] = scale[i] * V[i * n + j];
                vi[i * n + j] = 0.0;
            }
        } else if (wi[j] > 0.0 && j + 1 < n) {
            for (i = 0; i < n; i++) {
                vr[i * n + j] = vr[i * n + j + 1] = scale[i] * V[i * n + j];
                vi[i * n + j] = scale[i] * V[i * n + j + 1];
                vi[i * n + j + 1] = -vi[i * n + j];
            }
        }
    }
    for (j = 0; j < n; j++) {
        normalize_vector(n, j, vr, vi);
        if (wi[j] > 0.0 && j + 1 < n) {    /* the conjugate: exactly the conjugate */
            for (i = 0; i < n; i++) {
                vr[i * n + j + 1] = vr[i * n + j];
                vi[i * n + j + 1] = -vi[i * n + j];
            }
            j++;
        }
    }
    return 0;
}

/* ---- quadratic --------------------------------------------------------------------- */

int crane_quadratic_roots(double m, double c, double k, double *re, double *im)
{
    double disc;
    if (re == NULL || im == NULL || !(m != 0.0) || !isfinite(m) || !isfinite(c) || !isfinite(k))
        return CRANE_LINALG_BAD_ARGUMENT;
    /* the discriminant of s^2 + (c/m) s + k/m, as the companion matrix numpy.roots
     * takes the eigenvalues of */
    {
        const double b = c / m, a0 = k / m, hb = 0.5 * b;
        disc = hb * hb - a0;
        if (disc < 0.0) {
            const double sq = sqrt(-disc);
            re[0] = re[1] = -hb;
            im[0] = sq;
            im[1] = -sq;
        } else {
            /* no cancellation: the larger root from -hb - sign(hb) sqrt(disc), the
             * other from the product of the roots, a0 */
            const double sq = sqrt(disc);
            const double big = hb >= 0.0 ? -hb - sq : -hb + sq;
            re[0] = big;
            re[1] = big != 0.0 ? a0 / big : 0.0;
            im[0] = im[1] = 0.0;
        }
    }
    return 0;
}
