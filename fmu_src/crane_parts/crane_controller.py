r"""Operator command profiles, luff/slew control and the load-moment limiter.

Profiles
    Each command follows a piecewise-linear table of four points
    ``(t1, v1) .. (t4, v4)`` (times non-decreasing), held at ``v1`` before
    ``t1`` and at ``v4`` after ``t4``: the luff-angle reference [rad], the slew
    speed [rad/s], the hoist speed [m/s] (positive lifts) and the telescope
    speed [m/s] (positive extends).

Luff control
    PI on the luff-angle error ``e = ref - luff.angle``:
    ``y = Kp e + Ki \int e dt``, saturated to [-1, 1] (valve command for the
    hydraulics FMU, ``output_mode = 1``) or to ``+-max_speed`` (luff speed
    command for the crane's kinematic drive, ``output_mode = 2``).  Anti-windup:
    the integrator stops while the output saturates in the direction of the
    error or while the limiter blocks the motion.

Slew control
    ``slew.speed_cmd = ref + Kp_slew (ref - slew.rate)``, its rate of change
    limited to ``slew.max_acceleration``.

Load-moment limiter
    With support forces ``S_i`` and ``f = min S_i / (sum S_i / 4)``, the limiter
    trips when ``f < threshold_fraction + dynamic_allowance``: the allowance covers
    the dip of the support load while a swinging load and the boom settle after the
    stop, so that ``f`` itself stays above ``threshold_fraction``.  Once tripped it
    latches until ``f``, low-pass filtered over ``release_filter_time`` (longer than the
    load's swing period, so the swing does not count), exceeds the trip level by
    ``release_margin`` (a moment-reducing motion does that); a stopped motion thus
    does not restart and pump the sway.
    While active, a factor ``g`` ramps from 1 to 0 over ``ramp_time`` (and back when
    inactive);
    the motions that increase the overturning moment -- hoist up, luff down
    (boom lowering, either output) and telescope out -- are multiplied by ``g``.
    Motions that reduce the moment pass unchanged.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Dict, Sequence

import numpy as np

PROFILE_NAMES = ("luff", "slew", "hoist", "telescope")
VALVE_COMMAND = 1
SPEED_COMMAND = 2


@dataclass
class Profile:
    """Piecewise-linear command table ``times`` -> ``values`` (four points)."""

    times: Sequence[float] = (0.0, 1.0, 2.0, 3.0)
    values: Sequence[float] = (0.0, 0.0, 0.0, 0.0)

    def __post_init__(self):
        self.times = np.asarray(self.times, dtype=float)
        self.values = np.asarray(self.values, dtype=float)
        if self.times.shape != self.values.shape or self.times.ndim != 1:
            raise ValueError("profile times and values must be 1-D and of equal length")
        if np.any(np.diff(self.times) < 0.0):
            raise ValueError(f"profile times must be non-decreasing, got {self.times.tolist()}")

    def __call__(self, t: float) -> float:
        return float(np.interp(t, self.times, self.values))


@dataclass
class CraneControllerParameters:
    """Parameters of :class:`CraneController` (SI units)."""

    profiles: Dict[str, Profile] = field(default_factory=lambda: {n: Profile() for n in PROFILE_NAMES})
    luff_output_mode: int = VALVE_COMMAND
    luff_kp: float = 2.0            # 1/rad (valve) or 1/s (speed)
    luff_ki: float = 0.5            # 1/(rad.s) or 1/s2
    luff_max_speed: float = 0.05    # rad/s, saturation of the speed command
    slew_kp: float = 0.0            # 1, proportional correction on the slew-rate error
    slew_max_acceleration: float = 0.1  # rad/s2
    limiter_enabled: bool = True
    limiter_threshold_fraction: float = 0.1  # 1
    limiter_ramp_time: float = 0.5  # s
    limiter_dynamic_allowance: float = 0.15  # 1, added to the threshold to trip early
    limiter_release_margin: float = 0.1  # 1, hysteresis above the trip level
    limiter_release_filter_time: float = 5.0  # s, low-pass of f for the release decision

    def check(self) -> None:
        """Raise ``ValueError`` for inconsistent values."""
        if self.luff_output_mode not in (VALVE_COMMAND, SPEED_COMMAND):
            raise ValueError(f"luff output mode must be 1 (valve) or 2 (speed), got {self.luff_output_mode}")
        if self.limiter_release_filter_time <= 0.0:
            raise ValueError("the limiter release filter time must be positive")
        if self.limiter_dynamic_allowance < 0.0 or self.limiter_release_margin < 0.0:
            raise ValueError("limiter allowance and release margin must not be negative")
        if self.limiter_ramp_time <= 0.0 or self.luff_max_speed <= 0.0 or self.slew_max_acceleration <= 0.0:
            raise ValueError("ramp time, max speed and max acceleration must be positive")
        if set(self.profiles) != set(PROFILE_NAMES):
            raise ValueError(f"profiles must be {PROFILE_NAMES}")


@dataclass
class ControllerCommands:
    """Outputs of one controller update."""

    hoist_speed: float
    luff_speed: float
    slew_speed: float
    telescope_speed: float
    valve_command: float
    limiter_active: bool
    limiter_factor: float
    luff_reference: float
    min_support_fraction: float


def support_fraction(support_forces: Sequence[float]) -> float:
    """Smallest support force over the mean one (1 even, 0 at lift-off; 1 if unloaded)."""
    s = np.asarray(support_forces, dtype=float)
    total = float(s.sum())
    if total <= 0.0:
        return 1.0
    return float(s.min()) / (total / s.size)


class CraneController:
    """Discrete-time controller;
    state ``[luff_integral, limiter_factor, slew_cmd, latched, filtered_fraction]``.

    Parameters
    ----------
    parameters : CraneControllerParameters
    """

    def __init__(self, parameters: CraneControllerParameters):
        parameters.check()
        self.p = parameters

    def initial_state(self) -> np.ndarray:
        """Integrator empty, limiter open, slew command at its profile start."""
        return np.array([0.0, 1.0, self.p.profiles["slew"](-math.inf), 0.0, math.nan])

    def limiter_is_active(self, support_forces: Sequence[float], latched: bool = False,
                          filtered: float = math.nan) -> bool:
        """True if the limiter is enabled and the support fraction is below the trip level
        (threshold + dynamic allowance), or, while latched, the filtered fraction is below
        the release level."""
        p = self.p
        trip = p.limiter_threshold_fraction + p.limiter_dynamic_allowance
        f = support_fraction(support_forces)
        if not p.limiter_enabled:
            return False
        if latched and not math.isnan(filtered):
            return f < trip or filtered < trip + p.limiter_release_margin
        return f < trip

    def update(self, state: np.ndarray, time: float, step_size: float, luff_angle: float,
               slew_rate: float, support_forces: Sequence[float]):
        """Advance the controller over ``[time, time + step_size]``.

        Inputs are sampled at ``time``; the commands returned hold over the step.

        Returns
        -------
        new_state : ndarray, shape (5,)
        commands : ControllerCommands
        """
        p = self.p
        integral, factor, slew_cmd, latched, filtered = (float(v) for v in state)
        f = support_fraction(support_forces)
        if math.isnan(filtered):
            # seeded by the first real step: the zero-length update at start-up sees the
            # inputs before the crane's outputs have arrived
            filtered = f if step_size > 0.0 else math.nan
        else:
            filtered += (f - filtered) * min(step_size / p.limiter_release_filter_time, 1.0)
        active = self.limiter_is_active(support_forces, latched > 0.5, filtered)
        rate = step_size / p.limiter_ramp_time
        factor = max(factor - rate, 0.0) if active else min(factor + rate, 1.0)

        hoist = p.profiles["hoist"](time)
        telescope = p.profiles["telescope"](time)
        if hoist > 0.0:
            hoist *= factor
        if telescope > 0.0:
            telescope *= factor

        reference = p.profiles["luff"](time)
        error = reference - luff_angle
        limit = 1.0 if p.luff_output_mode == VALVE_COMMAND else p.luff_max_speed
        raw = p.luff_kp * error + p.luff_ki * integral
        command = min(max(raw, -limit), limit)
        blocked = command < 0.0 and factor < 1.0
        if command < 0.0:
            command *= factor
        saturated_same_way = (raw > limit and error > 0.0) or (raw < -limit and error < 0.0)
        if not (saturated_same_way or blocked):
            integral += error * step_size

        slew_ref = p.profiles["slew"](time)
        target = slew_ref + p.slew_kp * (slew_ref - slew_rate)
        dmax = p.slew_max_acceleration * step_size
        slew_cmd += min(max(target - slew_cmd, -dmax), dmax)

        valve = command if p.luff_output_mode == VALVE_COMMAND else 0.0
        luff_speed = command if p.luff_output_mode == SPEED_COMMAND else 0.0
        commands = ControllerCommands(hoist, luff_speed, slew_cmd, telescope, valve, active,
                                      factor, reference, support_fraction(support_forces))
        return np.array([integral, factor, slew_cmd, float(active), filtered]), commands
