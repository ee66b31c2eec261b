"""stability.margin and the tyres' rolling resistance from the weight the supports
actually carry: a load on the ground only through the rope's share."""
from __future__ import annotations

import pytest

from truck_crane.signals import OUTPUT_INDEX as OI
from truck_crane.simulator import CraneSimulator

S = slice(OI["S0.force"], OI["S0.force"] + 4)


@pytest.mark.parametrize("backend", ["python", "native"])
@pytest.mark.parametrize("case", [1, 2, 3])
def test_margin_over_a_quarter_of_the_static_support_sum(case, backend):
    sim = CraneSimulator({"load.lift_case": case}, backend=backend)
    sim.initialize()
    o = sim.outputs()
    carried = o[S].sum()                      # statics: the supports carry exactly this
    assert o[OI["stability.margin"]] == pytest.approx(o[S].min() / (carried / 4), rel=1e-9)
    v = sim.model.par
    on_ground = (v["load.mass"] + v["load.hook_mass"]) * v["environment.gravity"] - o[OI["rope.force"]]
    assert carried == pytest.approx(sim.model.weight - (on_ground if case > 1 else 0.0), rel=1e-9)


@pytest.mark.parametrize("backend", ["python", "native"])
@pytest.mark.parametrize("case", [1, 3])
def test_rolling_resistance_from_the_carried_weight(case, backend):
    """On tyres, rolling at 1 m/s (far past the friction's 1e-2 m/s regularization) the
    travel coordinate feels mu times the carried weight; without the load's own ground
    friction nothing else acts along it."""
    params = {"support.mode": 1, "travel.mode": 1, "load.lift_case": case, "load.friction_coefficient": 0.0}
    sim = CraneSimulator(params, backend=backend)
    sim.initialize()
    carried = sim.outputs()[S].sum()
    x = sim.x.copy()
    x[18 + 16] = 1.0
    evaluate = sim._stepper.evaluate if sim._stepper is not None else sim.model.evaluate
    _, d = evaluate(x, sim.inputs, diagnostics=True)
    mu = sim.model.par["travel.rolling_resistance"]
    assert -d["Q"][16] == pytest.approx(mu * carried, rel=1e-6)
    if case == 3:
        assert carried < 0.95 * sim.model.weight
