"""Pure numpy models of the project's external FMUs (no FMI imports).

* :mod:`crane_parts.luff_hydraulics` -- luffing cylinder with proportional valve,
* :mod:`crane_parts.crane_controller` -- operator profiles, luff/slew control and
  the load-moment limiter.
"""
