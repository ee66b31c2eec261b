"""Small oscillations: the model linearized about a static state (eigenvalues of M^-1 K)."""
from __future__ import annotations

import numpy as np
import scipy.linalg

from .model import N_Q, CraneModel


def stiffness_and_mass(model: CraneModel, x0: np.ndarray, coords=None, h: float = 1e-7):
    """K = -d(Q - h)/dq and M at x0, restricted to ``coords`` (default: free coordinates).

    Contacts keep the state they have at x0 (a support in contact stays a spring).
    """
    coords = model.drives.free if coords is None else np.asarray(coords)
    u = np.zeros(14)

    def force(x):
        _, d = model.evaluate(x, u, diagnostics=True)
        return d["Q"] - d["h"]

    K = np.empty((len(coords), len(coords)))
    for j, c in enumerate(coords):
        xp, xm = x0.copy(), x0.copy()
        xp[c] += h
        xm[c] -= h
        K[:, j] = -(force(xp) - force(xm))[coords] / (2 * h)
    _, d = model.evaluate(x0, u, diagnostics=True)
    M = d["M"][np.ix_(coords, coords)]
    return 0.5 * (K + K.T), M, coords


def natural_modes(model: CraneModel, x0: np.ndarray, coords=None):
    """Angular frequencies [rad/s] (ascending) and mode shapes (columns, over coords)."""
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


def largest_rate(model: CraneModel, x0: np.ndarray, h: float = 1e-7) -> float:
    """Largest |eigenvalue| of the linearized first-order system about x0 [1/s].

    Stiff damping (Rayleigh) and contact springs both enter; an explicit RK4 step is
    stable for h |lambda| < 2.78.
    """
    coords = model.drives.free
    n = len(coords)
    u = np.zeros(14)

    def qdd(x):
        return model.evaluate(x, u)[N_Q:2 * N_Q][coords]

    A = np.zeros((2 * n, 2 * n))
    A[:n, n:] = np.eye(n)
    for j, c in enumerate(coords):
        for off, col in ((0, j), (N_Q, n + j)):
            xp, xm = x0.copy(), x0.copy()
            xp[off + c] += h
            xm[off + c] -= h
            A[n:, col] = (qdd(xp) - qdd(xm)) / (2 * h)
    return float(np.abs(np.linalg.eigvals(A)).max())
