"""Variable table of the CraneController FMU.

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
    real_output("hoist.speed_cmd", "m/s", "Hoist speed command, positive lifts (crane input)."),
    real_output("luff.speed_cmd", "rad/s", "Luff speed command for the kinematic luff drive (mode 2)."),
    real_output("slew.speed_cmd", "rad/s", "Slew speed command (crane input)."),
    real_output("telescope.speed_cmd", "m/s", "Telescope speed command, positive extends (crane input)."),
    real_output("valve.command", "1", "Luff valve command for LuffHydraulics (mode 1), in [-1, 1]."),
    boolean_output("limiter.active", "True while the load-moment limiter blocks moment-increasing motions."),
    real_output("limiter.factor", "1", "Ramp factor applied to blocked motions (1 free, 0 fully blocked).",
                start=1.0),
    real_output("limiter.min_support_fraction", "1",
                "Smallest support force over the mean support force (0 at lift-off).", start=1.0),
    real_output("luff.angle_reference", "rad", "Current luff-angle reference from the profile."),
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
    boolean_parameter("limiter.enabled", "Enable the load-moment limiter.", _D.limiter_enabled),
    real_parameter("limiter.threshold_fraction", "1",
                   "Limiter acts when the smallest support force is below this fraction of a quarter of the total.",
                   _D.limiter_threshold_fraction, 0.0, 1.0),
    real_parameter("limiter.ramp_time", "s", "Time for blocked commands to ramp to zero (and back).",
                   _D.limiter_ramp_time, 1e-6, 100.0),
    real_parameter("limiter.dynamic_allowance", "1",
                   "Added to the threshold to trip early enough for the dynamic dip after the stop.",
                   _D.limiter_dynamic_allowance, 0.0, 1.0),
    real_parameter("limiter.release_margin", "1",
                   "Hysteresis: a tripped limiter releases only this far above its trip level.",
                   _D.limiter_release_margin, 0.0, 1.0),
    real_parameter("limiter.release_filter_time", "s",
                   "Low-pass time constant of the support fraction used to release a tripped limiter.",
                   _D.limiter_release_filter_time, 1e-3, 1000.0),
])
