"""Reading an SSP 1.0 package: SystemStructure.ssd (or a variant), its .ssv and .ssm files.

:func:`open_package` accepts a ``.ssp`` archive (extracted into a temporary
directory that lives as long as the returned :class:`SystemStructure`) or an
unpacked directory.  Further ``.ssd`` files in the package root are variants
of the system (SSP 1.0); ``variant="NAME"`` reads ``NAME.ssd`` instead of
SystemStructure.ssd.  Only flat systems (FMU components directly under the
root system) are supported.  Parameter bindings are read from the components
and from the system itself (``ssd:System/ssd:ParameterBindings``).  Every
``source`` (FMU, parameter set, mapping) must be a relative path inside the
package (:func:`package_file`): the package is read here before any engine
(the runner, Ecos, libcosim) is handed it, so none runs a file from elsewhere.

The fixed step size is read from ``ssd:DefaultExperiment`` annotations of the
types in :data:`STEP_SIZE_ANNOTATIONS` (the one libcosim reads, this
project's own) and from OMSimulator's system annotation; where several are
given they must agree.
"""

import tempfile
import zipfile
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath
from urllib.parse import unquote, urlsplit

from lxml import etree

from .errors import SSPError
from .parameter_files import (SSC, SSM, SSV, VALUE_TYPES, ParameterBinding, load_xml,
                              parse_parameter_mapping, parse_parameter_set)
from .units import LinearTransformation, Unit, UnitConversion

SSD = "http://ssp-standard.org/SSP1/SystemStructureDescription"
DEFAULT_SSD = "SystemStructure.ssd"
STEP_SIZE_ANNOTATIONS = {
    "com.opensimulationplatform": ("{http://opensimulationplatform.com/SSP/OSPAnnotations}FixedStepAlgorithm",
                                   "baseStepSize"),
    "org.truck-crane-fmu.cosimulation": ("{urn:truck-crane-fmu:cosimulation}FixedStepMaster", "stepSize"),
}
"""``ssd:DefaultExperiment`` annotation types: (element carrying the step size, its attribute)."""
OMS_ANNOTATION = "org.openmodelica"
"""``ssd:System`` annotation type of OMSimulator; its ``oms:FixedStepMaster`` carries ``stepSize``."""

CONNECTOR_TYPES = VALUE_TYPES          # ssc types a connector or a parameter can carry


@dataclass
class Connector:
    """An ``ssd:Connector`` of a component."""

    name: str
    kind: str
    type_name: str | None
    unit: str | None = None


@dataclass
class Component:
    """An ``ssd:Component``: an FMU with connectors and parameter bindings."""

    name: str
    source: str
    fmu_path: Path
    connectors: dict[str, Connector]
    parameter_bindings: list[ParameterBinding] = field(default_factory=list)


@dataclass
class Connection:
    """An ``ssd:Connection`` from an output connector to an input connector."""

    start_element: str
    start_connector: str
    end_element: str
    end_connector: str
    transformation: LinearTransformation | UnitConversion | None = None

    @property
    def label(self):
        """``'Start.connector -> End.connector'``, used in messages."""
        return (f"connection {self.start_element}.{self.start_connector} -> "
                f"{self.end_element}.{self.end_connector}")


@dataclass
class DefaultExperiment:
    """``ssd:DefaultExperiment`` with the step size from the project annotation."""

    start_time: float = 0.0
    stop_time: float | None = None
    step_size: float | None = None


@dataclass
class SystemStructure:
    """A flat SSP system read from a package.

    Attributes
    ----------
    name : str
        Name of the ``ssd:SystemStructureDescription``.
    components : dict of str to Component
        In document order (the Gauss-Seidel order).
    connections : list of Connection
    units : dict of str to Unit
    default_experiment : DefaultExperiment
    directory : pathlib.Path
        Directory holding SystemStructure.ssd and resources/.
    """

    name: str
    version: str
    system_name: str
    components: dict[str, Component]
    connections: list[Connection]
    units: dict[str, Unit]
    default_experiment: DefaultExperiment
    directory: Path
    system_bindings: list[ParameterBinding] = field(default_factory=list)
    ssd_name: str = DEFAULT_SSD
    _temporary: object = None

    def parameter_set_names(self):
        """Names of all parameter sets bound anywhere in the system."""
        names = []
        bindings = [b for component in self.components.values() for b in component.parameter_bindings]
        for binding in bindings + self.system_bindings:
            if binding.parameter_set.name not in names:
                names.append(binding.parameter_set.name)
        return names

    def variants(self):
        """Names of the variants in the package (``NAME.ssd`` besides SystemStructure.ssd)."""
        return sorted(path.stem for path in self.directory.glob("*.ssd") if path.name != DEFAULT_SSD)


def _float_attribute(element, name, label):
    text = element.get(name)
    if text is None:
        return None
    try:
        return float(text)
    except ValueError:
        raise SSPError(f"{label}: {name}={text!r} is not a number") from None


def _read_connector(node, component_name):
    typed = [child for child in node if etree.QName(child).localname in CONNECTOR_TYPES]
    type_name = etree.QName(typed[0]).localname if typed else None
    unit = typed[0].get("unit") if typed else None
    name, kind = node.get("name"), node.get("kind")
    if not name or kind not in ("input", "output", "parameter", "calculatedParameter", "inout"):
        raise SSPError(f"component {component_name!r}: connector {name!r} has an invalid kind {kind!r}")
    return Connector(name, kind, type_name, unit)


def package_file(directory, source, label):
    """The file a ``source`` attribute names inside the package ``directory``.

    SSP 1.0 sources are URI references relative to the package root; only those
    that stay inside the package are accepted (an engine would otherwise run or
    read a file from anywhere).  Refused, with one line naming the source: any
    scheme or authority (``file:``, ``http:``, ``//host/``, a drive ``C:``), an
    absolute path, and a path that climbs out (``../``, percent-encoded or not,
    or through a symbolic link).
    """
    refused = f"{label}: source {source!r} is not inside the package"
    split = urlsplit(source)
    if split.scheme or split.netloc:
        raise SSPError(f"{refused} (a URI with {'scheme ' + repr(split.scheme) if split.scheme else 'a host'}; "
                       "only a path relative to the package root is allowed)")
    for form in dict.fromkeys((source, unquote(source))):
        path = PurePosixPath(form.replace("\\", "/"))
        if path.is_absolute():
            raise SSPError(f"{refused} (an absolute path; only a path relative to the package root is allowed)")
        depth = 0
        for part in path.parts:
            depth += -1 if part == ".." else 0 if part == "." else 1
            if depth < 0:
                raise SSPError(f"{refused} (it climbs out with '..')")
    root = Path(directory).resolve()
    target = (root / source).resolve()
    if target != root and root not in target.parents:
        raise SSPError(f"{refused} (it leads to {target} through a symbolic link)")
    return Path(directory) / source


def _missing(directory, name, label, source_folder):
    """The error for a file the package lacks; for a source folder, how to build what the build adds."""
    from crane_cosim import ssp_packages

    generated = ssp_packages.generated_sources(directory) if source_folder else {}
    if name not in generated:
        return SSPError(f"{label}: {name!r} not found in the package")
    absent = [n for n in generated if not (directory / n).is_file()]
    return SSPError(f"{label} {name!r} not found: {directory.name}/ is a package source without what the "
                    f"package build adds ({', '.join(absent)}): run `{ssp_packages.BUILD_COMMAND}`, then run "
                    f"dist/{directory.name}.ssp")


def _read_binding(node, directory, owner, source_folder=False):
    label = f"{owner} ParameterBinding"
    if node.get("source"):
        source = node.get("source")
        if not package_file(directory, source, label).is_file():
            raise _missing(directory, source, label, source_folder)
        root = load_xml(directory / source, label)
        parameter_set = parse_parameter_set(root, source)
    else:
        values = node.find(f"{{{SSD}}}ParameterValues/{{{SSV}}}ParameterSet")
        if values is None:
            raise SSPError(f"{label}: neither a source nor inline ssd:ParameterValues")
        parameter_set = parse_parameter_set(values, f"{owner} inline values")
    mapping, mapping_origin = [], None
    mapping_node = node.find(f"{{{SSD}}}ParameterMapping")
    if mapping_node is not None:
        if mapping_node.get("source"):
            mapping_origin = mapping_node.get("source")
            root = load_xml(package_file(directory, mapping_origin, f"{label} ParameterMapping"), label)
        else:
            mapping_origin = f"{owner} inline mapping"
            root = mapping_node.find(f"{{{SSM}}}ParameterMapping")
            if root is None:
                raise SSPError(f"{label}: empty ssd:ParameterMapping")
        mapping = parse_parameter_mapping(root, mapping_origin)
    return ParameterBinding(parameter_set, mapping, node.get("prefix", ""), mapping_origin)


def _read_component(node, directory, source_folder=False):
    name, source = node.get("name"), node.get("source")
    if not name or not source:
        raise SSPError(f"component {name!r}: needs a name and a source")
    kind = node.get("type", "application/x-fmu-sharedlibrary")
    if kind != "application/x-fmu-sharedlibrary":
        raise SSPError(f"component {name!r}: type {kind!r} is not supported (FMUs only)")
    fmu_path = package_file(directory, source, f"component {name!r}")
    if not fmu_path.is_file():
        raise _missing(directory, source, f"component {name!r}: FMU", source_folder)
    connectors = {}
    for connector_node in node.iterfind(f"{{{SSD}}}Connectors/{{{SSD}}}Connector"):
        connector = _read_connector(connector_node, name)
        connectors[connector.name] = connector
    bindings = [_read_binding(binding, directory, f"component {name!r}", source_folder)
                for binding in node.iterfind(f"{{{SSD}}}ParameterBindings/{{{SSD}}}ParameterBinding")]
    return Component(name, source, fmu_path, connectors, bindings)


def _read_connection(node):
    connection = Connection(node.get("startElement"), node.get("startConnector"),
                            node.get("endElement"), node.get("endConnector"))
    if not connection.start_element or not connection.end_element:
        raise SSPError(f"{connection.label}: connections to the system's own connectors are not supported")
    linear = node.find(f"{{{SSC}}}LinearTransformation")
    conversion = node.find(f"{{{SSC}}}UnitConversion")
    if linear is not None:
        connection.transformation = LinearTransformation.from_element(linear, connection.label)
    elif conversion is not None:
        connection.transformation = UnitConversion(conversion.get("unit"))
    return connection


def _step_sizes(root):
    """``{annotation type: step size}`` of every step-size annotation in the ssd."""
    found = {}
    node = root.find(f"{{{SSD}}}DefaultExperiment")
    annotations = [] if node is None else list(node.iterfind(f"{{{SSD}}}Annotations/{{{SSC}}}Annotation"))
    for annotation in annotations:
        tag, attribute = STEP_SIZE_ANNOTATIONS.get(annotation.get("type"), (None, None))
        for element in annotation.iter(tag) if tag else ():
            found[annotation.get("type")] = _float_attribute(element, attribute, f"{annotation.get('type')} annotation")
    system = root.find(f"{{{SSD}}}System")
    for annotation in system.iterfind(f"{{{SSD}}}Annotations/{{{SSC}}}Annotation") if system is not None else ():
        if annotation.get("type") != OMS_ANNOTATION:
            continue
        for element in annotation.iter():
            if etree.QName(element).localname == "FixedStepMaster" and element.get("stepSize") is not None:
                found[OMS_ANNOTATION] = _float_attribute(element, "stepSize", f"{OMS_ANNOTATION} annotation")
    return found


def _read_default_experiment(root):
    node = root.find(f"{{{SSD}}}DefaultExperiment")
    experiment = DefaultExperiment()
    steps = _step_sizes(root)
    if len(set(steps.values())) > 1:
        raise SSPError(f"step-size annotations disagree: {', '.join(f'{k} {v!r}' for k, v in steps.items())}")
    experiment.step_size = next(iter(steps.values()), None)
    if node is None:
        return experiment
    label = "ssd:DefaultExperiment"
    experiment.start_time = _float_attribute(node, "startTime", label) or 0.0
    experiment.stop_time = _float_attribute(node, "stopTime", label)
    return experiment


def read_system_structure(directory, variant=None, source_folder=True):
    """Read ``SystemStructure.ssd`` (or ``<variant>.ssd``) from an unpacked package directory.

    Parameters
    ----------
    directory : path-like
        Directory holding SystemStructure.ssd.
    variant : str, optional
        Read ``<variant>.ssd`` instead.
    source_folder : bool
        A folder the user gave (not an extracted archive): a missing file the
        package build writes is reported with the build command.

    Returns
    -------
    SystemStructure

    Raises
    ------
    SSPError
        For a missing or malformed ssd, missing FMU or parameter file,
        a nested system or an unsupported element.
    """
    directory = Path(directory)
    ssd_name = DEFAULT_SSD if variant is None else f"{variant}.ssd"
    if variant is not None and not (directory / ssd_name).is_file():
        others = sorted(p.stem for p in directory.glob("*.ssd") if p.name != DEFAULT_SSD)
        raise SSPError(f"unknown variant {variant!r} (the package has {', '.join(map(repr, others)) or 'none'})")
    root = load_xml(directory / ssd_name, "package")
    if root.tag != f"{{{SSD}}}SystemStructureDescription":
        raise SSPError("SystemStructure.ssd: root is not an ssd:SystemStructureDescription")
    system = root.find(f"{{{SSD}}}System")
    if system is None:
        raise SSPError("SystemStructure.ssd: no ssd:System")
    components = {}
    for node in system.iterfind(f"{{{SSD}}}Elements/*"):
        kind = etree.QName(node).localname
        if kind != "Component":
            raise SSPError(f"element {node.get('name')!r}: ssd:{kind} is not supported (flat systems only)")
        component = _read_component(node, directory, source_folder)
        if component.name in components:
            raise SSPError(f"component {component.name!r}: defined twice")
        components[component.name] = component
    connections = [_read_connection(node) for node in system.iterfind(f"{{{SSD}}}Connections/{{{SSD}}}Connection")]
    system_bindings = [_read_binding(node, directory, "system", source_folder)
                       for node in system.iterfind(f"{{{SSD}}}ParameterBindings/{{{SSD}}}ParameterBinding")]
    units = {}
    for node in root.iterfind(f"{{{SSD}}}Units/{{{SSC}}}Unit"):
        unit = Unit.from_element(node)
        units[unit.name] = unit
    return SystemStructure(root.get("name", ""), root.get("version", ""), system.get("name", ""),
                           components, connections, units, _read_default_experiment(root), directory,
                           system_bindings, ssd_name)


def open_package(path, variant=None):
    """Open a ``.ssp`` archive or an unpacked package directory.

    Parameters
    ----------
    path : path-like
        A ``.ssp`` (zip) file or a directory with SystemStructure.ssd.
    variant : str, optional
        Open the variant ``<variant>.ssd`` instead of SystemStructure.ssd.

    Returns
    -------
    SystemStructure
        For an archive, the extraction directory is removed when the
        returned object is garbage-collected.
    """
    path = Path(path)
    if path.is_dir():
        return read_system_structure(path, variant)
    if not path.is_file():
        raise SSPError(f"package {str(path)!r} not found")
    if not zipfile.is_zipfile(path):
        raise SSPError(f"package {path.name!r} is not a zip archive")
    temporary = tempfile.TemporaryDirectory(prefix="ssp_")
    with zipfile.ZipFile(path) as archive:
        archive.extractall(temporary.name)
    structure = read_system_structure(temporary.name, variant, source_folder=False)
    structure._temporary = temporary
    return structure
