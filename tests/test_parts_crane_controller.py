"""crane_parts.crane_controller: profiles, limiter logic and PI behaviour."""
import math

import numpy as np
import pytest

from crane_parts.crane_controller import (CraneController, CraneControllerParameters, Profile,
                                          support_fraction, PROFILE_NAMES)


def test_profile_interpolates_and_holds_ends():
    p = Profile([1.0, 2.0, 2.0, 4.0], [0.0, 1.0, 3.0, 5.0])
    assert [p(0.0), p(1.5), p(3.0), p(9.0)] == [0.0, 0.5, 4.0, 5.0]
    with pytest.raises(ValueError, match="non-decreasing"):
        Profile([0.0, 2.0, 1.0, 3.0], [0, 0, 0, 0])


def test_support_fraction_worked_cases():
    assert support_fraction([1.0, 1.0, 1.0, 1.0]) == 1.0
    assert support_fraction([0.0, 2.0, 1.0, 1.0]) == 0.0
    assert support_fraction([1.0, 3.0, 2.0, 2.0]) == pytest.approx(0.5)
    assert support_fraction([0.0, 0.0, 0.0, 0.0]) == 1.0  # unloaded: no alarm


def _controller(**profiles):
    prof = {n: Profile() for n in PROFILE_NAMES}
    for name, value in profiles.items():
        prof[name] = Profile([0, 1, 2, 3], [value] * 4)
    return CraneController(CraneControllerParameters(profiles=prof, limiter_ramp_time=0.2))


def test_limiter_blocks_only_moment_increasing_motions():
    weak = [1e5, 1e5, 1e5, 1e3]
    for hoist, telescope, blocked in [(0.4, 0.2, True), (-0.4, -0.2, False)]:
        c = _controller(hoist=hoist, telescope=telescope, luff=0.0)
        state = c.initial_state()
        for k in range(50):
            state, out = c.update(state, 0.01 * k, 0.01, 0.5, 0.0, weak)  # luff error < 0: lowering
        assert out.limiter_active
        if blocked:
            assert out.hoist_speed == 0.0 and out.telescope_speed == 0.0
        else:
            assert (out.hoist_speed, out.telescope_speed) == (hoist, telescope)
        assert out.valve_command == 0.0  # boom lowering blocked in both cases


def test_limiter_latches_and_releases_with_a_ramp():
    c = _controller(hoist=1.0)
    p = c.p
    trip = p.limiter_threshold_fraction + p.limiter_dynamic_allowance
    state = c.initial_state()
    state, out = c.update(state, 0.0, 0.3, 0.0, 0.0, [1e5, 1e5, 1e5, 0.0])
    assert out.hoist_speed == 0.0 and out.limiter_active
    # just above the trip level but below the release level: stays latched
    f = trip + 0.5 * p.limiter_release_margin
    weak = [1e5, 1e5, 1e5, 1e5 * f * 3 / (4 - f)]        # min / mean = f
    for k in range(100):
        state, out = c.update(state, 0.3 + 0.1 * k, 0.1, 0.0, 0.0, weak)
    assert out.limiter_active and out.hoist_speed == 0.0
    # evenly loaded again: releases once the filtered fraction recovers, then ramps up
    released = None
    for k in range(300):
        state, out = c.update(state, 10.3 + 0.1 * k, 0.1, 0.0, 0.0, [1e5] * 4)
        if released is None and not out.limiter_active:
            released = 0.1 * (k + 1)
    assert released is not None and 0.1 < released < 3 * p.limiter_release_filter_time
    assert out.hoist_speed == pytest.approx(1.0)


def test_limiter_trips_at_threshold_plus_allowance():
    c = _controller(hoist=1.0)
    trip = c.p.limiter_threshold_fraction + c.p.limiter_dynamic_allowance
    for f, active in ((trip * 1.02, False), (trip * 0.98, True)):
        state, out = c.update(c.initial_state(), 0.0, 0.01, 0.0, 0.0,
                              [1e5, 1e5, 1e5, 1e5 * f * 3 / (4 - f)])
        assert out.limiter_active is active


def test_slew_command_is_rate_limited():
    c = _controller()
    c.p.profiles["slew"] = Profile([1.0, 1.0, 5.0, 6.0], [0.0, 0.2, 0.2, 0.2])  # step at t = 1 s
    state = c.initial_state()
    state, out = c.update(state, 1.0, 0.5, 0.0, 0.0, [1e5] * 4)
    assert out.slew_speed == pytest.approx(c.p.slew_max_acceleration * 0.5)
    for k in range(40):
        state, out = c.update(state, 1.5 + 0.1 * k, 0.1, 0.0, 0.0, [1e5] * 4)
    assert out.slew_speed == pytest.approx(0.2)


def test_valve_command_saturates_and_integrator_does_not_wind_up():
    c = _controller(luff=1.0)
    state = c.initial_state()
    for k in range(100):
        state, out = c.update(state, 0.1 * k, 0.1, 0.0, 0.0, [1e5] * 4)
    assert out.valve_command == 1.0
    assert state[0] == 0.0  # saturated in the direction of the error: no integration


# ---- rated capacity limiter -------------------------------------------------------------

from crane_parts import rated_capacity  # noqa: E402

EVEN = [1e5] * 4
LENGTH, ANGLE = 13.0, 0.8          # boom 13 m at 45.8 deg


def _rope_force(p, utilization, slew=0.0):
    """The rope force [N] at which the limiter measures ``utilization``."""
    rated = rated_capacity.rated_load(p.limiter_support_mode, LENGTH, ANGLE, slew)
    return (utilization * rated + p.limiter_hook_mass) * p.limiter_gravity


def _rcl(**profiles):
    c = _controller(**profiles)
    c.p.limiter_stability_guard = False
    return c


def _steps(c, rope_force, n=50, state=None, slew=0.0, angle=ANGLE, length=LENGTH, t0=0.0, h=0.01):
    state = c.initial_state() if state is None else state
    for k in range(n):
        state, out = c.update(state, t0 + h * k, h, angle, 0.0, EVEN, slew, length, rope_force)
    return state, out


def test_utilization_is_the_rope_load_over_the_rated_load():
    c = _rcl()
    p = c.p
    # a 4 t load on 13 m at 45.8 deg over the rear: the rope carries load and hook block
    state, out = _steps(c, (4000.0 + p.limiter_hook_mass) * p.limiter_gravity)
    assert out.measured_load == pytest.approx(4000.0, rel=1e-9)
    assert out.rated_load == rated_capacity.rated_load(0, LENGTH, ANGLE, 0.0)
    assert out.utilization == pytest.approx(4000.0 / out.rated_load, rel=1e-9)
    # a slack rope or a negative force: no load, not a negative one
    assert _steps(c, 0.0)[1].utilization == 0.0 and _steps(c, -1e4)[1].measured_load == 0.0


@pytest.mark.parametrize("u, warning, cutoff", [(0.89, False, False), (0.91, True, False), (0.99, True, False),
                                                (1.01, True, True)])
def test_warning_at_90_and_cutoff_at_100_percent(u, warning, cutoff):
    c = _rcl(hoist=0.3)
    state, out = _steps(c, _rope_force(c.p, u))
    assert (out.warning, out.cutoff, out.limiter_active) == (warning, cutoff, cutoff)
    assert out.hoist_speed == (0.0 if cutoff else 0.3)


def test_cutoff_latches_until_the_utilization_falls_below_the_hysteresis():
    c = _rcl(hoist=0.3)
    state, out = _steps(c, _rope_force(c.p, 1.02))
    assert out.cutoff
    below = 1.0 - 0.5 * c.p.limiter_cutoff_hysteresis
    state, out = _steps(c, _rope_force(c.p, below), state=state)
    assert out.cutoff and out.hoist_speed == 0.0          # still latched
    state, out = _steps(c, _rope_force(c.p, 1.0 - 2 * c.p.limiter_cutoff_hysteresis), state=state)
    assert not out.cutoff and out.hoist_speed == pytest.approx(0.3)   # released, ramped back


@pytest.mark.parametrize("command, value, blocked", [
    ("hoist", 0.3, True), ("hoist", -0.3, False), ("telescope", 0.2, True), ("telescope", -0.2, False)])
def test_cutoff_blocks_only_the_moment_increasing_motions(command, value, blocked):
    c = _rcl(**{command: value})
    state, out = _steps(c, _rope_force(c.p, 1.05))
    assert out.cutoff
    speed = out.hoist_speed if command == "hoist" else out.telescope_speed
    assert speed == (0.0 if blocked else value)


def test_cutoff_blocks_luffing_down_and_lets_the_boom_luff_up():
    for reference, blocked in ((ANGLE - 0.2, True), (ANGLE + 0.2, False)):
        c = _rcl(luff=reference)
        c.p.luff_output_mode = 2
        state, out = _steps(c, _rope_force(c.p, 1.05))
        assert out.cutoff
        assert (out.luff_speed == 0.0) is blocked and (out.luff_speed > 0.0) is not blocked


def test_slew_is_blocked_only_towards_a_lower_rating():
    # on outriggers the rear (slew 0) rates least: from 45 deg, slewing towards the rear
    # lowers the rating, slewing towards the side raises it
    slew = math.radians(45.0)
    assert rated_capacity.rated_load(0, LENGTH, ANGLE, slew - 0.01) < rated_capacity.rated_load(0, LENGTH, ANGLE, slew)
    for speed, blocked in ((-0.05, True), (0.05, False)):
        c = _rcl(slew=speed)
        state, out = _steps(c, _rope_force(c.p, 1.05, slew), n=200, slew=slew)
        assert out.cutoff
        assert out.slew_speed == (0.0 if blocked else pytest.approx(speed))


def test_soft_stop_slows_the_moment_increasing_motions_above_the_warning():
    c = _rcl(hoist=0.3, telescope=-0.2)
    c.p.limiter_slowdown = 0.2
    for u, share in ((0.85, 1.0), (0.95, 0.6), (0.975, 0.4)):    # linear: 1 at 0.9 .. 0.2 at 1.0
        state, out = _steps(c, _rope_force(c.p, u))
        assert out.hoist_speed == pytest.approx(0.3 * share)
        assert out.telescope_speed == -0.2                         # telescoping in is never slowed


def test_the_stability_guard_trips_independently_of_the_rated_capacity():
    c = _controller(hoist=0.3)
    state = c.initial_state()
    for k in range(50):   # light load, one support unloaded
        state, out = c.update(state, 0.01 * k, 0.01, ANGLE, 0.0, [1e5, 1e5, 1e5, 1e3], 0.0, LENGTH, 2e4)
    assert out.utilization < 0.5 and not out.cutoff
    assert out.stability_trip and out.limiter_active and out.hoist_speed == 0.0
    c.p.limiter_stability_guard = False
    state, out = _steps(c, 2e4)
    assert not out.stability_trip and out.hoist_speed == 0.3


def test_a_disabled_limiter_warns_and_cuts_nothing_but_still_measures():
    c = _rcl(hoist=0.3)
    c.p.limiter_enabled = False
    state, out = _steps(c, _rope_force(c.p, 1.2))
    assert out.utilization == pytest.approx(1.2, rel=1e-9)
    assert not (out.warning or out.cutoff or out.limiter_active) and out.hoist_speed == 0.3


def test_parameter_checks():
    for field, value, text in (("limiter_support_mode", 2, "support mode"),
                               ("limiter_warning_level", 1.0, "warning level"),
                               ("limiter_slowdown", 0.0, "slow-down"),
                               ("limiter_cutoff_hysteresis", 1.0, "hysteresis"),
                               ("limiter_load_filter_time", 0.0, "filter time")):
        p = CraneControllerParameters(**{field: value})
        with pytest.raises(ValueError, match=text):
            CraneController(p)
