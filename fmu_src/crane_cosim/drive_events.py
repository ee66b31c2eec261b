"""When each drive of a run moved: the event markers of the result plots.

A drive's window runs from the time its command leaves its value at rest to the time
it is back at it (``stop`` nan: still commanded at the end).  The windows come from
the scenario's commands when the scenario is known, each drive by its name; a CSV
without its scenario gets them from the result's own motion of the drive's
coordinate (slew q11, luff q12, the winch's unstretched rope, telescope q15, travel
q16/q17), never from another drive's (the rope's elastic stretch in a slew is no
hoist).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["DRIVES", "DriveWindow", "command_window", "drive_windows", "motion_window"]

#: drive -> (its inputs, the result columns of its coordinate)
DRIVES = {
    "slew": (("slew.speed_cmd", "slew.torque"), ("q[11]",)),
    "luff": (("luff.speed_cmd", "luff.cylinder_force", "luff.torque"), ("q[12]",)),
    "hoist": (("hoist.speed_cmd", "hoist.force"), ("hoist.rope_unstretched",)),
    "telescope": (("telescope.speed_cmd", "telescope.force"), ("q[15]",)),
    "travel": (("travel.speed_cmd_x", "travel.speed_cmd_y", "travel.force_x", "travel.force_y"),
               ("q[16]", "q[17]")),
}
#: a coordinate moves when its rate exceeds this share of its largest rate ...
MOVING_SHARE = 0.05
#: ... and this absolute rate [rad/s or m/s] (a drive at rest changes by round-off only)
MOVING_RATE = 1e-4


@dataclass(frozen=True)
class DriveWindow:
    drive: str
    start: float      # s
    stop: float       # s, nan: still moving at the end of the run
    source: str       # "command" or "motion"


def command_window(profile, t_end: float = math.inf, times=None) -> tuple[float, float] | None:
    """(start, stop) of a command: a :class:`truck_crane.api.Profile` from its knots, a
    constant never, another callable sampled at ``times``; None if it never leaves its
    value at t = 0.  ``stop`` is nan when the command does not return to that value
    by ``t_end``."""
    if hasattr(profile, "times") and hasattr(profile, "values"):
        t, v = np.asarray(profile.times, float), np.asarray(profile.values, float)
    elif callable(profile) and times is not None:
        t = np.asarray(times, float)
        v = np.array([float(profile(x)) for x in t])
    else:
        return None
    change = np.flatnonzero(np.diff(v) != 0.0)
    if len(change) == 0:
        return None
    start = float(t[change[0]])
    stop = float(t[change[-1] + 1]) if v[-1] == v[0] else math.nan
    if start >= t_end:
        return None
    return start, (stop if stop <= t_end else math.nan)


def motion_window(t: np.ndarray, x: np.ndarray) -> tuple[float, float] | None:
    """(start, stop) of the motion of coordinate ``x(t)``; None if it stays put."""
    if len(t) < 3:
        return None
    rate = np.abs(np.gradient(x, t))
    moving = rate > max(MOVING_RATE, MOVING_SHARE * rate.max())
    idx = np.flatnonzero(moving)
    if len(idx) == 0:
        return None
    start = float(t[max(idx[0] - 1, 0)])
    stop = float(t[idx[-1] + 1]) if idx[-1] < len(t) - 2 else math.nan
    return start, stop


def _rope_column(result) -> str | None:
    names = result.dtype.names
    if "hoist.rope_unstretched" in names:
        return "hoist.rope_unstretched"
    return "q[13]" if "q[13]" in names else None       # e.g. an SSP run recording q13 only


def drive_windows(result=None, commands=None) -> list[DriveWindow]:
    """The windows of the drives, in :data:`DRIVES` order.

    ``commands`` (input name -> profile or constant, a scenario's ``commands``) when
    known; otherwise the motion in ``result``.
    """
    t = result["time"] if result is not None else None
    t_end = float(t[-1]) if t is not None and len(t) else math.inf
    out = []
    for drive, (inputs, coordinates) in DRIVES.items():
        if commands is not None:
            found = [w for w in (command_window(commands[n], t_end, t) for n in inputs if n in commands) if w]
            source = "command"
        elif result is not None:
            if drive == "hoist":
                coordinates = tuple(c for c in (_rope_column(result),) if c)
            found = [w for w in (motion_window(t, result[c]) for c in coordinates if c in result.dtype.names)
                     if w]
            source = "motion"
        else:
            found = []
        if found:
            stops = [s for _, s in found]
            stop = math.nan if any(math.isnan(s) for s in stops) else max(stops)
            out.append(DriveWindow(drive, min(s for s, _ in found), stop, source))
    return out
