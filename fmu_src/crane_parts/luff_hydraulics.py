r"""Luffing circuit: a flow-limited pump, a proportional 4/3 valve, a cylinder-mounted
counterbalance valve and a single-stage double-acting cylinder with end cushions.

Four oil volumes (nodes), their pressures ``g`` gauge (the oil law works in absolute
pressure ``g + p_amb``):

* ``P`` pump line: a pressure-compensated pump feeds it with at most ``Q_max``,
  ``Q_pump = Q_max clamp((p_set - g_P) / dp_reg, 0, 1)``;
* ``L`` line A, the hose from valve port A to the counterbalance valve;
* ``A`` bore side, behind the counterbalance valve (which is mounted on the cylinder);
* ``B`` rod side with its hose to valve port B.

Valve (spool ``x`` in [-1, 1], first-order lag on the command, overlap ``x_0``,
supply area ``A_v = A_max max(|x| - x_0, 0) / (1 - x_0)``, return lands ``r A_v``):
``x > 0`` connects P->L and B->T, ``x < 0`` P->B and L->T; centred, it vents L and B to
tank (``A_n``, closing by the overlap's edge) so that the counterbalance pilot is
drained. Orifices are turbulent, ``Q = C_d A sqrt(2/rho) dp / (dp^2 + p_tr^2)^{1/4}``.
Counterbalance valve between L and A: a check valve lets oil into A; the valve opens
from A to L when ``g_A + psi g_pilot`` exceeds its setting (pilot ratio ``psi``; the pilot
pressure follows port B through a damping orifice, a first-order lag), fully over
``dp_open``, so it holds the boom with the ports blocked or a line broken, and meters the
overrunning load out while lowering. End cushions throttle the
flow out of the chamber that empties in the last ``cushion_length`` of stroke (area
falling to ``cushion_area``, in series with the outlet). Port reliefs on L and B,
anti-cavitation valves from the tank line into L and B, leakage of the blocked ports to
tank and of the counterbalance seat, and ``fault.line_break`` (both lines open to
ambient) complete it.

Oil with entrained air (volume fraction ``alpha`` at ambient pressure, polytropic
exponent ``kappa``) and the liquid's bulk modulus ``beta`` (oil with the compliance of
hoses and walls): the specific volume relative to ambient,

.. math::

    v(g) = (1 - \alpha) e^{-g/\beta}
           + \alpha \left(\frac{p_{amb} - p_v}{g + p_{amb} - p_v}\right)^{1/\kappa},

grows without bound as the absolute pressure falls to the vapour pressure ``p_v``, so
no node goes below it. Each node keeps its oil content ``W = V / v(g)`` (volume at
ambient pressure); per sub-step ``h``, backward Euler ``V(s) / v(g) = W + h Q(g)`` is
solved by Newton on the four coupled pressures (analytic Jacobian). The volumes are
those of the piston position ``s`` taken from the crane's length (the input), so no
volume drifts: the state is the pressures and the position they hold at.

Coupling: the piston moves over a step from where the last step left it to the length
``position + velocity H``. ``coupling.force`` adds ``Z velocity`` to the cylinder force
for a crane that damps the cylinder with ``Z`` inside its own step (TruckCrane's
``luff.cylinder_damping``): in steady motion the two cancel, within a step the crane's
damper answers the velocity change implicitly, which keeps an explicit master stable
against the stiff oil column (docs/helper_fmus.md).

Sign convention: ``F > 0`` pushes the cylinder out (raises the boom); ``position`` is
the pin-to-pin cylinder length, ``velocity`` its rate.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

P, L, A, B = 0, 1, 2, 3           # nodes: pump line, line A, bore side, rod side
NODES = 4
PILOT = 2 + NODES                 # state index of the counterbalance pilot pressure


@dataclass
class LuffHydraulicsParameters:
    """Parameters of :class:`LuffHydraulics` (SI units, pressures gauge unless named
    absolute), defaults for the luffing circuit of a 16 t truck crane."""

    bore_diameter: float = 0.20          # m
    rod_diameter: float = 0.14           # m
    stroke: float = 2.70                 # m
    retracted_length: float = 3.34       # m, pin-to-pin length at s = 0
    min_dead_length: float = 0.3         # m, retracted length - stroke of a single-stage cylinder
    viscous_friction: float = 2.0e4      # N.s/m
    coulomb_friction: float = 2.0e4      # N, seals: 2 % of the force at the relief setting
    friction_velocity: float = 0.01      # m/s, tanh regularization of Coulomb friction
    initial_force: float = 2.0e5         # N, force held at start
    cushion_length: float = 0.04         # m
    cushion_area: float = 5.0e-6         # m2, outlet area at the stroke end
    port_area: float = 3.0e-4            # m2, cylinder port (outlet area outside the cushion)
    dead_volume_a: float = 3.0e-4        # m3, bore side at s = 0 with the counterbalance block
    dead_volume_b: float = 1.0e-3        # m3, rod side at full stroke with its hose
    line_volume_a: float = 1.0e-3        # m3, hose valve -> counterbalance valve
    pump_line_volume: float = 5.0e-4     # m3
    pump_max_flow: float = 1.667e-3      # m3/s (100 L/min)
    pump_pressure: float = 25.0e6        # Pa, pressure-compensator setting
    pump_regulator_band: float = 1.0e6   # Pa, flow falls from max to 0 over this below the setting
    tank_pressure: float = 0.3e6         # Pa
    ambient_pressure: float = 101325.0   # Pa, absolute
    relief_pressure: float = 32.0e6      # Pa, port relief valves
    relief_conductance: float = 1.0e-9   # m3/(s.Pa), relief and anti-cavitation valves
    bulk_modulus: float = 1.0e9          # Pa, oil with hose and wall compliance (pure oil ~1.5e9)
    air_fraction: float = 0.005          # 1, entrained air by volume at ambient pressure
    air_exponent: float = 1.4            # 1, polytropic exponent of the air
    vapour_pressure: float = 2.0e3       # Pa, absolute
    oil_density: float = 870.0           # kg/m3
    discharge_coefficient: float = 0.65  # 1
    valve_max_area: float = 4.0e-5       # m2, orifice area per land at full opening
    valve_overlap: float = 0.02          # 1, spool overlap (fraction of full stroke)
    valve_time_constant: float = 0.05    # s, spool first-order lag
    transition_pressure: float = 1.0e5   # Pa, regularization of sqrt near dp = 0
    valve_return_ratio: float = 4.0      # 1, area of the A->T, B->T lands over that of P->A, P->B
    valve_neutral_area: float = 1.0e-5   # m2, A->T and B->T each with the spool centred (pilot vented)
    valve_leakage: float = 1.0e-13       # m3/(s.Pa), blocked port P to tank, ports A, B in the overlap
    cbv_pilot_ratio: float = 4.0         # 1
    cbv_setting: float = 17.0e6          # Pa, 1.3 x the largest load-holding pressure (docs)
    cbv_opening_pressure: float = 3.0e7  # Pa, rise of g_A + psi g_pilot above the setting to full opening
    cbv_pilot_time: float = 0.05         # s, pilot line damping orifice: lag of the pilot pressure
    cbv_max_area: float = 1.2e-4         # m2
    cbv_check_area: float = 2.0e-4       # m2, check valve (free flow into A)
    cbv_check_pressure: float = 3.0e5    # Pa, check valve fully open at this drop
    cbv_leakage: float = 1.0e-16         # m3/(s.Pa), seat leakage A -> line A
    break_area: float = 2.0e-4           # m2, opening of a broken line to ambient
    coupling_impedance: float = 1.0e6    # N.s/m, the damper the crane applies within its step (coupling.force)
    max_substep: float = 1.0e-3          # s

    @property
    def area_a(self) -> float:
        """Bore-side piston area [m2]."""
        return math.pi / 4.0 * (self.bore_diameter * self.bore_diameter)

    @property
    def area_b(self) -> float:
        """Rod-side annulus area [m2]."""
        return math.pi / 4.0 * (self.bore_diameter * self.bore_diameter - self.rod_diameter * self.rod_diameter)

    def check(self) -> None:
        """Raise ``ValueError`` for inconsistent values."""
        for f in fields(self):
            if not math.isfinite(getattr(self, f.name)):
                raise ValueError(f"{f.name} is not finite")
        if not 0.0 < self.rod_diameter < self.bore_diameter:
            raise ValueError("rod diameter must be positive and smaller than the bore")
        if not self.retracted_length >= self.stroke + self.min_dead_length:
            raise ValueError(f"a single-stage cylinder needs retracted length >= stroke + dead length "
                             f"({self.retracted_length:g} < {self.stroke:g} + {self.min_dead_length:g} m)")
        if not self.tank_pressure < self.pump_pressure < self.relief_pressure:
            raise ValueError("need tank pressure < pump pressure < relief pressure")
        if not self.vapour_pressure < self.ambient_pressure:
            raise ValueError("vapour pressure must be below the ambient pressure")
        if not 0.0 <= self.valve_overlap < 1.0:
            raise ValueError("valve overlap must be in [0, 1)")


def above_floor(old: float, new: float, floor: float) -> float:
    """A Newton update ``old -> new`` kept above the vapour pressure ``floor``: halve the
    way there instead of crossing it."""
    return new if new > floor else old - 0.5 * (old - floor)


def series_area(a1: float, a2: float):
    """Area of two orifices in series (same law) and its derivative by ``a1``."""
    r = a1 * a1 + a2 * a2
    root = math.sqrt(r)
    return a1 * a2 / root, a2 * a2 * a2 / (r * root)


class LuffHydraulics:
    """The luffing circuit with state ``[spool, g_P, g_L, g_A, g_B, s, pilot]``: spool
    position, the four gauge pressures [Pa], the piston position [m] they hold at and the
    counterbalance valve's pilot pressure [Pa].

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
        """Node volumes ``[V_P, V_L, V_A, V_B]`` [m3] at piston position ``s``."""
        p = self.p
        return [p.pump_line_volume, p.line_volume_a, p.dead_volume_a + p.area_a * s,
                p.dead_volume_b + p.area_b * (p.stroke - s)]

    def specific_volume(self, g: float):
        """Oil-and-air volume per ambient volume at gauge pressure ``g``, and its derivative."""
        p = self.p
        liquid = (1.0 - p.air_fraction) * math.exp(-g / p.bulk_modulus)
        above_vapour = g + p.ambient_pressure - p.vapour_pressure
        gas = p.air_fraction * ((p.ambient_pressure - p.vapour_pressure) / above_vapour) ** (1.0 / p.air_exponent)
        return liquid + gas, -liquid / p.bulk_modulus - gas / (p.air_exponent * above_vapour)

    def friction(self, velocity: float) -> float:
        """Friction force [N] opposing ``velocity``."""
        p = self.p
        return p.viscous_friction * velocity + p.coulomb_friction * math.tanh(velocity / p.friction_velocity)

    def force(self, state: np.ndarray, velocity: float) -> float:
        """Cylinder force [N], positive pushing the cylinder out."""
        return float(state[1 + A]) * self.p.area_a - float(state[1 + B]) * self.p.area_b - self.friction(velocity)

    def opening(self, spool: float) -> float:
        """Orifice area [m2] of the open lands at spool position ``spool``."""
        p = self.p
        return p.valve_max_area * max(abs(spool) - p.valve_overlap, 0.0) / (1.0 - p.valve_overlap)

    def neutral_opening(self, spool: float) -> float:
        """Area [m2] of each of the A->T, B->T connections of the centred spool, closing
        linearly by the overlap's edge."""
        p = self.p
        if p.valve_overlap <= 0.0:
            return 0.0
        return p.valve_neutral_area * max(1.0 - abs(spool) / p.valve_overlap, 0.0)

    def cushion(self, travel_left: float) -> float:
        """Outlet area [m2] of a chamber ``travel_left`` [m] before its stroke end."""
        p = self.p
        return p.cushion_area + (p.port_area - p.cushion_area) * min(travel_left / p.cushion_length, 1.0)

    def cbv_opening(self, ga: float, pilot: float):
        """Counterbalance opening in [0, 1] at bore-side pressure ``g_A`` and pilot pressure
        ``pilot``, and its derivative by ``g_A``."""
        p = self.p
        y = (ga + p.cbv_pilot_ratio * pilot - p.cbv_setting) / p.cbv_opening_pressure
        if y <= 0.0:
            return 0.0, 0.0
        if y >= 1.0:
            return 1.0, 0.0
        return y, 1.0 / p.cbv_opening_pressure

    def pump_flow(self, gp: float):
        """Pump delivery [m3/s] at pump-line pressure ``gp`` and its derivative."""
        p = self.p
        x = (p.pump_pressure - gp) / p.pump_regulator_band
        if x >= 1.0:
            return p.pump_max_flow, 0.0
        if x <= 0.0:
            return 0.0, 0.0
        return p.pump_max_flow * x, -p.pump_max_flow / p.pump_regulator_band

    def _orifice(self, area: float, dp: float):
        """Flow through an orifice, its derivative by ``dp`` and the flow per area (products
        and square roots only, where both flavours round alike: libm's pow does not)."""
        pt = self.p.transition_pressure
        r = dp * dp + pt * pt
        root = math.sqrt(math.sqrt(r))
        per_area = self._k_orifice * dp / root
        dq = self._k_orifice * area * (1.0 / root - 0.5 * dp * dp / (root * r))
        return area * per_area, dq, per_area

    def flows(self, spool: float, g, s: float, line_break: float, pilot: float):
        """Net inflow ``Q`` of each node [m3/s] (volumes at ambient pressure) and its Jacobian
        ``dQ[i][j] = dQ_i/dg_j``; ``pilot`` is the counterbalance valve's pilot pressure."""
        p = self.p
        q = [0.0] * NODES
        dq = [[0.0] * NODES for _ in range(NODES)]

        def link(i, j, f, d):        # flow f from node i to node j, d = df/d(g_i - g_j)
            q[i] -= f
            q[j] += f
            dq[i][i] -= d
            dq[i][j] += d
            dq[j][i] += d
            dq[j][j] -= d

        def drain(i, f, d):          # flow f out of node i to a fixed pressure, d = df/dg_i
            q[i] -= f
            dq[i][i] -= d

        pt = p.tank_pressure
        area = self.opening(spool)
        if spool > 0.0:              # P -> L, B -> T through the rod-side cushion
            f, d, _ = self._orifice(area, g[P] - g[L])
            link(P, L, f, d)
            a_out, _ = series_area(p.valve_return_ratio * area, self.cushion(p.stroke - s))
            f, d, _ = self._orifice(a_out, g[B] - pt)
            drain(B, f, d)
        else:                        # P -> B, L -> T
            f, d, _ = self._orifice(area, g[P] - g[B])
            link(P, B, f, d)
            f, d, _ = self._orifice(p.valve_return_ratio * area, g[L] - pt)
            drain(L, f, d)
        a_neutral = self.neutral_opening(spool)
        if a_neutral > 0.0:          # spool centred: A -> T, B -> T vent the pilot
            for i in (L, B):
                f, d, _ = self._orifice(a_neutral, g[i] - pt)
                drain(i, f, d)
        for i in (P, L, B):          # leakage of the blocked ports
            drain(i, p.valve_leakage * (g[i] - pt), p.valve_leakage)
        f, d = self.pump_flow(g[P])
        drain(P, -f, -d)
        # counterbalance valve A -> L, the bore-side cushion in series with it
        y, dy_a = self.cbv_opening(g[A], pilot)
        a_cbv, da = y * p.cbv_max_area, 1.0
        if g[A] > g[L]:
            a_cbv, da = series_area(a_cbv, self.cushion(s))
        f, d, per_area = self._orifice(a_cbv, g[A] - g[L])
        link(A, L, f, d)
        c = per_area * da * p.cbv_max_area * dy_a
        dq[A][A] -= c
        dq[L][A] += c
        dp = g[L] - g[A]             # check valve L -> A
        if dp > 0.0:
            x = min(dp / p.cbv_check_pressure, 1.0)
            f, d, per_area = self._orifice(x * p.cbv_check_area, dp)
            if x < 1.0:
                d += per_area * p.cbv_check_area / p.cbv_check_pressure
            link(L, A, f, d)
        link(A, L, p.cbv_leakage * (g[A] - g[L]), p.cbv_leakage)
        for i in (L, B):             # port relief, anti-cavitation from the tank line, a broken line
            if g[i] > p.relief_pressure:
                drain(i, p.relief_conductance * (g[i] - p.relief_pressure), p.relief_conductance)
            elif g[i] < pt:
                drain(i, p.relief_conductance * (g[i] - pt), p.relief_conductance)
            if line_break > 0.0:
                f, d, _ = self._orifice(line_break * p.break_area, g[i])
                drain(i, f, d)
        return q, dq

    def valve_flow(self, state: np.ndarray) -> float:
        """Flow from valve port A into line A [m3/s] (negative: out of it)."""
        p = self.p
        spool, g = float(state[0]), [float(x) for x in state[1:1 + NODES]]   # Python floats, as the C
        area = self.opening(spool)
        if spool > 0.0:
            f = self._orifice(area, g[P] - g[L])[0]
        else:
            f = -self._orifice(p.valve_return_ratio * area, g[L] - p.tank_pressure)[0]
        f -= self._orifice(self.neutral_opening(spool), g[L] - p.tank_pressure)[0]
        return f - p.valve_leakage * (g[L] - p.tank_pressure)

    def outputs(self, state: np.ndarray, velocity: float):
        """``(force, coupling force, g_A, g_B, g_L, g_P, pump flow, pump power, valve flow, spool,
        cbv opening)``."""
        g = [float(x) for x in state[1:1 + NODES]]
        pump = self.pump_flow(g[P])[0]
        force = self.force(state, velocity)
        return (force, force + self.p.coupling_impedance * velocity, g[A], g[B], g[L], g[P], pump, g[P] * pump,
                self.valve_flow(state), float(state[0]), self.cbv_opening(g[A], float(state[PILOT]))[0])

    # -------------------------------------------------------------- dynamics
    def initial_state(self, velocity: float = 0.0) -> np.ndarray:
        """State holding ``initial_force`` (plus friction at ``velocity``), spool centred.

        The lower chamber pressure and line A are at tank pressure, the other chamber
        pressure follows from the force balance; the pump line stands by at the
        pressure where the pump delivers the ports' leakage. The piston position is
        -1, "not yet known": the first step takes it from its length input (an FMU's
        inputs at initialization may be the start values of the crane's outputs).
        """
        p = self.p
        f = p.initial_force + self.friction(velocity)
        gb = p.tank_pressure
        ga = (f + gb * p.area_b) / p.area_a
        if ga < p.tank_pressure:
            ga = p.tank_pressure
            gb = (ga * p.area_a - f) / p.area_b
        if max(ga, gb) > p.relief_pressure:
            raise ValueError(f"initial force {p.initial_force:g} N needs {max(ga, gb):g} Pa, "
                             f"above the relief pressure {p.relief_pressure:g} Pa")
        if self.cbv_opening(ga, gb)[0] > 0.0:
            raise ValueError(f"initial force {p.initial_force:g} N opens the counterbalance valve "
                             f"(bore side {ga:g} Pa, setting {p.cbv_setting:g} Pa)")
        k = p.pump_max_flow / p.pump_regulator_band
        gp = (k * p.pump_pressure + p.valve_leakage * p.tank_pressure) / (k + p.valve_leakage)
        return np.array([0.0, gp, p.tank_pressure, ga, gb, -1.0, gb])

    def check_state(self, state) -> None:
        """Raise ``ValueError`` for a state that no step can start from (a restored one)."""
        floor = self.p.vapour_pressure - self.p.ambient_pressure
        for i in range(NODES):
            if not state[1 + i] > floor:
                raise ValueError("model state holds a pressure at or below the vapour pressure")
        if not (0.0 <= state[1 + NODES] <= self.p.stroke or state[1 + NODES] == -1.0):
            raise ValueError("model state holds a piston position outside the stroke")

    def _residual(self, spool, x, s, volumes, content, h, line_break, pilot):
        """Backward-Euler residual ``V / v(x) - W - h Q(x)``, its Jacobian and the merit
        ``sum((residual / (V / beta))^2)`` (squared pressure-like units)."""
        q, dq = self.flows(spool, x, s, line_break, pilot)
        jac = [[-h * dq[i][j] for j in range(NODES)] for i in range(NODES)]
        res = [0.0] * NODES
        merit = 0.0
        for i in range(NODES):
            v, dv = self.specific_volume(x[i])
            res[i] = volumes[i] / v - content[i] - h * q[i]
            jac[i][i] -= volumes[i] * dv / (v * v)
            scaled = res[i] * self.p.bulk_modulus / volumes[i]
            merit += scaled * scaled
        return res, jac, merit

    def _newton(self, spool, g, s, volumes, content, h, line_break, pilot):
        """Pressures at the end of a sub-step: backward Euler ``V / v(g) = W + h Q(g)``,
        Newton with a backtracking line search (valves switch within a step)."""
        floor = self.p.vapour_pressure - self.p.ambient_pressure
        x = list(g)
        res, jac, merit = self._residual(spool, x, s, volumes, content, h, line_break, pilot)
        for _ in range(50):
            delta = solve(jac, res)
            size, step = 0.0, 0.0    # sums, so that a NaN fails the test below
            for i in range(NODES):
                size += abs(x[i] - delta[i])
                step += abs(delta[i])
            if step < 1e-9 * (size + self.p.ambient_pressure):
                return [above_floor(x[i], x[i] - delta[i], floor) for i in range(NODES)]
            alpha = 1.0
            for _ in range(10):
                trial = [0.0] * NODES
                for i in range(NODES):
                    trial[i] = above_floor(x[i], x[i] - alpha * delta[i], floor)
                res_t, jac_t, merit_t = self._residual(spool, trial, s, volumes, content, h, line_break, pilot)
                if merit_t < (1.0 - 1e-4 * alpha) * merit:
                    break
                alpha *= 0.5
            x, res, jac, merit = trial, res_t, jac_t, merit_t
        raise RuntimeError(f"pressure iteration did not converge (h={h:g} s)")

    def step(self, state: np.ndarray, position: float, velocity: float,
             command: float, step_size: float, line_break: float = 0.0) -> np.ndarray:
        """Advance ``state`` by ``step_size`` with inputs held constant.

        Parameters
        ----------
        state : ndarray, shape (7,)
            ``[spool, g_P, g_L, g_A, g_B, s, pilot]`` at the start of the step (``s`` = -1:
            the piston position of ``position``).
        position, velocity : float
            Pin-to-pin cylinder length [m] and its rate [m/s] at the start.
        command : float
            Valve command in [-1, 1].
        step_size : float
            [s]
        line_break : float
            Fraction in [0, 1] of ``break_area`` by which both lines are open to ambient.

        Returns
        -------
        ndarray, shape (7,)
            New state.
        """
        p = self.p
        n = max(1, math.ceil(step_size / p.max_substep - 1e-9))
        h = step_size / n
        decay = math.exp(-h / p.valve_time_constant)
        pilot_decay = math.exp(-h / p.cbv_pilot_time)
        spool, pilot = float(state[0]), float(state[PILOT])
        g = [float(x) for x in state[1:1 + NODES]]
        s0 = float(state[1 + NODES])
        if s0 < 0.0:                 # the first step: the pressures hold at the length it starts at
            s0 = self.stroke_position(position)
        u = min(max(command, -1.0), 1.0)
        s_end = self.stroke_position(position + velocity * step_size)
        volumes = self.volumes(s0)
        for k in range(n):
            content = [volumes[i] / self.specific_volume(g[i])[0] for i in range(NODES)]
            spool = u + (spool - u) * decay
            pilot = g[B] + (pilot - g[B]) * pilot_decay
            s = s0 + (s_end - s0) * (k + 1) / n
            volumes = self.volumes(s)
            g = self._newton(spool, g, s, volumes, content, h, line_break, pilot)
        return np.array([spool, *g, s_end, pilot])


def solve(a, b):
    """``x`` with ``a x = b`` (Gaussian elimination with partial pivoting, small dense)."""
    n = len(b)
    a = [row[:] for row in a]
    b = list(b)
    for c in range(n):
        piv = c
        for r in range(c + 1, n):
            if abs(a[r][c]) > abs(a[piv][c]):
                piv = r
        a[c], a[piv] = a[piv], a[c]
        b[c], b[piv] = b[piv], b[c]
        if a[c][c] == 0.0:
            raise RuntimeError("singular pressure iteration")
        for r in range(c + 1, n):
            f = a[r][c] / a[c][c]
            for k in range(c + 1, n):
                a[r][k] -= f * a[c][k]
            b[r] -= f * b[c]
    x = [0.0] * n
    for c in range(n - 1, -1, -1):
        t = b[c]
        for k in range(c + 1, n):
            t -= a[c][k] * x[k]
        x[c] = t / a[c][c]
    return x
