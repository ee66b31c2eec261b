"""crane_parts.crane_controller: profiles, limiter logic and PI behaviour."""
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
