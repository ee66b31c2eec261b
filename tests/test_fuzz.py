"""Property-based: random parameter sets and command sequences within range never crash,
never produce NaN, and keep the energy balance closed."""
import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from truck_crane.parameters import ParameterError
from truck_crane.signals import INPUT_INDEX, OUTPUT_INDEX as OI
from truck_crane.simulator import CraneSimulator, SimulationError
from truck_crane.statics import EquilibriumError

COMMANDS = {"slew.speed_cmd": 0.2, "luff.speed_cmd": 0.05, "hoist.speed_cmd": 0.4,
            "telescope.speed_cmd": 0.4, "travel.speed_cmd_x": 1.0, "travel.speed_cmd_y": 0.5,
            "wind.speed": 20.0}

parameter_sets = st.fixed_dictionaries({
    "load.mass": st.floats(0.0, 6000.0),
    "luff.angle_start": st.floats(0.3, 1.25),
    "boom.length_start": st.floats(8.0, 18.0),
    "slew.angle_start": st.floats(-3.2, 3.2),
    "hoist.rope_length_start": st.floats(1.0, 6.0),
    "support.mode": st.integers(0, 1),
    "load.lift_case": st.integers(1, 3),
    "ground.stiffness": st.floats(5e6, 3e7),
    "hoist.mode": st.sampled_from([1, 2]),
})
segments = st.lists(st.fixed_dictionaries({k: st.floats(-v, v) for k, v in COMMANDS.items()}),
                    min_size=1, max_size=4)


@settings(max_examples=500, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(params=parameter_sets, commands=segments)
def test_random_use_never_crashes_or_breaks_the_energy_balance(params, commands):
    if params["hoist.mode"] == 1:
        params["load.lift_case"] = 1           # force mode: the hoist.force input holds the load
    try:
        sim = CraneSimulator(params)
        sim.initialize()
    except (ParameterError, EquilibriumError) as exc:
        assert str(exc)                          # a declared, explained refusal
        return
    o = sim.outputs()
    e0 = o[OI["energy.kinetic"]] + o[OI["energy.potential"]]
    try:
        for seg in commands:
            for name, value in seg.items():
                sim.set_input(name, value)
            for _ in range(5):                  # 0.1 s per segment
                sim.step(0.02)
    except SimulationError as exc:
        assert "tipped" in str(exc)             # the only way out: tipping, reported
    o = sim.outputs()
    assert np.all(np.isfinite(o))
    bal = o[OI["energy.kinetic"]] + o[OI["energy.potential"]] + o[OI["energy.dissipated"]] \
        - o[OI["energy.input"]] - e0
    # contact and slack-rope transitions limit RK4's accuracy: judged, as the energy
    # test is, relative to T + V (gravity from z = 0)
    assert abs(bal) < 1e-6 * abs(e0), (bal, e0)
