"""The derived equations of motion against T and V built independently.

``reference_kinematics`` re-implements the kinematic chain with numpy rotation
matrices; T and V from it, differentiated numerically, must reproduce the generated
mass matrix and the whole Lagrange right-hand side.
"""
import numpy as np
import pytest

from reference_kinematics import ReferenceCrane
from truck_crane.model import CraneModel, N_Q


def random_state(rng):
    q = rng.normal(0, 1, N_Q) * [3e-3] * 4 + 0
    q = np.concatenate([rng.normal(0, 3e-3, 4), rng.normal(0, 2e-3, 3), rng.normal(0, 5e-3, 2),
                        rng.normal(0, 0.1, 2), [rng.uniform(-3, 3), rng.uniform(0.2, 1.2),
                                                rng.uniform(3, 12), rng.normal(0, 5e-3),
                                                rng.uniform(8, 18)], rng.normal(0, 1, 2)])
    qd = rng.normal(0, 0.05, N_Q)
    return q, qd


@pytest.fixture(scope="module")
def crane():
    model = CraneModel({"support.mode": 0}, backend="python")
    return model, ReferenceCrane(model.par)


def mass_matrix_from_T(ref, q, eps=1e-3):
    """Hessian of T in the velocities (T is quadratic in qd: exact by polarization)."""
    n = N_Q
    E = np.eye(n) * eps
    T = lambda qd: ref.kinetic(q, qd)
    M = np.empty((n, n))
    d = [T(E[i]) for i in range(n)]
    for i in range(n):
        M[i, i] = 2 * d[i] / eps**2
        for j in range(i):
            M[i, j] = M[j, i] = (T(E[i] + E[j]) - d[i] - d[j]) / eps**2
    return M


def test_mass_matrix_is_hessian_of_T(crane):
    model, ref = crane
    rng = np.random.default_rng(1)
    for _ in range(3):
        q, qd = random_state(rng)
        x = np.zeros(40)
        x[:N_Q], x[N_Q:2 * N_Q] = q, qd
        _, d = model.evaluate(x, np.zeros(14), diagnostics=True)
        M_ref = mass_matrix_from_T(ref, q)
        err = np.abs(d["M"] - M_ref).max() / np.abs(M_ref).max()
        assert err < 1e-6, err


def test_rhs_is_lagrange_of_T_and_V(crane):
    """M qdd + h + dV/dq equals d/dt(dT/dqd) - dT/dq + dV/dq by finite differences."""
    model, ref = crane
    rng = np.random.default_rng(2)
    eom = model.eom
    for _ in range(2):
        q, qd = random_state(rng)
        qdd = rng.normal(0, 0.5, N_Q)
        # generated side
        x = np.zeros(40)
        x[:N_Q], x[N_Q:2 * N_Q] = q, qd
        _, d = model.evaluate(x, np.zeros(14), diagnostics=True)
        _, dV = eom.potential(q, model.p)
        lhs_gen = d["M"] @ qdd + d["h"] + dV
        # reference side: p(q, qd) = dT/dqd = M_ref(q) qd
        def dpdt_central(h):
            p_plus = mass_matrix_from_T(ref, q + h * qd) @ (qd + h * qdd)
            p_minus = mass_matrix_from_T(ref, q - h * qd) @ (qd - h * qdd)
            return (p_plus - p_minus) / (2 * h)
        dpdt = (4 * dpdt_central(1e-3) - dpdt_central(2e-3)) / 3      # Richardson: O(h^4)
        dTdq = np.empty(N_Q)
        dVdq = np.empty(N_Q)
        for i in range(N_Q):
            e = np.zeros(N_Q)
            e[i] = 1e-5 * max(1.0, abs(q[i]))
            dTdq[i] = (ref.kinetic(q + e, qd) - ref.kinetic(q - e, qd)) / (2 * e[i])
            dVdq[i] = (ref.potential(q + e) - ref.potential(q - e)) / (2 * e[i])
        lhs_ref = dpdt - dTdq + dVdq
        scale = np.abs(lhs_ref).max()
        err = np.abs(lhs_gen - lhs_ref).max() / scale
        assert err < 1e-6, (err, np.argmax(np.abs(lhs_gen - lhs_ref)))


def test_framewise_generators_equal_the_expanded_chain(crane):
    """The generated generator kernel (composed frame by frame, derivation.framewise)
    against the chain of kinematics.generators() evaluated directly: positions, the
    Jacobians by central differences of those positions, gamma = (dJ/dt) qd by central
    differences of J qd along qd."""
    import sympy as sp
    from truck_crane.derivation import kinematics
    model, _ = crane
    exprs = [r for _, r in kinematics.generators()]
    positions = sp.lambdify([kinematics.q, kinematics.p], sp.Matrix.vstack(*[r.T for r in exprs]), "numpy")
    p = model.p

    def chain(q):
        return np.asarray(positions(q, p), dtype=float)

    rng = np.random.default_rng(4)
    for _ in range(3):
        q, qd = random_state(rng)
        r, J, gam = model.eom.generators(q, qd, p)
        assert np.abs(r - chain(q)).max() < 1e-12 * np.abs(r).max()
        h = 1e-6
        J_fd = np.stack([(chain(q + h * e) - chain(q - h * e)) / (2 * h) for e in np.eye(N_Q)], axis=-1)
        assert np.abs(J - J_fd).max() < 1e-6 * np.abs(J).max()
        Jqd = lambda qq: model.eom.generators(qq, qd, p)[1] @ qd          # noqa: E731
        gam_fd = (Jqd(q + h * qd) - Jqd(q - h * qd)) / (2 * h)
        assert np.abs(gam - gam_fd).max() < 1e-6 * max(np.abs(gam).max(), 1e-3)
