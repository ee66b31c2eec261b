"""Generator kinematics by frames: the chain rule through the upper-structure frame.

Every moving generator is g = c o + R b, with (o, R) the origin and rotation of the
upper structure (chassis tilt, slew, bearing tilt; coordinates q0..q6, q11, q14, q16,
q17) and b a short vector in that frame (boom elastic line, luff and telescope: q7,
q8, q12, q15). Instead of expanding r, J = dr/dq and gamma = (dJ/dt) qd of each
generator into one large expression, the frame quantities are derived once,

    o, Jo = do/dq, gamma_o;   R, dR/dq_c, R' = sum_c dR/dq_c qd_c, gamma_R = (dR'/dq) qd,

and each generator is composed from them and its own small b:

    r = o + R b
    J[:, c] = Jo[:, c] + (dR/dq_c) b + R db/dq_c
    gamma = gamma_o + gamma_R b + 2 R' b' + R gamma_b.

This is the same kinematics as :func:`kinematics.generators` (a test compares them),
only evaluated frame by frame: the generated program is several times shorter.
The load hangs from the tip: g_load = g_tip + q13 e(q9, q10, q11).
"""
from __future__ import annotations

import sympy as sp

from .kinematics import boom_local, boom_points, load_direction, q, qd, upper_frame

N_Q = 18


def _jacobian_and_gamma(v: sp.Matrix):
    J = v.jacobian(q)
    return J, (J * qd).jacobian(q) * qd


class _Frame:
    """Frame quantities as named symbols; ``assignments`` holds their expressions."""

    def __init__(self):
        self.assignments: list[tuple[sp.Symbol, sp.Expr]] = []
        o, R = upper_frame()
        Jo, gam_o = _jacobian_and_gamma(o)
        self.o = self._vector("o", o)
        self.Jo = sp.Matrix(3, N_Q, lambda i, c: self._name(f"Jo{i}_{c}", Jo[i, c]))
        self.gam_o = self._vector("go", gam_o)
        self.R = sp.Matrix(3, 3, lambda i, j: self._name(f"R{i}{j}", R[i, j]))
        dR = [R.diff(q[c]) for c in range(N_Q)]
        self.dR = [sp.Matrix(3, 3, lambda i, j, c=c: self._name(f"dR{i}{j}_{c}", dR[c][i, j]))
                   for c in range(N_Q)]
        Rdot = sum((dR[c] * qd[c] for c in range(N_Q)), sp.zeros(3, 3))
        gam_R = sum((Rdot.diff(q[c]) * qd[c] for c in range(N_Q)), sp.zeros(3, 3))
        self.Rdot = sp.Matrix(3, 3, lambda i, j: self._name(f"Rd{i}{j}", Rdot[i, j]))
        self.gam_R = sp.Matrix(3, 3, lambda i, j: self._name(f"gR{i}{j}", gam_R[i, j]))

    def _name(self, name: str, expr):
        expr = sp.sympify(expr)
        if expr == 0:
            return sp.Integer(0)
        s = sp.Symbol(f"f_{name}", real=True)
        self.assignments.append((s, expr))
        return s

    def _vector(self, name, v):
        return sp.Matrix([self._name(f"{name}{i}", v[i]) for i in range(3)])

    def point(self, b: sp.Matrix):
        """(r, J, gamma) of g = o + R b."""
        Jb, gam_b = _jacobian_and_gamma(b)
        bdot = Jb * qd
        r = self.o + self.R * b
        J = sp.Matrix(3, N_Q, lambda i, c: self.Jo[i, c] + (self.dR[c] * b)[i] + (self.R * Jb[:, c])[i])
        gam = self.gam_o + self.gam_R * b + 2 * self.Rdot * bdot + self.R * gam_b
        return r, J, gam

    def axis(self, i: int):
        """(r, J, gamma) of the axis vector g = R e_i."""
        J = sp.Matrix(3, N_Q, lambda k, c: self.dR[c][k, i])
        return self.R[:, i], J, self.gam_R[:, i]


def generator_program():
    """(frame assignments, [(name, r, J, gamma)]) in the order of
    :func:`kinematics.generators`; r, J, gamma are written in the frame symbols."""
    f = _Frame()
    gens = [("upper.origin", f.o, f.Jo, f.gam_o)]
    gens += [(f"upper.axis{i}", *f.axis(i)) for i in range(3)]
    for k, (_, z) in enumerate(boom_points()):
        gens.append((f"boom.point{k}", *f.point(boom_local(z))))
    r_tip, J_tip, gam_tip = f.point(boom_local(q[15]))
    gens.append(("boom.tip", r_tip, J_tip, gam_tip))
    offset = q[13] * load_direction()
    J_off, gam_off = _jacobian_and_gamma(offset)
    gens.append(("load", r_tip + offset, J_tip + J_off, gam_tip + gam_off))
    return f.assignments, gens
