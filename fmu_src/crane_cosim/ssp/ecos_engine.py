"""Running a package in Ecos (PyPI ``ecospy``), the independent SSP engine.

Ecos 0.7 reads SSP 1.0 with a narrow parser: one binding per component, no
prefix, no mapping, parameter sets applied by name (``EcosSimulation.init``).
A package within those limits whose bindings in the system all name one set
(the shipped packages: every set is named after its system) is given to Ecos
*as written* (:func:`ecos_reads_as_written`; a variant through a directory of
links whose SystemStructure.ssd is the variant's file) and initialized with
that set.  Any other package is run from an *Ecos-ready* copy (a directory,
which Ecos accepts in place of an archive) that Ecos parses as intended:

* literal ``ssd:``/``ssc:``/``ssv:`` prefixes (Ecos matches element names
  as text, not by namespace) and ``version="1.0"``;
* a flat system, connectors typed with ``ssc:Real`` etc.;
* every connection transformation as ``ssc:LinearTransformation`` with both
  ``factor`` and ``offset`` written (Ecos defaults a missing factor to 0);
  ``ssc:UnitConversion`` is turned into its factor and offset;
* Ecos does not read ``.ssm`` mappings nor apply several bindings, so the
  parameters resolved by :func:`~crane_cosim.ssp.validation.plan_system`
  (mappings, transformations and the chosen parameter set applied) go into
  one inline ``ssv:ParameterSet`` named :data:`ECOS_PARAMETER_SET`, which
  is passed to ``EcosSimulation.init``.

Ecos's ``fixed_step_algorithm`` is a Jacobi scheme: every instance sets its
inputs, steps and reads its outputs, then all connections are transferred.
The run is driven with ``step(1)`` per macro step rather than
``step_until`` (whose ``while t < t_end`` loop on an accumulated time can
take one step too many); Ecos's own clock accumulates ``t += h``, but the
result rows carry the exact grid times of the runner.

Parameters: Ecos applies a parameter set only when ``init`` names it, and
applies nothing, without a word, when it names none (or another); so the
engine always names one (the package's own set, or :data:`ECOS_PARAMETER_SET`)
and after ``init`` reads every bound parameter back, failing the run if one does
not hold the package's value.

Failures: Ecos 0.7 ignores the status of ``fmi2DoStep`` (a refusing FMU just
keeps its values) and passes no FMU log messages on.  Ecos runs in the
process that builds this engine (the runner's child process,
:mod:`~crane_cosim.ssp.engine_process`), and the shipped FMUs are pythonfmu FMUs whose Python slaves log
through ``pythonfmu.Fmi2Slave.log``; while the engine runs, that method also
hands every message of status error or fatal to :class:`PythonfmuErrors`, and
a step after which an FMU has logged one fails with the FMU's first message.
An FMU of another kind that refuses a step without such a message goes
unnoticed in Ecos (use the fmpy or libcosim engine for it).
"""

import os
import tempfile
from pathlib import Path

from lxml import etree

from .errors import SSPError

ECOS_PARAMETER_SET = "resolved"
"""Name of the single parameter set in the Ecos-ready package."""

_NAMESPACES = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
}


def ecos_identifier(full_name):
    """Ecos 0.7 names a variable ``'Component::variable'`` (the runner: ``'Component.variable'``)."""
    component, variable = full_name.split(".", 1)
    return f"{component}::{variable}"


def _element(parent, prefixed_tag, **attributes):
    prefix, tag = prefixed_tag.split(":")
    node = etree.SubElement(parent, f"{{{_NAMESPACES[prefix]}}}{tag}")
    for key, value in attributes.items():
        node.set(key, value)
    return node


def _value_text(value):
    if isinstance(value, bool):
        return "true" if value else "false"
    return repr(value) if isinstance(value, float) else str(value)


def ecos_ready_ssd(plan):
    """The SystemStructure.ssd that Ecos 0.7 parses as intended.

    Parameters
    ----------
    plan : SystemPlan

    Returns
    -------
    lxml.etree._ElementTree
    """
    structure = plan.structure
    root = etree.Element(f"{{{_NAMESPACES['ssd']}}}SystemStructureDescription", nsmap=_NAMESPACES)
    root.set("name", structure.name or "system")
    root.set("version", "1.0")
    system = _element(root, "ssd:System", name=structure.system_name or "system")
    elements = _element(system, "ssd:Elements")
    for name, component in structure.components.items():
        node = _element(elements, "ssd:Component", name=name, source=component.source)
        connectors = _element(node, "ssd:Connectors")
        variables = plan.components[name].variables
        for connector in component.connectors.values():
            kind = "input" if connector.kind == "inout" else connector.kind
            child = _element(connectors, "ssd:Connector", name=connector.name, kind=kind)
            _element(child, f"ssc:{variables[connector.name].type}")
        parameters = plan.components[name].parameters
        if parameters:
            bindings = _element(node, "ssd:ParameterBindings")
            values = _element(_element(bindings, "ssd:ParameterBinding"), "ssd:ParameterValues")
            parameter_set = _element(values, "ssv:ParameterSet", version="1.0", name=ECOS_PARAMETER_SET)
            listed = _element(parameter_set, "ssv:Parameters")
            for parameter in parameters:
                type_name = variables[parameter.variable].type
                entry = _element(listed, "ssv:Parameter", name=parameter.variable)
                _element(entry, f"ssv:{type_name}", value=_value_text(parameter.value))
    connections = _element(system, "ssd:Connections")
    for connection in plan.connections:
        node = _element(connections, "ssd:Connection", startElement=connection.start_component,
                        startConnector=connection.start_variable.name, endElement=connection.end_component,
                        endConnector=connection.end_variable.name)
        if connection.transformation is not None:
            _element(node, "ssc:LinearTransformation", factor=repr(float(connection.transformation.factor)),
                     offset=repr(float(connection.transformation.offset)))
    experiment = structure.default_experiment
    attributes = {"startTime": repr(float(experiment.start_time))}
    if experiment.stop_time is not None:
        attributes["stopTime"] = repr(float(experiment.stop_time))
    _element(root, "ssd:DefaultExperiment", **attributes)
    return etree.ElementTree(root)


def ecos_reads_as_written(plan):
    """The one parameter-set name Ecos initializes the package with as written, or None.

    None when Ecos would not read the package as the runner does (more than
    one binding per component, a prefix, a mapping, system-level bindings,
    bindings naming different sets, transformed connections, inout
    connectors) or a parameter set is chosen.
    """
    structure = plan.structure
    if plan.parameter_set is not None or structure.system_bindings:
        return None
    names = set()
    for component in structure.components.values():
        if any(c.kind == "inout" for c in component.connectors.values()):
            return None
        if len(component.parameter_bindings) > 1:
            return None
        for binding in component.parameter_bindings:
            if binding.prefix or binding.mapping:
                return None
            names.add(binding.parameter_set.name)
    if len(names) != 1 or any(c.transformation is not None for c in structure.connections):
        return None
    name = names.pop()
    return name or None         # a set without a name: Ecos could not be told to apply it


def _as_written_directory(structure, directory):
    """``structure.directory`` itself, or for a variant a directory of links whose
    SystemStructure.ssd is the variant's .ssd (Ecos reads only that name)."""
    if structure.ssd_name == "SystemStructure.ssd":
        return structure.directory
    directory = Path(directory)
    for entry in structure.directory.iterdir():
        if entry.suffix != ".ssd":
            os.symlink(entry.resolve(), directory / entry.name)
    os.symlink((structure.directory / structure.ssd_name).resolve(), directory / "SystemStructure.ssd")
    return directory


def write_ecos_package(plan, directory):
    """Write the Ecos-ready package into ``directory`` (FMUs are symlinked).

    Returns
    -------
    pathlib.Path
        The package directory.
    """
    directory = Path(directory)
    for component in plan.structure.components.values():
        target = directory / component.source
        target.parent.mkdir(parents=True, exist_ok=True)
        if not target.exists():
            os.symlink(Path(component.fmu_path).resolve(), target)
    ecos_ready_ssd(plan).write(str(directory / "SystemStructure.ssd"), xml_declaration=True,
                               encoding="UTF-8", pretty_print=True)
    return directory


class PythonfmuErrors:
    """Error messages logged by the in-process pythonfmu slaves while installed.

    Wraps ``pythonfmu.fmi2slave.Fmi2Slave.log`` (the original still runs) for
    every pythonfmu slave in this process, so one Ecos run at a time;
    :meth:`remove` restores it.
    """

    def __init__(self):
        from pythonfmu.enums import Fmi2Status
        from pythonfmu.fmi2slave import Fmi2Slave

        self.messages = []
        self._class = Fmi2Slave
        self._original = Fmi2Slave.log
        threshold = int(Fmi2Status.error)
        original, messages = self._original, self.messages

        def log(slave, msg, status=Fmi2Status.ok, category=None, debug=None):
            if int(status) >= threshold:
                messages.append(" ".join(str(msg).split()))
            return original(slave, msg, status, category, debug)

        Fmi2Slave.log = log

    def remove(self):
        """Put the original ``Fmi2Slave.log`` back."""
        if self._original is not None:
            self._class.log = self._original
            self._original = None


class EcosEngine:
    """Runs a :class:`~crane_cosim.ssp.validation.SystemPlan` in Ecos.

    Parameters
    ----------
    plan : SystemPlan
    recorded : sequence of str
        ``'Component.variable'`` names read after each step.
    step_size : float
        Macro step size given to ``EcosSimulation``.
    """

    def __init__(self, plan, recorded, step_size):
        try:
            from ecospy import EcosLib, EcosSimulation
        except ImportError as error:
            raise SSPError(f"the Ecos engine needs ecospy ({error})") from None
        EcosLib.set_log_level("warn")
        self.plan = plan
        self.recorded = list(recorded)
        self._types = {}
        for full_name in self.recorded:
            component, variable = full_name.split(".", 1)
            self._types[full_name] = plan.components[component].variables[variable].type
            if self._types[full_name] == "Enumeration":
                raise SSPError(f"{full_name!r} is an Enumeration: Ecos 0.7 has no property for those "
                               "(record it with the fmpy engine)")
        self._directory = tempfile.TemporaryDirectory(prefix="ecos_ssp_")
        self._errors = PythonfmuErrors()
        self.as_written_set = ecos_reads_as_written(plan)
        if self.as_written_set is not None:
            package = _as_written_directory(plan.structure, self._directory.name)
        else:
            package = write_ecos_package(plan, self._directory.name)
        try:
            self.simulation = EcosSimulation(step_size, ssp_path=str(package))
        except Exception as error:
            self._errors.remove()
            raise SSPError(f"Ecos could not load the package: {error}") from None
        self._has_parameters = any(component.parameters for component in plan.components.values())

    def read_recorded(self):
        """Values of the recorded variables as Ecos holds them."""
        getters = {"Real": self.simulation.get_real, "Integer": self.simulation.get_integer,
                   "Enumeration": self.simulation.get_integer, "Boolean": self.simulation.get_bool,
                   "String": self.simulation.get_string}
        return {name: getters[self._types[name]](ecos_identifier(name)) for name in self.recorded}

    def initialize(self, start_time, stop_time):
        """``EcosSimulation.init`` with the package's set (as written) or the resolved one."""
        if self.as_written_set is not None:
            parameter_set = self.as_written_set
        else:
            parameter_set = ECOS_PARAMETER_SET if self._has_parameters else None
        if not self.simulation.init(start_time, parameter_set):
            from ecospy import EcosLib
            said = self._errors.messages[0] if self._errors.messages else EcosLib.get_last_error() or "no message"
            raise RuntimeError(f"Ecos could not initialize the system: {said}")
        self._check_parameters(parameter_set)

    def _check_parameters(self, parameter_set):
        """Every bound parameter holds the package's value after ``init``.

        Ecos applies a set only by its name and, given none or another, applies
        nothing without a word; reading the parameters back makes that an error.
        """
        getters = {"Real": self.simulation.get_real, "Integer": self.simulation.get_integer,
                   "Boolean": self.simulation.get_bool, "String": self.simulation.get_string}
        for name, component in self.plan.components.items():
            final = {parameter.variable: parameter.value for parameter in component.parameters}  # last wins
            for variable_name, value in final.items():
                variable = component.variables[variable_name]
                # inputs' start values may be overwritten; Ecos 0.7 shows no Enumeration
                if variable.causality != "parameter" or variable.type not in getters:
                    continue
                held = getters[variable.type](ecos_identifier(f"{name}.{variable_name}"))
                if held != value:
                    raise RuntimeError(f"Ecos did not apply the parameter {name}.{variable_name} "
                                       f"(set {parameter_set!r}): the FMU holds {held!r}, the package says "
                                       f"{value!r}")

    def step(self, time, step_size):
        """One Ecos step (``step(1)``); ``time`` and ``step_size`` are Ecos's own.

        Raises
        ------
        RuntimeError
            If an FMU has logged an error (it then refuses its steps), with its first message.
        """
        if not self._errors.messages:
            self.simulation.step(1)
        if self._errors.messages:
            raise RuntimeError(f"Ecos step from t={time:g} s: an FMU refused: {self._errors.messages[0]}")

    def close(self):
        """Terminate and free the Ecos simulation, remove the package copy."""
        self._errors.remove()
        simulation = getattr(self, "simulation", None)
        if simulation is not None:
            try:
                simulation.terminate()
            finally:
                simulation.free()
                self.simulation = None
        self._directory.cleanup()
