"""The native output vector and communication step (native_src/crane_outputs.c).

``crane_outputs`` must give exactly what ``CraneSimulator._compute_outputs`` packs in
Python from the same diagnostics (``NativeStepper.evaluate``), and ``crane_advance``
must keep the simulator's behaviour: the same state, latch, errors and messages as
the Python path.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from truck_crane.signals import OUTPUT_INDEX as OI
from truck_crane.simulator import CraneSimulator, SimulationError

from test_native_step import perturbed_inputs, start_state

# (parameters, how the state is changed from start_state, output that shows the case)
STATES = {
    "hanging_load": ({}, None, None),
    "rope_slack": ({}, "slack", "rope.slack"),
    "load_on_ground": ({"load.lift_case": 2}, "grounded", "load.on_ground"),
    "support_lifted": ({}, "lifted", "S0.lifted"),
    "tipped_latch": ({}, "tipped", "stability.tipped"),
    "rigid_rope": ({"hoist.mode": 0}, None, None),
    "force_hoist": ({"hoist.mode": 1}, None, None),
    "force_drives": ({"slew.mode": 1, "luff.mode": 1, "telescope.mode": 1}, None, None),
    "tyres": ({"support.mode": 1, "travel.mode": 1}, None, None),
    "ground_pressure_exceeded": ({"ground.allowable_pressure": 1e4}, None, "ground.pressure_exceeded"),
}


def state_for(sim, change, rng):
    model = sim.model
    x = start_state(model, grounded=change == "grounded")
    x[18:36] = 0.02 * rng.normal(size=18)          # some motion everywhere
    x[37:40] = [0.01, 12.0, 340.0]                  # winch speed, energies
    if change == "slack":
        x[36] += 0.05                              # unstretched rope longer than needed
    if change in ("lifted", "tipped"):
        x[0] = x[1] = -0.03                        # front pair off the ground (> tip_lift)
    return x


@pytest.mark.parametrize("name", sorted(STATES))
def test_c_outputs_equal_python_outputs(name):
    params, change, shown = STATES[name]
    sim = CraneSimulator(params, backend="native")
    st = sim._stepper
    assert st is not None
    rng = np.random.default_rng(7)
    for k in range(3):
        x, u = state_for(sim, change, rng), 0.2 * perturbed_inputs(rng)
        tipped = change == "tipped"
        sim.x, sim.inputs, sim.tipped, sim._out = x.copy(), u.copy(), tipped, None
        expected = sim._python_outputs(st.evaluate)
        for got in (st.outputs(x, u, tipped), sim.outputs()):
            err = np.abs(got - expected) / np.maximum(np.abs(expected), 1e-300)
            assert np.all(err <= 1e-12), [(n, got[i], expected[i]) for n, i in OI.items() if err[i] > 1e-12]
        assert sim.outputs_finite()
        if shown is not None:
            assert expected[OI[shown]] == 1.0, shown


def test_outputs_are_independent_copies():
    sim = CraneSimulator(backend="native")
    sim.initialize()
    sim.set_input("hoist.speed_cmd", 0.25)
    first = sim.outputs()
    assert sim.outputs() is not first
    keep = first.copy()
    for _ in range(5):
        sim.step(0.01)
    assert np.array_equal(first, keep)
    assert not np.array_equal(sim.outputs(), first)
    own = sim.outputs(copy=False)            # the simulator's buffer, for the FMU
    assert own is sim.outputs(copy=False)
    np.testing.assert_array_equal(own, sim.outputs())


def test_state_get_set_copies_with_the_native_buffers():
    sim = CraneSimulator(backend="native")
    sim.initialize()
    sim.step(0.01)
    saved = sim.get_state()
    x_saved = saved[1].copy()
    sim.step(0.01)
    after = sim.outputs()
    assert np.array_equal(saved[1], x_saved)           # get_state's copy did not move on
    sim.set_state(saved)
    sim.step(0.01)
    np.testing.assert_array_equal(sim.outputs(), after)
    assert np.array_equal(saved[1], x_saved)           # set_state did not adopt the caller's array


def both_backends(params=None):
    sims = [CraneSimulator(params, backend=b) for b in ("native", "python")]
    for s in sims:
        s.initialize()
    return sims


def test_failed_steps_same_messages_and_kept_state():
    for field, value, match in [("hoist.speed_cmd", math.inf, "hoist.speed_cmd"),
                                ("wind.speed", math.nan, "wind.speed")]:
        messages = []
        for sim in both_backends():
            x0 = sim.x.copy()
            sim.set_input(field, value)
            with pytest.raises(SimulationError, match=match) as err:
                sim.step(0.01)
            messages.append(str(err.value))
            assert np.array_equal(sim.x, x0) and sim.t == 0.0
        assert messages[0] == messages[1]


def test_lift_beyond_max_lift_same_error_latch_and_outputs():
    messages, outputs = [], []
    for sim in both_backends():
        sim.step(0.01)
        before = sim.outputs()
        sim.x = sim.x.copy()
        sim.x[2] = -0.7                       # a rear support far above the ground
        x_kept = sim.x.copy()
        with pytest.raises(SimulationError, match="tipped over") as err:
            sim.step(0.01)
        messages.append(str(err.value))
        assert sim.tipped and np.array_equal(sim.x, x_kept) and sim.t == pytest.approx(0.01)
        outputs.append(sim.outputs())
        assert np.array_equal(outputs[-1], before)   # the cached outputs of the last good step
    assert messages[0] == messages[1] and "support S2 lifted 0.6" in messages[0]


def test_tipping_latch_set_by_the_native_step_as_in_python():
    latched = []
    for sim in both_backends():
        sim.x = sim.x.copy()
        sim.x[0] = sim.x[2] = -0.05           # the left pair lifted beyond tip_lift
        sim.step(0.001)
        latched.append((sim.tipped, sim.outputs()[OI["stability.tipped"]]))
    assert latched == [(True, 1.0), (True, 1.0)]
