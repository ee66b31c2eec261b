"""The paper's idealization of Table 1: lift case 4 (impact load), the rigid rope in
cases 1 and 4, the velocity-step hoist start, the output boom.dip_vertical_paper, the
paper's slew 0 (boom over the side) and what drives q7."""
from __future__ import annotations

import math

import numpy as np
import pytest

from truck_crane.api import run_scenario
from truck_crane.parameters import ParameterError, resolve_parameters
from truck_crane.scenarios import PAPER_SLEW, paper_case
from truck_crane.signals import OUTPUT_INDEX as OI
from truck_crane.simulator import CraneSimulator
from truck_crane.statics import initial_state, unloaded_model

DIP = OI["boom.dip_vertical_paper"]


def unloaded_q8(params):
    """q8 of the crane without the load, solved here on its own model (Python kernel)."""
    model = unloaded_model(CraneSimulator(params, backend="python").model)
    return initial_state(model)[0][8]


@pytest.mark.parametrize("backend", ["python", "native"])
@pytest.mark.parametrize("mode", [0, 2])
def test_impact_load_starts_from_the_unloaded_static_state(backend, mode):
    params = {"load.lift_case": 4, "hoist.mode": mode}
    sim = CraneSimulator(params, backend=backend)
    sim.initialize()
    o = sim.outputs()
    assert o[DIP] == 0.0
    assert o[8] == pytest.approx(unloaded_q8(params), rel=1e-9)
    # the crane without the load is in equilibrium: no support force beyond its own weight
    v = sim.model.par
    g = v["environment.gravity"]
    assert o[OI["S0.force"]:OI["S0.force"] + 4].sum() < sim.model.weight - 0.9 * v["load.mass"] * g
    if mode == 2:      # just-taut elastic rope: it carries the hook block only
        assert o[OI["rope.force"]] == pytest.approx(v["load.hook_mass"] * g, rel=1e-9)


def test_case1_dip_from_the_unloaded_boom_is_the_static_difference():
    sim = CraneSimulator({"hoist.mode": 0}, backend="native")
    sim.initialize()
    o = sim.outputs()
    q8_0 = unloaded_q8({"hoist.mode": 0})
    assert o[DIP] == pytest.approx(o[8] - q8_0, rel=1e-9, abs=1e-15)
    assert 0.005 < o[DIP] < 0.02          # the 3 t load bends the boom by about 1 % rad


@pytest.mark.parametrize("case", [1, 4])
def test_c_outputs_equal_python_outputs_after_initialization(case):
    sim = CraneSimulator({"load.lift_case": case, "hoist.mode": 0}, backend="native")
    sim.initialize()
    sim.step(0.05)
    expected = sim._python_outputs(sim._stepper.evaluate)
    got = sim.outputs()
    assert got[DIP] != 0.0
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-300)


@pytest.mark.parametrize("case, ok", [(1, True), (2, False), (3, False), (4, True)])
def test_rigid_rope_allowed_where_the_load_hangs(case, ok):
    params = {"load.lift_case": case, "hoist.mode": 0}
    if ok:
        resolve_parameters(params)
    else:
        with pytest.raises(ParameterError, match="load.lift_case = .*hoist.mode 1 or 2"):
            resolve_parameters(params)


def test_paper_case2_is_an_impact_load():
    """The load acting from t = 0 on the unloaded crane: q8 from the unloaded boom starts
    at zero and overshoots its static value with the load (a step load nearly doubles it)."""
    r1, r2 = run_scenario(paper_case(1, duration=2.0)), run_scenario(paper_case(2, duration=2.0))
    static = CraneSimulator(paper_case(1).parameters)
    static.initialize()
    q8_static = static.outputs()[DIP]
    assert r2["boom.dip_vertical_paper"][0] == 0.0 and r2["boom.dip_vertical_paper"].min() >= -1e-4
    assert r2["boom.dip_vertical_paper"].max() > 1.6 * q8_static
    # the hoist starts as a velocity step: the winch speed reached within 30 ms
    v = paper_case(1).commands["hoist.speed_cmd"]
    assert -r1["qd[13]"][5] == pytest.approx(v, rel=1e-3)
    assert r1["boom.dip_vertical_paper"].max() > q8_static      # the step jerks the load


def test_paper_case_numbers_refused():
    with pytest.raises(ValueError, match="paper case 3"):
        paper_case(3)


def test_paper_runs_at_the_paper_slew_and_no_pad_lifts_in_case2():
    """The paper's slew 0 is the model's 90 deg (boom over the right side): there no pad
    lifts off under the impact load ("minimum differences" between the support
    responses of cases I and II); at the model's slew 0 both front pads would."""
    assert paper_case(1).parameters["slew.angle_start"] == PAPER_SLEW == pytest.approx(math.pi / 2)
    side = run_scenario(paper_case(2, duration=2.0))
    rear = run_scenario(paper_case(2, duration=2.0, **{"slew.angle_start": 0.0}))
    assert min(side[f"q[{i}]"].min() for i in range(4)) > 0.0
    assert rear["q[0]"].min() < -1e-3 and rear["q[1]"].min() < -1e-3
    # the loaded side's front pad is pressed about as the paper's S1 (5.2 mm), the other
    # front pad stays pressed too (paper S0 0.2 mm, "a minor separation")
    one = run_scenario(paper_case(1, duration=2.0))
    assert 0.004 < one["q[1]"].min() < 0.006 and 0.0 < one["q[0]"].min() < one["q[1]"].min()


SYMMETRIC_UPPER = {"upper.cab_y": 0.0, "upper.drive_y": 0.0}
SYMMETRIC_CARRIER = {"support.outrigger_front_x": 2.25, "support.outrigger_rear_x": -2.25,
                     "chassis.cab_x": 0.0, "chassis.drive_x": 0.0}


@pytest.mark.parametrize("slew, over, symmetric", [
    (0.0, SYMMETRIC_UPPER, True),                              # boom over the rear, upper offsets 0
    (0.0, {}, False),                                          # the cab and drive unit beside the boom
    (math.pi / 2, SYMMETRIC_UPPER, False),                     # over the side: pads ahead of / behind the axis
    (math.pi / 2, dict(SYMMETRIC_UPPER, **SYMMETRIC_CARRIER), True)])
def test_q7_comes_only_from_asymmetry_about_the_boom_plane(slew, over, symmetric):
    r = run_scenario(paper_case(1, duration=1.0, **dict({"slew.angle_start": slew}, **over)))
    q7 = np.abs(r["q[7]"]).max()
    if symmetric:
        assert q7 < 1e-14, q7
    else:
        assert q7 > 5e-6, q7


def test_the_rigid_rope_has_no_lead_line():
    """hoist.drum_y acts through the elastic rope's lead line only: the paper runs' q7 does
    not depend on it, the elastic rope's does."""
    base = run_scenario(paper_case(1, duration=1.0))
    lead = run_scenario(paper_case(1, duration=1.0, **{"hoist.drum_y": 0.29}))
    np.testing.assert_array_equal(base["q[7]"], lead["q[7]"])
    e0 = run_scenario(paper_case(1, duration=1.0, **{"hoist.mode": 2}))
    e1 = run_scenario(paper_case(1, duration=1.0, **{"hoist.mode": 2, "hoist.drum_y": 0.29}))
    assert abs(e1["q[7]"][0] - e0["q[7]"][0]) > 1e-5
