"""Energy: conserved without damping and drives; balanced with them (paper eq. 4, 8-11)."""
import numpy as np
import pytest

from truck_crane.api import Profile
from truck_crane.signals import OUTPUT_INDEX as OI
from truck_crane.simulator import CraneSimulator

NO_DAMPING = {"ground.damping": 0, "outrigger.damping": 0, "chassis.damping_beta": 0,
              "bearing.damping_beta": 0, "boom.damping_beta": 0, "luff.cylinder_damping": 0,
              "chassis.damping_ratio": 0, "bearing.damping_ratio": 0, "boom.damping_ratio": 0,
              "hoist.damping_ratio": 0, "load.ground_damping": 0, "slew.friction_torque": 0,
              "slew.viscous": 0, "luff.friction_torque": 0, "telescope.friction_force": 0,
              "hoist.friction_force": 0,
              # converged step: at the default, stability-bounded sub-step (5 ms) RK4 damps
              # the now undamped 60 Hz support modes numerically; this test is about the
              # equations, not the integrator's numerical damping
              "solver.max_step": 0.002}


def energy(o):
    return o[OI["energy.kinetic"]] + o[OI["energy.potential"]]


def test_undamped_free_motion_conserves_T_plus_V():
    sim = CraneSimulator(NO_DAMPING)
    sim.initialize()
    e_static = energy(sim.outputs())
    # perturb: boom dip, load swing, bearing tilt rate
    sim.x[8] += 0.002
    sim.x[18 + 9] = 0.05
    sim.x[18 + 14] = 0.01
    sim._out = None
    e0 = energy(sim.outputs())
    drift = 0.0
    for _ in range(500):                     # 10 s
        sim.step(0.02)
        drift = max(drift, abs(energy(sim.outputs()) - e0))
    o = sim.outputs()
    assert o[OI["energy.dissipated"]] == 0.0 and o[OI["energy.input"]] == 0.0
    assert drift / abs(e0) < 1e-6, drift / abs(e0)
    # and against the energy of the perturbation itself, far smaller than T+V
    assert drift / (e0 - e_static) < 1e-3, drift / (e0 - e_static)


def test_balance_closes_with_damping_and_all_drives():
    sim = CraneSimulator({"load.mass": 2000.0})
    sim.initialize()
    cmds = {"hoist.speed_cmd": Profile.pulse(0.5, 3.0, 0.25), "slew.speed_cmd": Profile.pulse(1.0, 5.0, 0.1),
            "luff.speed_cmd": Profile.pulse(2.0, 4.0, 0.02), "telescope.speed_cmd": Profile.pulse(3.0, 5.0, 0.2)}
    e0 = energy(sim.outputs())
    worst, work = 0.0, 0.0
    for k in range(400):                     # 8 s
        for name, prof in cmds.items():
            sim.set_input(name, prof(k * 0.02))
        sim.step(0.02)
        o = sim.outputs()
        bal = energy(o) + o[OI["energy.dissipated"]] - o[OI["energy.input"]] - e0
        worst = max(worst, abs(bal))
        work = max(work, abs(o[OI["energy.input"]]))
    assert o[OI["energy.dissipated"]] > 0 and work > 1e4
    assert worst / work < 1e-6, (worst, work)
