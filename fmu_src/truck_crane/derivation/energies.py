"""Energies of paper eq. 8-11 and the Lagrange terms derived from them (sympy).

T = 1/2 sum_a sum_b W_ab g_a' . g_b'  (all bodies through their generators)
V = gravity of every body + support-independent elastic energies (chassis beams,
    chassis torsion, bearing tilt, boom bending in both planes)
Phi = Rayleigh dissipation of the chassis, bearing, boom and luffing cylinder.

With g_a' = J_a qd, Lagrange's equations of the second kind,
d/dt(dT/dqd) - dT/dq + dV/dq + dPhi/dqd = Q, become exactly
M qdd + h = Q - dV/dq - dPhi/dqd with M = sum W_ab J_a^T J_b and
h = sum W_ab J_a^T gamma_b, gamma_b = (dJ_b/dt) qd. The generated code evaluates J_a and
gamma_a symbolically derived here; the test suite checks M against the Hessian of T and
the whole right-hand side against a finite-difference Lagrange evaluation of T and V.
Unilateral supports, rope, contact, friction and drives are generalized forces Q
evaluated numerically in ``truck_crane.forces``.
"""
from __future__ import annotations

import sympy as sp

from .kinematics import (P, boom_points, chassis_points, cylinder_length, generators, q, qd,
                         roll_front, roll_rear)


def generator_terms():
    """Positions r_a, Jacobians J_a = dr_a/dq and gamma_a = (dJ_a/dt) qd."""
    out = []
    for name, r in generators():
        J = r.jacobian(q)
        v = J * qd
        gamma = v.jacobian(q) * qd
        out.append((name, r, J, gamma))
    return out


def point_masses():
    """Masses of the point generators (boom points, pulley head, hook with load)."""
    return [m for m, _ in boom_points()] + [P["m_head"], P["m_hook"] + P["m_load"]]


def elastic_stiffness_terms():
    """(stiffness, coordinate expression) pairs with V_el = 1/2 sum k x^2."""
    lF, lR, lL = 2 * P["bY"], 2 * P["bY"], P["xF"] - P["xR"]
    L = q[15]
    return [
        (64 * P["EI_F"] / lF**3, q[4]),      # parabola w = 4 s(1-s) q: V = 32 EI q^2 / l^3
        (64 * P["EI_R"] / lR**3, q[5]),
        (64 * P["EI_L"] / lL**3, q[6]),
        (P["k_tor"], roll_front() - roll_rear()),
        (P["c14"], q[14]),
        (4 * P["EI_h"] / L, q[7]),           # boom: 1/2 int EI (2 q / L)^2 dz = 2 EI q^2 / L
        (4 * P["EI_v"] / L, q[8]),
    ]


def potential_energy():
    """Smooth potential energy V(q): gravity of all bodies plus elastic energies."""
    g = P["g"]
    V = sum(m * r[2] for m, r in chassis_points()) * g
    gens = dict(generators())
    V += g * (P["m_u"] * gens["upper.origin"][2] + P["s_ux"] * gens["upper.axis0"][2]
              + P["s_uy"] * gens["upper.axis1"][2] + P["s_uz"] * gens["upper.axis2"][2])
    names = [f"boom.point{k}" for k in range(len(boom_points()))] + ["boom.tip", "load"]
    V += g * sum(m * gens[n][2] for m, n in zip(point_masses(), names))
    V += sum(k * x**2 for k, x in elastic_stiffness_terms()) / 2
    return V


def dissipation_function():
    """Rayleigh function Phi(q, qd) of the smooth dampers."""
    terms = elastic_stiffness_terms()
    beta = [P["beta_ch"]] * 4 + [P["beta_14"]] + [P["beta_b"]] * 2
    Phi = 0
    for b, (k, x) in zip(beta, terms):
        xdot = sum(sp.diff(x, q[i]) * qd[i] for i in range(18))
        Phi += b * k * xdot**2 / 2
    lc = cylinder_length()
    Phi += P["c_cyl"] * (sp.diff(lc, q[12]) * qd[12])**2 / 2
    return Phi


def chassis_terms():
    """Masses, positions and (constant) Jacobians of the chassis mass points."""
    pts = chassis_points()
    return [(m, r, r.jacobian(q)) for m, r in pts]
