"""CraneController FMU: validation, rated capacity limiter, stability guard, luff PI on a
first-order plant."""
import math

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu




@pytest.fixture(scope="module")
def fmu(project_build):
    return str(project_build / "CraneController.fmu")      # the session's build (tests/project_build.py)


def test_validates_with_no_problems(fmu):
    assert validate_fmu(fmu) == []


HOIST_UP = {f"hoist.profile_v{k}": 0.5 for k in range(1, 5)}


@pytest.mark.parametrize("weak_support, blocked", [(0.5e4, True), (2.0e4, False)])
def test_limiter_zeros_hoist_up_only_below_threshold(fmu, weak_support, blocked):
    # total 3*1e5 + weak; threshold 0.1 * total/4 ~ 7.6e3 N
    start = dict(HOIST_UP, **{"S0.force": 1e5, "S1.force": 1e5, "S2.force": 1e5,
                              "S3.force": weak_support, "limiter.threshold_fraction": 0.1,
                              "limiter.ramp_time": 0.5})
    r = simulate_fmu(fmu, stop_time=2.0, output_interval=0.01, start_values=start,
                     output=["hoist.speed_cmd", "limiter.active", "limiter.factor"])
    after_ramp = r["time"] > 0.6
    if blocked:
        assert r["limiter.active"].all()
        assert np.all(r["hoist.speed_cmd"][after_ramp] == 0.0)
        assert r["hoist.speed_cmd"][0] > 0.0  # ramps, does not jump
    else:
        assert not r["limiter.active"].any()
        assert np.all(r["hoist.speed_cmd"] == 0.5)


def test_disabled_limiter_never_blocks(fmu):
    start = dict(HOIST_UP, **{"S0.force": 1e5, "S1.force": 1e5, "S2.force": 1e5, "S3.force": 0.0,
                              "limiter.enabled": False})
    r = simulate_fmu(fmu, stop_time=1.0, output_interval=0.01, start_values=start,
                     output=["hoist.speed_cmd", "limiter.active"])
    assert not r["limiter.active"].any() and np.all(r["hoist.speed_cmd"] == 0.5)


@pytest.mark.parametrize("utilization, cut", [(0.95, False), (1.05, True)])
def test_rated_capacity_limiter_from_the_rope_force(fmu, utilization, cut):
    from crane_parts import rated_capacity
    from crane_parts.rated_load_chart import GRAVITY, HOOK_MASS
    # tyres, boom 11 m at 0.9 rad, slewed 1 rad from the rear
    rated = rated_capacity.rated_load(1, 11.0, 0.9, 1.0)
    start = dict(HOIST_UP, **{f"S{i}.force": 1e5 for i in range(4)}, **{
        "limiter.support_mode": 1, "boom.length": 11.0, "luff.angle": 0.9, "luff.profile_v1": 0.9,
        "luff.profile_v2": 0.9, "luff.profile_v3": 0.9, "luff.profile_v4": 0.9, "slew.angle": 1.0,
        "rope.force": (utilization * rated + HOOK_MASS) * GRAVITY})
    r = simulate_fmu(fmu, stop_time=1.0, output_interval=0.01, start_values=start,
                     output=["hoist.speed_cmd", "limiter.utilization", "limiter.rated_load", "limiter.load",
                             "limiter.warning", "limiter.cutoff", "limiter.active", "limiter.stability_trip"])
    assert r["limiter.rated_load"][-1] == pytest.approx(rated, rel=1e-12)
    assert r["limiter.load"][-1] == pytest.approx(utilization * rated, rel=1e-9)
    assert r["limiter.utilization"][-1] == pytest.approx(utilization, rel=1e-9)
    assert r["limiter.warning"][-1] and not r["limiter.stability_trip"].any()
    assert bool(r["limiter.cutoff"][-1]) is cut and bool(r["limiter.active"][-1]) is cut
    assert r["hoist.speed_cmd"][-1] == (0.0 if cut else 0.5)


@pytest.mark.parametrize("mode", [1, 2])
def test_luff_pi_converges_on_a_first_order_plant(fmu, mode):
    """Plant tau dtheta/dt = K y - (theta - theta0), y the controller output."""
    md = read_model_description(fmu)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    s = FMU2Slave(guid=md.guid, unzipDirectory=extract(fmu),
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="ctrl")
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    reference = {"luff.profile_t1": 1.0, "luff.profile_t2": 1.0, "luff.profile_t3": 2.0,
                 "luff.profile_t4": 3.0, "luff.profile_v1": 0.3, "luff.profile_v2": 0.5,
                 "luff.profile_v3": 0.5, "luff.profile_v4": 0.5}
    s.setReal([vr[n] for n in reference], list(reference.values()))
    s.setInteger([vr["luff.output_mode"]], [mode])
    s.setReal([vr["luff.kp"], vr["luff.ki"]], [2.0, 4.0])
    s.exitInitializationMode()
    output = vr["valve.command"] if mode == 1 else vr["luff.speed_cmd"]
    tau, gain, theta0 = 0.5, 1.0 if mode == 1 else 10.0, 0.2
    theta, h = 0.3, 0.01
    decay = math.exp(-h / tau)
    for k in range(3000):
        s.setReal([vr["luff.angle"]], [theta])
        s.doStep(k * h, h)
        y = s.getReal([output])[0]
        target = theta0 + gain * y
        theta = target + (theta - target) * decay
    assert theta == pytest.approx(0.5, abs=1e-4)
    assert s.getReal([output])[0] == pytest.approx((0.5 - theta0) / gain, abs=1e-3)
    s.terminate()
    s.freeInstance()
