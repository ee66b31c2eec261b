"""crane_parts.luff_hydraulics: worked cases and cross-checks of the numpy model."""
import math

import numpy as np
import pytest

from crane_parts.luff_hydraulics import LuffHydraulics, LuffHydraulicsParameters


@pytest.fixture
def model():
    return LuffHydraulics(LuffHydraulicsParameters())


def test_areas_of_the_default_cylinder(model):
    assert model.p.area_a == pytest.approx(math.pi * 0.1 ** 2)
    assert model.p.area_b == pytest.approx(math.pi * (0.1 ** 2 - 0.07 ** 2))


@pytest.mark.parametrize("force", [2e5, 0.0, -5e4])
def test_initial_state_holds_the_initial_force(force):
    m = LuffHydraulics(LuffHydraulicsParameters(initial_force=force))
    state = m.initial_state()
    assert m.force(state, 0.0) == pytest.approx(force, abs=1e-6)
    assert min(state[1], state[2]) == pytest.approx(m.p.tank_pressure)


def test_initial_force_beyond_relief_is_rejected():
    m = LuffHydraulics(LuffHydraulicsParameters(initial_force=5e6))
    with pytest.raises(ValueError, match="relief"):
        m.initial_state()


def test_orifice_tends_to_the_square_root_law(model):
    area, dp = 1e-5, 5e6
    q, _ = model._orifice(area, dp)
    expected = model.p.discharge_coefficient * area * math.sqrt(2 * dp / model.p.oil_density)
    assert q == pytest.approx(expected, rel=1e-3)
    assert model._orifice(area, 0.0)[0] == 0.0
    assert model._orifice(area, -dp)[0] == pytest.approx(-q)


def test_orifice_derivative_matches_finite_difference(model):
    for dp in (-2e6, -1e4, 0.0, 3e4, 1e6):
        _, dq = model._orifice(1e-5, dp)
        fd = (model._orifice(1e-5, dp + 1.0)[0] - model._orifice(1e-5, dp - 1.0)[0]) / 2.0
        assert dq == pytest.approx(fd, rel=1e-5)


def test_steady_extension_conserves_volume(model):
    """At steady state the valve feeds exactly A_A v into chamber A (mass balance)."""
    v, position = 0.03, model.p.retracted_length + 0.7
    state = model.initial_state()
    for _ in range(300):
        state = model.step(state, position, v, 0.8, 0.01)
    assert model.valve_flow(state) == pytest.approx(model.p.area_a * v, rel=1e-4)


def test_result_independent_of_communication_step(model):
    position, v = model.p.retracted_length + 0.5, 0.02
    results = []
    for h in (1e-4, 1e-3, 1e-2, 0.1):
        state = model.initial_state()
        for _ in range(int(round(0.5 / h))):
            state = model.step(state, position, v, 0.5, h)
        results.append(state)
    for state in results[1:]:
        assert state[1] == pytest.approx(results[0][1], rel=1e-3)
        assert state[2] == pytest.approx(results[0][2], rel=1e-2)


def test_blocked_chamber_compression_matches_bulk_modulus(model):
    """Valve centred, piston pushed in by ds: dp_A = beta A_A ds / V_A (small strain)."""
    p = model.p
    m = LuffHydraulics(LuffHydraulicsParameters(leakage_conductance=0.0))
    s0 = 0.5
    state = m.initial_state()
    ds = 1e-5
    new = m.step(state, p.retracted_length + s0, -ds / 0.01, 0.0, 0.01)
    va = p.dead_volume_a + p.area_a * s0
    assert new[1] - state[1] == pytest.approx(p.bulk_modulus * p.area_a * ds / va, rel=1e-3)


def test_inconsistent_parameters_are_rejected():
    with pytest.raises(ValueError, match="rod"):
        LuffHydraulics(LuffHydraulicsParameters(rod_diameter=0.3))
    with pytest.raises(ValueError, match="supply"):
        LuffHydraulics(LuffHydraulicsParameters(supply_pressure=40e6))
