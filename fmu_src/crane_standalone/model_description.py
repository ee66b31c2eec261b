"""The standalone FMUs' modelDescription.xml, from the same VariableTable as the pythonfmu one.

:func:`model_description` writes the skeleton pythonfmu writes (names, value
references, causality, variability, start values as pythonfmu formats them, the log
categories of pythonfmu's slaves) and completes it with
:func:`crane_fmi.model_description.complete_model_description`, the completion the
pythonfmu flavour gets: so units, types, ranges, descriptions, DefaultExperiment and
ModelStructure are those of the pythonfmu FMU. What differs: the FMU's own GUID, no
``needsExecutionTool``, ``<SourceFiles>``, the generation tool.
"""
from __future__ import annotations

from typing import Iterable

from lxml import etree

from crane_fmi.model_description import complete_model_description

#: pythonfmu's Fmi2Slave.log_categories (the C layer logs with the same categories)
LOG_CATEGORIES = (
    ("logStatusWarning", "Log messages with fmi2Warning status."),
    ("logStatusDiscard", "Log messages with fmi2Discard status."),
    ("logStatusError", "Log messages with fmi2Error status."),
    ("logStatusFatal", "Log messages with fmi2Fatal status."),
    ("logAll", "Log all messages."),
)
GENERATION_TOOL = "truck-crane-fmu crane_standalone (C, no Python)"


def _start_text(v) -> str:
    """The start attribute as pythonfmu writes it (variables.py: Real ``:.16g``)."""
    if v.type == "Real":
        return f"{float(v.start):.16g}"
    if v.type == "Integer":
        return str(int(v.start))
    return "true" if v.start else "false"


def skeleton(table, name: str, identifier: str, guid: str) -> bytes:
    root = etree.Element("fmiModelDescription", fmiVersion="2.0", modelName=name, guid=guid,
                         generationTool=GENERATION_TOOL, variableNamingConvention="structured")
    etree.SubElement(root, "CoSimulation", modelIdentifier=identifier)
    categories = etree.SubElement(root, "LogCategories")
    for category, text in LOG_CATEGORIES:
        etree.SubElement(categories, "Category", name=category, description=text)
    variables = etree.SubElement(root, "ModelVariables")
    for vr, v in enumerate(table):
        sv = etree.SubElement(variables, "ScalarVariable", name=v.name, valueReference=str(vr),
                              description=v.description, causality=v.causality, variability=v.variability)
        typed = etree.SubElement(sv, v.type)
        if v.causality != "output":
            typed.set("start", _start_text(v))
    return etree.tostring(root, xml_declaration=True, encoding="UTF-8")


def model_description(table, name: str, identifier: str, guid: str, description: str,
                      default_experiment, source_files: Iterable[str]) -> bytes:
    """The complete modelDescription.xml (UTF-8 bytes)."""
    start, stop, step = default_experiment
    xml = complete_model_description(
        skeleton(table, name, identifier, guid), table, description=description,
        default_experiment={"startTime": start, "stopTime": stop, "stepSize": step})
    root = etree.fromstring(xml, etree.XMLParser(remove_blank_text=True))
    cosim = root.find("CoSimulation")
    cosim.attrib.pop("needsExecutionTool", None)     # nothing but the binary (default false)
    files = etree.SubElement(cosim, "SourceFiles")
    for source in source_files:
        etree.SubElement(files, "File", name=source)
    return etree.tostring(root, pretty_print=True, xml_declaration=True, encoding="UTF-8")
