"""The impact load (paper case II) mode by mode.

Paper case II starts the crane in its static state without the load and lets the hook
load act from t = 0. Linearized about that state, the load is a step force F whose
static answer is the loaded-minus-unloaded static deflection d = K^-1 F. With the
modes K phi_i = omega_i^2 M phi_i (mass-normalized), d splits into

    d = sum_i phi_i (phi_i^T F) / omega_i^2,

and each part answers the step as a damped oscillator,
1 - exp(-zeta w t) (cos w_d t + zeta / sqrt(1 - zeta^2) sin w_d t), peaking at
1 + exp(-zeta pi / sqrt(1 - zeta^2)) after half a period. A coordinate whose static
deflection lies in one mode nearly doubles; one spread over modes of different periods
does not, because they peak at different times. ``zeta_i`` is the ratio the damping
of the run (per-mode structural damping built at this state, support and cylinder
dampers) gives mode i: phi_i^T C phi_i / (2 omega_i), C the linearized damping.
"""
from __future__ import annotations

import math

import numpy as np

from .model import N_Q, CraneModel
from .statics import initial_state, unloaded_static_state


def impact_load_modes(parameters: dict) -> dict:
    """Modal split of the hook load's static deflection for ``parameters`` (a paper
    run's: rigid rope; either lift case). Returns {"coords", "omega", "zeta", "phi",
    "static" (d over coords), "share" (columns: mode i's part of d, as a fraction of d per
    coordinate), "unloaded" (x of the unloaded static state)}."""
    import scipy.linalg      # here: off the FMU's start-up path
    from .linearize import stiffness_and_mass
    from .modal_damping import modal_damping_matrix
    # the same crane with the load hanging in equilibrium (lift case 1) gives d
    model = CraneModel(dict(parameters, **{"load.lift_case": 1}), backend="python")
    loaded, _ = initial_state(model)
    unloaded, _ = unloaded_static_state(model)
    model.C_modal[...] = modal_damping_matrix(model, unloaded)[0]    # as the simulator builds it
    K, M, coords = stiffness_and_mass(model, unloaded)
    C = _damping_matrix(model, unloaded, coords)
    w2, phi = scipy.linalg.eigh(K, M)
    omega = np.sqrt(np.clip(w2, 0.0, None))
    zeta = np.array([phi[:, i] @ C @ phi[:, i] / (2 * omega[i]) if omega[i] > 0 else 0.0
                     for i in range(len(omega))])
    d = (loaded[:N_Q] - unloaded[:N_Q])[coords]
    parts = phi * (phi.T @ (K @ d)) / np.where(w2 > 0, w2, np.inf)
    with np.errstate(divide="ignore", invalid="ignore"):
        share = np.where(np.abs(d)[:, None] > 0, parts / d[:, None], 0.0)
    return {"coords": np.asarray(coords), "omega": omega, "zeta": zeta, "phi": phi, "M": M,
            "static": d, "share": share, "unloaded": unloaded}


def _damping_matrix(model: CraneModel, x0: np.ndarray, coords, h: float = 1e-6) -> np.ndarray:
    """Linearized damping -d(Q - h)/d(qd) over coords at x0 (every damper of the model)."""
    u = np.zeros(14)

    def force(x):
        _, d = model.evaluate(x, u, diagnostics=True)
        return d["Q"] - d["h"]

    C = np.empty((len(coords), len(coords)))
    for j, c in enumerate(coords):
        xp, xm = x0.copy(), x0.copy()
        xp[N_Q + c] += h
        xm[N_Q + c] -= h
        C[:, j] = -(force(xp) - force(xm))[coords] / (2 * h)
    return 0.5 * (C + C.T)


def step_response(omega: float, zeta: float, t) -> np.ndarray:
    """Response of a damped oscillator to a unit step of its static deflection."""
    t = np.asarray(t, dtype=float)
    if omega <= 0.0:
        return np.zeros_like(t)
    z = min(zeta, 0.999999)
    wd = omega * math.sqrt(1 - z * z)
    return 1 - np.exp(-z * omega * t) * (np.cos(wd * t) + z / math.sqrt(1 - z * z) * np.sin(wd * t))


def linear_impact_response(modes: dict, t) -> np.ndarray:
    """Deflection from the unloaded state over time (rows: t, columns: coords), the sum
    of every mode's step response: the linear prediction of the impact load alone (no
    hoist motion)."""
    d = modes["static"]
    y = np.zeros((len(t), len(d)))
    for i, w in enumerate(modes["omega"]):
        y += np.outer(step_response(w, modes["zeta"][i], t), modes["share"][:, i] * d)
    return y


def modal_parts(modes: dict, run, coordinate: int, row: int) -> np.ndarray:
    """Mode by mode, the part of ``coordinate``'s deflection from the unloaded state that a
    simulated run has at output row ``row``, as fractions of that coordinate's static
    deflection: phi_i (phi_i^T M (q - q_unloaded)), projected over the free coordinates."""
    coords = list(modes["coords"])
    q = np.array([run[f"q[{c}]"][row] for c in coords]) - modes["unloaded"][coords]
    eta = modes["phi"].T @ modes["M"] @ q
    k = coords.index(coordinate)
    return modes["phi"][k] * eta / modes["static"][k]
