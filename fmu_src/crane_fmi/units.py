"""SI units known to the FMUs of this project.

Each unit maps to the FMI 2.0 ``BaseUnit`` exponents of the seven SI base units
(plus ``rad``) and to the name of the ``SimpleType`` that carries it in the
model description (``TypeDefinitions``).  A ``Variable`` may only use a unit
listed here, so the model description always declares every unit it uses.
"""
from __future__ import annotations

from typing import Dict, NamedTuple


class UnitDefinition(NamedTuple):      # not a dataclass: quicker to import in an FMU
    """One SI unit as FMI 2.0 declares it (immutable).

    Parameters
    ----------
    name : str
        Unit symbol as used in ``unit=""`` attributes, e.g. ``"N.m"``.
    quantity : str
        Physical quantity, also the name of the ``SimpleType``, e.g. ``"Torque"``.
    exponents : dict of str to int
        Exponents of the SI base units ``kg, m, s, A, K, mol, cd, rad``.
    """

    name: str
    quantity: str
    exponents: Dict[str, int]


def _unit(name: str, quantity: str, **exponents: int) -> UnitDefinition:
    return UnitDefinition(name, quantity, dict(exponents))


#: Every unit the project's FMUs may use, keyed by unit symbol.
SI_UNITS: Dict[str, UnitDefinition] = {u.name: u for u in [
    _unit("1", "Dimensionless"),
    _unit("s", "Time", s=1),
    _unit("m", "Length", m=1),
    _unit("m/s", "Velocity", m=1, s=-1),
    _unit("m/s2", "Acceleration", m=1, s=-2),
    _unit("rad", "Angle", rad=1),
    _unit("rad/s", "AngularVelocity", rad=1, s=-1),
    _unit("rad/s2", "AngularAcceleration", rad=1, s=-2),
    _unit("kg", "Mass", kg=1),
    _unit("kg.m2", "MomentOfInertia", kg=1, m=2),
    _unit("N", "Force", kg=1, m=1, s=-2),
    _unit("N.m", "Torque", kg=1, m=2, s=-2),
    _unit("N/m", "TranslationalStiffness", kg=1, s=-2),
    _unit("N.s/m", "TranslationalDamping", kg=1, s=-1),
    _unit("N.m/rad", "RotationalStiffness", kg=1, m=2, s=-2, rad=-1),
    _unit("N.m.s/rad", "RotationalDamping", kg=1, m=2, s=-1, rad=-1),
    _unit("N.m2", "FlexuralRigidity", kg=1, m=3, s=-2),
    _unit("J", "Energy", kg=1, m=2, s=-2),
    _unit("W", "Power", kg=1, m=2, s=-3),
    _unit("Pa", "Pressure", kg=1, m=-1, s=-2),
    _unit("m2", "Area", m=2),
    _unit("m3", "Volume", m=3),
    _unit("m3/s", "VolumeFlowRate", m=3, s=-1),
    _unit("kg/m3", "Density", kg=1, m=-3),
    _unit("1/s", "Frequency", s=-1),
    _unit("m3/(s.Pa)", "FlowConductance", kg=-1, m=4, s=1),
    _unit("1/rad", "InverseAngle", rad=-1),
    _unit("1/(rad.s)", "InverseAngleTime", rad=-1, s=-1),
]}

#: Order of the exponent attributes on ``<BaseUnit>``.
BASE_UNIT_ATTRIBUTES = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


def unit_definition(name: str) -> UnitDefinition:
    """Return the definition of unit ``name``; raise ``KeyError`` with the known units."""
    try:
        return SI_UNITS[name]
    except KeyError:
        raise KeyError(f"unit {name!r} is not in crane_fmi.units.SI_UNITS "
                       f"(known: {', '.join(sorted(SI_UNITS))})") from None
