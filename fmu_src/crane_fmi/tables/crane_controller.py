"""Variable table of the CraneController FMU.

Inputs are the crane outputs the controller reads; outputs the commands, the rated
capacity limiter's utilization, warning and cut-off and the stability guard's state.
Profiles are four-point piecewise-linear tables: parameters
``<command>.profile_t1..t4`` [s] and ``<command>.profile_v1..v4`` for the
commands ``luff`` (angle reference, rad), ``slew`` (speed, rad/s),
``hoist`` (speed, m/s, positive lifts) and ``telescope`` (speed, m/s).
"""
from __future__ import annotations

from crane_parts.crane_controller import CraneControllerParameters

from ..variables import (VariableTable, boolean_output, boolean_parameter, integer_parameter,
                         real_input, real_output, real_parameter)

_D = CraneControllerParameters()

PROFILE_UNITS = {"luff": ("rad", "luff-angle reference"), "slew": ("rad/s", "slew speed"),
                 "hoist": ("m/s", "hoist speed (positive lifts)"),
                 "telescope": ("m/s", "telescope speed (positive extends)")}
PROFILE_POINTS = 4


def _profile_parameters():
    out = []
    for command, (unit, text) in PROFILE_UNITS.items():
        profile = _D.profiles[command]
        for k in range(PROFILE_POINTS):
            out.append(real_parameter(f"{command}.profile_t{k + 1}", "s",
                                      f"Time of point {k + 1} of the {text} profile.",
                                      profile.times[k], 0.0, 1e6))
        for k in range(PROFILE_POINTS):
            out.append(real_parameter(f"{command}.profile_v{k + 1}", unit,
                                      f"Value of point {k + 1} of the {text} profile.",
                                      profile.values[k], -10.0, 10.0))
    return out


TABLE = VariableTable([
    real_input("luff.angle", "rad", "Measured luff angle (crane output q[12]).", 0.0),
    real_input("slew.rate", "rad/s", "Measured slew rate (crane output qd[11]).", 0.0),
    *[real_input(f"S{i}.force", "N", f"Load on support {i} (crane output S{i}.force).", 0.0)
      for i in range(4)],
    real_input("slew.angle", "rad", "Measured slew angle, 0 over the rear (crane output q[11]).", 0.0),
    real_input("boom.length", "m", "Measured boom length (crane output q[15]).", 0.0),
    real_input("rope.force", "N", "Measured rope force on the hook, all falls (crane output rope.force).", 0.0),
    real_output("hoist.speed_cmd", "m/s", "Hoist speed command, positive lifts (crane input)."),
    real_output("luff.speed_cmd", "rad/s", "Luff speed command for the kinematic luff drive (mode 2)."),
    real_output("slew.speed_cmd", "rad/s", "Slew speed command (crane input)."),
    real_output("telescope.speed_cmd", "m/s", "Telescope speed command, positive extends (crane input)."),
    real_output("valve.command", "1", "Luff valve command for LuffHydraulics (mode 1), in [-1, 1]."),
    real_output("limiter.utilization", "1",
                "Measured load over the rated load of the chart at this configuration (1 at the rated load)."),
    real_output("limiter.load", "kg", "Measured load: filtered rope force over gravity, less the hook block."),
    real_output("limiter.rated_load", "kg",
                "Rated load of the chart at the support mode, boom length, luff angle and slew angle."),
    real_output("limiter.radius", "m", "Working radius of the chart at this boom length and luff angle."),
    real_output("limiter.factor", "1",
                "Factor applied to the moment-increasing motions (1 free, 0 fully blocked).", start=1.0),
    real_output("limiter.min_support_fraction", "1",
                "Smallest support force over the mean support force (0 at lift-off).", start=1.0),
    real_output("luff.angle_reference", "rad", "Current luff-angle reference from the profile."),
    boolean_output("limiter.warning", "True while the utilization is at or above limiter.warning_level."),
    boolean_output("limiter.cutoff", "True while the rated capacity limiter cuts off (utilization at the cut-off "
                   "level, latched until it falls below the level less limiter.cutoff_hysteresis)."),
    boolean_output("limiter.stability_trip", "True while the stability guard (support loads) has tripped."),
    boolean_output("limiter.active", "True while either guard blocks the moment-increasing motions."),
    *_profile_parameters(),
    integer_parameter("luff.output_mode", "Luff control output: 1 valve command, 2 luff speed command.",
                      _D.luff_output_mode, 1, 2),
    real_parameter("luff.kp", "1/rad", "Proportional gain of the luff-angle PI: output units per rad of error (valve: 1/rad; speed mode: rad/s per rad).",
                   _D.luff_kp, 0.0, 1e4),
    real_parameter("luff.ki", "1/(rad.s)", "Integral gain of the luff-angle PI: output units per rad.s of integrated error.", _D.luff_ki, 0.0, 1e4),
    real_parameter("luff.max_speed", "rad/s", "Saturation of the luff speed command (mode 2).",
                   _D.luff_max_speed, 1e-6, 10.0),
    real_parameter("slew.kp", "1", "Proportional correction on the slew-rate error.", _D.slew_kp, 0.0, 100.0),
    real_parameter("slew.max_acceleration", "rad/s2", "Rate limit of the slew speed command.",
                   _D.slew_max_acceleration, 1e-6, 100.0),
    boolean_parameter("limiter.enabled", "Enable the limiter: the rated capacity limiter and the stability guard.",
                      _D.limiter_enabled),
    real_parameter("limiter.ramp_time", "s", "Time for blocked commands to ramp to zero (and back).",
                   _D.limiter_ramp_time, 1e-6, 100.0),
    integer_parameter("limiter.support_mode", "Support mode of the crane, whose chart applies: 0 outriggers, "
                      "1 tyres (the crane's support.mode).", _D.limiter_support_mode, 0, 1),
    real_parameter("limiter.warning_level", "1", "Utilization of the pre-warning.", _D.limiter_warning_level,
                   0.0, 2.0),
    real_parameter("limiter.cutoff_level", "1", "Utilization at which the moment-increasing motions are cut off.",
                   _D.limiter_cutoff_level, 0.0, 2.0),
    real_parameter("limiter.cutoff_hysteresis", "1",
                   "A cut-off releases once the utilization is this far below the cut-off level.",
                   _D.limiter_cutoff_hysteresis, 0.0, 1.0),
    real_parameter("limiter.slowdown", "1", "Soft stop: share of the speed of the moment-increasing motions at "
                   "the cut-off level, falling linearly from 1 at the warning level (1: none).",
                   _D.limiter_slowdown, 1e-3, 1.0),
    real_parameter("limiter.load_filter_time", "s", "Low-pass time constant of the rope force.",
                   _D.limiter_load_filter_time, 1e-6, 100.0),
    real_parameter("limiter.hook_mass", "kg", "Hook block mass, subtracted from the measured load (the chart "
                   "rates the load without it).", _D.limiter_hook_mass, 0.0, 5000.0),
    real_parameter("limiter.gravity", "m/s2", "Gravitational acceleration for the measured load.",
                   _D.limiter_gravity, 1.0, 30.0),
    boolean_parameter("limiter.stability_guard", "Enable the stability guard, the second limiter on the "
                      "support loads.", _D.limiter_stability_guard),
    real_parameter("limiter.threshold_fraction", "1",
                   "Stability guard: trips when the smallest support force is below this fraction of a quarter "
                   "of the total (plus the dynamic allowance).",
                   _D.limiter_threshold_fraction, 0.0, 1.0),
    real_parameter("limiter.dynamic_allowance", "1",
                   "Stability guard: added to the threshold to trip early enough for the dynamic dip after the stop.",
                   _D.limiter_dynamic_allowance, 0.0, 1.0),
    real_parameter("limiter.release_margin", "1",
                   "Stability guard: releases only this far above its trip level.",
                   _D.limiter_release_margin, 0.0, 1.0),
    real_parameter("limiter.release_filter_time", "s",
                   "Stability guard: low-pass time constant of the support fraction used to release it.",
                   _D.limiter_release_filter_time, 1e-3, 1000.0),
])
