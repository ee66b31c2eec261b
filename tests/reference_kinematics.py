"""An independent numeric forward kinematics of the crane, written from
crane-model.md section 2 with plain numpy rotation matrices (no sympy, no generated
code). The tests use it to build T and V from first principles and check the derived
equations of motion against them.
"""
from __future__ import annotations

import numpy as np

from truck_crane.model import GAP_MID, upper_bodies

G3 = [(-np.sqrt(0.6), 5 / 9), (0.0, 8 / 9), (np.sqrt(0.6), 5 / 9)]
G4 = list(zip(*np.polynomial.legendre.leggauss(4)))


def rx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def ry(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


class ReferenceCrane:
    """Mass points (m_i, r_i(q)) of the whole crane and its smooth potential energy."""

    def __init__(self, v: dict):
        self.v = v
        tyres = v["support.mode"] == 1
        self.xF = v["support.tyre_front_x"] if tyres else v["support.outrigger_front_x"]
        self.xR = v["support.tyre_rear_x"] if tyres else v["support.outrigger_rear_x"]
        self.b = (v["support.tyre_track"] if tyres else v["support.outrigger_span"]) / 2

    # chassis displacement field
    def _wF(self, q, s):
        return -((1 - s) * q[0] + s * q[1]) - 4 * s * (1 - s) * q[4]

    def _wR(self, q, s):
        return -((1 - s) * q[2] + s * q[3]) - 4 * s * (1 - s) * q[5]

    def _wL(self, q, sig):
        return (1 - sig) * self._wR(q, 0.5) + sig * self._wF(q, 0.5) - 4 * sig * (1 - sig) * q[6]

    def _roll(self, q, sig):
        return (1 - sig) * (q[3] - q[2]) / (2 * self.b) + sig * (q[1] - q[0]) / (2 * self.b)

    def points(self, q):
        """List of (mass, position) for every mass point; rigid bodies as point sets."""
        v, xF, xR, b = self.v, self.xF, self.xR, self.b
        hc, span = v["chassis.height"], self.xF - self.xR
        off = np.array([q[16], q[17], 0.0])
        pts = []
        for xi, wi in G4:
            s = (xi + 1) / 2
            y = b * (1 - 2 * s)
            pts.append((v["chassis.front_beam_mass"] * wi / 2, off + [xF, y, hc + self._wF(q, s)]))
            pts.append((v["chassis.rear_beam_mass"] * wi / 2, off + [xR, y, hc + self._wR(q, s)]))
            pts.append((v["chassis.long_beam_mass"] * wi / 2, off + [xR + s * span, 0, hc + self._wL(q, s)]))
        for i, (x, y) in enumerate([(xF, b), (xF, -b), (xR, b), (xR, -b)]):
            pts.append((v["outrigger.mass"], off + [x, y, hc - q[i]]))
        for key in ("cab", "drive"):
            x, y, z = (v[f"chassis.{key}_{a}"] for a in "xyz")
            sig = (x - xR) / span
            pts.append((v[f"chassis.{key}_mass"], off + [x, y, z + self._wL(q, sig) + y * self._roll(q, sig)]))
        # turntable frame: vertical displacement, pitch = -slope, roll
        sig = (v["turntable.x"] - xR) / span
        eps = 1e-6
        slope = (self._wL(q, sig + eps) - self._wL(q, sig - eps)) / (2 * eps) / span
        o = off + [v["turntable.x"], 0, v["turntable.height"] + self._wL(q, sig)]
        Rs = rz(np.pi + q[11])
        Ru = ry(-slope) @ rx(self._roll(q, sig)) @ Rs @ ry(q[14])
        for m, c, theta in upper_bodies(v):
            # a body with second moments theta about its centre: six points at +-a_k
            c = np.array(c)
            if m <= 0:
                continue
            if any(theta):
                for k in range(3):
                    a = np.sqrt(3 * theta[k] / m) if theta[k] else 0.0
                    for sgn in (1, -1):
                        e = np.zeros(3)
                        e[k] = sgn * a
                        pts.append((m / 6, o + Ru @ (c + e)))
            else:
                pts.append((m, o + Ru @ c))
        L, L0, ls = q[15], v["boom.length_min"], v["boom.section_length"]
        e = L - L0
        foot = np.array([v["boom.foot_x"], 0, v["boom.foot_z"]])

        def boom(z):
            return o + Ru @ (foot + ry(-q[12]) @ np.array([z, q[7] * z * z / L, -q[8] * z * z / L]))

        for m, a, bb in [(v["boom.base_mass"], 0, L0),
                         (v["boom.middle_mass"], L0 - GAP_MID - ls + e / 2, L0 - GAP_MID + e / 2),
                         (v["boom.fly_mass"], L0 - ls + e, L)]:
            c, h = (a + bb) / 2, (bb - a) / 2
            for xi, wi in G3:
                pts.append((m * wi / 2, boom(c + xi * h)))
        tip = boom(L)
        pts.append((v["boom.head_mass"], tip))
        eload = Rs @ np.array([np.sin(q[9]) * np.cos(q[10]), np.sin(q[10]), -np.cos(q[9]) * np.cos(q[10])])
        pts.append((v["load.mass"] + v["load.hook_mass"], tip + q[13] * eload))
        return pts

    def kinetic(self, q, qd):
        """T = 1/2 sum m |r'|^2 with r' by central differences along qd."""
        eps = 1e-5 / max(np.abs(qd).max(), 1e-300)     # displacement ~1e-5: round-off ~1e-11
        a, b = self.points(q + eps * qd), self.points(q - eps * qd)
        return 0.5 * sum(m * np.sum(((ra - rb) / (2 * eps)) ** 2) for (m, ra), (_, rb) in zip(a, b))

    def potential(self, q):
        """Gravity of every point plus the closed-form elastic energies of section 3."""
        v = self.v
        g = v["environment.gravity"]
        V = g * sum(m * r[2] for m, r in self.points(q))
        lF = lR = 2 * self.b
        lL = self.xF - self.xR
        V += 32 * v["chassis.front_beam_EI"] * q[4] ** 2 / lF**3
        V += 32 * v["chassis.rear_beam_EI"] * q[5] ** 2 / lR**3
        V += 32 * v["chassis.long_beam_EI"] * q[6] ** 2 / lL**3
        V += 0.5 * v["chassis.torsion_stiffness"] * ((q[1] - q[0]) / lF - (q[3] - q[2]) / lR) ** 2
        V += 0.5 * v["bearing.stiffness"] * q[14] ** 2
        V += 2 * (v["boom.EI_vertical"] * q[8] ** 2 + v["boom.EI_horizontal"] * q[7] ** 2) / q[15]
        return V

    def total_mass_and_cg(self, q):
        pts = self.points(q)
        m = sum(mi for mi, _ in pts)
        return m, sum(mi * r for mi, r in pts) / m
