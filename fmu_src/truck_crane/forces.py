"""Non-smooth generalized-force laws: unilateral contacts, rope, friction, drives.

Each law returns the force and splits its power into a conservative part (a potential
the model reports) and a dissipated part, so the energy balance can be checked.
"""
from __future__ import annotations

import math

# Velocity scales of the regularized Coulomb laws: small against drive speeds, large
# enough that the viscous slope F_c / eps near rest stays within the RK4 sub-step's
# stability (a slope of mu g / EPS_SLIDE = 100 1/s for a load sliding on the ground).
EPS_ROT = 2e-3     # rad/s
EPS_LIN = 1e-2     # m/s
EPS_SLIDE = 5e-2   # m/s, load on the ground


DAMPING_RAMP = 1e-3    # m: contact dampers build up over the first millimetre of contact


def unilateral_spring(x: float, xdot: float, k: float, c: float) -> tuple[float, float, float]:
    """Compression spring-damper that can only push, for x > 0:
    F = max(0, k x + c min(1, x / DAMPING_RAMP) xdot).

    The damper ramps in over the first millimetre (Hunt-Crossley-like), so the force is
    continuous when contact begins (no jump c xdot at x = 0): fixed-step integration
    then stays accurate through impacts and re-contacts.
    Returns (force, stored energy, dissipated power).
    """
    if x <= 0.0:
        return 0.0, 0.0, 0.0
    ce = c if x >= DAMPING_RAMP else c * x / DAMPING_RAMP
    f = k * x + ce * xdot
    if f < 0.0:
        f = 0.0
    return f, 0.5 * k * x * x, (f - k * x) * xdot


def coulomb(v: float, f_c: float, eps: float) -> float:
    """Regularized Coulomb friction opposing v."""
    return f_c * math.tanh(v / eps) if f_c else 0.0


def rope_stiffness(l_u: float, falls: int, ea: float, dead: float) -> tuple[float, float]:
    """Hook stiffness k = n^2 EA / (n l_u + l_dead) and dk/dl_u (docs/model.md, section 5)."""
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
