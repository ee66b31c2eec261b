"""Physics at its limits: end stops of force-mode drives, two-blocking, gravity.

Both integration paths (native C step and Python) must hold the limits and agree.
"""
import numpy as np
import pytest

from truck_crane.model import ROPE_MIN
from truck_crane.parameters import ParameterError, resolve_parameters
from truck_crane.signals import OUTPUT_INDEX as OI
from truck_crane.simulator import CraneSimulator

BACKENDS = ["native", "python"]


def run(params, inputs, seconds, h=0.01, backend="native", late=None):
    sim = CraneSimulator(params, backend=backend)
    sim.initialize()
    for name, value in inputs.items():
        sim.set_input(name, value)
    rows, events = [], []
    for k in range(int(round(seconds / h))):
        if late is not None and k >= late[0]:
            sim.set_input(*late[1:])
        sim.step(h)
        rows.append(sim.outputs())
        if sim.stop_event:
            events.append(sim.stop_event)
    return sim, np.array(rows), events


@pytest.mark.parametrize("mode, name, value, coord, side", [
    ("luff.mode", "luff.cylinder_force", 0.0, 12, "lower"),          # the boom falls
    ("telescope.mode", "telescope.force", -3e4, 15, "lower"),       # pulled in
    ("telescope.mode", "telescope.force", 3e4, 15, "upper"),        # pushed out
])
def test_force_mode_drives_stop_at_their_end_stops(mode, name, value, coord, side):
    results = {}
    for backend in BACKENDS:
        sim, rows, events = run({mode: 1, "load.mass": 500.0}, {name: value}, 6.0, backend=backend)
        lo, hi = sim.model.limits[coord]
        q = rows[:, coord]
        assert q.min() >= lo and q.max() <= hi
        assert (q == (lo if side == "lower" else hi)).any()
        assert rows[:, OI["drive.at_end_stop"]].max() == 1.0
        assert events and all(side in e for e in events)
        assert np.isfinite(rows).all()
        results[backend] = rows
    scale = np.abs(results["native"]).max(axis=0) + 1e-300
    assert (np.abs(results["native"] - results["python"]) / scale).max() < 1e-8


def test_two_blocking_is_held_flagged_and_stops_the_telescope():
    results = {}
    for backend in BACKENDS:
        # winch hauls in to its end stop, then the boom is told to telescope out
        sim, rows, events = run({"load.mass": 500.0, "hoist.rope_length_start": 1.0},
                                {"hoist.speed_cmd": 0.5}, 15.0, backend=backend,
                                late=(500, "telescope.speed_cmd", 0.4))
        assert rows[:, 13].min() >= ROPE_MIN                 # the hook never enters the head
        assert np.isfinite(rows).all() and not rows[:, OI["stability.tipped"]].any()
        assert rows[-1, OI["drive.at_end_stop"]] == 1.0
        assert len(events) == 1 and "two-blocking" in events[0]
        assert rows[-1, 15] - rows[500, 15] < 0.05           # the telescope was cut off
        results[backend] = rows
    scale = np.abs(results["native"]).max(axis=0) + 1e-300
    assert (np.abs(results["native"] - results["python"]) / scale).max() < 1e-8


@pytest.mark.parametrize("g", [0.0, 0.5, -9.81])
def test_gravity_below_its_minimum_is_refused_with_its_range(g):
    with pytest.raises(ParameterError, match=r"environment.gravity .* outside the allowed range \[1, 30\]"):
        resolve_parameters({"environment.gravity": g})
    assert resolve_parameters({"environment.gravity": 1.0})["environment.gravity"] == 1.0


def test_rigid_rope_refuses_to_push_a_landed_load():
    """hoist.mode 0 paying out until the load lands: the rope's constraint reaction
    would push (old code: rope force 0 while the boom tip rose 1.475 m and the crane
    tipped backwards); the step where it would is refused, the state kept."""
    from truck_crane.simulator import SimulationError
    results = {}
    for backend in BACKENDS:
        sim = CraneSimulator({"load.mass": 3000.0, "hoist.mode": 0, "load.lift_case": 1,
                              "hoist.rope_length_start": 11.0}, backend=backend)
        sim.initialize()
        # the highest the tip can go: the static crane without the load (boom unloaded)
        free = CraneSimulator({"load.mass": 0.0, "hoist.mode": 0, "load.lift_case": 1,
                               "hoist.rope_length_start": 11.0}, backend=backend)
        free.initialize()
        tip_z_unloaded = free.outputs()[OI["boom.tip.z"]]
        sim.set_input("hoist.speed_cmd", -0.5)
        rows = []
        with pytest.raises(SimulationError, match=r"hoist.mode = 0 \(rigid rope\) refused at t = .*"
                           r"a rigid rope cannot push: the load is on the ground; use hoist.mode 2"):
            for _ in range(400):                 # the load lands after about 1.2 s
                sim.step(0.01)
                rows.append(sim.outputs())
        rows = np.array(rows)
        assert 0.5 < sim.t < 3.0
        assert (rows[:, OI["rope.force"]] > 0.0).all()          # it pulled up to the refusal
        assert rows[:, OI["boom.tip.z"]].max() < tip_z_unloaded + 0.01   # the tip was not pushed up
        assert not rows[:, OI["stability.tipped"]].any()
        assert rows[:, 36:40].min() > 0.5 * rows[0, 36:40].min()  # no support unloaded
        np.testing.assert_array_equal(sim.outputs(), rows[-1])    # state kept at the last step
        t_kept = sim.t
        with pytest.raises(SimulationError, match="cannot push"):
            sim.step(0.01)                                        # and refused again
        assert sim.t == t_kept
        results[backend] = rows
    assert results["native"].shape == results["python"].shape
    scale = np.abs(results["native"]).max(axis=0) + 1e-300
    assert (np.abs(results["native"] - results["python"]) / scale).max() < 1e-8
