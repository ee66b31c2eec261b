r"""Double-acting luffing cylinder driven by a proportional 4/3 directional valve.

Equations (``s`` piston stroke position, ``v`` its rate, ``x`` spool position
normalized to [-1, 1]; chamber A is the bore side, B the rod side):

.. math::

    \dot x &= (u - x) / \tau_v                                   \\
    A_v(x) &= A_{max} \max(|x| - x_0, 0) / (1 - x_0)             \\
    Q(\Delta p) &= C_d A_v \sqrt{2/\rho}\; \Delta p / (\Delta p^2 + p_{tr}^2)^{1/4} \\
    \dot p_A &= \beta / V_A(s)\; (Q_A - A_A v - Q_{leak,A} - Q_{relief,A}) \\
    \dot p_B &= \beta / V_B(s)\; (Q_B + A_B v - Q_{leak,B} - Q_{relief,B}) \\
    F &= p_A A_A - p_B A_B - c\, v - F_c \tanh(v / v_c)

with ``x > x_0`` connecting P->A and B->T, ``x < -x_0`` P->B and A->T, and
``V_A = V_{0A} + A_A s``, ``V_B = V_{0B} + A_B (L_s - s)``.  Inside the overlap
``|x| <= x_0`` both ports are blocked (pilot-operated check valves): the load is
held and only the tiny leakage ``Q_{leak} = G_{leak} (p - p_T)`` flows.  A
pressure-relief valve (``Q_{relief} = G_{relief} \max(p - p_{relief}, 0)``)
and an anti-cavitation check valve (inflow ``G_{relief} \max(-p, 0)``) bound
the pressures.

The pressures are integrated with backward Euler (Newton on the 2x2 system,
analytic Jacobian) on sub-steps of at most ``max_substep``; the spool lag is
integrated exactly.  Backward Euler is L-stable, so any communication step
from 1e-4 s to 0.1 s is robust.

Sign convention: ``F > 0`` pushes the cylinder out (raises the boom);
``position`` is the pin-to-pin cylinder length, ``velocity`` its rate.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np


@dataclass
class LuffHydraulicsParameters:
    """Parameters of :class:`LuffHydraulics` (SI units), defaults for a 16 t truck crane."""

    bore_diameter: float = 0.20          # m
    rod_diameter: float = 0.14           # m
    stroke: float = 1.5                  # m
    retracted_length: float = 2.2        # m, pin-to-pin length at s = 0
    dead_volume_a: float = 1.0e-3        # m3, bore side incl. hoses
    dead_volume_b: float = 1.0e-3        # m3, rod side incl. hoses
    supply_pressure: float = 25.0e6      # Pa
    tank_pressure: float = 0.3e6         # Pa
    relief_pressure: float = 32.0e6      # Pa
    relief_conductance: float = 1.0e-9   # m3/(s.Pa)
    bulk_modulus: float = 1.4e9          # Pa, effective (oil, hoses, air)
    oil_density: float = 870.0           # kg/m3
    discharge_coefficient: float = 0.65  # 1
    valve_max_area: float = 4.0e-5       # m2, orifice area per land at full opening
    valve_overlap: float = 0.02          # 1, spool overlap (fraction of full stroke)
    valve_time_constant: float = 0.05    # s, spool first-order lag
    transition_pressure: float = 1.0e5   # Pa, regularization of sqrt near dp = 0
    leakage_conductance: float = 1.0e-15 # m3/(s.Pa), past the blocked ports to tank
    viscous_friction: float = 2.0e4      # N.s/m
    coulomb_friction: float = 2.0e3      # N
    friction_velocity: float = 0.01      # m/s, tanh regularization of Coulomb friction
    initial_force: float = 2.0e5         # N, force held at start
    max_substep: float = 1.0e-3          # s

    @property
    def area_a(self) -> float:
        """Bore-side piston area [m2]."""
        return math.pi / 4.0 * self.bore_diameter ** 2

    @property
    def area_b(self) -> float:
        """Rod-side annulus area [m2]."""
        return math.pi / 4.0 * (self.bore_diameter ** 2 - self.rod_diameter ** 2)

    def check(self) -> None:
        """Raise ``ValueError`` for inconsistent values."""
        if not 0.0 < self.rod_diameter < self.bore_diameter:
            raise ValueError("rod diameter must be positive and smaller than the bore")
        if not self.tank_pressure < self.supply_pressure < self.relief_pressure:
            raise ValueError("need tank pressure < supply pressure < relief pressure")
        if not 0.0 <= self.valve_overlap < 1.0:
            raise ValueError("valve overlap must be in [0, 1)")
        for f in fields(self):
            value = getattr(self, f.name)
            if not math.isfinite(value):
                raise ValueError(f"{f.name} is not finite")


class LuffHydraulics:
    """Cylinder + valve model with state ``[spool, p_a, p_b]``.

    Parameters
    ----------
    parameters : LuffHydraulicsParameters
    """

    def __init__(self, parameters: LuffHydraulicsParameters):
        parameters.check()
        self.p = parameters
        self._k_orifice = parameters.discharge_coefficient * math.sqrt(2.0 / parameters.oil_density)

    # -------------------------------------------------------------- algebra
    def stroke_position(self, position: float) -> float:
        """Piston position ``s`` in [0, stroke] from the pin-to-pin length."""
        return min(max(position - self.p.retracted_length, 0.0), self.p.stroke)

    def volumes(self, s: float):
        """Chamber volumes ``(V_A, V_B)`` [m3] at piston position ``s``."""
        p = self.p
        return p.dead_volume_a + p.area_a * s, p.dead_volume_b + p.area_b * (p.stroke - s)

    def friction(self, velocity: float) -> float:
        """Friction force [N] opposing ``velocity``."""
        p = self.p
        return p.viscous_friction * velocity + p.coulomb_friction * math.tanh(velocity / p.friction_velocity)

    def force(self, state: np.ndarray, velocity: float) -> float:
        """Cylinder force [N], positive pushing the cylinder out."""
        return state[1] * self.p.area_a - state[2] * self.p.area_b - self.friction(velocity)

    def opening(self, spool: float) -> float:
        """Orifice area [m2] of the open lands at spool position ``spool``."""
        p = self.p
        return p.valve_max_area * max(abs(spool) - p.valve_overlap, 0.0) / (1.0 - p.valve_overlap)

    def _orifice(self, area: float, dp: float):
        """Flow through an orifice and its derivative with respect to ``dp``."""
        pt2 = self.p.transition_pressure ** 2
        r = dp * dp + pt2
        root = r ** 0.25
        q = self._k_orifice * area * dp / root
        dq = self._k_orifice * area * (1.0 / root - 0.5 * dp * dp / (root * r))
        return q, dq

    def _chamber_flows(self, spool: float, pa: float, pb: float):
        """Net valve flows into A and B and the diagonal Jacobian entries."""
        p = self.p
        area = self.opening(spool)
        ps, pt = p.supply_pressure, p.tank_pressure
        if spool > 0.0:    # P -> A, B -> T
            qa, dqa = self._orifice(area, ps - pa)
            qb, dqb = self._orifice(area, pb - pt)
            qa, dqa, qb, dqb = qa, -dqa, -qb, -dqb
        else:              # P -> B, A -> T
            qb, dqb = self._orifice(area, ps - pb)
            qa, dqa = self._orifice(area, pa - pt)
            qa, dqa, qb, dqb = -qa, -dqa, qb, -dqb
        g = p.leakage_conductance
        qa -= g * (pa - pt)
        qb -= g * (pb - pt)
        dqa -= g
        dqb -= g
        qra, dqra = self._relief(pa)
        qrb, dqrb = self._relief(pb)
        return qa + qra, qb + qrb, dqa + dqra, dqb + dqrb

    def _relief(self, pressure: float):
        """Flow into a chamber through the relief valve (out, above ``relief_pressure``)
        and the anti-cavitation check valve (in, below 0 Pa), and its derivative."""
        g = self.p.relief_conductance
        if pressure > self.p.relief_pressure:
            return -g * (pressure - self.p.relief_pressure), -g
        if pressure < 0.0:
            return -g * pressure, -g
        return 0.0, 0.0

    def valve_flow(self, state: np.ndarray) -> float:
        """Flow from the valve into chamber A [m3/s] (negative: out of A)."""
        return self._chamber_flows(state[0], state[1], state[2])[0]

    # -------------------------------------------------------------- dynamics
    def initial_state(self, velocity: float = 0.0) -> np.ndarray:
        """State holding ``initial_force`` (plus friction at ``velocity``), spool centred.

        The lower chamber pressure is the tank pressure; the other is set from
        the force balance.
        """
        p = self.p
        f = p.initial_force + self.friction(velocity)
        pb = p.tank_pressure
        pa = (f + pb * p.area_b) / p.area_a
        if pa < p.tank_pressure:
            pa = p.tank_pressure
            pb = (pa * p.area_a - f) / p.area_b
        if max(pa, pb) > p.relief_pressure:
            raise ValueError(f"initial force {p.initial_force:g} N needs {max(pa, pb):g} Pa, "
                             f"above the relief pressure {p.relief_pressure:g} Pa")
        return np.array([0.0, pa, pb])

    def step(self, state: np.ndarray, position: float, velocity: float,
             command: float, step_size: float) -> np.ndarray:
        """Advance ``state`` by ``step_size`` with inputs held constant.

        Parameters
        ----------
        state : ndarray, shape (3,)
            ``[spool, p_a, p_b]`` at the start of the step.
        position, velocity : float
            Pin-to-pin cylinder length [m] and its rate [m/s] at the start; the
            length moves with ``velocity`` over the step.
        command : float
            Valve command in [-1, 1].
        step_size : float
            [s]

        Returns
        -------
        ndarray, shape (3,)
            New state.
        """
        p = self.p
        n = max(1, math.ceil(step_size / p.max_substep - 1e-9))
        h = step_size / n
        decay = math.exp(-h / p.valve_time_constant)
        spool, pa, pb = float(state[0]), float(state[1]), float(state[2])
        u = min(max(command, -1.0), 1.0)
        aa, ab, beta = p.area_a, p.area_b, p.bulk_modulus
        for k in range(n):
            spool = u + (spool - u) * decay
            s = self.stroke_position(position + velocity * (k + 1) * h)
            va, vb = self.volumes(s)
            ca, cb = h * beta / va, h * beta / vb
            xa, xb = pa, pb
            for _ in range(30):  # Newton on the backward-Euler residual
                qa, qb, dqa, dqb = self._chamber_flows(spool, xa, xb)
                ra = xa - pa - ca * (qa - aa * velocity)
                rb = xb - pb - cb * (qb + ab * velocity)
                ja, jb = 1.0 - ca * dqa, 1.0 - cb * dqb
                da, db = ra / ja, rb / jb
                xa, xb = xa - da, xb - db
                if abs(da) + abs(db) < 1e-6 * (abs(xa) + abs(xb) + 1.0):
                    break
            else:
                raise RuntimeError(f"pressure iteration did not converge (h={h:g} s)")
            pa, pb = xa, xb
        return np.array([spool, pa, pb])
