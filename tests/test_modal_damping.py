"""Structural damping per mode (truck_crane.modal_damping): the damping ratios measured
on the damped linearization of the model (eigenvalues of its first-order system, which
know nothing of how C was built) are the ones the element ratios state."""
import numpy as np
import pytest

from truck_crane.linearize import damped_modes
from truck_crane.modal_damping import modal_damping_matrix
from truck_crane.simulator import CraneSimulator

VISCOUS_OFF = {"ground.damping": 0.0, "outrigger.damping": 0.0, "tyre.damping": 0.0,
               "luff.cylinder_damping": 0.0, "hoist.damping_ratio": 0.0, "load.ground_damping": 0.0,
               "slew.viscous": 0.0}


def initialized(params):
    sim = CraneSimulator(params)
    sim.initialize()
    return sim


@pytest.mark.parametrize("support", [0, 1])
def test_measured_ratios_are_the_stated_per_mode_ratios(support):
    ratios = {"chassis.damping_ratio": 0.03, "bearing.damping_ratio": 0.05, "boom.damping_ratio": 0.02}
    sim = initialized(dict(VISCOUS_OFF, **ratios, **{"support.mode": support}))
    stated = [(w / (2 * np.pi), z) for w, z in modal_damping_matrix(sim.model, sim.x)[1] if w > 1.0]
    measured = [(f, z) for f, z, _, _ in damped_modes(sim.model, sim.x) if f > 1.0 / (2 * np.pi)]
    assert len(measured) == len(stated) >= 9
    for (f_m, z_m), (f_s, z_s) in zip(measured, sorted(stated)):
        assert f_m == pytest.approx(f_s, rel=1e-4)
        assert z_m == pytest.approx(z_s, abs=2e-4)
        # a share of each element's ratio: never more than the largest
        assert z_m <= max(ratios.values()) + 2e-4
    # the slewing-bearing mode holds a large share of its strain energy in the bearing
    # (about 0.9 on outriggers, 0.5 on the soft tyres)
    bearing = [z for f, z, c, _ in damped_modes(sim.model, sim.x) if c == 14][0]
    assert 0.4 * ratios["bearing.damping_ratio"] < bearing <= ratios["bearing.damping_ratio"]


def test_structural_damping_dissipates_what_the_energy_balance_counts():
    """Free vibration from a disturbed static state, only the per-mode damping acting:
    T + V falls by exactly energy.dissipated (Python evaluation and native stepper)."""
    from truck_crane.signals import OUTPUT_INDEX as OI
    for backend in ("python", "native"):
        sim = CraneSimulator(dict(VISCOUS_OFF), backend=backend)
        sim.initialize()
        o = sim.outputs()
        e0 = o[OI["energy.kinetic"]] + o[OI["energy.potential"]]
        sim.x[18 + 8] = 0.02            # boom luffing-plane rate
        sim.x[18 + 14] = 0.01           # bearing tilt rate
        sim._out = None
        o = sim.outputs()
        e1 = o[OI["energy.kinetic"]] + o[OI["energy.potential"]]
        for _ in range(100):
            sim.step(0.01)
        o = sim.outputs()
        lost = e1 - (o[OI["energy.kinetic"]] + o[OI["energy.potential"]])
        assert o[OI["energy.dissipated"]] > 0.05 * (e1 - e0)   # 2-3 % damped modes, 1 s
        assert lost == pytest.approx(o[OI["energy.dissipated"]], rel=1e-4), backend
