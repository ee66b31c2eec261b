"""Checking a system structure against the FMUs' model descriptions.

:func:`plan_system` reads every FMU's modelDescription.xml and returns a
:class:`SystemPlan` in which each connection and parameter is resolved to a
variable of known type, with unit conversions turned into linear
transformations.  Every inconsistency raises :class:`SSPError` naming the
element: unknown component or connector, a connector that is not a variable
of its FMU, causality or type mismatches, units that differ without a
transformation, parameter bindings to unknown variables or outside the
variable's min/max.
"""

from dataclasses import dataclass, field, replace

from fmpy import read_model_description

from .errors import SSPError
from .parameter_files import ResolvedParameter, resolve_binding
from .units import LinearTransformation, UnitConversion

START_KINDS = ("output", "calculatedParameter", "parameter")
END_KINDS = ("input", "parameter")


@dataclass
class ComponentPlan:
    """A component with its model description and validated parameter values."""

    name: str
    fmu_path: object
    model_description: object
    variables: dict
    parameters: list[ResolvedParameter] = field(default_factory=list)


@dataclass
class ConnectionPlan:
    """A validated connection: start and end variables, type, transformation."""

    label: str
    type_name: str
    start_component: str
    start_variable: object
    end_component: str
    end_variable: object
    transformation: LinearTransformation | None

    @property
    def start_name(self):
        """``'Component.variable'`` of the start."""
        return f"{self.start_component}.{self.start_variable.name}"

    @property
    def end_name(self):
        """``'Component.variable'`` of the end."""
        return f"{self.end_component}.{self.end_variable.name}"


@dataclass
class SystemPlan:
    """Everything a master needs: components in ssd order and connections."""

    structure: object
    components: dict[str, ComponentPlan]
    connections: list[ConnectionPlan]
    parameter_set: str | None


def variable_unit(variable):
    """Unit of an FMU variable, from its own attribute or its declared type."""
    if getattr(variable, "unit", None):
        return variable.unit
    declared = getattr(variable, "declaredType", None)
    return getattr(declared, "unit", None) if declared is not None else None


def _bounds(variable):
    declared = getattr(variable, "declaredType", None)
    low = variable.min if getattr(variable, "min", None) is not None else getattr(declared, "min", None)
    high = variable.max if getattr(variable, "max", None) is not None else getattr(declared, "max", None)
    return (float(low) if low is not None else None, float(high) if high is not None else None)


def _check_connector(component, connector, variable):
    label = f"component {component.name!r}: connector {connector.name!r}"
    if variable is None:
        raise SSPError(f"{label} is not a variable of {component.source}")
    kind = "input" if connector.kind == "inout" else connector.kind
    if variable.causality != kind:
        raise SSPError(f"{label} is declared {connector.kind} but is {variable.causality} in {component.source}")
    if connector.type_name and connector.type_name != variable.type:
        raise SSPError(f"{label} is ssc:{connector.type_name} but {variable.type} in {component.source}")
    fmu_unit = variable_unit(variable)
    if connector.unit and fmu_unit and connector.unit != fmu_unit:
        raise SSPError(f"{label} has unit {connector.unit!r} but {fmu_unit!r} in {component.source}")


def _resolve_end(connection, end, structure, plans):
    element = getattr(connection, f"{end}_element")
    connector_name = getattr(connection, f"{end}_connector")
    if element not in structure.components:
        raise SSPError(f"{connection.label}: unknown component {element!r}")
    component = structure.components[element]
    connector = component.connectors.get(connector_name)
    if connector is None:
        raise SSPError(f"{connection.label}: component {element!r} has no connector {connector_name!r}")
    return component, connector, plans[element].variables[connector_name]


def _plan_connection(connection, structure, plans):
    start_component, start, start_variable = _resolve_end(connection, "start", structure, plans)
    end_component, end, end_variable = _resolve_end(connection, "end", structure, plans)
    if start.kind not in START_KINDS:
        raise SSPError(f"{connection.label}: start connector {start_component.name}.{start.name} is an {start.kind}")
    if end.kind not in END_KINDS and end.kind != "inout":
        raise SSPError(f"{connection.label}: end connector {end_component.name}.{end.name} is an {end.kind}")
    if start_variable.type != end_variable.type:
        raise SSPError(f"{connection.label}: types differ ({start_variable.type} -> {end_variable.type})")
    start_unit = start.unit or variable_unit(start_variable)
    end_unit = end.unit or variable_unit(end_variable)
    transformation = connection.transformation
    if transformation is not None and start_variable.type != "Real":
        raise SSPError(f"{connection.label}: a transformation needs Real connectors")
    if isinstance(transformation, UnitConversion):
        if transformation.unit != end_unit:
            raise SSPError(f"{connection.label}: UnitConversion to {transformation.unit!r} "
                           f"but the end unit is {end_unit!r}")
        transformation = transformation.as_linear(start_unit, structure.units, connection.label)
    elif transformation is None and start_unit and end_unit and start_unit != end_unit:
        raise SSPError(f"{connection.label}: unit mismatch {start_unit!r} -> {end_unit!r} "
                       "without a LinearTransformation or UnitConversion")
    return ConnectionPlan(connection.label, start_variable.type, start_component.name, start_variable,
                          end_component.name, end_variable, transformation)


def _check_parameter(component, parameter, variables):
    label = f"component {component.name!r}: {parameter.origin}"
    variable = variables.get(parameter.variable)
    if variable is None:
        raise SSPError(f"{label}: unknown variable {parameter.variable!r} in {component.source}")
    if variable.causality not in ("parameter", "input") and variable.initial not in ("exact", "approx"):
        raise SSPError(f"{label}: variable {parameter.variable!r} is {variable.causality} and cannot be set")
    if parameter.type_name != variable.type and not (parameter.type_name == "Integer" and variable.type == "Real"):
        raise SSPError(f"{label}: a {parameter.type_name} value for {variable.type} variable {parameter.variable!r}")
    fmu_unit = variable_unit(variable)
    if parameter.unit and fmu_unit and parameter.unit != fmu_unit:
        raise SSPError(f"{label}: unit {parameter.unit!r} but {parameter.variable!r} is in {fmu_unit!r} "
                       "(map it with a LinearTransformation or UnitConversion)")
    if variable.type in ("Real", "Integer"):
        low, high = _bounds(variable)
        value = parameter.value
        if (low is not None and value < low) or (high is not None and value > high):
            raise SSPError(f"{label}: value {value:g} for {parameter.variable!r} is outside "
                           f"[{low if low is not None else '-inf'}, {high if high is not None else 'inf'}]")


def plan_system(structure, parameter_set=None):
    """Validate a system structure and resolve it for simulation.

    Parameters
    ----------
    structure : SystemStructure
        As returned by :func:`~crane_cosim.ssp.ssd_reader.open_package`.
    parameter_set : str, optional
        Apply only the parameter bindings whose ``ssv:ParameterSet`` has this
        name; by default every binding is applied, in document order (later
        bindings override earlier ones), the system's bindings after the
        components' (they take precedence, SSP 1.0).

    Returns
    -------
    SystemPlan

    Raises
    ------
    SSPError
        Naming the first inconsistent element.
    """
    if parameter_set is not None and parameter_set not in structure.parameter_set_names():
        raise SSPError(f"unknown parameter set {parameter_set!r} (the package has "
                       f"{', '.join(map(repr, structure.parameter_set_names())) or 'none'})")
    plans = {}
    for component in structure.components.values():
        try:
            description = read_model_description(str(component.fmu_path), validate=False)
        except Exception as error:  # fmpy raises plain Exception for broken FMUs
            raise SSPError(f"component {component.name!r}: cannot read {component.source} ({error})") from None
        if description.coSimulation is None:
            raise SSPError(f"component {component.name!r}: {component.source} has no CoSimulation interface")
        by_name = {variable.name: variable for variable in description.modelVariables}
        plans[component.name] = ComponentPlan(component.name, component.fmu_path, description, by_name)
        for connector in component.connectors.values():
            _check_connector(component, connector, by_name.get(connector.name))
        for binding in component.parameter_bindings:
            if parameter_set is not None and binding.parameter_set.name != parameter_set:
                continue
            for parameter in resolve_binding(binding, structure.units):
                _check_parameter(component, parameter, by_name)
                plans[component.name].parameters.append(parameter)
    # system-level bindings come last: SSP 1.0 gives them precedence over component bindings
    for binding in structure.system_bindings:
        if parameter_set is not None and binding.parameter_set.name != parameter_set:
            continue
        for parameter in resolve_binding(binding, structure.units):
            component_name, _, variable = parameter.variable.partition(".")
            if component_name not in structure.components or not variable:
                raise SSPError(f"system ParameterBinding: {parameter.origin}: {parameter.variable!r} names no "
                               f"component variable (Component.variable; components: "
                               f"{', '.join(structure.components)})")
            component = structure.components[component_name]
            resolved = replace(parameter, variable=variable)
            _check_parameter(component, resolved, plans[component_name].variables)
            plans[component_name].parameters.append(resolved)
    connections = [_plan_connection(connection, structure, plans) for connection in structure.connections]
    seen_ends = {}
    for connection in connections:
        if connection.end_name in seen_ends:
            raise SSPError(f"{connection.label}: input {connection.end_name} is already driven by "
                           f"{seen_ends[connection.end_name]}")
        seen_ends[connection.end_name] = connection.start_name
    return SystemPlan(structure, plans, connections, parameter_set)
