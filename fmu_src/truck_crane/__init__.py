"""Dynamics of a truck crane: the 18-generalized-coordinate model of Mijailovic.

The physics package of truck-crane-fmu (numpy and scipy only; no FMI). Entry points:
:class:`truck_crane.simulator.CraneSimulator` (stepping),
:func:`truck_crane.api.run_scenario` (time series), :mod:`truck_crane.scenarios`.
"""
__version__ = "0.1.0"
