"""The unit of a recorded column by its name, from the FMUs' own variable tables.

An SSP run's CSV names its columns ``Component.variable`` (``Crane.q[12]``,
``Hydraulics.cylinder.force``) and carries no units; the variable after the
component's name is looked up among the TruckCrane signals and the variables of the
LuffHydraulics and CraneController FMUs.  A name found with two different units is
left without one rather than guessed.
"""
from __future__ import annotations

from functools import lru_cache

__all__ = ["unit_of"]


def _helper_tables() -> list:
    """The helper FMUs' variable tables (none when they cannot be imported: units are a label)."""
    import importlib

    tables = []
    for module in ("crane_fmi.tables.luff_hydraulics", "crane_fmi.tables.crane_controller"):
        try:
            tables.append(importlib.import_module(module).TABLE)
        except ImportError:
            pass
    return tables


@lru_cache(maxsize=1)
def _units() -> dict:
    from truck_crane.parameters import PARAMETERS
    from truck_crane.signals import INPUTS, OUTPUTS

    found: dict[str, set] = {"time": {"s"}}
    pairs = [(s.name, s.unit) for s in (*INPUTS, *OUTPUTS)] + [(n, p.unit) for n, p in PARAMETERS.items()]
    pairs += [(v.name, v.unit) for table in _helper_tables() for v in table]
    for name, unit in pairs:
        if unit:
            found.setdefault(name, set()).add(unit)
    return {name: units.pop() for name, units in found.items() if len(units) == 1}


def unit_of(column: str) -> str:
    """Unit of ``column`` (``"1"`` for ratios and flags), or "" when not known."""
    units = _units()
    if column in units:
        return units[column]
    _, _, variable = column.partition(".")
    return units.get(variable, "")
