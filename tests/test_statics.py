"""Static equilibrium (eq. 13): support loads against hand calculations."""
import math

import numpy as np
import pytest

from reference_kinematics import ReferenceCrane
from truck_crane.parameters import total_mass
from truck_crane.signals import OUTPUT_INDEX as OI
from truck_crane.simulator import CraneSimulator

RIGID = {"chassis.front_beam_EI": 1e13, "chassis.rear_beam_EI": 1e13, "chassis.long_beam_EI": 1e13,
         "chassis.torsion_stiffness": 1e12, "bearing.stiffness": 1e12, "boom.EI_vertical": 1e12,
         "boom.EI_horizontal": 1e12}


def support_forces(params):
    sim = CraneSimulator(params)
    sim.initialize()
    o = sim.outputs()
    return sim, o[[OI[f"S{i}.force"] for i in range(4)]]


@pytest.mark.parametrize("params", [{}, {"support.mode": 1, "load.mass": 1000.0},
                                    {"slew.angle_start": 2.0, "load.mass": 5000.0}])
def test_support_loads_sum_to_total_weight(params):
    sim, s = support_forces(params)
    w = total_mass(sim.model.par) * 9.81
    assert abs(s.sum() / w - 1) < 1e-3


def test_load_over_a_support_raises_its_load():
    # S2 rear left sits at (x, y) = (-1.2, 2.4): the boom direction (-cos q11, -sin q11)
    slew_over_s2 = math.atan2(-2.4, 1.2)
    _, s_rear = support_forces({"slew.angle_start": 0.0})
    _, s_over = support_forces({"slew.angle_start": slew_over_s2})
    assert s_over[2] > s_rear[2] * 1.1
    assert s_over[2] == s_over.max()


@pytest.mark.parametrize("mode", [0, 1])
def test_rigid_plate_limit_matches_four_spring_reactions(mode):
    """Rigid chassis and upper: F_i = k (a + b x_i + c y_i) with the three equilibrium
    equations, the centre of gravity taken from the independent reference kinematics."""
    sim, s = support_forces(dict(RIGID, **{"support.mode": mode}))
    v = sim.model.par
    ref = ReferenceCrane(v)
    m, cg = ref.total_mass_and_cg(sim.x[:18])
    xs = [ref.xF, ref.xF, ref.xR, ref.xR]
    ys = [ref.b, -ref.b, ref.b, -ref.b]
    A = np.array([[1, x, y] for x, y in zip(xs, ys)])
    # equilibrium: sum F = W, sum F x = W x_c, sum F y = W y_c with F = k A [a b c]
    w = m * v["environment.gravity"]
    abc = np.linalg.solve(A.T @ A, np.array([w, w * cg[0], w * cg[1]]))
    f_hand = A @ abc
    assert np.allclose(s, f_hand, rtol=1e-3), (s, f_hand)


@pytest.mark.parametrize("case", [2, 3])
@pytest.mark.parametrize("k_ground", [1e6, 2e7, 3e10, 1e11])
def test_grounded_load_stands_over_the_whole_contact_stiffness_range(case, k_ground):
    """Lift cases 2 and 3 (load on the ground) for every allowed load.ground_stiffness:
    the load's compression is (its weight - rope force) / k, and the crane's support
    loads do not depend on k (the load's contact carries the rest of its weight)."""
    rope = 12000.0 if case == 2 else 0.0
    base = {"load.lift_case": case, "load.initial_rope_force": rope}
    sim, s = support_forces(dict(base, **{"load.ground_stiffness": k_ground}))
    _, s_ref = support_forces(dict(base, **{"load.ground_stiffness": 2e7}))
    assert np.allclose(s, s_ref, rtol=1e-7)
    o = sim.outputs()
    assert abs(o[OI["rope.force"]] - rope) < 1e-6 * sim.model.weight
    g = sim.model.par["environment.gravity"]
    squeeze = sim.model.ground_contact_z - o[OI["load.z"]]
    assert squeeze * k_ground == pytest.approx(sim.model.m_hook_load * g - rope, rel=1e-6)
