"""crane_parts.luff_hydraulics: worked cases and cross-checks of the luffing circuit model
(pump, valve, counterbalance valve, cylinder; the oil law in absolute pressure)."""
import math

import numpy as np
import pytest

from crane_parts.luff_hydraulics import A, B, L, NODES, P, PILOT, LuffHydraulics, LuffHydraulicsParameters

D = LuffHydraulicsParameters()
#: the AD-16's cylinder at 50 deg holding the 3 t case (ssp/luff_hydraulics, docs/ssp.md)
HELD_FORCE, HELD_STROKE = 1.88e5, 1.85


@pytest.fixture
def model():
    return LuffHydraulics(LuffHydraulicsParameters(initial_force=HELD_FORCE))


def run(m, steps, h, position, velocity=0.0, command=0.0, line_break=0.0, state=None):
    """``steps`` steps; ``position`` and ``velocity`` may be functions of the step index."""
    state = m.initial_state() if state is None else state
    for k in range(steps):
        x = position(k) if callable(position) else position
        v = velocity(k) if callable(velocity) else velocity
        state = m.step(state, x, v, command, h, line_break)
    return state


def held_position(m):
    return m.p.retracted_length + HELD_STROKE


def drive_mass(m, steps, h, command, mass=2.0e4, load=HELD_FORCE, line_break=0.0, state=None, x=None, v=0.0):
    """The cylinder moving a mass under a constant load force (a boom's weight, pushing it
    in), coupled as the crane is: coupling.force held over each step, the damper
    coupling.impedance inside the mass's step (implicit). Returns (state, length, velocity)."""
    z = m.p.coupling_impedance
    state = m.initial_state() if state is None else state
    x = held_position(m) if x is None else x
    force = m.outputs(state, v)[1]
    for _ in range(steps):
        x_k, v_k = x, v
        v = (mass * v + h * (force - load)) / (mass + h * z)
        x += h * v
        state = m.step(state, x_k, v_k, command, h, line_break)
        force = m.outputs(state, v_k)[1]
    return state, x, v


def test_areas_of_the_default_cylinder(model):
    assert model.p.area_a == pytest.approx(math.pi * 0.1 ** 2)
    assert model.p.area_b == pytest.approx(math.pi * (0.1 ** 2 - 0.07 ** 2))


def test_defaults_are_a_single_stage_cylinder_with_seal_friction_of_one_to_three_percent():
    assert D.retracted_length >= D.stroke + D.min_dead_length >= D.stroke + 0.3
    largest_force = D.relief_pressure * D.area_a
    assert 0.01 <= D.coulomb_friction / largest_force <= 0.03
    assert 0.8e9 <= D.bulk_modulus <= 1.0e9       # with hoses (the air comes on top)
    assert 3.0 <= D.cbv_pilot_ratio <= 10.0
    assert 60.0 / 6e4 <= D.pump_max_flow <= 120.0 / 6e4


def test_a_cylinder_shorter_than_stroke_plus_dead_length_is_refused():
    with pytest.raises(ValueError, match="single-stage"):
        LuffHydraulics(LuffHydraulicsParameters(stroke=2.75, retracted_length=1.61))


@pytest.mark.parametrize("force", [2e5, 0.0, -1e4])
def test_initial_state_holds_the_initial_force(force):
    m = LuffHydraulics(LuffHydraulicsParameters(initial_force=force))
    state = m.initial_state()
    assert m.force(state, 0.0) == pytest.approx(force, abs=1e-6)
    assert min(state[1 + A], state[1 + B]) == pytest.approx(m.p.tank_pressure)
    assert state[1 + L] == m.p.tank_pressure
    assert state[1 + NODES] == -1.0                # the first step's length fixes the piston
    assert state[PILOT] == state[1 + B]
    assert m.cbv_opening(state[1 + A], state[PILOT])[0] == 0.0


def test_initial_force_beyond_relief_or_counterbalance_setting_is_rejected():
    with pytest.raises(ValueError, match="relief"):
        LuffHydraulics(LuffHydraulicsParameters(initial_force=5e6)).initial_state()
    with pytest.raises(ValueError, match="counterbalance"):
        LuffHydraulics(LuffHydraulicsParameters(initial_force=6e5)).initial_state()


def test_orifice_tends_to_the_square_root_law(model):
    area, dp = 1e-5, 5e6
    q, _, per_area = model._orifice(area, dp)
    expected = model.p.discharge_coefficient * area * math.sqrt(2 * dp / model.p.oil_density)
    assert q == pytest.approx(expected, rel=1e-3)
    assert per_area == pytest.approx(q / area)
    assert model._orifice(area, 0.0)[0] == 0.0
    assert model._orifice(area, -dp)[0] == pytest.approx(-q)


def test_orifice_derivative_matches_finite_difference(model):
    for dp in (-2e6, -1e4, 0.0, 3e4, 1e6):
        _, dq, _ = model._orifice(1e-5, dp)
        fd = (model._orifice(1e-5, dp + 1.0)[0] - model._orifice(1e-5, dp - 1.0)[0]) / 2.0
        assert dq == pytest.approx(fd, rel=1e-5)


# pressures [bar] of P, L, A, B, spool, piston position, line break: every valve in its
# partly open range (the Jacobian is checked where it is smooth)
REGIMES = [
    ((238.0, 90.0, 80.0, 5.0), 0.4, 1.0, 0.0),      # lifting: P->L, check valve L->A partly open, B->T
    ((238.0, 90.0, 89.9, 5.0), 0.4, 0.02, 0.0),     # check valve near closed, rod-side cushion
    ((238.0, 3.5, 120.0, 13.0), -0.5, 1.0, 0.0),    # lowering: counterbalance valve partly open
    ((238.0, 3.5, 120.0, 13.0), -0.5, 2.69, 0.0),   # ... in the bore-side cushion
    ((249.5, 2.0, 60.0, 330.0), 0.01, 1.0, 0.0),    # centred (vents), pump regulating, B relief
    ((249.5, -0.5, 60.0, 1.0), 0.0, 1.0, 0.5),      # broken lines, anti-cavitation
]


@pytest.mark.parametrize("bars, spool, s, line_break", REGIMES)
def test_flow_jacobian_matches_finite_differences(model, bars, spool, s, line_break):
    g = [b * 1e5 for b in bars]
    pilot = g[B]
    _, dq = model.flows(spool, g, s, line_break, pilot)
    for j in range(NODES):
        e = 1.0
        up, down = list(g), list(g)
        up[j] += e
        down[j] -= e
        fd = (np.array(model.flows(spool, up, s, line_break, pilot)[0])
              - np.array(model.flows(spool, down, s, line_break, pilot)[0]))
        fd /= 2 * e
        for i in range(NODES):
            assert dq[i][j] == pytest.approx(fd[i], rel=1e-4, abs=1e-16), (i, j)


def test_flows_conserve_volume_between_nodes(model):
    """Without pump, tank, relief and breaks, flows only move oil between the nodes."""
    m = LuffHydraulics(LuffHydraulicsParameters(valve_leakage=0.0, valve_neutral_area=0.0, pump_max_flow=1e-12))
    q, _ = m.flows(0.0, [2e7, 8e6, 9e6, 5e6], 1.0, 0.0, 5e6)
    assert abs(sum(q)) < 1e-12


def test_steady_extension_feeds_the_bore_side_its_displacement(model):
    """Mass balance: at steady extension the valve feeds line A with the oil that fills
    A_A v at the bore side's pressure (flows are volumes at ambient pressure) and the
    leakage of the port."""
    v, h = 0.03, 0.01
    x0 = held_position(model)
    state = run(model, 500, h, lambda k: x0 + v * k * h, v, command=0.8)
    ga, gl = state[1 + A], state[1 + L]
    leak = model.p.valve_leakage * (gl - model.p.tank_pressure)          # taken off by valve_flow
    fills = model.p.area_a * v / model.specific_volume(ga)[0]
    assert model.valve_flow(state) == pytest.approx(fills, rel=1e-6)          # net of the port's leakage
    assert leak > 0.0


def test_result_independent_of_communication_step(model):
    v = 0.02
    x0 = held_position(model)
    results = []
    for h in (1e-4, 1e-3, 1e-2, 0.1):
        results.append(run(model, int(round(0.5 / h)), h, lambda k, h=h: x0 + v * k * h, v, command=0.5))
    for state in results[1:]:
        assert state[1 + A] == pytest.approx(results[0][1 + A], rel=1e-3)
        assert state[1 + B] == pytest.approx(results[0][1 + B], rel=1e-2)


def _absolute_specific_volume(p, g):
    """v(g) of the docstring's law, written here from the formula."""
    pabs = g + p.ambient_pressure
    return ((1 - p.air_fraction) * math.exp(-(pabs - p.ambient_pressure) / p.bulk_modulus)
            + p.air_fraction * ((p.ambient_pressure - p.vapour_pressure) / (pabs - p.vapour_pressure))
            ** (1 / p.air_exponent))


def _pressure_of(p, v_target, lo, hi):
    for _ in range(200):                       # bisection: v falls with pressure
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _absolute_specific_volume(p, mid) > v_target else (lo, mid)
    return 0.5 * (lo + hi)


@pytest.mark.parametrize("ds", [-1e-3, -1e-5, 2e-3, 0.02])
def test_closed_bore_side_follows_the_oil_and_air_law(ds):
    """Valve centred, no leakage: the bore side's oil content V / v(p) stays; the pressure
    after moving the piston by ds is the law's, found here by bisection."""
    m = LuffHydraulics(LuffHydraulicsParameters(initial_force=HELD_FORCE, cbv_leakage=0.0, valve_leakage=0.0,
                                                cbv_check_area=1e-30, cbv_setting=9e7,
                                                cbv_pilot_ratio=1.0))   # no refill of the bore side
    x0 = held_position(m)
    start = run(m, 1, 0.01, x0)
    new = m.step(start, x0 + ds, 0.0, 0.0, 0.01)
    va0 = m.p.dead_volume_a + m.p.area_a * HELD_STROKE
    va1 = va0 + m.p.area_a * ds
    expected = _pressure_of(m.p, _absolute_specific_volume(m.p, start[1 + A]) * va1 / va0,
                            m.p.vapour_pressure - m.p.ambient_pressure, 1e8)
    assert new[1 + A] == pytest.approx(expected, rel=1e-7, abs=1.0)


@pytest.mark.parametrize("h", [1e-3, 0.01])
def test_no_chamber_goes_below_the_vapour_pressure(h):
    """The cylinder pulled out 6 cm in 0.3 s with the valve closed and nothing to refill the bore
    side (its check valve shut, the counterbalance valve set out of reach of the pilot): its
    absolute pressure falls to the vapour pressure, not below. With the valves as they are,
    line A's anti-cavitation valve refills it from the tank line (not all of 6 L/s)."""
    floor = D.vapour_pressure - D.ambient_pressure
    lowest = {}
    for check_area in (1e-30, D.cbv_check_area):
        m = LuffHydraulics(LuffHydraulicsParameters(initial_force=HELD_FORCE, cbv_check_area=check_area,
                                                    cbv_setting=9e7 if check_area < 1e-20 else D.cbv_setting,
                                                    cbv_pilot_ratio=1.0 if check_area < 1e-20 else D.cbv_pilot_ratio))
        x0 = held_position(m)
        state = m.initial_state()
        lowest[check_area] = np.inf
        for k in range(int(round(0.3 / h))):
            state = m.step(state, x0 + 0.2 * k * h, 0.2, 0.0, h)
            assert np.all(state[1:1 + NODES] > floor)
            lowest[check_area] = min(lowest[check_area], state[1 + A])
    assert floor < lowest[1e-30] < floor + 0.2e5        # cavitating: within 0.2 bar of the vapour pressure
    assert lowest[D.cbv_check_area] > lowest[1e-30]


def test_the_volumes_follow_the_length_input_so_none_drifts():
    """Lengths that do not match the velocities (as a crane's length at the step's end
    does not match its start velocity): back at the start length, the closed chambers are
    back at their start pressures."""
    m = LuffHydraulics(LuffHydraulicsParameters(initial_force=HELD_FORCE, cbv_leakage=0.0, valve_leakage=0.0,
                                                valve_neutral_area=0.0, cbv_setting=9e7))
    x0 = held_position(m)
    rng = np.random.default_rng(7)
    state = run(m, 1, 0.005, x0)
    state[1 + B] = 20e5                        # above the tank line: no anti-cavitation inflow
    start = state.copy()
    for k in range(2000):
        x = x0 + 1e-3 * math.sin(2 * math.pi * k / 400)
        state = m.step(state, x, float(rng.uniform(-0.1, 0.1)), 0.0, 0.005)
    state = m.step(state, x0, 0.0, 0.0, 0.005)
    assert state[1 + A] == pytest.approx(start[1 + A], rel=1e-9)
    assert state[1 + B] == pytest.approx(start[1 + B], rel=1e-9)


def test_closed_valve_holds_with_both_lines_broken(model):
    """Line break between valve and cylinder: the lines go to ambient, the counterbalance
    valve stays shut and the bore side keeps its pressure (only its seat leaks)."""
    x0 = held_position(model)
    start = run(model, 10, 0.01, x0)
    state = run(model, 500, 0.01, x0, line_break=1.0, state=start)
    assert abs(state[1 + L]) < 0.5e5 and abs(state[1 + B]) < 0.5e5
    assert model.cbv_opening(state[1 + A], state[PILOT])[0] == 0.0
    assert state[1 + A] == pytest.approx(start[1 + A], rel=1e-3)


def test_counterbalance_valve_meters_the_overrunning_load_out(model):
    """Powered lowering of the held load: the pump fills the rod side, whose pressure
    pilots the counterbalance valve open just so far that the bore side's outflow matches,
    g_A + psi g_pilot between the setting and setting + opening pressure; the rod side
    needs only that pilot pressure, not the load's (means over the last 0.5 s)."""
    p = model.p
    state, x, v = drive_mass(model, 2500, 1e-3, -0.6)
    rows = []
    for _ in range(500):
        state, x, v = drive_mass(model, 1, 1e-3, -0.6, state=state, x=x, v=v)
        rows.append((v, state[1 + A], state[1 + B], state[PILOT], model.cbv_opening(state[1 + A], state[PILOT])[0]))
    v, ga, gb, pilot, y = np.mean(rows, axis=0)
    assert v < -0.05                                              # lowering, at the pump's flow
    assert 0.05 < y < 0.95
    assert p.cbv_setting < ga + p.cbv_pilot_ratio * pilot < p.cbv_setting + p.cbv_opening_pressure
    assert pilot == pytest.approx(gb, rel=0.05)
    assert gb < 0.25 * p.pump_pressure
    # the bore side carries the load, the rod side's push and friction (which helps now)
    assert ga == pytest.approx((HELD_FORCE + model.friction(v) + gb * p.area_b) / p.area_a, rel=0.02)


def test_the_load_holds_with_both_lines_broken_and_falls_without_the_valve():
    """A line break at the held load: with the counterbalance valve the load stays (the
    rod side vents, the load rises by the rod side's share); with the bore side open to
    line A (a valve without counterbalance function) it falls."""
    m = LuffHydraulics(LuffHydraulicsParameters(initial_force=HELD_FORCE))
    state, x, _ = drive_mass(m, 500, 1e-3, 0.0)
    _, x_break, _ = drive_mass(m, 2000, 1e-3, 0.0, line_break=1.0, state=state, x=x)
    assert 0.0 < x_break - x < 1e-3                 # the rod side's 3 bar off: 0.3 mm up
    open_valve = LuffHydraulics(LuffHydraulicsParameters(initial_force=HELD_FORCE, cbv_leakage=1e-8))
    state, x, _ = drive_mass(open_valve, 500, 1e-3, 0.0)
    _, x_break, _ = drive_mass(open_valve, 2000, 1e-3, 0.0, line_break=1.0, state=state, x=x)
    assert x_break < x - 0.05


def test_pump_delivers_at_most_its_flow_and_reports_its_power(model):
    x0 = held_position(model)
    fast = run(model, 200, 0.01, lambda k: x0 + 0.08 * k * 0.01, 0.08, command=1.0)   # asks 151 L/min
    force, _, ga, gb, gl, gp, flow, power, *_ = model.outputs(fast, 0.08)
    assert flow == pytest.approx(model.p.pump_max_flow)
    assert power == pytest.approx(gp * flow)
    assert gp < model.p.pump_pressure - model.p.pump_regulator_band    # the pump line sags
    closed = run(model, 100, 0.01, x0)
    *_, gp, flow, power, _, _, _ = model.outputs(closed, 0.0)
    assert flow == pytest.approx(model.p.valve_leakage * (gp - model.p.tank_pressure))   # standby: leakage
    assert model.p.pump_pressure - model.p.pump_regulator_band < gp < model.p.pump_pressure


def _lower_into_the_stroke_end(m, h=1e-3):
    """Lower the held load from 15 cm above the stroke end: the velocity and the highest
    bore-side pressure when 2 mm are left."""
    state, x, v, peak = m.initial_state(), m.p.retracted_length + 0.15, 0.0, 0.0
    for _ in range(5000):
        state, x, v = drive_mass(m, 1, h, -0.6, state=state, x=x, v=v)
        peak = max(peak, state[1 + A])
        if x - m.p.retracted_length < 2e-3:
            return v, peak
    raise AssertionError("the load did not reach the stroke end")


def test_end_cushion_brakes_the_piston_before_the_stroke_end():
    """Lowering into the stroke end: the cushion throttles the bore side's outflow in its
    last cushion_length, the piston arrives at half the speed, the pressure rises."""
    cushioned = _lower_into_the_stroke_end(LuffHydraulics(LuffHydraulicsParameters(initial_force=HELD_FORCE)))
    none = _lower_into_the_stroke_end(LuffHydraulics(LuffHydraulicsParameters(initial_force=HELD_FORCE,
                                                                              cushion_area=D.port_area)))
    assert none[0] < -0.09                         # the pump's flow into the rod side: 0.10 m/s
    assert 0.0 > cushioned[0] > 0.6 * none[0]
    assert cushioned[1] > none[1] + 5e5


def test_restored_states_are_checked(model):
    state = model.initial_state()
    model.check_state(state)
    bad = state.copy()
    bad[1 + A] = -2e5                              # below absolute vacuum
    with pytest.raises(ValueError, match="vapour"):
        model.check_state(bad)
    bad = state.copy()
    bad[1 + NODES] = model.p.stroke + 0.1
    with pytest.raises(ValueError, match="stroke"):
        model.check_state(bad)


def test_inconsistent_parameters_are_rejected():
    with pytest.raises(ValueError, match="rod"):
        LuffHydraulics(LuffHydraulicsParameters(rod_diameter=0.3))
    with pytest.raises(ValueError, match="pump"):
        LuffHydraulics(LuffHydraulicsParameters(pump_pressure=40e6))
    with pytest.raises(ValueError, match="vapour"):
        LuffHydraulics(LuffHydraulicsParameters(vapour_pressure=2e5))
