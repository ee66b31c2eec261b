"""Ground bearing pressure per support: S{i}.pressure and ground.pressure_exceeded."""
import numpy as np
import pytest

from truck_crane.parameters import resolve_parameters
from truck_crane.signals import OUTPUT_INDEX as OI
from truck_crane.simulator import CraneSimulator

P = [OI[f"S{i}.pressure"] for i in range(4)]
F = [OI[f"S{i}.force"] for i in range(4)]


@pytest.mark.parametrize("backend", ["python", "native"])
@pytest.mark.parametrize("mode, area_name", [(0, "support.pad_area_outrigger"), (1, "support.pad_area_tyre")])
def test_pressures_carry_the_weight_over_the_pad_area_of_the_mode(mode, area_name, backend):
    params = {"support.mode": mode, "load.mass": 3000.0, area_name: 0.3}
    sim = CraneSimulator(params, backend=backend)
    sim.initialize()
    o = sim.outputs()
    v = resolve_parameters(params)
    # static equilibrium, load hanging: the four pads carry the whole weight
    assert (o[P] * 0.3).sum() == pytest.approx(sim.model.weight, rel=1e-6)
    assert o[P] == pytest.approx(o[F] / 0.3, rel=1e-15)
    assert bool(o[OI["ground.pressure_exceeded"]]) == (o[P].max() > v["ground.allowable_pressure"])


@pytest.mark.parametrize("backend", ["python", "native"])
def test_flag_is_set_exactly_when_a_pad_is_above_the_allowable(backend):
    sim = CraneSimulator({}, backend=backend)
    sim.initialize()
    peak = sim.outputs()[P].max()
    for allowable, exceeded in ((0.99 * peak, True), (1.01 * peak, False)):
        s = CraneSimulator({"ground.allowable_pressure": allowable}, backend=backend)
        s.initialize()
        assert bool(s.outputs()[OI["ground.pressure_exceeded"]]) is exceeded
