"""Parameter values (.ssv) and parameter mappings (.ssm) of SSP 1.0.

A :class:`ParameterBinding` of a component or of the system holds one
parameter set and an optional mapping.  :func:`resolve_binding` turns it into
the names and values that are then resolved against the FMU variables (of the
component, or hierarchically ``Component.variable`` for a system binding):

1. the binding's ``prefix`` is prepended to every name in the parameter source
   (SSP 1.0: "prepended to all names in the parameter source prior to
   processing the normal name resolution or name mapping rules"), so a set
   written for one component, with bare names, can be bound at system level
   with ``prefix="Component."``;
2. a mapping entry whose ``source`` is the (prefixed) name renames it to the
   entry's ``target`` and transforms a Real value with
   ``ssc:LinearTransformation`` (``target = factor * value + offset``) or
   ``ssc:UnitConversion``; parameters without a mapping entry keep their name.
"""

from dataclasses import dataclass, field
from pathlib import Path

from lxml import etree

from .errors import SSPError
from .units import LinearTransformation, UnitConversion, Unit

SSV = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
SSM = "http://ssp-standard.org/SSP1/SystemStructureParameterMapping"
SSC = "http://ssp-standard.org/SSP1/SystemStructureCommon"

VALUE_TYPES = ("Real", "Integer", "Boolean", "String", "Enumeration")


@dataclass
class ParameterValue:
    """One ``ssv:Parameter``: name, type name, value and optional unit."""

    name: str
    type_name: str
    value: object
    unit: str | None = None


@dataclass
class ParameterSet:
    """An ``ssv:ParameterSet``; ``origin`` says which file or element it came from."""

    name: str
    parameters: list[ParameterValue]
    origin: str


@dataclass
class MappingEntry:
    """An ``ssm:MappingEntry`` renaming ``source`` to ``target`` with a transformation."""

    source: str
    target: str
    transformation: LinearTransformation | UnitConversion | None = None


@dataclass
class ParameterBinding:
    """An ``ssd:ParameterBinding`` of a component or of the system."""

    parameter_set: ParameterSet
    mapping: list[MappingEntry] = field(default_factory=list)
    prefix: str = ""
    mapping_origin: str | None = None


@dataclass
class ResolvedParameter:
    """A value ready to be set on an FMU variable, with where it came from."""

    variable: str
    type_name: str
    value: object
    origin: str
    unit: str | None = None
    """Unit of the value as bound (None once a mapping transformed it)."""


def _parse_value(type_name, text, origin):
    try:
        if type_name == "Real":
            return float(text)
        if type_name in ("Integer", "Enumeration"):
            return int(text)
        if type_name == "Boolean":
            if text.strip().lower() not in ("true", "false", "1", "0"):
                raise ValueError(text)
            return text.strip().lower() in ("true", "1")
        return text
    except (TypeError, ValueError):
        raise SSPError(f"{origin}: value {text!r} is not a valid {type_name}") from None


def parse_parameter_set(element, origin):
    """Read an ``ssv:ParameterSet`` element.

    Parameters
    ----------
    element : lxml.etree._Element
        The ``ssv:ParameterSet`` element.
    origin : str
        Where it came from (file name), used in error messages.

    Returns
    -------
    ParameterSet
    """
    if element.tag != f"{{{SSV}}}ParameterSet":
        raise SSPError(f"{origin}: expected an ssv:ParameterSet, found {etree.QName(element).localname}")
    parameters = []
    for node in element.iterfind(f"{{{SSV}}}Parameters/{{{SSV}}}Parameter"):
        name = node.get("name")
        typed = [child for child in node if etree.QName(child).localname in VALUE_TYPES]
        if not name or not typed:
            raise SSPError(f"{origin}: parameter {name!r} has no name or no typed value")
        type_node = typed[0]
        type_name = etree.QName(type_node).localname
        label = f"{origin}: parameter {name!r}"
        value = _parse_value(type_name, type_node.get("value"), label)
        parameters.append(ParameterValue(name, type_name, value, type_node.get("unit")))
    return ParameterSet(element.get("name", ""), parameters, origin)


def parse_parameter_mapping(element, origin):
    """Read an ``ssm:ParameterMapping`` element into mapping entries.

    Parameters
    ----------
    element : lxml.etree._Element
        The ``ssm:ParameterMapping`` element.
    origin : str
        Where it came from, used in error messages.

    Returns
    -------
    list of MappingEntry
    """
    entries = []
    for node in element.iterfind(f"{{{SSM}}}MappingEntry"):
        source, target = node.get("source"), node.get("target")
        if not source or not target:
            raise SSPError(f"{origin}: a MappingEntry lacks source or target")
        transformation = None
        linear = node.find(f"{{{SSC}}}LinearTransformation")
        conversion = node.find(f"{{{SSC}}}UnitConversion")
        if linear is not None:
            transformation = LinearTransformation.from_element(linear, f"{origin}: mapping {source!r}")
        elif conversion is not None:
            transformation = UnitConversion(conversion.get("unit"))
        elif len(node):
            kind = etree.QName(node[0]).localname
            raise SSPError(f"{origin}: mapping {source!r} uses unsupported ssc:{kind}")
        entries.append(MappingEntry(source, target, transformation))
    return entries


def load_xml(path, what):
    """Parse an XML file, raising :class:`SSPError` naming it on failure."""
    path = Path(path)
    if not path.is_file():
        raise SSPError(f"{what}: file {path.name!r} not found")
    try:
        return etree.parse(str(path)).getroot()
    except etree.XMLSyntaxError as error:
        raise SSPError(f"{what}: {path.name} is not well-formed XML ({error})") from None


def resolve_binding(binding, units):
    """Apply prefix and mapping of a binding.

    Parameters
    ----------
    binding : ParameterBinding
    units : dict of str to Unit
        Unit definitions of the system, for ``ssc:UnitConversion`` entries.

    Returns
    -------
    list of ResolvedParameter
    """
    by_source = {entry.source: entry for entry in binding.mapping}
    resolved = []
    for parameter in binding.parameter_set.parameters:
        name = binding.prefix + parameter.name
        value, unit = parameter.value, parameter.unit
        origin = f"{binding.parameter_set.origin}: parameter {parameter.name!r}"
        entry = by_source.get(name)
        if entry is not None:
            origin += f" mapped by {binding.mapping_origin} to {entry.target!r}"
            name = entry.target
            if entry.transformation is not None:
                unit = None
                if parameter.type_name != "Real":
                    raise SSPError(f"{origin}: a transformation needs a Real value")
                if isinstance(entry.transformation, UnitConversion):
                    value = entry.transformation.convert(value, parameter.unit, units, origin)
                else:
                    value = entry.transformation.apply(value)
        resolved.append(ResolvedParameter(name, parameter.type_name, value, origin, unit))
    return resolved


__all__ = ["ParameterValue", "ParameterSet", "MappingEntry", "ParameterBinding",
           "ResolvedParameter", "parse_parameter_set", "parse_parameter_mapping",
           "resolve_binding", "load_xml", "Unit"]
