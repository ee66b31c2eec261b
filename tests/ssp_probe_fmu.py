"""Probe.fmu (tests/ssp_probe_fmu.c, built with gcc by the tests) and the SSP packages the
SSP engine tests craft around it: alone, beside the crane of a shipped package, with a
component source that points anywhere."""
from __future__ import annotations

import subprocess
import zipfile
from pathlib import Path

from lxml import etree

TESTS = Path(__file__).resolve().parent
SOURCE = TESTS / "ssp_probe_fmu.c"
CFLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-O1", "-fPIC", "-fvisibility=hidden"]
SSD = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSV = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
OSP = "http://opensimulationplatform.com/SSP/OSPAnnotations"
STEP = 0.01

MODEL_DESCRIPTION = """<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Probe" guid="{ssp-probe-1}"
    description="SSP engine test FMU: every variable type, a crash on demand" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="Probe" canHandleVariableCommunicationStepSize="true"
      canNotUseMemoryManagementFunctions="true"/>
  <TypeDefinitions>
    <SimpleType name="Mode"><Enumeration>
      <Item name="odd" value="1"/><Item name="even" value="2"/>
    </Enumeration></SimpleType>
  </TypeDefinitions>
  <DefaultExperiment startTime="0" stopTime="0.1" stepSize="0.01"/>
  <ModelVariables>
    <ScalarVariable name="gain" valueReference="0" causality="parameter" variability="fixed" initial="exact">
      <Real start="1"/></ScalarVariable>
    <ScalarVariable name="crash_time" valueReference="1" causality="parameter" variability="fixed" initial="exact">
      <Real start="1e300" unit="s"/></ScalarVariable>
    <ScalarVariable name="y" valueReference="2" causality="output" variability="continuous" initial="calculated">
      <Real/></ScalarVariable>
    <ScalarVariable name="u" valueReference="3" causality="input" variability="continuous">
      <Real start="0"/></ScalarVariable>
    <ScalarVariable name="u_seen" valueReference="4" causality="output" variability="continuous"
        initial="calculated"><Real/></ScalarVariable>
    <ScalarVariable name="steps" valueReference="0" causality="output" variability="discrete" initial="calculated">
      <Integer/></ScalarVariable>
    <ScalarVariable name="mode" valueReference="1" causality="output" variability="discrete" initial="calculated">
      <Enumeration declaredType="Mode"/></ScalarVariable>
    <ScalarVariable name="odd" valueReference="0" causality="output" variability="discrete" initial="calculated">
      <Boolean/></ScalarVariable>
    <ScalarVariable name="label" valueReference="0" causality="parameter" variability="fixed" initial="exact">
      <String start="probe"/></ScalarVariable>
    <ScalarVariable name="label_out" valueReference="1" causality="output" variability="discrete">
      <String/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="3"/><Unknown index="5"/><Unknown index="6"/><Unknown index="7"/>
      <Unknown index="8"/><Unknown index="10"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="3"/><Unknown index="5"/><Unknown index="6"/><Unknown index="7"/><Unknown index="8"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
"""


CRASH_ON_LOAD_GUID = "{ssp-probe-crash-on-load}"


def build_probe(folder: Path, crash_on_load=False) -> Path:
    """``folder/Probe.fmu`` compiled from tests/ssp_probe_fmu.c (about 0.2 s); with
    ``crash_on_load``, ``folder/CrashOnLoad.fmu``: the same library, whose fmi2Instantiate
    crashes for the guid of its model description."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    library = folder / "Probe.so"
    if not library.is_file():
        subprocess.run(["gcc", *CFLAGS, "-shared", "-o", str(library), str(SOURCE)], check=True,
                       capture_output=True, text=True)
    fmu = folder / ("CrashOnLoad.fmu" if crash_on_load else "Probe.fmu")
    description = MODEL_DESCRIPTION.replace("{ssp-probe-1}", CRASH_ON_LOAD_GUID) if crash_on_load else \
        MODEL_DESCRIPTION
    with zipfile.ZipFile(fmu, "w") as archive:
        archive.writestr("modelDescription.xml", description)
        archive.write(library, "binaries/linux64/Probe.so")
    return fmu


def _element(parent, namespace, tag, **attributes):
    return etree.SubElement(parent, f"{{{namespace}}}{tag}", attrib=attributes)


def parameter_set(name: str, values: dict) -> bytes:
    """An ``ssv:ParameterSet`` of Real values."""
    root = etree.Element(f"{{{SSV}}}ParameterSet", nsmap={"ssv": SSV}, version="1.0", name=name)
    listed = _element(root, SSV, "Parameters")
    for parameter, value in values.items():
        _element(_element(listed, SSV, "Parameter", name=parameter), SSV, "Real", value=repr(float(value)))
    return etree.tostring(root, xml_declaration=True, encoding="UTF-8")


def probe_component(elements, source="resources/Probe.fmu", binding=None, name="Probe"):
    """A Probe component (connectors u, y, u_seen) under ``ssd:Elements``."""
    node = _element(elements, SSD, "Component", name=name, source=source, type="application/x-fmu-sharedlibrary")
    connectors = _element(node, SSD, "Connectors")
    for connector, kind in (("u", "input"), ("y", "output"), ("u_seen", "output")):
        _element(_element(connectors, SSD, "Connector", name=connector, kind=kind), SSC, "Real")
    if binding is not None:
        _element(_element(node, SSD, "ParameterBindings"), SSD, "ParameterBinding", source=binding)
    return node


def _connect(system, start, end):
    connections = system.find(f"{{{SSD}}}Connections")
    if connections is None:
        connections = _element(system, SSD, "Connections")
    (a, b), (c, d) = start.split(".", 1), end.split(".", 1)
    _element(connections, SSD, "Connection", startElement=a, startConnector=b, endElement=c, endConnector=d)


def probe_ssd(source="resources/Probe.fmu", binding=None, stop=0.1, name="probe", component="Probe") -> bytes:
    """A package of one Probe fed by itself (y -> u), step :data:`STEP`, as written for every engine."""
    nsmap = {"ssd": SSD, "ssc": SSC, "osp": OSP}
    root = etree.Element(f"{{{SSD}}}SystemStructureDescription", nsmap=nsmap, version="1.0", name=name)
    system = _element(root, SSD, "System", name=name)
    probe_component(_element(system, SSD, "Elements"), source, binding, component)
    _connect(system, f"{component}.y", f"{component}.u")
    experiment = _element(root, SSD, "DefaultExperiment", startTime="0.0", stopTime=repr(float(stop)))
    annotation = _element(_element(experiment, SSD, "Annotations"), SSC, "Annotation",
                          type="com.opensimulationplatform")
    _element(_element(annotation, OSP, "Algorithm"), OSP, "FixedStepAlgorithm", baseStepSize=repr(STEP))
    return etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)


def write_archive(path: Path, members: dict, files: dict = ()) -> Path:
    """A .ssp with ``members`` (name: bytes) and ``files`` (name in archive: path on disk)."""
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as archive:
        for name, data in members.items():
            archive.writestr(name, data)
        for name, on_disk in dict(files).items():
            archive.write(on_disk, name)
    return Path(path)


def probe_package(path: Path, fmu: Path, parameters: dict | None = None, set_name="probe", stop=0.1,
                  component="Probe") -> Path:
    """The Probe package as a .ssp, its parameters (if any) in ``probe.ssv`` named ``set_name``."""
    members = {"SystemStructure.ssd": probe_ssd(binding="probe.ssv" if parameters else None, stop=stop,
                                                component=component)}
    if parameters:
        members["probe.ssv"] = parameter_set(set_name, parameters)
    return write_archive(path, members, {"resources/Probe.fmu": fmu})


def beside_the_crane(package: Path, fmu: Path, out: Path, fmu_name="Probe.fmu", connect=True) -> Path:
    """``package`` (a shipped .ssp with a ``Crane``) with a Probe component added, its input
    ``u`` fed by the crane's luff angle ``q[12]`` when ``connect``."""
    with zipfile.ZipFile(package) as archive:
        members = {n: archive.read(n) for n in archive.namelist()}
    root = etree.fromstring(members["SystemStructure.ssd"])
    system = root.find(f"{{{SSD}}}System")
    probe_component(system.find(f"{{{SSD}}}Elements"), f"resources/{fmu_name}")
    if connect:
        _connect(system, "Crane.q[12]", "Probe.u")
    members["SystemStructure.ssd"] = etree.tostring(root, xml_declaration=True, encoding="UTF-8")
    return write_archive(out, members, {f"resources/{fmu_name}": fmu})
