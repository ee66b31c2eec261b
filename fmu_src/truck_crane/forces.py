"""Non-smooth generalized-force laws: unilateral contacts, rope, friction, drives.

Each law returns the force and splits its power into a conservative part (a potential
the model reports) and a dissipated part, so the energy balance can be checked.
"""
from __future__ import annotations

import math

# Velocity scales of the regularized Coulomb laws (tanh): small against drive speeds.
EPS_ROT = 1e-3     # rad/s
EPS_LIN = 1e-3     # m/s


def unilateral_spring(x: float, xdot: float, k: float, c: float) -> tuple[float, float, float]:
    """Compression spring-damper that can only push: F = max(0, k x + c xdot) for x > 0.

    Returns (force, stored energy, dissipated power).
    """
    if x <= 0.0:
        return 0.0, 0.0, 0.0
    f = k * x + c * xdot
    if f < 0.0:
        f = 0.0
    return f, 0.5 * k * x * x, (f - k * x) * xdot


def coulomb(v: float, f_c: float, eps: float) -> float:
    """Regularized Coulomb friction opposing v."""
    return f_c * math.tanh(v / eps) if f_c else 0.0


def rope_stiffness(l_u: float, falls: int, ea: float, dead: float) -> tuple[float, float]:
    """Hook stiffness k = n^2 EA / (n l_u + l_dead) and dk/dl_u (crane-model.md s. 5)."""
    den = falls * max(l_u, 1e-3) + dead
    k = falls * falls * ea / den
    return k, -k * falls / den


def follower(v_cmd: float, q: float, v: float, lo: float, hi: float, a_max: float,
             tau: float) -> tuple[float, bool]:
    """Acceleration of a kinematic drive: rate-limited speed follower with end stops.

    The speed target is capped by the braking curve sqrt(2 a_max d) towards the nearer
    limit (d less the distance the first-order follower lags by), so the drive stops at
    its end stop as a real crane drive does.
    Returns (acceleration, at_end_stop).
    """
    target = v_cmd
    # distance left after the follower's lag (v tau) has been travelled
    up = math.sqrt(2.0 * a_max * max(hi - q - max(v, 0.0) * tau, 0.0))
    dn = math.sqrt(2.0 * a_max * max(q - lo + min(v, 0.0) * tau, 0.0))
    if target > up:
        target = up
    elif target < -dn:
        target = -dn
    a = (target - v) / tau
    if a > a_max:
        a = a_max
    elif a < -a_max:
        a = -a_max
    stop = (v_cmd > 0.0 and hi - q < 1e-3) or (v_cmd < 0.0 and q - lo < 1e-3)
    return a, stop
