"""Extreme use of the simulator: end stops, communication steps, bad input, tipping."""
import math

import numpy as np
import pytest

from truck_crane.model import ROPE_MIN
from truck_crane.parameters import ParameterError, resolve_parameters
from truck_crane.signals import OUTPUT_INDEX as OI
from truck_crane.simulator import CraneSimulator, SimulationError


def run(sim, seconds, h=0.01, **inputs):
    for name, value in inputs.items():
        sim.set_input(name, value)
    for _ in range(int(round(seconds / h))):
        sim.step(h)
    return sim.outputs()


@pytest.mark.parametrize("params, command, coord, limit", [
    ({"luff.angle_start": 1.25}, {"luff.speed_cmd": 0.1}, 12, "boom.angle_max"),
    ({"luff.angle_start": 0.05, "load.mass": 500.0, "hoist.rope_length_start": 1.0}, {"luff.speed_cmd": -0.1}, 12, "boom.angle_min"),
    ({"boom.length_start": 17.0, "load.mass": 500.0}, {"telescope.speed_cmd": 0.5}, 15, "boom.length_max"),
])
def test_drives_stop_at_their_end_stops(params, command, coord, limit):
    sim = CraneSimulator(params)
    sim.initialize()
    o = run(sim, 6.0, **command)
    lim = sim.model.par[limit]
    assert abs(sim.x[coord] - lim) < 2e-3, (sim.x[coord], lim)
    assert abs(sim.x[18 + coord]) < 1e-3              # motion has stopped
    assert o[OI["drive.at_end_stop"]] == 1.0


def test_winch_stops_when_the_hook_reaches_the_head():
    sim = CraneSimulator({"hoist.rope_length_start": 1.5, "load.mass": 500.0})
    sim.initialize()
    o = run(sim, 8.0, **{"hoist.speed_cmd": 0.25})
    assert abs(o[OI["hoist.rope_unstretched"]] - ROPE_MIN) < 2e-3
    assert o[OI["drive.at_end_stop"]] == 1.0
    assert np.all(np.isfinite(o))


def test_communication_steps_from_1e5_to_1_s_agree():
    """Sub-stepping makes the result independent of the master's step."""
    def final(h, seconds=1.0):
        sim = CraneSimulator({"load.mass": 2000.0})
        sim.initialize()
        sim.set_input("slew.speed_cmd", 0.1)
        for _ in range(int(round(seconds / h))):
            sim.step(h)
        return sim.x.copy()
    ref = final(1e-2)
    for h in (1.0, 0.1):            # same sub-steps as 1e-2: bit-identical up to round-off
        assert np.allclose(final(h), ref, rtol=1e-9, atol=1e-12)
    fine = final(1e-5, seconds=0.2)  # other sub-steps: agree within solver accuracy
    ref02 = final(1e-2, seconds=0.2)
    assert np.allclose(fine[:18], ref02[:18], rtol=1e-4, atol=1e-7)
    # rates: the support modes (12-30 Hz, 6 % of critical) carry RK4's phase error at 5 ms
    assert np.allclose(fine[18:36], ref02[18:36], rtol=2e-3, atol=1e-6)


def test_non_finite_input_is_refused_and_state_kept():
    sim = CraneSimulator()
    sim.initialize()
    x0 = sim.x.copy()
    sim.set_input("hoist.speed_cmd", math.nan)
    with pytest.raises(SimulationError, match="hoist.speed_cmd"):
        sim.step(0.01)
    assert np.array_equal(sim.x, x0)
    sim.set_input("hoist.speed_cmd", 0.1)
    sim.step(0.01)                      # the master can retry
    assert sim.t == pytest.approx(0.01)


@pytest.mark.parametrize("name, value", [("load.mass", -1.0), ("boom.EI_vertical", 0.0),
                                         ("hoist.falls", 2.5), ("boom.length_start", 30.0),
                                         ("solver.max_step", math.inf), ("no.such", 1.0)])
def test_bad_parameters_name_value_and_range(name, value):
    with pytest.raises(ParameterError) as err:
        resolve_parameters({name: value})
    assert name in str(err.value)


def test_tipping_is_reported_then_stops_cleanly():
    sim = CraneSimulator({"load.mass": 8000.0, "luff.angle_start": 1.0})
    sim.initialize()
    sim.set_input("luff.speed_cmd", -0.05)
    with pytest.raises(SimulationError, match="tipped over"):
        for _ in range(2000):
            sim.step(0.01)
    o = sim.outputs()
    assert o[OI["stability.tipped"]] == 1.0
    assert np.all(np.isfinite(o))
