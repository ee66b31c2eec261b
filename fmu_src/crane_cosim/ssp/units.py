"""Units and value transformations of SSP 1.0 (``ssc:Unit``, ``ssc:LinearTransformation``).

A unit is a product of SI base-unit exponents with a ``factor`` and ``offset``
relating it to the SI value: ``si = factor * value + offset``.  Two units are
convertible when their exponents agree.
"""

from dataclasses import dataclass, field

from .errors import SSPError

BASE_UNITS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


@dataclass
class Unit:
    """An ``ssc:Unit``: name, base-unit exponents, factor and offset to SI."""

    name: str
    exponents: dict = field(default_factory=dict)
    factor: float = 1.0
    offset: float = 0.0

    @classmethod
    def from_element(cls, element):
        """Read an ``ssc:Unit`` element (with its ``ssc:BaseUnit`` child)."""
        base = element[0] if len(element) else None
        exponents, factor, offset = {}, 1.0, 0.0
        if base is not None:
            exponents = {key: int(base.get(key)) for key in BASE_UNITS if base.get(key) not in (None, "0")}
            factor = float(base.get("factor", 1.0))
            offset = float(base.get("offset", 0.0))
        return cls(element.get("name"), exponents, factor, offset)


@dataclass
class LinearTransformation:
    """``target = factor * source + offset`` (``ssc:LinearTransformation``)."""

    factor: float = 1.0
    offset: float = 0.0

    @classmethod
    def from_element(cls, element, label):
        """Read the ``factor`` and ``offset`` attributes (defaults 1 and 0)."""
        try:
            return cls(float(element.get("factor", 1.0)), float(element.get("offset", 0.0)))
        except ValueError:
            raise SSPError(f"{label}: LinearTransformation factor/offset is not a number") from None

    def apply(self, value):
        """Transform one value."""
        return self.factor * value + self.offset


@dataclass
class UnitConversion:
    """``ssc:UnitConversion``: convert from a source unit into ``unit``."""

    unit: str

    def as_linear(self, source_unit, units, label):
        """The equivalent :class:`LinearTransformation` from ``source_unit``.

        Parameters
        ----------
        source_unit : str
            Unit of the value before conversion.
        units : dict of str to Unit
            Unit definitions (``ssd:Units``) of the system.
        label : str
            Element named in error messages.
        """
        missing = [name for name in (source_unit, self.unit) if name not in units]
        if missing:
            raise SSPError(f"{label}: UnitConversion needs unit {missing[0]!r} defined in ssd:Units")
        source, target = units[source_unit], units[self.unit]
        if source.exponents != target.exponents:
            raise SSPError(f"{label}: cannot convert {source_unit!r} to {self.unit!r}")
        factor = source.factor / target.factor
        return LinearTransformation(factor, (source.offset - target.offset) / target.factor)

    def convert(self, value, source_unit, units, label):
        """Convert one value given in ``source_unit``."""
        return self.as_linear(source_unit, units, label).apply(value)
