/* Small dense linear algebra for the crane's start in C (statics, modal damping,
 * sub-step): what numpy.linalg does there, for matrices of at most a few dozen rows.
 *
 * Matrices are row major, n x n. No globals; work space on the stack (n is at most
 * CRANE_LINALG_NMAX) or allocated per call. tests/test_native_linalg.py compares every
 * function with numpy on random matrices.
 */
#ifndef CRANE_LINALG_H
#define CRANE_LINALG_H

#define CRANE_LINALG_NMAX 36   /* 2 x 18 free coordinates: the first-order matrix */

/* Return codes: 0 success, else one of these. */
enum {
    CRANE_LINALG_SINGULAR = 1,       /* zero pivot / not positive definite */
    CRANE_LINALG_NO_CONVERGENCE = 2, /* an iteration reached its cap */
    CRANE_LINALG_BAD_ARGUMENT = 3    /* n out of range, NULL, or a non-finite entry */
};

/* numpy.linalg.cholesky: A = L L^T, L written to the lower triangle of A (the strict
 * upper triangle is set to zero). CRANE_LINALG_SINGULAR unless A is positive definite. */
int crane_cholesky(int n, double *A);

/* numpy.linalg.solve: A x = b by LU with partial pivoting (A overwritten with its
 * factors, b with x). CRANE_LINALG_SINGULAR for an exactly zero pivot, as LAPACK's
 * dgesv (numpy's LinAlgError "Singular matrix"). */
int crane_lu_solve(int n, double *A, double *b);

/* numpy.linalg.eigh: eigenvalues of the symmetric A (its lower and upper triangles
 * equal) ascending in w, orthonormal eigenvectors in the columns of V (cyclic
 * Jacobi). A is destroyed. */
int crane_sym_eigen(int n, double *A, double *w, double *V);

/* numpy.linalg.eig: eigenvalues wr + i wi of the real A and their eigenvectors, column
 * j of (vr + i vi) for eigenvalue j, each of unit 2-norm with its largest component
 * real (as LAPACK's dgeev; the sign of a real vector is not fixed). Complex pairs are
 * adjacent, the one with positive imaginary part first, their vectors conjugate.
 * Balancing, Householder reduction to Hessenberg form, Francis double-shift QR, and
 * back-substitution on the quasi-triangular Schur form. A is destroyed; vr and vi
 * may be NULL for eigenvalues only. */
int crane_eigen(int n, double *A, double *wr, double *wi, double *vr, double *vi);

/* numpy.roots([m, c, k]) for m != 0: the roots of m s^2 + c s + k, re[0..1] + i im[0..1]
 * (a complex pair: positive imaginary part first). */
int crane_quadratic_roots(double m, double c, double k, double *re, double *im);

/* ---- crane_powell.c: MINPACK's hybrj, scipy.optimize.root(method="hybr", jac=...) */
#define CRANE_POWELL_NMAX 18   /* unknowns */

/* out = f(x) (n values), or the Jacobian, row major: out[i n + j] = d f_i / d x_j */
typedef void (*crane_powell_fn)(void *ctx, const double *x, double *out);

/* A root of fcn from x (overwritten with the last iterate), as scipy's root with
 * options xtol, maxfev (scipy's default 100 (n + 1)) and factor (100). Returns
 * MINPACK's info: 0 bad arguments, 1 converged (xtol), 2 maxfev calls of fcn, 3 xtol
 * too small, 4 no progress over five Jacobians, 5 no progress over ten iterations.
 * *nfev (may be NULL): calls of fcn. */
int crane_hybrj(int n, crane_powell_fn fcn, crane_powell_fn jac, void *ctx, double *x, double xtol,
                int maxfev, double factor, int *nfev);

#endif
