"""Structural damping per mode (truck_crane.modal_damping): the damping ratios measured
on the damped linearization of the model (eigenvalues of its first-order system, which
know nothing of how C was built) are the ones the element ratios state."""
import numpy as np
import pytest

from truck_crane.linearize import damped_modes
from truck_crane.modal_damping import modal_damping_matrix
from truck_crane.simulator import CraneSimulator

VISCOUS_OFF = {"ground.damping": 0.0, "outrigger.damping": 0.0, "tyre.damping": 0.0,
               "luff.cylinder_damping": 0.0, "hoist.damping_ratio": 0.0, "load.ground_damping": 0.0,
               "slew.viscous": 0.0}


def initialized(params):
    sim = CraneSimulator(params)
    sim.initialize()
    return sim


@pytest.mark.parametrize("support", [0, 1])
def test_measured_ratios_are_the_stated_per_mode_ratios(support):
    ratios = {"chassis.damping_ratio": 0.03, "bearing.damping_ratio": 0.05, "boom.damping_ratio": 0.02}
    sim = initialized(dict(VISCOUS_OFF, **ratios, **{"support.mode": support}))
    stated = [(w / (2 * np.pi), z) for w, z in modal_damping_matrix(sim.model, sim.x)[1] if w > 1.0]
    measured = [(f, z) for f, z, _, _ in damped_modes(sim.model, sim.x) if f > 1.0 / (2 * np.pi)]
    assert len(measured) == len(stated) >= 9
    for (f_m, z_m), (f_s, z_s) in zip(measured, sorted(stated)):
        assert f_m == pytest.approx(f_s, rel=1e-4)
        assert z_m == pytest.approx(z_s, abs=2e-4)
        # a share of each element's ratio: never more than the largest
        assert z_m <= max(ratios.values()) + 2e-4
    # the slewing-bearing mode holds a large share of its strain energy in the bearing
    # (about 0.9 on outriggers, 0.5 on the soft tyres)
    bearing = [z for f, z, c, _ in damped_modes(sim.model, sim.x) if c == 14][0]
    assert 0.4 * ratios["bearing.damping_ratio"] < bearing <= ratios["bearing.damping_ratio"]


def test_structural_damping_dissipates_what_the_energy_balance_counts():
    """Free vibration from a disturbed static state, only the per-mode damping acting:
    T + V falls by exactly energy.dissipated (Python evaluation and native stepper)."""
    from truck_crane.signals import OUTPUT_INDEX as OI
    for backend in ("python", "native"):
        sim = CraneSimulator(dict(VISCOUS_OFF), backend=backend)
        sim.initialize()
        o = sim.outputs()
        e0 = o[OI["energy.kinetic"]] + o[OI["energy.potential"]]
        sim.x[18 + 8] = 0.02            # boom luffing-plane rate
        sim.x[18 + 14] = 0.01           # bearing tilt rate
        sim._out = None
        o = sim.outputs()
        e1 = o[OI["energy.kinetic"]] + o[OI["energy.potential"]]
        for _ in range(100):
            sim.step(0.01)
        o = sim.outputs()
        lost = e1 - (o[OI["energy.kinetic"]] + o[OI["energy.potential"]])
        assert o[OI["energy.dissipated"]] > 0.05 * (e1 - e0)   # 2-3 % damped modes, 1 s
        assert lost == pytest.approx(o[OI["energy.dissipated"]], rel=1e-4), backend


def _classified(model, x):
    """(ratio, kind) of the damped modes below 100 Hz: the first mode dominated by the
    bearing tilt is the bearing mode, load sway is not judged."""
    out, bearing_seen = [], False
    for f, z, c, _ in damped_modes(model, x):
        if f >= 100.0 or c in (9, 10):
            continue
        kind = "bearing" if c == 14 and not bearing_seen else "structural"
        bearing_seen |= kind == "bearing"
        out.append((z, kind))
    return out


def _in_range(rows):
    return all((0.02 <= z <= 0.05) if k == "bearing" else (0.01 <= z <= 0.10) for z, k in rows)


@pytest.mark.parametrize("degrees", [90, 180])
def test_damping_is_rebuilt_after_a_large_slew(degrees):
    """A 3 t load slewed by 90 / 180 deg at 2 rpm: the start configuration's damping
    matrix would leave modes outside 1-10 % (bearing mode 2-5 %) there; the matrix the
    simulator rebuilt on the way keeps every mode inside (Python and native alike, the
    Python path checked on the 90 deg slew)."""
    from truck_crane.api import Profile, Scenario, run_scenario
    w = 2 * 2 * np.pi / 60
    t_run = np.radians(degrees) / w
    scenario = Scenario("slew", {"load.mass": 3000.0},
                        {"slew.speed_cmd": Profile.pulse(0.5, 0.5 + t_run, w, ramp=0.05)},
                        duration=t_run + 3.0)
    from truck_crane.signals import OUTPUT_INDEX as OI
    names = ("energy.kinetic", "energy.potential", "energy.dissipated", "energy.input")

    def balance(sim):
        o = sim.outputs()
        return np.array([o[OI[n]] for n in names]) @ np.array([1.0, 1.0, 1.0, -1.0]), o[OI["energy.input"]]

    sims = {}
    for backend in ("python", "native") if degrees == 90 else ("native",):
        sim = CraneSimulator({"load.mass": 3000.0}, backend=backend)
        sim.initialize()
        c_start = sim.model.C_modal.copy()
        e0, _ = balance(sim)
        builds = 0
        for k in range(int(round(scenario.duration / 0.01))):
            sim.set_input("slew.speed_cmd", scenario.commands["slew.speed_cmd"](k * 0.01))
            ref = sim._damping_ref
            sim.step(0.01)
            builds += sim._damping_ref is not ref
        e1, work = balance(sim)
        assert builds == degrees // 30 - 1              # just past 30, 60 (.., 150) deg
        assert abs(e1 - e0) < 1e-6 * work, backend     # the energy balance closes across them
        sims[backend] = sim
    sim = sims["native"]
    assert np.degrees(sim.x[11]) == pytest.approx(degrees, abs=0.5)
    if "python" in sims:
        np.testing.assert_allclose(sims["python"].model.C_modal, sim.model.C_modal, rtol=0,
                                   atol=1e-6 * abs(sim.model.C_modal).max())
    x = sim.x.copy()
    x[18:36] = 0.0
    assert _in_range(_classified(sim.model, x))
    sim.model.C_modal[...] = c_start
    assert not _in_range(_classified(sim.model, x))


def test_restored_state_rebuilds_the_damping_it_was_saved_with():
    """A state saved after the matrix was rebuilt, restored into a fresh simulator, runs
    on bit for bit as the original does."""
    a = CraneSimulator({"load.mass": 3000.0})
    a.initialize()
    a.set_input("slew.speed_cmd", 0.2)
    for _ in range(400):                  # 0.6 rad: rebuilt once on the way
        a.step(0.01)
    assert a._damping_ref[11] > np.radians(30)
    b = CraneSimulator({"load.mass": 3000.0})
    b.initialize()
    b.deserialize(a.serialize())
    np.testing.assert_array_equal(a.model.C_modal, b.model.C_modal)
    for _ in range(50):
        a.step(0.01)
        b.step(0.01)
    np.testing.assert_array_equal(a.x, b.x)
