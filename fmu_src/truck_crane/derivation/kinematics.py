"""Kinematic chain of the truck crane (paper section 2, eq. 5-7), in sympy.

Bodies are described by *generators*: vectors g_a(q) in the ground frame such that the
position of every mass point is a fixed linear combination of them. A point mass is one
generator; the rigid upper structure is four (its origin and its three axis vectors),
so its kinetic energy is exact with its full inertia (mass moment matrix W).
"""
from __future__ import annotations

import sympy as sp

N_Q = 18
q = sp.Matrix(sp.symbols("q0:18", real=True))
qd = sp.Matrix(sp.symbols("qd0:18", real=True))

# Parameters that enter the symbolic expressions (order = generated code's p vector).
P_NAMES = [
    "xF", "xR", "bY",            # support geometry of the active support mode
    "h_ch", "x_t", "h_t",       # chassis beam height, slewing axis station, bearing height
    "x_f", "z_f",               # boom foot in the upper frame
    "L0", "l_sec", "gap_mid",   # retracted length, section length, middle-section end gap
    "m_base", "m_mid", "m_fly", "m_head", "m_hook",  # boom and hook masses (load mass separate)
    "m_u", "s_ux", "s_uy", "s_uz",   # upper structure mass and first moments (upper frame)
    "m_FB", "m_RB", "m_LB", "m_out", # chassis beam and outrigger masses
    "m_cab", "x_cab", "y_cab", "z_cab", "m_cd", "x_cd", "y_cd", "z_cd",
    "EI_F", "EI_R", "EI_L", "k_tor", "c14", "EI_v", "EI_h", "g",
    "x_A", "z_A", "s_B", "d_B",      # luffing cylinder pivots
    "beta_ch", "beta_b", "beta_14", "c_cyl",
    "m_load",
]
p = sp.Matrix(sp.symbols(P_NAMES, real=True))
P = dict(zip(P_NAMES, p))

# Gauss-Legendre 3-point rule on [-1, 1]
_GAUSS3 = [(-sp.sqrt(sp.Rational(3, 5)), sp.Rational(5, 9)), (sp.Integer(0), sp.Rational(8, 9)),
           (sp.sqrt(sp.Rational(3, 5)), sp.Rational(5, 9))]
_GAUSS4 = [(-0.8611363115940526, 0.3478548451374538), (-0.3399810435848563, 0.6521451548625461),
           (0.3399810435848563, 0.6521451548625461), (0.8611363115940526, 0.3478548451374538)]


def Rx(a):
    c, s = sp.cos(a), sp.sin(a)
    return sp.Matrix([[1, 0, 0], [0, c, -s], [0, s, c]])


def Ry(a):
    c, s = sp.cos(a), sp.sin(a)
    return sp.Matrix([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def Rz(a):
    c, s = sp.cos(a), sp.sin(a)
    return sp.Matrix([[c, -s, 0], [s, c, 0], [0, 0, 1]])


# ---- chassis grillage (linear displacement field, section 2) -------------------------
def front_beam_w(s):
    """Vertical displacement of the front beam at s in [0,1] from S0 (left) to S1."""
    return -((1 - s) * q[0] + s * q[1]) - 4 * s * (1 - s) * q[4]


def rear_beam_w(s):
    return -((1 - s) * q[2] + s * q[3]) - 4 * s * (1 - s) * q[5]


def long_beam_w(sig):
    """Longitudinal beam, sig in [0,1] from the rear to the front beam mid-points."""
    return (1 - sig) * rear_beam_w(sp.Rational(1, 2)) + sig * front_beam_w(sp.Rational(1, 2)) \
        - 4 * sig * (1 - sig) * q[6]


def roll_front():
    return (-q[0] + q[1]) / (2 * P["bY"])      # left side up is positive (about +x)


def roll_rear():
    return (-q[2] + q[3]) / (2 * P["bY"])


def station(x):
    return (x - P["xR"]) / (P["xF"] - P["xR"])


def chassis_w(x, y):
    sig = station(x)
    return long_beam_w(sig) + y * ((1 - sig) * roll_rear() + sig * roll_front())


def chassis_point(x, y, z):
    return sp.Matrix([x + q[16], y + q[17], z + chassis_w(x, y)])


def chassis_points():
    """(mass, position) of every chassis mass point: beams by Gauss quadrature,
    outriggers at the supports, lumped cab and carrier drive unit."""
    pts = []
    hc, bY = P["h_ch"], P["bY"]
    for xi, wi in _GAUSS4:
        s = sp.Float((xi + 1) / 2)
        y = bY * (1 - 2 * s)
        pts.append((P["m_FB"] * wi / 2, sp.Matrix([P["xF"] + q[16], y + q[17], hc + front_beam_w(s)])))
        pts.append((P["m_RB"] * wi / 2, sp.Matrix([P["xR"] + q[16], y + q[17], hc + rear_beam_w(s)])))
        x = P["xR"] + s * (P["xF"] - P["xR"])
        pts.append((P["m_LB"] * wi / 2, sp.Matrix([x + q[16], q[17], hc + long_beam_w(s)])))
    corners = [(P["xF"], bY, 0), (P["xF"], -bY, 1), (P["xR"], bY, 2), (P["xR"], -bY, 3)]
    for x, y, i in corners:
        pts.append((P["m_out"], sp.Matrix([x + q[16], y + q[17], hc - q[i]])))
    pts.append((P["m_cab"], chassis_point(P["x_cab"], P["y_cab"], P["z_cab"])))
    pts.append((P["m_cd"], chassis_point(P["x_cd"], P["y_cd"], P["z_cd"])))
    return pts


# ---- turntable, slew, bearing tilt -----------------------------------------------------
def turntable_frame():
    sig = station(P["x_t"])
    w = long_beam_w(sig)
    slope = sp.diff(long_beam_w(sp.Symbol("_s")), sp.Symbol("_s")).subs(sp.Symbol("_s"), sig) \
        / (P["xF"] - P["xR"])
    pitch = -slope                                       # Ry(+) tilts x downwards
    roll = (1 - sig) * roll_rear() + sig * roll_front()
    origin = sp.Matrix([P["x_t"] + q[16], q[17], P["h_t"] + w])
    return origin, Ry(pitch) * Rx(roll)


def slew_matrix():
    """Ground-vertical slewed frame: slew 0 puts the boom over the rear (x' = -x)."""
    return Rz(sp.pi + q[11])


def upper_frame():
    """Origin and rotation of the upper structure: turntable, slew Rz(q11), tilt Ry(q14)."""
    o, Rt = turntable_frame()
    return o, Rt * slew_matrix() * Ry(q[14])


# ---- boom ------------------------------------------------------------------------------
def boom_local(z):
    """Point of the boom's elastic line at axial station z, in the upper frame (eq. 3)."""
    L = q[15]
    local = sp.Matrix([z, q[7] * z**2 / L, -q[8] * z**2 / L])
    return sp.Matrix([P["x_f"], 0, P["z_f"]]) + Ry(-q[12]) * local


def boom_points():
    """(mass, axial station) of boom mass points; sections extend in step."""
    L, L0, ls = q[15], P["L0"], P["l_sec"]
    e = L - L0
    sections = [(P["m_base"], 0, L0), (P["m_mid"], L0 - P["gap_mid"] - ls + e / 2, L0 - P["gap_mid"] + e / 2),
                (P["m_fly"], L0 - ls + e, L)]
    pts = []
    for m, a, b in sections:
        c, h = (a + b) / 2, (b - a) / 2
        for xi, wi in _GAUSS3:
            pts.append((m * wi / 2, c + xi * h))
    return pts


def load_direction():
    """Unit vector tip -> load, angles from the vertical in the slewed, untilted frame."""
    e_loc = sp.Matrix([sp.sin(q[9]) * sp.cos(q[10]), sp.sin(q[10]), -sp.cos(q[9]) * sp.cos(q[10])])
    return slew_matrix() * e_loc


def cylinder_length():
    """Luffing cylinder length between its stand and boom pivots (depends on q12 only)."""
    A = sp.Matrix([P["x_A"], 0, P["z_A"]])
    B = sp.Matrix([P["x_f"], 0, P["z_f"]]) + Ry(-q[12]) * sp.Matrix([P["s_B"], 0, P["d_B"]])
    d = B - A
    return sp.sqrt(d.dot(d))


def generators():
    """Moving generators and their kind.

    Returns a list of (name, vector) with the upper structure first (origin and three
    axis vectors), then boom points, the pulley head (tip) and the load point.
    """
    o, Ru = upper_frame()
    gens = [("upper.origin", o)] + [(f"upper.axis{i}", Ru[:, i]) for i in range(3)]
    for k, (m, z) in enumerate(boom_points()):
        gens.append((f"boom.point{k}", o + Ru * boom_local(z)))
    tip = o + Ru * boom_local(q[15])
    gens.append(("boom.tip", tip))
    gens.append(("load", tip + q[13] * load_direction()))
    return gens
