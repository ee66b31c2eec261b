"""Building the test FMUs and assembling small SSP 1.0 packages for the tests.

The FMUs are built with pythonfmu's FmuBuilder; their model descriptions
are then given units, min/max and UnitDefinitions with lxml (pythonfmu 0.7
writes none).  Packages are described by a plain dict (see
:func:`default_spec`) so that a test can break one element and check the
error message.
"""

import copy
import shutil
import zipfile
from pathlib import Path

from lxml import etree
from pythonfmu import FmuBuilder

HERE = Path(__file__).parent
SCHEMA_DIRECTORY = None

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "ssm": "http://ssp-standard.org/SSP1/SystemStructureParameterMapping",
}

VARIABLE_ATTRIBUTES = {
    "SspPlant": {
        "mass": {"unit": "kg", "min": "0.01", "max": "1000"},
        "stiffness": {"unit": "N/m", "min": "0"},
        "damping": {"unit": "N.s/m", "min": "0"},
        "position_start": {"unit": "m"},
        "velocity_start": {"unit": "m/s"},
        "force": {"unit": "N"},
        "position": {"unit": "m"},
        "velocity": {"unit": "m/s"},
    },
    "SspController": {
        "gain_position": {"unit": "N/m", "min": "0"},
        "gain_velocity": {"unit": "N.s/m", "min": "0"},
        "target": {"unit": "m"},
        "position": {"unit": "m"},
        "velocity": {"unit": "m/s"},
        "target_shift": {"unit": "mm"},
        "force": {"unit": "N"},
    },
}
FMU_SOURCES = {"SspPlant": "ssp_plant_fixture.py", "SspController": "ssp_controller_fixture.py"}


def annotate_model_description(fmu_path, attributes):
    """Add units, min/max and UnitDefinitions to a pythonfmu FMU in place.

    Parameters
    ----------
    fmu_path : pathlib.Path
    attributes : dict of str to dict
        Variable name to the attributes of its ``<Real>`` element.
    """
    with zipfile.ZipFile(fmu_path) as archive:
        members = {name: archive.read(name) for name in archive.namelist()}
    root = etree.fromstring(members["modelDescription.xml"])
    units = sorted({values["unit"] for values in attributes.values() if "unit" in values})
    definitions = etree.Element("UnitDefinitions")
    for unit in units:
        etree.SubElement(definitions, "Unit", name=unit)
    root.insert(0, definitions)
    for variable in root.iter("ScalarVariable"):
        real = variable.find("Real")
        for key, value in attributes.get(variable.get("name"), {}).items():
            real.set(key, value)
    members["modelDescription.xml"] = etree.tostring(root, xml_declaration=True, encoding="UTF-8",
                                                     pretty_print=True)
    with zipfile.ZipFile(fmu_path, "w", zipfile.ZIP_DEFLATED) as archive:
        for name, data in members.items():
            archive.writestr(name, data)


def build_fixture_fmus(directory):
    """Build both test FMUs into ``directory``; returns ``{model name: path}``."""
    directory = Path(directory)
    fmus = {}
    for model, source in FMU_SOURCES.items():
        path = Path(FmuBuilder.build_FMU(HERE / source, dest=directory))
        annotate_model_description(path, VARIABLE_ATTRIBUTES[model])
        fmus[model] = path
    return fmus


PLANT_CONNECTORS = [("force", "input", "Real", "N"), ("position", "output", "Real", "m"),
                    ("velocity", "output", "Real", "m/s"), ("step_count", "output", "Integer", None),
                    ("moving_forward", "output", "Boolean", None)]
CONTROLLER_CONNECTORS = [("position", "input", "Real", "m"), ("velocity", "input", "Real", "m/s"),
                         ("target_shift", "input", "Real", "mm"), ("plant_steps", "input", "Integer", None),
                         ("plant_moving_forward", "input", "Boolean", None), ("force", "output", "Real", "N"),
                         ("steps_seen", "output", "Integer", None), ("forward_seen", "output", "Boolean", None)]


def default_spec():
    """The closed-loop Plant/Controller system as an editable dict (``system_bindings``:
    optional list of system-level bindings, as the components' ``bindings``)."""
    return {
        "components": [
            {"name": "Plant", "fmu": "SspPlant", "connectors": list(PLANT_CONNECTORS),
             "bindings": [{"ssv": "plant.ssv"}]},
            {"name": "Controller", "fmu": "SspController", "connectors": list(CONTROLLER_CONNECTORS),
             "bindings": [{"ssv": "controller.ssv"}]},
        ],
        "connections": [
            ("Plant", "position", "Controller", "position", None),
            ("Plant", "velocity", "Controller", "velocity", None),
            ("Controller", "force", "Plant", "force", None),
            ("Plant", "step_count", "Controller", "plant_steps", None),
            ("Plant", "moving_forward", "Controller", "plant_moving_forward", None),
        ],
        "parameter_files": {
            "plant.ssv": ("nominal", [("mass", "Real", 2.0, "kg"), ("stiffness", "Real", 8.0, "N/m"),
                                      ("damping", "Real", 0.5, "N.s/m"), ("position_start", "Real", 1.0, "m"),
                                      ("velocity_start", "Real", 0.0, "m/s")]),
            "controller.ssv": ("nominal", [("gain_position", "Real", 4.0, "N/m"),
                                           ("gain_velocity", "Real", 1.5, "N.s/m"),
                                           ("target", "Real", 0.2, "m")]),
        },
        "mapping_files": {},
        "experiment": (0.0, 4.0, 0.01),
        "units": [("m", {"m": 1}, 1.0, 0.0), ("mm", {"m": 1}, 0.001, 0.0), ("N", {"kg": 1, "m": 1, "s": -2}, 1.0, 0.0),
                  ("m/s", {"m": 1, "s": -1}, 1.0, 0.0), ("kg", {"kg": 1}, 1.0, 0.0)],
    }


def _sub(parent, tag, **attributes):
    prefix, name = tag.split(":")
    node = etree.SubElement(parent, f"{{{NS[prefix]}}}{name}")
    for key, value in attributes.items():
        node.set(key, str(value))
    return node


def _text(value):
    if isinstance(value, bool):
        return "true" if value else "false"
    return repr(value) if isinstance(value, float) else str(value)


def _transformation(parent, transformation):
    if transformation is None:
        return
    if transformation[0] == "linear":
        _sub(parent, "ssc:LinearTransformation", factor=_text(transformation[1]), offset=_text(transformation[2]))
    else:
        _sub(parent, "ssc:UnitConversion", unit=transformation[1])


def _bindings(parent, bindings):
    """``ssd:ParameterBindings`` of a component or system: dicts with ssv, optional prefix and ssm."""
    listed = _sub(parent, "ssd:ParameterBindings")
    for binding in bindings:
        node = _sub(listed, "ssd:ParameterBinding", source=binding["ssv"])
        if binding.get("prefix"):
            node.set("prefix", binding["prefix"])
        if binding.get("ssm"):
            _sub(node, "ssd:ParameterMapping", source=binding["ssm"])


def ssd_tree(spec):
    """The SystemStructure.ssd of a spec, as an lxml tree."""
    root = etree.Element(f"{{{NS['ssd']}}}SystemStructureDescription", nsmap=NS)
    root.set("version", "1.0")
    root.set("name", "closed_loop")
    system = _sub(root, "ssd:System", name="closed_loop")
    if spec.get("system_bindings"):
        _bindings(system, spec["system_bindings"])
    elements = _sub(system, "ssd:Elements")
    for component in spec["components"]:
        node = _sub(elements, "ssd:Component", name=component["name"],
                    source=component.get("source", f"resources/{component['fmu']}.fmu"),
                    type="application/x-fmu-sharedlibrary")
        connectors = _sub(node, "ssd:Connectors")
        for name, kind, type_name, unit in component["connectors"]:
            typed = _sub(_sub(connectors, "ssd:Connector", name=name, kind=kind), f"ssc:{type_name}")
            if unit:
                typed.set("unit", unit)
        if component.get("bindings"):
            _bindings(node, component["bindings"])
    connections = _sub(system, "ssd:Connections")
    for start_element, start_connector, end_element, end_connector, transformation in spec["connections"]:
        node = _sub(connections, "ssd:Connection", startElement=start_element, startConnector=start_connector,
                    endElement=end_element, endConnector=end_connector)
        _transformation(node, transformation)
    units = _sub(root, "ssd:Units")
    for name, exponents, factor, offset in spec["units"]:
        _sub(_sub(units, "ssc:Unit", name=name), "ssc:BaseUnit", factor=_text(factor), offset=_text(offset),
             **{key: str(value) for key, value in exponents.items()})
    start, stop, step = spec["experiment"]
    experiment = _sub(root, "ssd:DefaultExperiment", startTime=_text(start), stopTime=_text(stop))
    if step is not None:
        annotation = _sub(_sub(experiment, "ssd:Annotations"), "ssc:Annotation",
                          type="org.truck-crane-fmu.cosimulation")
        etree.SubElement(annotation, "{urn:truck-crane-fmu:cosimulation}FixedStepMaster", stepSize=_text(step))
    return etree.ElementTree(root)


def ssv_tree(name, parameters):
    """An ``ssv:ParameterSet`` document."""
    root = etree.Element(f"{{{NS['ssv']}}}ParameterSet", nsmap={"ssv": NS["ssv"]})
    root.set("version", "1.0")
    root.set("name", name)
    listed = _sub(root, "ssv:Parameters")
    for parameter_name, type_name, value, unit in parameters:
        typed = _sub(_sub(listed, "ssv:Parameter", name=parameter_name), f"ssv:{type_name}", value=_text(value))
        if unit:
            typed.set("unit", unit)
    return etree.ElementTree(root)


def ssm_tree(entries):
    """An ``ssm:ParameterMapping`` document; entries are (source, target, transformation)."""
    root = etree.Element(f"{{{NS['ssm']}}}ParameterMapping", nsmap={"ssm": NS["ssm"], "ssc": NS["ssc"]})
    root.set("version", "1.0")
    for source, target, transformation in entries:
        _transformation(_sub(root, "ssm:MappingEntry", source=source, target=target), transformation)
    return etree.ElementTree(root)


def write_package(spec, fmus, path, archive=True):
    """Write a package for ``spec``.

    Parameters
    ----------
    spec : dict
        As :func:`default_spec`, possibly edited.
    fmus : dict of str to pathlib.Path
        From :func:`build_fixture_fmus`.
    path : pathlib.Path
        ``.ssp`` file (``archive=True``) or directory.

    Returns
    -------
    pathlib.Path
    """
    path = Path(path)
    directory = path.with_suffix(".d") if archive else path
    if directory.exists():
        shutil.rmtree(directory)
    (directory / "resources").mkdir(parents=True)
    for component in spec["components"]:
        if component.get("omit_fmu"):
            continue
        shutil.copy(fmus[component["fmu"]], directory / "resources" / f"{component['fmu']}.fmu")
    write = dict(xml_declaration=True, encoding="UTF-8", pretty_print=True)
    ssd_tree(spec).write(str(directory / "SystemStructure.ssd"), **write)
    for file_name, (set_name, parameters) in spec["parameter_files"].items():
        ssv_tree(set_name, parameters).write(str(directory / file_name), **write)
    for file_name, entries in spec["mapping_files"].items():
        ssm_tree(entries).write(str(directory / file_name), **write)
    if not archive:
        return directory
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zipped:
        for file in sorted(directory.rglob("*")):
            if file.is_file():
                zipped.write(file, file.relative_to(directory).as_posix())
    shutil.rmtree(directory)
    return path


def edited_spec(**changes):
    """A deep copy of :func:`default_spec` with top-level keys replaced."""
    spec = copy.deepcopy(default_spec())
    spec.update(changes)
    return spec


_BUILT = {}


def fixture_fmus_once(directory_factory):
    """Build the test FMUs once per test session (shared by the test modules)."""
    if "fmus" not in _BUILT:
        _BUILT["fmus"] = build_fixture_fmus(directory_factory("ssp_fmus"))
    return _BUILT["fmus"]
