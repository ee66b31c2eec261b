"""Physics at its limits: end stops of force-mode drives, two-blocking, gravity, the
rigid rope going slack.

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


def assert_kernels_agree(results, rows=slice(None)):
    """The C and Python kernels' outputs within 1e-6 of each output's range. The runs
    rebuild the modal damping matrix as the boom moves (every 5 deg of luff, 1 m of
    length), from finite-difference stiffnesses in which the kernels differ at 1e-12;
    the end stops amplify that to 2e-8..9e-8 (5e-10 without the rebuilds)."""
    scale = np.abs(results["native"]).max(axis=0) + 1e-300
    assert (np.abs(results["native"][rows] - results["python"][rows]) / scale).max() < 1e-6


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
    # the pulled-in telescope rebounds 19 times in 6 s and each hit amplifies the kernels'
    # difference (measured 2e-8 at 4 s, 3.5e-6 at 6 s): the later rebounds are checked
    # for the limits above, not for agreement
    assert_kernels_agree(results, rows=slice(0, 400))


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
    assert_kernels_agree(results)


@pytest.mark.parametrize("g", [0.0, 0.5, -9.81])
def test_gravity_below_its_minimum_is_refused_with_its_range(g):
    with pytest.raises(ParameterError, match=r"environment.gravity .* outside the allowed range \[1, 30\]"):
        resolve_parameters({"environment.gravity": g})
    assert resolve_parameters({"environment.gravity": 1.0})["environment.gravity"] == 1.0


RIGID = {"load.mass": 3000.0, "hoist.mode": 0, "load.lift_case": 1, "hoist.rope_length_start": 11.0}


def energy_residual(rows):
    """T + V + dissipated - input, from its value at the start (0 for exact bookkeeping)."""
    e = rows[:, OI["energy.kinetic"]] + rows[:, OI["energy.potential"]]
    return e + rows[:, OI["energy.dissipated"]] - rows[:, OI["energy.input"]]


def static_outputs(params, backend="native"):
    sim = CraneSimulator(params, backend=backend)
    sim.initialize()
    return sim.outputs()


def test_a_rigid_rope_goes_slack_on_a_landed_load_and_lifts_it_again():
    """hoist.mode 0 paying out 0.5 m/s for 2.25 s (the load lands after about 1.2 s), then
    hauling in: the rope goes slack instead of pushing (old code: rope force 0 while the
    boom tip was pushed up 1.475 m and the crane tipped backwards; then a refusal), and
    re-tightens with a plastic impact when the distance reaches the rope length."""
    hanging = static_outputs(RIGID)
    unloaded = static_outputs(dict(RIGID, **{"load.mass": 0.0}))
    rise = unloaded[OI["boom.tip.z"]] - hanging[OI["boom.tip.z"]]
    results = {}
    for backend in BACKENDS:
        _, rows, _ = run(RIGID, {"hoist.speed_cmd": -0.5}, 4.5, backend=backend,
                         late=(225, "hoist.speed_cmd", 0.5))
        rope, slack = rows[:, OI["rope.force"]], rows[:, OI["rope.slack"]] == 1.0
        ground = rows[:, OI["load.on_ground"]] == 1.0
        assert (rope >= 0.0).all() and (rope[slack] == 0.0).all()
        assert slack.sum() > 50 and ground[slack].all()          # slack only with the load down
        # the tip-load distance never exceeds the rope length the winch paid out
        assert (rows[:, 13] <= rows[:, OI["hoist.rope_unstretched"]] + 1e-12).all()
        # no push: the tip rises at most twice its static rise from releasing the load
        assert rows[:, OI["boom.tip.z"]].max() < hanging[OI["boom.tip.z"]] + 2.0 * rise
        assert not rows[:, OI["stability.tipped"]].any() and rows[:, 36:40].min() > 0.0
        # re-tightened and lifted again: the impact is booked as dissipated energy
        first_slack, last_slack = np.flatnonzero(slack)[[0, -1]]
        assert 1.0 < first_slack * 0.01 < 2.0 and 3.0 < last_slack * 0.01 < 4.0
        e_d = rows[:, OI["energy.dissipated"]]
        assert e_d[last_slack + 1] - e_d[last_slack] > 20 * np.median(np.diff(e_d[:100]))
        assert not ground[-1] and rope[-20:].max() > hanging[OI["rope.force"]]
        res = energy_residual(rows) - energy_residual(hanging[None, :])[0]
        assert np.abs(res).max() < 2e-3 * e_d[-1]                # measured 1.06 J of 849 J
        results[backend] = rows
    assert_kernels_agree(results)


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_rigid_rope_paid_out_faster_than_free_fall_lets_the_load_fall_freely(backend):
    """The winch at 100 m/s2 to 2 m/s: the rope goes slack, the load falls at g (the
    rope must not push it down), is caught with plastic impacts, and the energy
    balance closes, converging with the sub-step."""
    params = dict(RIGID, **{"hoist.rope_length_start": 4.0, "hoist.max_accel": 100.0})
    g = 9.81
    residuals = []
    for max_step in (0.005, 0.001) if backend == "native" else (0.005,):
        _, rows, _ = run(dict(params, **{"solver.max_step": max_step}), {"hoist.speed_cmd": -2.0}, 1.5,
                         backend=backend, late=(60, "hoist.speed_cmd", 0.0))
        rope, slack = rows[:, OI["rope.force"]], rows[:, OI["rope.slack"]] == 1.0
        assert (rope >= 0.0).all() and slack[:2].all() and not rows[:, OI["load.on_ground"]].any()
        z = rows[:, OI["load.z"]]
        acc = (z[2:] - 2 * z[1:-1] + z[:-2]) / 0.01**2
        in_flight = slack[1:-1] & slack[:-2] & slack[2:]
        assert in_flight.sum() >= 5
        np.testing.assert_allclose(acc[in_flight], -g, rtol=1e-4)    # free fall
        e_d = rows[:, OI["energy.dissipated"]]
        assert e_d[-1] > 0.5 * 3000.0 * 1.0**2                     # caught: impacts of ~1-2 m/s
        start = static_outputs(params, backend)
        res = energy_residual(rows) - energy_residual(start[None, :])[0]
        residuals.append(np.abs(res).max() / e_d[-1])
    assert residuals[0] < 1e-2                                        # measured 5.4e-3 (30.6 J of 5664 J)
    if len(residuals) > 1:
        assert residuals[1] < residuals[0] / 20                       # measured 1.05e-5 at 1 ms


def test_a_rigid_rope_goes_slack_when_the_boom_tip_drops_faster_than_g():
    """Kinematic luff down at 0.5 rad/s reached at 100 rad/s2: the tip drops faster than
    the load can fall. The rope goes slack (old code: its reaction pushed the load down
    with the tip), the load falls at g, is caught again, and both paths agree."""
    params = dict(RIGID, **{"hoist.rope_length_start": 4.0, "luff.max_accel": 100.0})
    results = {}
    for backend in BACKENDS:
        _, rows, _ = run(params, {"luff.speed_cmd": -0.5}, 1.0, backend=backend, late=(20, "luff.speed_cmd", 0.0))
        rope, slack = rows[:, OI["rope.force"]], rows[:, OI["rope.slack"]] == 1.0
        assert (rope >= 0.0).all() and (rope[slack] == 0.0).all()
        first = np.flatnonzero(slack)[0]
        last = first + np.flatnonzero(~slack[first:])[0] - 1              # the first flight
        assert first * 0.01 < 0.15 and last - first >= 20 and rope[last + 1] > 0.0   # caught
        z = rows[first:last + 1, OI["load.z"]]
        acc = (z[2:] - 2 * z[1:-1] + z[:-2]) / 0.01**2
        np.testing.assert_allclose(acc, -9.81, rtol=1e-4)                  # free fall
        res = energy_residual(rows) - energy_residual(static_outputs(params, backend)[None, :])[0]
        assert np.abs(res).max() < 1e-3 * rows[-1, OI["energy.dissipated"]]   # measured 2.1 J of 50.4 kJ
        results[backend] = rows
    scale = np.abs(results["native"]).max(axis=0) + 1e-300
    assert (np.abs(results["native"] - results["python"]) / scale).max() < 1e-8    # measured 7.9e-11
