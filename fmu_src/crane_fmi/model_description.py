"""Complete the modelDescription.xml that pythonfmu writes.

pythonfmu 0.7.0 writes names, causality, variability and start values only.
:func:`complete_model_description` adds, from the FMU's
:class:`~crane_fmi.variables.VariableTable`:

* ``UnitDefinitions`` (SI base-unit exponents) and ``TypeDefinitions`` (one
  ``SimpleType`` per unit used), a ``declaredType`` and ``unit`` on every Real,
* a description on every variable and min/max where the table gives them,
* ``ModelStructure/Outputs`` with ``dependencies`` and ``InitialUnknowns``,
* ``DefaultExperiment`` and the ``CoSimulation`` capability flags.

The result passes ``fmpy.validation.validate_fmu`` without problems.
"""
from __future__ import annotations

from typing import Dict, Optional

from lxml import etree

from .units import BASE_UNIT_ATTRIBUTES, unit_definition
from .variables import VariableTable

#: Capability flags written on <CoSimulation>.
COSIMULATION_FLAGS: Dict[str, str] = {
    "needsExecutionTool": "true",  # a Python interpreter must be present
    "canHandleVariableCommunicationStepSize": "true",
    "canInterpolateInputs": "false",
    "maxOutputDerivativeOrder": "0",
    "canRunAsynchronuously": "false",
    "canBeInstantiatedOnlyOncePerProcess": "false",
    "canNotUseMemoryManagementFunctions": "true",
    "canGetAndSetFMUstate": "true",
    "canSerializeFMUstate": "true",
    "providesDirectionalDerivative": "false",
}

# Order of the children of <fmiModelDescription> in the FMI 2.0 schema.
_ROOT_ORDER = ("ModelExchange", "CoSimulation", "UnitDefinitions", "TypeDefinitions",
               "LogCategories", "DefaultExperiment", "VendorAnnotations",
               "ModelVariables", "ModelStructure")


def _fmt(x: float) -> str:
    return f"{x:.16g}"


def _insert_in_schema_order(root, element) -> None:
    rank = _ROOT_ORDER.index(element.tag)
    for i, child in enumerate(root):
        if child.tag in _ROOT_ORDER and _ROOT_ORDER.index(child.tag) > rank:
            root.insert(i, element)
            return
    root.append(element)


def _replace(root, tag: str):
    for old in root.findall(tag):
        root.remove(old)
    element = etree.Element(tag)
    _insert_in_schema_order(root, element)
    return element


def complete_model_description(xml: bytes, table: VariableTable, *,
                               description: Optional[str] = None,
                               default_experiment: Optional[Dict[str, float]] = None) -> bytes:
    """Return ``xml`` (pythonfmu's modelDescription.xml) completed from ``table``.

    Parameters
    ----------
    xml : bytes
        Model description as written by pythonfmu.
    table : VariableTable
        The FMU's variable table; names must match the XML one to one.
    description : str, optional
        Model description text (``fmiModelDescription@description``).
    default_experiment : dict, optional
        Keys ``startTime``, ``stopTime``, ``stepSize``, ``tolerance``.

    Returns
    -------
    bytes
        The completed, pretty-printed XML (UTF-8).

    Raises
    ------
    ValueError
        If the XML variables and the table disagree.
    """
    root = etree.fromstring(xml, etree.XMLParser(remove_blank_text=True))
    if description:
        root.set("description", description)
    root.set("variableNamingConvention", "structured")
    cosim = root.find("CoSimulation")
    for key, value in COSIMULATION_FLAGS.items():
        cosim.set(key, value)

    scalars = root.find("ModelVariables").findall("ScalarVariable")
    names = [sv.get("name") for sv in scalars]
    if names != table.names():
        raise ValueError(f"model description variables {names} differ from the table {table.names()}")

    used_units = sorted({v.unit for v in table if v.type == "Real"})
    unit_defs = _replace(root, "UnitDefinitions")
    type_defs = _replace(root, "TypeDefinitions")
    for unit in used_units:
        ud = unit_definition(unit)
        u = etree.SubElement(unit_defs, "Unit", name=ud.name)
        etree.SubElement(u, "BaseUnit", {k: str(ud.exponents[k]) for k in BASE_UNIT_ATTRIBUTES
                                         if ud.exponents.get(k)})
        st = etree.SubElement(type_defs, "SimpleType", name=ud.quantity)
        etree.SubElement(st, "Real", quantity=ud.quantity, unit=ud.name)

    for sv, var in zip(scalars, table):
        sv.set("description", var.description)
        sv.set("valueReference", str(table.value_reference(var.name)))
        if "initial" in sv.attrib:
            del sv.attrib["initial"]
        typed = sv[0]
        if var.type == "Real":
            typed.set("declaredType", unit_definition(var.unit).quantity)
            typed.set("unit", var.unit)
        if var.causality in ("parameter", "input") and var.type != "Boolean":
            if var.min is not None:
                typed.set("min", _fmt(var.min) if var.type == "Real" else str(int(var.min)))
            if var.max is not None:
                typed.set("max", _fmt(var.max) if var.type == "Real" else str(int(var.max)))
        if var.causality == "output" and "start" in typed.attrib:
            del typed.attrib["start"]
        # attribute order of the typed element in the schema is free; keep start last for readability
        if "start" in typed.attrib:
            start = typed.attrib.pop("start")
            typed.set("start", start)

    if default_experiment:
        de = _replace(root, "DefaultExperiment")
        for key in ("startTime", "stopTime", "tolerance", "stepSize"):
            if key in default_experiment:
                de.set(key, _fmt(default_experiment[key]))

    structure = _replace(root, "ModelStructure")
    index = {name: i + 1 for i, name in enumerate(names)}
    outputs = [v for v in table if v.causality == "output"]
    if outputs:
        out_node = etree.SubElement(structure, "Outputs")
        init_node = etree.SubElement(structure, "InitialUnknowns")
        for v in outputs:
            deps = " ".join(str(index[n]) for n in table.dependencies(v))
            etree.SubElement(out_node, "Unknown", index=str(index[v.name]), dependencies=deps)
            # initial values are computed from parameters and start inputs: depend on all knowns
            etree.SubElement(init_node, "Unknown", index=str(index[v.name]))

    return etree.tostring(root, pretty_print=True, xml_declaration=True, encoding="UTF-8")
