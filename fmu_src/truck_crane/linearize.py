"""Small oscillations: the model linearized about a static state (eigenvalues of M^-1 K)."""
from __future__ import annotations

import math

import numpy as np

from .model import N_Q, CraneModel


def stiffness_and_mass(model: CraneModel, x0: np.ndarray, coords=None, h: float = 1e-7, evaluate=None):
    """K = -d(Q - h)/dq and M at x0, restricted to ``coords`` (default: free coordinates).

    Contacts keep the state they have at x0 (a support in contact stays a spring).
    ``evaluate`` replaces ``model.evaluate`` (same signature and diagnostics).
    """
    coords = model.drives.free if coords is None else np.asarray(coords)
    u = np.zeros(14)
    evaluate = evaluate or model.evaluate

    def force(x):
        _, d = evaluate(x, u, diagnostics=True)
        return d["Q"] - d["h"]

    K = np.empty((len(coords), len(coords)))
    for j, c in enumerate(coords):
        xp, xm = x0.copy(), x0.copy()
        xp[c] += h
        xm[c] -= h
        K[:, j] = -(force(xp) - force(xm))[coords] / (2 * h)
    _, d = evaluate(x0, u, diagnostics=True)
    M = d["M"][np.ix_(coords, coords)]
    return 0.5 * (K + K.T), M, coords


def natural_modes(model: CraneModel, x0: np.ndarray, coords=None):
    """Angular frequencies [rad/s] (ascending) and mode shapes (columns, over coords)."""
    import scipy.linalg      # here, not at module level: off the FMU's start-up path
    K, M, coords = stiffness_and_mass(model, x0, coords)
    w2, shapes = scipy.linalg.eigh(K, M)
    return np.sqrt(np.clip(w2, 0.0, None)), shapes, coords


def dominant_mode(model: CraneModel, x0: np.ndarray, coordinate: int, coords=None) -> float:
    """Frequency of the mode in which ``coordinate`` has the largest kinetic share."""
    w, shapes, coords = natural_modes(model, x0, coords)
    _, d = model.evaluate(x0, np.zeros(14), diagnostics=True)
    M = d["M"][np.ix_(coords, coords)]
    k = list(coords).index(coordinate)
    share = [shapes[k, i] * (M[k] @ shapes[:, i]) for i in range(len(w))]
    return float(w[int(np.argmax(share))])


def first_order_matrix(model: CraneModel, x0: np.ndarray, h: float = 1e-7, rhs=None) -> np.ndarray:
    """System matrix A of the linearized first-order system about x0 over the free
    coordinates and their rates ([q_free, qd_free])."""
    coords = model.drives.free
    n = len(coords)
    u = np.zeros(14)
    rhs = rhs or model.evaluate

    def qdd(x):
        return rhs(x, u)[N_Q:2 * N_Q][coords]

    A = np.zeros((2 * n, 2 * n))
    A[:n, n:] = np.eye(n)
    for j, c in enumerate(coords):
        for off, col in ((0, j), (N_Q, n + j)):
            xp, xm = x0.copy(), x0.copy()
            xp[off + c] += h
            xm[off + c] -= h
            A[n:, col] = (qdd(xp) - qdd(xm)) / (2 * h)
    return A


def first_order_eigenvalues(model: CraneModel, x0: np.ndarray, h: float = 1e-7, rhs=None) -> np.ndarray:
    """Eigenvalues of the linearized first-order system about x0 [1/s] (free coordinates).

    Stiff damping (Rayleigh) and contact springs both enter. ``rhs(x, u)`` replaces
    ``model.evaluate`` (e.g. the native stepper's, the same equations).
    """
    return np.linalg.eigvals(first_order_matrix(model, x0, h, rhs))


def damped_modes(model: CraneModel, x0: np.ndarray, rhs=None) -> list[tuple[float, float, int, float]]:
    """Modes of the damped linearization about x0, ascending in frequency:
    (undamped natural frequency |lambda| / 2 pi [Hz], damping ratio -Re(lambda)/|lambda|,
    coordinate with the largest kinetic share, that share). One entry per complex pair;
    overdamped (real) roots are listed with ratio 1."""
    coords = model.drives.free
    n = len(coords)
    lam, vec = np.linalg.eig(first_order_matrix(model, x0, rhs=rhs))
    _, d = model.evaluate(x0, np.zeros(14), diagnostics=True)
    M = d["M"][np.ix_(coords, coords)]
    modes = []
    for i, l in enumerate(lam):
        if l.imag < 0 or abs(l) == 0:
            continue
        v = vec[:n, i]
        share = np.real(np.conj(v) * (M @ v))
        k = int(np.argmax(share))
        ratio = 1.0 if l.imag == 0 else -l.real / abs(l)
        modes.append((abs(l) / (2 * math.pi), float(ratio), int(coords[k]), float(share[k] / share.sum())))
    return sorted(modes)


def rk4_amplification(z):
    """Amplification factor of one classical RK4 step on y' = lambda y, z = h lambda."""
    return 1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24


def rk4_step_limits(eigenvalues) -> np.ndarray:
    """Per eigenvalue, the largest step h for which RK4 amplifies that mode no more than
    the exact solution does (|R(h lambda)| <= max(1, |exp(h lambda)|)), i.e. h lambda
    lies inside RK4's stability region; infinite where the mode does not limit the
    step. The first crossing of the boundary along each eigenvalue's ray is bracketed on
    a grid of h |lambda| (step 0.01, up to 4: the region ends below 3) and refined by 40
    bisections (to about 1e-14)."""
    lam = np.asarray(eigenvalues, dtype=complex).ravel()
    out = np.full(lam.shape, math.inf)
    mag = np.abs(lam)
    nz = mag > 0
    if not nz.any():
        return out
    ray = lam[nz] / mag[nz]
    # the crossing depends on the ray's direction only, and both sides of the test are
    # symmetric about the real axis (to the bit: real coefficients): one search per
    # direction, shared by a conjugate pair and by the real eigenvalues of one sign
    rays, back = np.unique(ray.real + 1j * np.abs(ray.imag), return_inverse=True)

    def outside(t, ray):
        z = t * ray
        return np.abs(rk4_amplification(z)) > np.maximum(1.0, np.abs(np.exp(z))) + 1e-12

    t = np.linspace(0.01, 4.0, 400)
    bad = outside(t[None, :], rays[:, None])
    limiting = bad.any(axis=1)
    if not limiting.any():
        return out
    first = np.argmax(bad[limiting], axis=1)
    hi = t[first]
    lo = np.where(first > 0, t[np.maximum(first - 1, 0)], 0.0)
    r = rays[limiting]
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        o = outside(mid, r)
        hi, lo = np.where(o, mid, hi), np.where(o, lo, mid)
    crossing = np.full(rays.shape, math.inf)
    crossing[limiting] = lo
    out[nz] = crossing[back.ravel()] / mag[nz]
    return out


def rk4_step_limit(eigenvalues) -> float:
    """Largest step h for which every eigenvalue lies inside RK4's stability region
    (the smallest of :func:`rk4_step_limits`); infinite if no eigenvalue limits it."""
    lim = rk4_step_limits(eigenvalues)
    return float(lim.min()) if lim.size else math.inf
