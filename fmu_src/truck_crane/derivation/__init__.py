"""Symbolic derivation of the equations of motion (sympy; build time only).

Never imported when a simulation runs: the results are generated into
``truck_crane/generated/`` by ``python -m truck_crane.derivation``.
"""
