"""Structural damping as a ratio of critical per mode (crane-model: "per-mode ratio").

Each structural element group (chassis beams and torsion, slewing bearing, boom) has a
damping ratio zeta_e: the ratio of critical a mode would have if that group held all of
its strain energy (half the group's loss factor, as for hysteretic damping). A mode of
the crane linearized about its static state at the start then gets

    zeta_i = sum_e zeta_e * (strain energy of group e in mode i) / (its total energy),

so no mode gets more than the largest zeta_e from the structure, whatever its frequency
(stiffness-proportional damping grows with frequency: a bearing damper strong enough
for the 0.8 Hz bearing mode put 25 % on a 6.9 Hz mode on tyres). The damping matrix over
the free coordinates is the modal sum

    C = M Phi diag(2 zeta_i omega_i) Phi^T M     (Phi mass-normalized),

symmetric and positive semidefinite: the force -C qd only ever dissipates (power
qd^T C qd, which the energy balance counts). Rigid-body motion (free drives, load sway
without strain) is not damped. The simulator rebuilds C from the current configuration
when the drives have moved far from the last one (truck_crane.simulator.DAMPING_REBUILD). Contact, rope and cylinder
dampers are separate viscous laws and add to it.
"""
from __future__ import annotations

import numpy as np

from .model import N_Q

#: element groups: their damping-ratio parameter and their stiffnesses in the kernel vector
GROUPS = (("chassis.damping_ratio", ("EI_F", "EI_R", "EI_L", "k_tor")),
          ("bearing.damping_ratio", ("c14",)),
          ("boom.damping_ratio", ("EI_v", "EI_h")))
_STIFFNESSES = tuple(n for _, names in GROUPS for n in names)


def group_stiffness(model, group: tuple[str, ...], coords, q0, h: float = 1e-7) -> np.ndarray:
    """Hessian over ``coords`` of the strain energy of one element group at q0 (the
    kernel's potential with gravity and every other stiffness set to zero)."""
    names = list(model.eom.P_NAMES)
    p = np.array(model.p, dtype=float)
    p[names.index("g")] = 0.0
    for n in _STIFFNESSES:
        if n not in group:
            p[names.index(n)] = 0.0
    K = np.empty((len(coords), len(coords)))
    for j, c in enumerate(coords):
        qp, qm = q0.copy(), q0.copy()
        qp[c] += h
        qm[c] -= h
        K[:, j] = (model.eom.potential(qp, p)[1] - model.eom.potential(qm, p)[1])[coords] / (2 * h)
    return 0.5 * (K + K.T)


def modal_damping_matrix(model, x0: np.ndarray, evaluate=None) -> tuple[np.ndarray, list]:
    """(C over all N_Q coordinates, [(omega_i, zeta_i)]) for the static state x0.

    ``evaluate`` replaces ``model.evaluate`` (e.g. the native stepper's). The model's
    own modal damping must be zero while K is taken (it does not enter at qd = 0)."""
    from .linearize import stiffness_and_mass
    coords = model.drives.free
    # a step of 1e-6 (not 1e-7): Python and native kernels then give C alike to 1e-10
    K, M, _ = stiffness_and_mass(model, x0, coords, h=1e-6, evaluate=evaluate)
    # K phi = omega^2 M phi by numpy alone (no scipy on the FMU's start-up path)
    L = np.linalg.cholesky(M)
    Li = np.linalg.inv(L)
    w2, Y = np.linalg.eigh(Li @ K @ Li.T)
    Phi = Li.T @ Y                                   # mass-normalized: Phi^T M Phi = I
    zeta = np.zeros(len(w2))
    q0 = np.asarray(x0[:N_Q], dtype=float)
    for par, names in GROUPS:
        z_e = float(model.par[par])
        if z_e == 0.0:
            continue
        Ke = group_stiffness(model, names, coords, q0)
        strain = np.einsum("ij,ik,kj->j", Phi, Ke, Phi)      # phi_i^T K_e phi_i
        with np.errstate(divide="ignore", invalid="ignore"):
            share = np.where(w2 > 0.0, strain / w2, 0.0)
        zeta += z_e * np.clip(share, 0.0, 1.0)
    omega = np.sqrt(np.clip(w2, 0.0, None))
    MPhi = M @ Phi
    C_free = (MPhi * (2.0 * zeta * omega)) @ MPhi.T
    C = np.zeros((N_Q, N_Q))
    C[np.ix_(coords, coords)] = 0.5 * (C_free + C_free.T)
    return C, list(zip(omega.tolist(), zeta.tolist()))
