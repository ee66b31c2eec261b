r"""Operator command profiles, luff/slew control, the rated capacity limiter and the
stability guard.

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

Rated capacity limiter (EN 13000 sense)
    The measured load is the rope force, low-pass filtered over
    ``load_filter_time``, over gravity, less the hook block: ``W = F / g - m_hook``
    (at least 0). The rated load ``R`` is the project's rated-load chart at the
    crane's support mode, boom length, luffing angle and slew direction
    (:mod:`crane_parts.rated_capacity`). The utilization is ``u = W / R`` (1 at the
    rated load): a warning from ``u >= warning_level`` (0.9), a cut-off from
    ``u >= cutoff_level`` (1.0), which latches until ``u`` falls below
    ``cutoff_level - cutoff_hysteresis``.

Stability guard
    A second, independent guard on the support loads ``S_i``: with
    ``f = min S_i / (sum S_i / 4)`` it trips when ``f < threshold_fraction +
    dynamic_allowance`` (the allowance covers the dip while a swinging load and the
    boom settle after the stop). Once tripped it latches until ``f``, low-pass
    filtered over ``release_filter_time`` (longer than the load's swing period),
    exceeds the trip level by ``release_margin``.

Cut-off
    While either guard is active a factor ``g`` ramps from 1 to 0 over
    ``ramp_time`` (and back when neither is); the motions that increase the load
    moment are multiplied by ``g`` (and, with ``slowdown < 1``, by a soft-stop share
    falling linearly from 1 at the warning level to ``slowdown`` at the cut-off
    level): hoist up, luff down (boom lowering, either output), telescope out and a
    slew towards a lower rating (the rating :data:`SLEW_PROBE` ahead in the commanded
    direction below the rating here). Motions that reduce the moment pass unchanged.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Dict, Sequence

import numpy as np

from . import rated_capacity
from .rated_load_chart import GRAVITY, HOOK_MASS

PROFILE_NAMES = ("luff", "slew", "hoist", "telescope")
VALVE_COMMAND = 1
SPEED_COMMAND = 2
#: slew angle ahead [rad] at which the rating is compared to decide a slew's direction
SLEW_PROBE = 1e-3
#: entries of the controller state, in order
STATE = ("luff_integral", "limiter_factor", "slew_cmd", "stability_latched", "filtered_fraction",
         "filtered_rope_force", "cutoff_latched")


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
    """Parameters of :class:`CraneController` (SI units; loads in kg)."""

    profiles: Dict[str, Profile] = field(default_factory=lambda: {n: Profile() for n in PROFILE_NAMES})
    luff_output_mode: int = VALVE_COMMAND
    luff_kp: float = 2.0            # 1/rad (valve) or 1/s (speed)
    luff_ki: float = 0.5            # 1/(rad.s) or 1/s2
    luff_max_speed: float = 0.05    # rad/s, saturation of the speed command
    slew_kp: float = 0.0            # 1, proportional correction on the slew-rate error
    slew_max_acceleration: float = 0.1  # rad/s2
    limiter_enabled: bool = True    # both guards
    limiter_ramp_time: float = 0.5  # s
    # rated capacity limiter
    limiter_support_mode: int = 0   # the crane's support.mode: 0 outriggers, 1 tyres
    limiter_warning_level: float = 0.9  # 1, utilization of the pre-warning
    limiter_cutoff_level: float = 1.0   # 1, utilization of the cut-off
    limiter_cutoff_hysteresis: float = 0.05  # 1, a cut-off releases this far below its level
    limiter_slowdown: float = 1.0   # 1, speed share of moment-increasing motions at the cut-off level
    limiter_load_filter_time: float = 0.2  # s, low-pass of the rope force
    limiter_hook_mass: float = HOOK_MASS  # kg, hook block (the chart rates the load without it)
    limiter_gravity: float = GRAVITY      # m/s2
    # stability guard
    limiter_stability_guard: bool = True
    limiter_threshold_fraction: float = 0.1  # 1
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
        if self.limiter_support_mode not in rated_capacity.MODES:
            raise ValueError(f"limiter support mode must be 0 (outriggers) or 1 (tyres), "
                             f"got {self.limiter_support_mode}")
        if not (0.0 < self.limiter_warning_level < self.limiter_cutoff_level):
            raise ValueError("the warning level must be positive and below the cut-off level")
        if not (0.0 < self.limiter_slowdown <= 1.0):
            raise ValueError("the slow-down share must be in (0, 1]")
        if not (0.0 <= self.limiter_cutoff_hysteresis < self.limiter_cutoff_level):
            raise ValueError("the cut-off hysteresis must be at least 0 and below the cut-off level")
        if self.limiter_load_filter_time <= 0.0 or self.limiter_gravity <= 0.0 or self.limiter_hook_mass < 0.0:
            raise ValueError("load filter time and gravity must be positive, the hook mass not negative")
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
    utilization: float = 0.0
    warning: bool = False
    cutoff: bool = False
    stability_trip: bool = False
    rated_load: float = 0.0      # kg
    measured_load: float = 0.0   # kg
    radius: float = 0.0          # m, the chart's at this luffing angle and boom length


def support_fraction(support_forces: Sequence[float]) -> float:
    """Smallest support force over the mean one (1 even, 0 at lift-off; 1 if unloaded)."""
    s = np.asarray(support_forces, dtype=float)
    total = float(s.sum())
    if total <= 0.0:
        return 1.0
    return float(s.min()) / (total / s.size)


def _low_pass(filtered: float, value: float, step_size: float, time_constant: float) -> float:
    """One step of a first-order low-pass; NaN (not yet seeded) takes the value at the
    first real step: the zero-length update at start-up sees the inputs before the
    crane's outputs have arrived."""
    if math.isnan(filtered):
        return value if step_size > 0.0 else math.nan
    return filtered + (value - filtered) * min(step_size / time_constant, 1.0)


class CraneController:
    """Discrete-time controller; state :data:`STATE`.

    Parameters
    ----------
    parameters : CraneControllerParameters
    """

    def __init__(self, parameters: CraneControllerParameters):
        parameters.check()
        self.p = parameters

    def initial_state(self) -> np.ndarray:
        """Integrator empty, limiter open, slew command at its profile start, filters unseeded."""
        return np.array([0.0, 1.0, self.p.profiles["slew"](-math.inf), 0.0, math.nan, math.nan, 0.0])

    def stability_guard_trips(self, support_forces: Sequence[float], latched: bool = False,
                              filtered: float = math.nan) -> bool:
        """True if the guard is on and the support fraction is below the trip level
        (threshold + dynamic allowance), or, while latched, the filtered fraction is below
        the release level."""
        p = self.p
        trip = p.limiter_threshold_fraction + p.limiter_dynamic_allowance
        f = support_fraction(support_forces)
        if not (p.limiter_enabled and p.limiter_stability_guard):
            return False
        if latched and not math.isnan(filtered):
            return f < trip or filtered < trip + p.limiter_release_margin
        return f < trip

    def utilization(self, rope_force: float, boom_length: float, luff_angle: float, slew_angle: float):
        """``(utilization, measured load [kg], rated load [kg])`` from a rope force [N]."""
        p = self.p
        load = max(rope_force / p.limiter_gravity - p.limiter_hook_mass, 0.0)
        rated = rated_capacity.rated_load(p.limiter_support_mode, boom_length, luff_angle, slew_angle)
        return load / rated, load, rated        # rated >= rated_capacity.RATED_FLOOR

    def cutoff(self, utilization: float, latched: bool) -> bool:
        """True if the limiter is on and the utilization reaches the cut-off level (while
        latched: stays above the release level)."""
        p = self.p
        if not p.limiter_enabled:
            return False
        if latched:
            return utilization >= p.limiter_cutoff_level - p.limiter_cutoff_hysteresis
        return utilization >= p.limiter_cutoff_level

    def update(self, state: np.ndarray, time: float, step_size: float, luff_angle: float,
               slew_rate: float, support_forces: Sequence[float], slew_angle: float = 0.0,
               boom_length: float = 0.0, rope_force: float = 0.0):
        """Advance the controller over ``[time, time + step_size]``.

        Inputs are sampled at ``time``; the commands returned hold over the step.

        Returns
        -------
        new_state : ndarray, shape (7,)
        commands : ControllerCommands
        """
        p = self.p
        integral, factor, slew_cmd, latched, filtered, rope_filtered, cut_latched = (float(v) for v in state)
        f = support_fraction(support_forces)
        filtered = _low_pass(filtered, f, step_size, p.limiter_release_filter_time)
        stability = self.stability_guard_trips(support_forces, latched > 0.5, filtered)
        rope_filtered = _low_pass(rope_filtered, rope_force, step_size, p.limiter_load_filter_time)
        measured = rope_force if math.isnan(rope_filtered) else rope_filtered
        u, load, rated = self.utilization(measured, boom_length, luff_angle, slew_angle)
        warning = bool(p.limiter_enabled and u >= p.limiter_warning_level)
        cut = self.cutoff(u, cut_latched > 0.5)
        active = cut or stability
        rate = step_size / p.limiter_ramp_time
        factor = max(factor - rate, 0.0) if active else min(factor + rate, 1.0)
        slow = 1.0      # soft stop: from 1 at the warning level down to slowdown at the cut-off
        if p.limiter_enabled and p.limiter_slowdown < 1.0:
            above = (u - p.limiter_warning_level) / (p.limiter_cutoff_level - p.limiter_warning_level)
            slow = min(max(1.0 - (1.0 - p.limiter_slowdown) * above, p.limiter_slowdown), 1.0)
        factor_out = factor * slow      # applied to the moment-increasing motions

        hoist = p.profiles["hoist"](time)
        telescope = p.profiles["telescope"](time)
        if hoist > 0.0:
            hoist *= factor_out
        if telescope > 0.0:
            telescope *= factor_out

        reference = p.profiles["luff"](time)
        error = reference - luff_angle
        limit = 1.0 if p.luff_output_mode == VALVE_COMMAND else p.luff_max_speed
        raw = p.luff_kp * error + p.luff_ki * integral
        command = min(max(raw, -limit), limit)
        blocked = command < 0.0 and factor_out < 1.0
        if command < 0.0:
            command *= factor_out
        saturated_same_way = (raw > limit and error > 0.0) or (raw < -limit and error < 0.0)
        if not (saturated_same_way or blocked):
            integral += error * step_size

        slew_ref = p.profiles["slew"](time)
        target = slew_ref + p.slew_kp * (slew_ref - slew_rate)
        if factor_out < 1.0 and target != 0.0:
            ahead = slew_angle + math.copysign(SLEW_PROBE, target)
            if rated_capacity.rated_load(p.limiter_support_mode, boom_length, luff_angle, ahead) < rated:
                target *= factor_out            # towards a lower rating: moment-increasing
        dmax = p.slew_max_acceleration * step_size
        slew_cmd += min(max(target - slew_cmd, -dmax), dmax)

        valve = command if p.luff_output_mode == VALVE_COMMAND else 0.0
        luff_speed = command if p.luff_output_mode == SPEED_COMMAND else 0.0
        radius = rated_capacity.chart_radius(p.limiter_support_mode, boom_length, luff_angle)
        commands = ControllerCommands(hoist, luff_speed, slew_cmd, telescope, valve, active, factor_out, reference,
                                      f, u, warning, cut, stability, rated, load, radius)
        new_state = np.array([integral, factor, slew_cmd, float(stability), filtered, rope_filtered, float(cut)])
        return new_state, commands
