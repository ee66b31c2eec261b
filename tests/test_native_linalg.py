"""The C start's numerics (native_src/crane_linalg.c, crane_powell.c) against numpy and scipy.

Each function is compiled on its own into a temporary library (gcc -O2 -Wall -Wextra
-Werror) and compared with the numpy/scipy function it stands for, on random matrices
of the sizes the start uses (up to 2 x 18) and on graded ones (stiffnesses of 1e13
beside unit entries, as in the first-order matrix).
"""
from __future__ import annotations

import ctypes
import subprocess
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import root

from tools import need_tool

SRC = Path(__file__).resolve().parents[1] / "fmu_src" / "truck_crane" / "native_src"
CFLAGS = ["-O2", "-Wall", "-Wextra", "-Werror", "-std=c99", "-fPIC", "-ffp-contract=off"]
vp = ctypes.c_void_p
POWELL_FN = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.POINTER(ctypes.c_double),
                             ctypes.POINTER(ctypes.c_double))
SINGULAR, NO_CONVERGENCE, BAD_ARGUMENT = 1, 2, 3     # crane_linalg.h


@pytest.fixture(scope="module")
def lib(tmp_path_factory):
    cc = need_tool("gcc", "cc", why="builds the C linear algebra under test")
    out = tmp_path_factory.mktemp("linalg") / "liblinalg.so"
    subprocess.run([cc, *CFLAGS, "-shared", "-o", str(out), str(SRC / "crane_linalg.c"),
                    str(SRC / "crane_powell.c"), "-lm"], check=True, capture_output=True, text=True)
    lib = ctypes.CDLL(str(out))
    for name, n in (("crane_cholesky", 2), ("crane_lu_solve", 3), ("crane_sym_eigen", 4),
                    ("crane_eigen", 6)):
        f = getattr(lib, name)
        f.argtypes = [ctypes.c_int] + [vp] * (n - 1)
        f.restype = ctypes.c_int
    lib.crane_quadratic_roots.argtypes = [ctypes.c_double] * 3 + [vp, vp]
    lib.crane_hybrj.argtypes = [ctypes.c_int, POWELL_FN, POWELL_FN, vp, vp, ctypes.c_double,
                                ctypes.c_int, ctypes.c_double, ctypes.POINTER(ctypes.c_int)]
    return lib


def P(a: np.ndarray) -> int:
    return a.ctypes.data


def random_matrix(rng, n, graded=False):
    A = rng.normal(size=(n, n))
    if graded:      # rows and columns scaled over 12 decades
        d = 10.0 ** rng.uniform(-6, 6, size=n)
        A = A * d[:, None] / d[None, :]
    return A


def eig_c(lib, A):
    n = len(A)
    B = np.ascontiguousarray(A, dtype=float).copy()
    wr, wi, vr, vi = np.zeros(n), np.zeros(n), np.zeros((n, n)), np.zeros((n, n))
    rc = lib.crane_eigen(n, P(B), P(wr), P(wi), P(vr), P(vi))
    return rc, wr + 1j * wi, vr + 1j * vi


def test_cholesky_matches_numpy(lib):
    rng = np.random.default_rng(1)
    for _ in range(100):
        n = int(rng.integers(1, 19))
        G = rng.normal(size=(n, n))
        S = G @ G.T + n * np.diag(10.0 ** rng.uniform(-3, 3, size=n))
        L = S.copy()
        assert lib.crane_cholesky(n, P(L)) == 0
        ref = np.linalg.cholesky(S)
        assert np.max(np.abs(L - ref)) <= 1e-13 * np.max(np.abs(ref))
        assert np.all(np.triu(L, 1) == 0.0)
    bad = np.array([[1.0, 2.0], [2.0, 1.0]])         # indefinite
    assert lib.crane_cholesky(2, P(bad)) == SINGULAR


def test_lu_solve_matches_numpy(lib):
    rng = np.random.default_rng(2)
    for _ in range(200):
        n = int(rng.integers(1, 19))
        A = random_matrix(rng, n, graded=bool(rng.integers(0, 2)))
        b = rng.normal(size=n)
        Ac, x = A.copy(), b.copy()
        assert lib.crane_lu_solve(n, P(Ac), P(x)) == 0
        ref = np.linalg.solve(A, b)
        # backward error at round-off, the forward error as numpy's within the condition
        assert np.max(np.abs(A @ x - b)) <= 1e-12 * np.max(np.abs(A)) * np.max(np.abs(x)) * n
        assert np.max(np.abs(x - ref)) <= 1e-10 * np.linalg.cond(A) * np.max(np.abs(ref))
    S = np.array([[1.0, 2.0], [2.0, 4.0]])            # exactly singular: numpy raises
    with pytest.raises(np.linalg.LinAlgError):
        np.linalg.solve(S, [1.0, 1.0])
    assert lib.crane_lu_solve(2, P(S.copy()), P(np.ones(2))) == SINGULAR


def test_symmetric_eigen_matches_numpy(lib):
    rng = np.random.default_rng(3)
    for k in range(150):
        n = int(rng.integers(1, 19))
        G = random_matrix(rng, n, graded=k % 3 == 0)
        S = G @ G.T if k % 2 else G + G.T
        w, V = np.zeros(n), np.zeros((n, n))
        assert lib.crane_sym_eigen(n, P(S.copy()), P(w), P(V)) == 0
        w0, V0 = np.linalg.eigh(S)
        scale = np.max(np.abs(w0))
        assert np.all(np.diff(w) >= 0)                                 # ascending
        assert np.max(np.abs(w - w0)) <= 1e-13 * scale
        assert np.max(np.abs(V.T @ V - np.eye(n))) <= 1e-13
        assert np.max(np.abs(S @ V - V * w)) <= 1e-13 * scale
        # vectors of well-separated eigenvalues are numpy's up to their sign
        gaps = np.minimum(np.r_[np.inf, np.diff(w0)], np.r_[np.diff(w0), np.inf])
        for j in np.flatnonzero(gaps > 1e-6 * scale):
            d = min(np.max(np.abs(V[:, j] - V0[:, j])), np.max(np.abs(V[:, j] + V0[:, j])))
            assert d <= 1e-12 * scale / gaps[j]


def test_nonsymmetric_eigen_matches_numpy(lib):
    rng = np.random.default_rng(4)
    for k in range(150):
        n = int(rng.integers(1, 37))
        A = random_matrix(rng, n, graded=k % 2 == 1)
        rc, lam, V = eig_c(lib, A)
        assert rc == 0
        ref = np.linalg.eigvals(A)
        # the same multiset: each of ours next to one of numpy's, and the reverse
        norm = np.linalg.norm(A, 2)
        for a, b in ((lam, ref), (ref, lam)):
            assert max(np.min(np.abs(b - x)) for x in a) <= 1e-11 * norm
        # conjugate pairs exact and adjacent, positive imaginary part first
        for j in np.flatnonzero(lam.imag > 0):
            assert lam[j + 1] == np.conj(lam[j]) and np.all(V[:, j + 1] == np.conj(V[:, j]))
        # eigenvectors: A v = lambda v, unit norm, largest component real (dgeev's scaling)
        assert np.max(np.abs(A @ V - V * lam)) <= 1e-11 * norm
        assert np.allclose(np.linalg.norm(V, axis=0), 1.0, rtol=0, atol=1e-14)
        mag = np.abs(V)
        for j in range(n):              # a component of the largest size is real
            assert np.any((mag[:, j] >= mag[:, j].max() * (1 - 1e-15)) & (V[:, j].imag == 0.0))


def test_eigenvectors_match_numpy_up_to_phase(lib):
    """Simple eigenvalues: the same vectors as numpy's eig up to a unit factor (the
    kinetic share substep._modes takes is then the same)."""
    rng = np.random.default_rng(5)
    for _ in range(60):
        n = int(rng.integers(2, 37))
        A = rng.normal(size=(n, n))
        _, lam, V = eig_c(lib, A)
        lam0, V0 = np.linalg.eig(A)
        for j in range(n):
            i = int(np.argmin(np.abs(lam0 - lam[j])))
            sep = np.min(np.abs(np.delete(lam0, i) - lam0[i]))
            if sep < 1e-3:
                continue
            phase = np.vdot(V[:, j], V0[:, i])
            phase /= abs(phase)
            assert np.max(np.abs(V[:, j] * phase - V0[:, i])) <= 1e-10 / sep


def test_eigen_of_a_first_order_matrix(lib):
    """[[0, I], [-M^-1 K, -M^-1 C]] with stiffnesses from 1e3 to 1e13: the badly scaled
    form the sub-step takes the eigenvalues of; the stiff modes to 1e-12 relative."""
    rng = np.random.default_rng(6)
    for _ in range(20):
        n = 18
        k = 10.0 ** rng.uniform(3, 13, size=n)
        Q = np.linalg.qr(rng.normal(size=(n, n)))[0]
        K = (Q * k) @ Q.T
        m = 10.0 ** rng.uniform(1, 4, size=n)
        Minv = np.diag(1.0 / m)
        C = 1e-3 * K
        A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ C]])
        rc, lam, _ = eig_c(lib, A)
        assert rc == 0
        ref = np.linalg.eigvals(A)
        big = np.abs(ref) > 1e-3 * np.abs(ref).max()
        for x in ref[big]:
            assert np.min(np.abs(lam - x)) <= 1e-12 * abs(x)


def test_eigen_rejects_bad_input(lib):
    A = np.eye(3)
    A[1, 1] = np.nan
    assert eig_c(lib, A)[0] == BAD_ARGUMENT
    z = np.zeros(40)
    assert lib.crane_eigen(37, P(np.zeros(37 * 37)), P(z), P(z), None, None) == BAD_ARGUMENT
    assert lib.crane_eigen(0, P(z), P(z), P(z), None, None) == BAD_ARGUMENT
    assert lib.crane_cholesky(2, None) == BAD_ARGUMENT
    assert lib.crane_lu_solve(2, P(np.eye(2)), None) == BAD_ARGUMENT


def test_quadratic_roots_match_numpy_roots(lib):
    rng = np.random.default_rng(7)
    re, im = np.zeros(2), np.zeros(2)
    for _ in range(2000):
        m = 10.0 ** rng.uniform(0, 4)
        k = 10.0 ** rng.uniform(2, 11)
        c = rng.choice([0.0, 10.0 ** rng.uniform(0, 8)])
        assert lib.crane_quadratic_roots(m, c, k, P(re), P(im)) == 0
        ref = np.roots([m, c, k])
        ours = re + 1j * im
        # away from a double root (c^2 = 4 m k, where every method's roots move by
        # sqrt(eps)) the roots agree to rounding
        disc = abs(c * c - 4 * m * k) / (4 * m * k)
        tol = 1e-13 if disc > 1e-6 else 1e-6
        for x in ref:
            assert np.min(np.abs(ours - x)) <= tol * abs(x)
        if ours[0].imag != 0:
            assert ours[0].imag > 0 and ours[1] == np.conj(ours[0])
    assert lib.crane_quadratic_roots(0.0, 1.0, 1.0, P(re), P(im)) == BAD_ARGUMENT


def _c_hybrj(lib, f, J, x0, maxfev=None):
    n = len(x0)

    def cf(ctx, x, out):
        np.ctypeslib.as_array(out, (n,))[:] = f(np.ctypeslib.as_array(x, (n,)).copy())

    def cj(ctx, x, out):
        np.ctypeslib.as_array(out, (n * n,))[:] = np.asarray(J(np.ctypeslib.as_array(x, (n,)).copy())).ravel()

    a, b = POWELL_FN(cf), POWELL_FN(cj)
    x = np.array(x0, dtype=float)
    nfev = ctypes.c_int()
    info = lib.crane_hybrj(n, a, b, None, P(x), 1e-14, maxfev or 100 * (n + 1), 100.0, ctypes.byref(nfev))
    return x, info, nfev.value


def test_hybrj_follows_scipy_root_hybr(lib):
    """The same iterates as scipy.optimize.root(method="hybr", jac=...) to the bit: the
    same root, the same status (and so the same message) on systems that converge,
    stall or have no root."""
    rng = np.random.default_rng(8)
    statuses = set()
    for _ in range(150):
        n = int(rng.integers(1, 13))
        A, B = rng.normal(size=(n, n)), 0.5 * rng.normal(size=(n, n))
        c = rng.normal(size=n)

        def f(x):
            return A @ x + 2 * np.tanh(B @ x) + 0.3 * x**3 - c

        def J(x):
            return A + (2 * (1 - np.tanh(B @ x) ** 2))[:, None] * B + np.diag(0.9 * x**2)

        x0 = 3 * rng.normal(size=n)
        ref = root(f, x0, jac=J, method="hybr", options={"xtol": 1e-14})
        x, info, nfev = _c_hybrj(lib, f, J, x0)
        assert info == ref.status and np.array_equal(x, ref.x)
        assert nfev + 2 == ref.nfev          # scipy also counts its two argument checks
        statuses.add(info)
    assert {1, 4, 5} <= statuses             # converged and both kinds of no progress seen


def test_hybrj_stops_at_maxfev_as_scipy(lib):
    def f(x):                                # no root
        return np.array([x[0] ** 2 + 1.0 + 0.1 * x[1], x[1] - 0.5 * x[0]])

    def J(x):
        return np.array([[2 * x[0], 0.1], [-0.5, 1.0]])

    for maxfev in (3, 7, 12, 25):
        ref = root(f, [1.0, 0.3], jac=J, method="hybr", options={"xtol": 1e-14, "maxfev": maxfev})
        x, info, _ = _c_hybrj(lib, f, J, [1.0, 0.3], maxfev)
        assert info == ref.status == 2 and np.array_equal(x, ref.x)
